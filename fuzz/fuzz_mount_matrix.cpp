// SPDX-License-Identifier: MIT
// Fuzzes the iio-style mount matrix parser (daemon/config.h parse_mount_matrix).
// Properties: an accepted matrix is finite and orthonormal, a rotation unless it is a signed
// permutation (those may mirror, as iio allows), and reading back its own digits gives the same matrix.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include <Eigen/LU>

#include "daemon/config.h"
#include "fuzz/fuzz_check.h"

namespace {

bool is_signed_permutation(const Eigen::Matrix3d& m)
{
    for (int r = 0; r < 3; ++r) {
        int units = 0;
        for (int c = 0; c < 3; ++c) {
            if (std::abs(m(r, c)) == 1.0)
                ++units;
            else if (m(r, c) != 0.0)
                return false;
        }
        if (units != 1)
            return false;
    }
    return (m.cwiseAbs().colwise().sum().array() == 1.0).all();
}

std::string digits_of(const Eigen::Matrix3d& m)
{
    std::string s;
    char buf[40];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            std::snprintf(buf, sizeof buf, "%.17g", m(r, c));
            s += buf;
            s += c < 2 ? ", " : (r < 2 ? "; " : "");
        }
    }
    return s;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const auto m = acceld::daemon::parse_mount_matrix(text);
    if (!m) {
        FUZZ_CHECK(!m.error().message().empty(), text);
        return 0;
    }
    FUZZ_CHECK(m->allFinite(), text);
    const double off = (*m * m->transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    FUZZ_CHECK(off <= 1e-4, text);
    if (!is_signed_permutation(*m))
        FUZZ_CHECK(m->determinant() > 0, text);
    const std::string again = digits_of(*m);
    const auto m2 = acceld::daemon::parse_mount_matrix(again);
    FUZZ_CHECK(m2.ok(), again);
    FUZZ_CHECK(*m2 == *m, again);
    return 0;
}
