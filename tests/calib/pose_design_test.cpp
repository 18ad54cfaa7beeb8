// SPDX-License-Identifier: MIT
// The design of poses: the information a pose gives, the standard errors a set leaves (against those of
// the fit itself), and the choice of the next pose by each criterion (the default: the worst error).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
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

// The worst standard error of all nine, in units of the default targets (1 mg, 0.1 %, 1 mrad: each 1 mg
// of error at 1 g).
double worst_error(const Coefficients& c, const Eigen::MatrixXd& information)
{
    const auto se = design_standard_errors(information);
    if (!se)
        return std::numeric_limits<double>::infinity();
    const std::vector<double> t = error_targets_in_units(c, ErrorTargets {});
    double worst = 0;
    for (size_t i = 0; i < 9; ++i)
        worst = std::max(worst, (*se)[i] / t[i]);
    return worst;
}

// Poses (the six faces, then the criterion's choices) until the worst error is at most `goal`.
int poses_to_reach(PoseCriterion criterion, const Coefficients& c, const std::vector<Vec3>& dirs, double goal)
{
    std::vector<int> chosen = { 0, 1, 2, 3, 4, 5 };
    std::vector<bool> available(dirs.size(), true);
    for (int i : chosen)
        available[static_cast<size_t>(i)] = false;
    while (worst_error(c, information_of(c, dirs, chosen, 100, 0.004)) > goal * (1 + 1e-9)) {
        const int next = next_pose(
            criterion, information_of(c, dirs, chosen, 100, 0.004), c, dirs, available, 100, 0.004);
        if (next < 0)
            return 99;
        chosen.push_back(next);
        available[static_cast<size_t>(next)] = false;
    }
    return static_cast<int>(chosen.size());
}

// The default criterion, chosen by bench/pose_design_bench.cpp over 20 simulated sensors, is the worst
// standard error itself: after the six faces it asks for corners, and reaches the worst error of the
// balanced fixed twelve (six faces, six edges) in eleven poses, as no other criterion does in fewer.
TEST(PoseDesign, TheDefaultCriterionBeatsTheFixedTwelveByAPose)
{
    EXPECT_EQ(kDefaultPoseCriterion, PoseCriterion::kWorstError);
    const Coefficients c = truth_coefficients();
    const auto dirs = box_orientations();
    const double fixed
        = worst_error(c, information_of(c, dirs, { 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 }, 100, 0.004));
    const int by_default = poses_to_reach(kDefaultPoseCriterion, c, dirs, fixed);
    EXPECT_EQ(by_default, 11);
    for (const PoseCriterion other :
        { PoseCriterion::kDOptimal, PoseCriterion::kAOptimal, PoseCriterion::kEOptimal }) {
        const int n = poses_to_reach(other, c, dirs, fixed);
        EXPECT_GE(n, by_default) << pose_criterion_name(other);
        std::printf("%s: %d poses to the fixed twelve's worst error (%.3f of the targets)\n",
            std::string(pose_criterion_name(other)).c_str(), n, fixed);
    }
    // Its seventh pose, the first after the faces, is a corner (indices 18 to 25).
    std::vector<bool> available(dirs.size(), true);
    for (int i = 0; i < 6; ++i)
        available[static_cast<size_t>(i)] = false;
    EXPECT_GE(next_pose(kDefaultPoseCriterion, information_of(c, dirs, { 0, 1, 2, 3, 4, 5 }, 100, 0.004), c,
                  dirs, available, 100, 0.004),
        18);
    for (const PoseCriterion k : { PoseCriterion::kDOptimal, PoseCriterion::kAOptimal,
             PoseCriterion::kEOptimal, PoseCriterion::kWorstError })
        EXPECT_EQ(parse_pose_criterion(pose_criterion_name(k)), k);
    EXPECT_FALSE(parse_pose_criterion("c-optimal"));
}

// No set of eleven poses among the faces, edges and corners reaches the fixed twelve's worst error in each
// class (bias, scale and cross terms apart): the fixed twelve are balanced class by class, and a pose
// fewer leaves one class short, by 6.0 % at best on this sensor (all 15,504 sets of five searched).
TEST(PoseDesign, NoElevenPosesMatchTheFixedTwelveClassByClass)
{
    const Coefficients c = truth_coefficients();
    const auto dirs = box_orientations();
    auto per_class = [&](const std::vector<int>& which) {
        const auto se = design_standard_errors(information_of(c, dirs, which, 100, 0.004));
        constexpr double kInf = std::numeric_limits<double>::infinity();
        std::array<double, 3> w { 0, 0, 0 };
        if (!se) // the five leave a cross term undetermined (no edge or corner couples its two axes)
            return std::array<double, 3> { kInf, kInf, kInf };
        const std::vector<double> rel = relative_errors(c, *se);
        for (size_t i = 0; i < 9; ++i)
            w[i < 3 ? 0 : i < 6 ? 1 : 2] = std::max(w[i < 3 ? 0 : i < 6 ? 1 : 2], rel[i]);
        return w;
    };
    const auto fixed = per_class({ 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 });
    double best = std::numeric_limits<double>::infinity();
    std::vector<bool> pick(20, false);
    std::fill(pick.begin(), pick.begin() + 5, true);
    do {
        std::vector<int> which = { 0, 1, 2, 3, 4, 5 };
        for (int i = 0; i < 20; ++i)
            if (pick[static_cast<size_t>(i)])
                which.push_back(6 + i);
        const auto w = per_class(which);
        best = std::min(best, std::max({ w[0] / fixed[0], w[1] / fixed[1], w[2] / fixed[2] }));
    } while (std::prev_permutation(pick.begin(), pick.end()));
    EXPECT_GT(best, 1.0);
    std::printf("best eleven poses against the fixed twelve, class by class: %.4f\n", best);
}

} // namespace
} // namespace acceld::calib
