// SPDX-License-Identifier: MIT
// Orthogonal Procrustes: the rotation that best maps measured directions onto known ones.
#pragma once

#include <vector>

#include "calib/model.h"

namespace acceld::calib {

// R (det +1) minimising sum w_i |R from_i - to_i|^2 (Kabsch: SVD of sum w_i to_i from_i^T). With a
// single pair it is the smallest rotation taking from_0 onto to_0.
Mat3 rotation_aligning(
    const std::vector<Vec3>& from, const std::vector<Vec3>& to, const std::vector<double>& weights);

} // namespace acceld::calib
