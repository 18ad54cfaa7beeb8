// SPDX-License-Identifier: MIT
// See iio_rate_plan.h.
#include "driver/iio_rate_plan.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace acceld::driver {
namespace {

bool near(double a, double b, double relative)
{
    return std::abs(a - b) <= relative * std::max(std::abs(a), std::abs(b));
}

} // namespace

const char* to_string(IioMode mode)
{
    switch (mode) {
    case IioMode::kNone:
        return "none";
    case IioMode::kSysfs:
        return "sysfs";
    case IioMode::kBuffer:
        return "buffer";
    }
    return "unknown";
}

double choose_sampling_frequency(int output_hz, const std::vector<double>& available)
{
    if (available.empty() || output_hz <= 0)
        return 0;
    for (int n = 1; n <= 8; ++n)
        for (double f : available)
            if (near(f, static_cast<double>(n) * output_hz, 1e-3))
                return f;
    for (double f : available)
        if (f >= 2.0 * output_hz)
            return f;
    return available.back();
}

RatePlan plan_iio_rate(int output_hz, double device_hz, IioMode mode, int buffer_length)
{
    RatePlan plan;
    plan.output_hz = output_hz;
    plan.rate_code = 0;
    if (output_hz <= 0)
        return plan;
    if (mode == IioMode::kBuffer && device_hz > 0) {
        plan.native_hz = device_hz;
        plan.averaging = device_hz / output_hz;
        plan.integer_ratio = near(plan.averaging, std::round(plan.averaging), 1e-6);
        const int block = std::max(1, static_cast<int>(plan.averaging + 1e-9));
        const int per_service = std::max(1, static_cast<int>(std::ceil(output_hz / kMaxServiceHz)));
        plan.watermark = std::clamp(block * per_service, 1, std::max(1, buffer_length / 2));
        plan.service_hz = plan.native_hz / plan.watermark;
        plan.fifo_slack_s
            = buffer_length > plan.watermark ? (buffer_length - plan.watermark) / plan.native_hz : 0;
        return plan;
    }
    // Polls at a whole multiple of the output rate, as many per output sample as the device makes new
    // samples in that time: polling faster than the device would only average repeats.
    const int n
        = device_hz > 0 ? std::clamp(static_cast<int>(std::floor(device_hz / output_hz + 1e-9)), 1, 8) : 1;
    plan.averaging = n;
    plan.integer_ratio = true;
    plan.native_hz = static_cast<double>(n) * output_hz;
    plan.watermark = 1;
    plan.service_hz = plan.native_hz;
    // Nothing overflows: a late poll reads the value then.
    plan.fifo_slack_s = std::numeric_limits<double>::infinity();
    return plan;
}

} // namespace acceld::driver
