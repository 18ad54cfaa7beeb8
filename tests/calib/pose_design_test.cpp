// SPDX-License-Identifier: MIT
// The design of poses: the information a pose gives, the standard errors a set leaves (against those of
// the fit itself), and the D-optimal choice of the next pose.
#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "calib/least_squares.h"
#include "calib/pose_design.h"
#include "synthetic.h"

namespace acceld::calib {
namespace {

// The six faces, then the twelve edges (the session's order: one per plane in turn), then the corners.
std::vector<Vec3> box_orientations()
{
    std::vector<Vec3> d = { { 0, 0, 1 }, { 0, 0, -1 }, { 1, 0, 0 }, { -1, 0, 0 }, { 0, 1, 0 }, { 0, -1, 0 } };
    const double s[2] = { 1, -1 };
    const int planes[3][2] = { { 0, 1 }, { 0, 2 }, { 1, 2 } };
    for (int k = 0; k < 4; ++k)
        for (const auto& p : planes) {
            Vec3 v = Vec3::Zero();
            v[p[0]] = s[k / 2];
            v[p[1]] = s[k % 2];
            d.push_back(v.normalized());
        }
    for (double x : s)
        for (double y : s)
            for (double z : s)
                d.push_back(Vec3(x, y, z).normalized());
    return d;
}

Coefficients truth_coefficients()
{
    const testing::Truth t = testing::example_truth();
    Coefficients c;
    c.K = t.K();
    c.b = t.b;
    // The symmetric gauge's K (the polar factor): what the fit estimates.
    return from_parameters(Gauge::kSymmetric, to_parameters(Gauge::kSymmetric, c));
}

Eigen::MatrixXd information_of(const Coefficients& c, const std::vector<Vec3>& dirs,
    const std::vector<int>& which, double samples, double sigma_g)
{
    Eigen::MatrixXd f = Eigen::MatrixXd::Zero(9, 9);
    for (int i : which)
        f += pose_information(c, dirs[static_cast<size_t>(i)], samples, sigma_g);
    return f;
}

double log_det(const Eigen::MatrixXd& m)
{
    return 2 * Eigen::LLT<Eigen::MatrixXd>(m).matrixL().toDenseMatrix().diagonal().array().log().sum();
}

TEST(PoseDesign, SixFacesLeaveTheCrossTermsUndeterminedAndThreeMorePosesDetermineThem)
{
    const Coefficients c = truth_coefficients();
    const auto dirs = box_orientations();
    EXPECT_FALSE(design_standard_errors(information_of(c, dirs, { 0, 1, 2, 3, 4, 5 }, 250, 0.004)));
    EXPECT_FALSE(design_standard_errors(information_of(c, dirs, { 0, 1, 2, 3, 4, 5, 6, 7 }, 250, 0.004)));
    EXPECT_TRUE(design_standard_errors(information_of(c, dirs, { 0, 1, 2, 3, 4, 5, 6, 7, 8 }, 250, 0.004)));
}

// The design's standard errors, computed before any sample is taken, are those the fit reports from the
// samples afterwards (within the scatter of an estimated sigma).
TEST(PoseDesign, DesignStandardErrorsMatchTheFitsOwn)
{
    const Coefficients c = truth_coefficients();
    const testing::Truth t = testing::example_truth();
    const auto dirs = box_orientations();
    const double noise_counts = 1.0;
    const size_t per_pose = 250;
    std::mt19937_64 rng(5);
    std::normal_distribution<double> n01;
    FitPoints samples;
    std::vector<int> which;
    for (int i = 0; i < 12; ++i) {
        which.push_back(i);
        for (size_t k = 0; k < per_pose; ++k)
            samples.add(
                t.b + t.M * dirs[static_cast<size_t>(i)] + noise_counts * Vec3(n01(rng), n01(rng), n01(rng)),
                1.0);
    }
    // Noise of |g|: one axis' isotropic noise, through K (g per count).
    const double sigma_g = noise_counts * c.K.diagonal().mean();
    const auto design
        = design_standard_errors(information_of(c, dirs, which, static_cast<double>(per_pose), sigma_g));
    ASSERT_TRUE(design);
    const ParameterErrors fit = standard_errors(samples, Gauge::kSymmetric, c);
    ASSERT_EQ(fit.standard_error.size(), 9u);
    for (size_t i = 0; i < 9; ++i)
        EXPECT_NEAR((*design)[i] / fit.standard_error[i], 1.0, 0.1) << i;
}

TEST(PoseDesign, TargetsAreInPhysicalUnits)
{
    Coefficients c;
    c.K = Mat3::Identity() / 256.0;
    const std::vector<double> t = error_targets_in_units(c, ErrorTargets {});
    ASSERT_EQ(t.size(), 9u);
    EXPECT_NEAR(t[0], 0.256, 1e-12); // 1 mg of bias, in counts
    EXPECT_NEAR(t[3], 0.001 / 256.0, 1e-15); // 0.1 % of scale
    EXPECT_NEAR(t[6], 0.001 / 256.0, 1e-15); // 1 mrad of cross-axis coupling
    std::vector<double> se = t;
    EXPECT_TRUE(meets_targets(c, se, ErrorTargets {}));
    se[7] *= 1.01;
    EXPECT_FALSE(meets_targets(c, se, ErrorTargets {}));
    EXPECT_NEAR(relative_errors(c, se)[0], 0.001, 1e-12);
}

// After the six faces the D-optimal pose lies between the axes (a face again adds nothing to the cross
// terms), greedy choice is deterministic, and after as many poses it holds at least as much information
// as the session's fixed order of edges.
TEST(PoseDesign, DOptimalChoiceFillsWhatTheFacesLeaveAndBeatsTheFixedOrder)
{
    const Coefficients c = truth_coefficients();
    const auto dirs = box_orientations();
    std::vector<int> chosen = { 0, 1, 2, 3, 4, 5 };
    std::vector<bool> available(dirs.size(), true);
    for (int i : chosen)
        available[static_cast<size_t>(i)] = false;
    for (int step = 0; step < 6; ++step) {
        const Eigen::MatrixXd f = information_of(c, dirs, chosen, 250, 0.004);
        const int next = d_optimal_next(f, c, dirs, available, 250, 0.004);
        ASSERT_GE(next, 6);
        EXPECT_EQ(next, d_optimal_next(f, c, dirs, available, 250, 0.004));
        chosen.push_back(next);
        available[static_cast<size_t>(next)] = false;
    }
    const Eigen::MatrixXd adaptive = information_of(c, dirs, chosen, 250, 0.004);
    const Eigen::MatrixXd fixed
        = information_of(c, dirs, { 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 }, 250, 0.004);
    EXPECT_GE(log_det(adaptive), log_det(fixed) - 1e-9);
    std::printf("log det of the information after 12 poses: D-optimal %.3f, fixed %.3f\n", log_det(adaptive),
        log_det(fixed));
    std::vector<bool> none(dirs.size(), false);
    EXPECT_EQ(d_optimal_next(adaptive, c, dirs, none, 250, 0.004), -1);
}

} // namespace
} // namespace acceld::calib
