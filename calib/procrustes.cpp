// SPDX-License-Identifier: MIT
// Kabsch's SVD solution, with the reflection removed.
#include "calib/procrustes.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>

namespace acceld::calib {

Mat3 rotation_aligning(
    const std::vector<Vec3>& from, const std::vector<Vec3>& to, const std::vector<double>& weights)
{
    if (from.size() == 1)
        return Eigen::Quaterniond::FromTwoVectors(from[0], to[0]).toRotationMatrix();
    Mat3 H = Mat3::Zero();
    for (size_t i = 0; i < from.size(); ++i)
        H += weights[i] * to[i] * from[i].transpose();
    const Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3 D = Mat3::Identity();
    D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    return svd.matrixU() * D * svd.matrixV().transpose();
}

} // namespace acceld::calib
