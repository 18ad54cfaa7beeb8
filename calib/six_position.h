// SPDX-License-Identifier: MIT
// The paper's six-position method, equations (2)-(5) with their two typos corrected.
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "calib/model.h"

namespace acceld::calib {

// The paper's pose order, by the ideal reading g of each pose: -y, -z, +x, +y, -x, +z.
inline const std::array<Vec3, 6> kSixFaceDirections
    = { Vec3(0, -1, 0), Vec3(0, 0, -1), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, 0, 0), Vec3(0, 0, 1) };

// Raw means h1..h6 in the paper's order to K and b with g = K (h - b). With M = K^-1 the model is
// h = b + M g, so h_i = b + M g_i, and (corrected):
//   4 b_x = h_x1 + h_x2 + h_x4 + h_x6   2 S_x = h_x3 - h_x5   2 K12 = h_x4 - h_x1   2 K13 = h_x6 - h_x2
//   4 b_y = h_y2 + h_y3 + h_y5 + h_y6   2 S_y = h_y4 - h_y1   2 K21 = h_y3 - h_y5   2 K23 = h_y6 - h_y2
//   4 b_z = h_z1 + h_z3 + h_z4 + h_z5   2 S_z = h_z6 - h_z2   2 K31 = h_z3 - h_z5   2 K32 = h_z4 - h_z1
Coefficients six_position_closed_form(const std::array<Vec3, 6>& h);

// For each face in the paper's order, the index of the interval whose direction from `centre` lies
// closest to that face's axis, within `tolerance_deg`; nullopt where a face is missing.
std::array<std::optional<size_t>, 6> find_six_faces(
    const std::vector<Vec3>& directions, double tolerance_deg);

} // namespace acceld::calib
