// SPDX-License-Identifier: MIT
// What the sampler publishes: one output sample, in raw sensor counts and the sensor's own frame.
#pragma once

#include <array>
#include <cstdint>
#include <type_traits>

namespace acceld::driver {

struct Sample {
    enum Flags : uint16_t {
        kSaturated = 1u << 0, // a device sample in the block sat at the end of the range
        kAfterGap = 1u << 1, // device samples were lost just before this one (overrun, re-init)
    };

    uint64_t seq = 0; // output sample number; a jump means samples were lost
    int64_t mono_ns = 0; // CLOCK_MONOTONIC time of the block's newest device sample
    std::array<double, 3> counts {}; // mean raw counts per axis over the block
    uint16_t averaged = 0; // device samples averaged into this one
    uint16_t flags = 0;
};
static_assert(std::is_trivially_copyable_v<Sample>);

// One device sample as the ADXL345 delivered it, at its native rate, before any averaging: what the
// sampler's device tap (Sampler::tap_device_samples) publishes for noise measurements.
struct DeviceSample {
    uint64_t seq = 0; // device sample number; advances past lost samples, so a jump means a loss
    int64_t mono_ns = 0; // CLOCK_MONOTONIC time given to it on the reconstructed timeline
    std::array<int16_t, 3> counts {}; // raw counts per axis, sensor frame
    uint16_t flags = 0; // Sample::kSaturated, Sample::kAfterGap
};
static_assert(std::is_trivially_copyable_v<DeviceSample>);

} // namespace acceld::driver
