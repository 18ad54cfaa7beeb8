// SPDX-License-Identifier: MIT
// How an output rate is made from an IIO device's samples: the sampling frequency to ask of its driver,
// and the polls or scans averaged into each output sample, by the ADXL345 sampler's rule (rate_plan.h).
#pragma once

#include <cstdint>
#include <vector>

#include "driver/rate_plan.h"

namespace acceld::driver {

enum class IioMode : uint8_t {
    kNone, // not streaming yet
    kSysfs, // in_accel_{x,y,z}_raw read on the daemon's timer
    kBuffer, // scans read from /dev/iio:deviceN as the trigger fills the buffer
};
const char* to_string(IioMode mode); // "none", "sysfs", "buffer"

// The sampling frequency to ask for, from the driver's list: N x output_hz for the smallest N in 1..8
// the list holds (the ADXL345 sampler's rule), else the smallest listed rate of at least 2 x output_hz,
// else the fastest listed. 0 when the list is empty.
double choose_sampling_frequency(int output_hz, const std::vector<double>& available);

// How output_hz is made from device samples at `device_hz` (0: unknown). Sysfs polling reads at a
// whole multiple N of output_hz (N = device_hz / output_hz, 1..8) and averages N polls; buffer mode
// averages the scans as they come (time-bin averaging when device_hz is no multiple), `buffer_length`
// scans of kernel buffer.
RatePlan plan_iio_rate(int output_hz, double device_hz, IioMode mode, int buffer_length = 0);

} // namespace acceld::driver
