// SPDX-License-Identifier: MIT
// The choice of native rate, averaging factor and watermark for an output rate.
#include "driver/rate_plan.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <string>

#include "driver/adxl345_registers.h"

namespace acceld::driver {

Result<RatePlan> plan_rate(int output_hz)
{
    if (output_hz < kMinOutputHz || output_hz > kMaxOutputHz)
        return Error(EINVAL,
            "output rate " + std::to_string(output_hz) + " Hz is outside " + std::to_string(kMinOutputHz)
                + ".." + std::to_string(kMaxOutputHz) + " Hz");
    RatePlan plan;
    plan.output_hz = output_hz;
    const uint64_t r1024 = static_cast<uint64_t>(output_hz) * 1024;
    int chosen = -1;
    for (int n = 1; n <= 8 && chosen < 0; ++n)
        for (uint8_t code = 0; code < adxl345::kRateCodes; ++code)
            if (adxl345::rate_hz_x1024(code) == r1024 * static_cast<uint64_t>(n)) {
                chosen = code;
                plan.averaging = n;
                plan.integer_ratio = true;
                break;
            }
    if (chosen < 0) {
        for (uint8_t code = 0; code < adxl345::kRateCodes; ++code)
            if (adxl345::rate_hz_x1024(code) >= 2 * r1024) {
                chosen = code;
                break;
            }
        if (chosen < 0)
            chosen = adxl345::kRateCodes - 1;
        plan.integer_ratio = false;
        plan.averaging = adxl345::kRateHz[static_cast<size_t>(chosen)] / output_hz;
    }
    plan.rate_code = static_cast<uint8_t>(chosen);
    plan.native_hz = adxl345::kRateHz[plan.rate_code];
    // Whole output samples per interrupt (the smaller block size when blocks alternate), and half the
    // FIFO at most, so that a late service still has 16 samples of room before an overrun.
    const int block = std::max(1, static_cast<int>(plan.averaging));
    const int per_service = std::max(1, static_cast<int>(std::ceil(output_hz / kMaxServiceHz)));
    plan.watermark = std::clamp(block * per_service, 1, static_cast<int>(adxl345::kFifoDepth / 2));
    plan.service_hz = plan.native_hz / plan.watermark;
    plan.fifo_slack_s
        = static_cast<double>(static_cast<int>(adxl345::kFifoDepth) - plan.watermark) / plan.native_hz;
    return plan;
}

} // namespace acceld::driver
