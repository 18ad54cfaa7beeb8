// SPDX-License-Identifier: MIT
// Six-position closed form and the recognition of the six faces among static intervals.
#include "calib/six_position.h"

#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace acceld::calib {

Coefficients six_position_closed_form(const std::array<Vec3, 6>& h)
{
    const Vec3 &h1 = h[0], &h2 = h[1], &h3 = h[2], &h4 = h[3], &h5 = h[4], &h6 = h[5];
    Coefficients c;
    c.b.x() = (h1.x() + h2.x() + h4.x() + h6.x()) / 4;
    c.b.y() = (h2.y() + h3.y() + h5.y() + h6.y()) / 4;
    c.b.z() = (h1.z() + h3.z() + h4.z() + h5.z()) / 4; // the paper's h_z6 is a typo: h_z6 = b_z + S_z
    Mat3 M;
    M(0, 0) = (h3.x() - h5.x()) / 2;
    M(0, 1) = (h4.x() - h1.x()) / 2;
    M(0, 2) = (h6.x() - h2.x()) / 2;
    M(1, 0) = (h3.y() - h5.y()) / 2;
    M(1, 1) = (h4.y() - h1.y()) / 2;
    M(1, 2) = (h6.y() - h2.y()) / 2;
    M(2, 0) = (h3.z() - h5.z()) / 2;
    M(2, 1) = (h4.z() - h1.z()) / 2; // from h_z1 = b_z - K32 (the paper prints - S_z)
    M(2, 2) = (h6.z() - h2.z()) / 2;
    c.K = M.inverse();
    return c;
}

std::array<std::optional<size_t>, 6> find_six_faces(const std::vector<Vec3>& directions, double tolerance_deg)
{
    const double min_cos = std::cos(tolerance_deg * std::numbers::pi / 180.0);
    std::array<std::optional<size_t>, 6> faces {};
    std::array<double, 6> best {};
    best.fill(min_cos);
    for (size_t i = 0; i < directions.size(); ++i) {
        const double n = directions[i].norm();
        if (!(n > 0))
            continue;
        const Vec3 u = directions[i] / n;
        for (size_t f = 0; f < 6; ++f) {
            const double c = u.dot(kSixFaceDirections[f]);
            if (c >= best[f]) {
                best[f] = c;
                faces[f] = i;
            }
        }
    }
    return faces;
}

} // namespace acceld::calib
