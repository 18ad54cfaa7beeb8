// SPDX-License-Identifier: MIT
// How a requested output rate is produced from the ADXL345's native data rates: which rate code,
// how many device samples go into each output sample, and the FIFO watermark (docs/SAMPLING.md).
#pragma once

#include <cstdint>

#include "common/status.h"

namespace acceld::driver {

struct RatePlan {
    int output_hz = 0; // the rate asked for, 1..3200
    uint8_t rate_code = 0; // BW_RATE rate code
    double native_hz = 0; // the device's output data rate for that code
    // Device samples per output sample: exact when native_hz is an integer multiple of output_hz;
    // otherwise the mean block size of the time-bin averaging (blocks then alternate in size).
    double averaging = 1;
    bool integer_ratio = true;
    int watermark = 1; // FIFO_CTL samples: a Watermark interrupt after this many entries
    double service_hz = 0; // how often the FIFO is serviced (interrupts or timer polls)
    // How long the FIFO can go unserviced after a Watermark interrupt before it overflows: its 32
    // entries less the watermark, at the native rate.
    double fifo_slack_s = 0;
};

inline constexpr int kMinOutputHz = 1;
inline constexpr int kMaxOutputHz = 3200;

// The watermark holds whole output samples, as few as keep interrupts at or below this rate: at low
// rates every output sample is read as soon as its last device sample is in the FIFO (the lowest
// latency), at high rates several arrive together so the interrupt rate stays bounded.
inline constexpr double kMaxServiceHz = 100.0;

// A native rate N * R with N in 1..8 when one exists (the smallest such N), else the smallest native
// rate of at least 2 R with time-bin averaging. Fails with EINVAL outside 1..3200 Hz.
Result<RatePlan> plan_rate(int output_hz);

} // namespace acceld::driver
