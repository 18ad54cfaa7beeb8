// SPDX-License-Identifier: MIT
// See reading.h.
#include "calib/reading.h"

#include <cmath>
#include <numbers>

namespace acceld::calib {

Tilt tilt_of(const Vec3& g)
{
    // Multiplied then divided, in this order, as every published figure was computed.
    return { std::atan2(-g.x(), std::hypot(g.y(), g.z())) * 180.0 / std::numbers::pi,
        std::atan2(g.y(), g.z()) * 180.0 / std::numbers::pi,
        std::atan2(std::hypot(g.x(), g.y()), g.z()) * 180.0 / std::numbers::pi };
}

CalibratedReading read_counts(const std::array<double, 3>& counts, const Coefficients* coefficients,
    double lsb_per_g, const Eigen::Matrix3d& mount, const Eigen::Matrix3d* reference)
{
    const Vec3 h(counts[0], counts[1], counts[2]);
    const Vec3 sensor_g = coefficients ? Vec3(coefficients->apply(h)) : Vec3(h / lsb_per_g);
    CalibratedReading r;
    r.g = mount * sensor_g;
    r.frame_tilt = tilt_of(r.g);
    r.tilt = r.frame_tilt;
    if (reference) {
        r.g = *reference * r.g;
        r.tilt = tilt_of(r.g);
        r.referenced = true;
    }
    r.calibrated = coefficients != nullptr;
    return r;
}

} // namespace acceld::calib
