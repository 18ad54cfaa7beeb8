// SPDX-License-Identifier: MIT
// Levenberg-Marquardt steered by the poses' moments against a plain per-sample Gauss-Newton written here:
// the same optimum, the same standard errors, held parameters held, analytic rows equal to differences.
#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "calib/least_squares.h"
#include "synthetic.h"

namespace acceld::calib {
namespace {

// d|K (h - b)|/dp for the symmetric gauge, written out again: b, then K00 K11 K22 K01 K02 K12.
Eigen::Matrix<double, 9, 1> reference_row(const Coefficients& c, const Vec3& h)
{
    const Vec3 d = h - c.b;
    const Vec3 u = (c.K * d).normalized();
    Eigen::Matrix<double, 9, 1> r;
    r.head<3>() = -(c.K.transpose() * u);
    r(3) = u(0) * d(0);
    r(4) = u(1) * d(1);
    r(5) = u(2) * d(2);
    r(6) = u(0) * d(1) + u(1) * d(0);
    r(7) = u(0) * d(2) + u(2) * d(0);
    r(8) = u(1) * d(2) + u(2) * d(1);
    return r;
}

// Per-sample Gauss-Newton, every row of J formed and summed, to convergence.
std::vector<double> reference_optimum(const FitPoints& points, std::vector<double> p)
{
    for (int it = 0; it < 50; ++it) {
        const Coefficients c = from_parameters(Gauge::kSymmetric, p);
        Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(9, 9);
        Eigen::VectorXd jtr = Eigen::VectorXd::Zero(9);
        for (size_t i = 0; i < points.size(); ++i) {
            const Eigen::VectorXd row = reference_row(c, points.point(i));
            const double r = c.apply(points.point(i)).norm() - 1;
            jtj += row * row.transpose();
            jtr += r * row;
        }
        const Eigen::VectorXd step = jtj.ldlt().solve(-jtr);
        for (int k = 0; k < 9; ++k)
            p[static_cast<size_t>(k)] += step(k);
        if (step.norm() == 0)
            break;
    }
    return p;
}

struct Noisy {
    testing::Truth truth;
    FitPoints with_runs, without_runs;
    Coefficients start;
};

// 14 poses of 300 samples with 1 count of noise; the start a few percent and counts off the truth.
Noisy noisy_poses()
{
    Noisy n { testing::example_truth(), {}, {}, {} };
    std::mt19937_64 rng(11);
    std::normal_distribution<double> n01;
    for (const Vec3& pose : testing::box_poses(14)) {
        for (int k = 0; k < 300; ++k) {
            const Vec3 h = n.truth.b + n.truth.M * pose.normalized() + Vec3(n01(rng), n01(rng), n01(rng));
            n.with_runs.add(h, 1.0);
            n.without_runs.add(h, 1.0);
        }
        n.with_runs.end_run();
    }
    Coefficients off;
    off.K = n.truth.K() * 1.03;
    off.b = n.truth.b + Vec3(4, -3, 2);
    n.start = from_parameters(Gauge::kSymmetric, to_parameters(Gauge::kSymmetric, off)); // symmetric K
    return n;
}

TEST(LeastSquares, PoseMomentsReachThePerSampleOptimum)
{
    const Noisy n = noisy_poses();
    const std::vector<double> ref
        = reference_optimum(n.without_runs, to_parameters(Gauge::kSymmetric, n.start));
    const Coefficients ref_c = from_parameters(Gauge::kSymmetric, ref);
    const ParameterErrors se = standard_errors(n.without_runs, Gauge::kSymmetric, ref_c);
    for (const FitPoints* points : { &n.with_runs, &n.without_runs }) {
        const PolishResult lm = polish_levenberg_marquardt(*points, Gauge::kSymmetric, n.start);
        EXPECT_TRUE(lm.converged);
        EXPECT_LT(lm.iterations, 20);
        const std::vector<double> p = to_parameters(Gauge::kSymmetric, lm.coefficients);
        // Within a thousandth of a standard error of the per-sample optimum, in every parameter.
        for (size_t i = 0; i < 9; ++i)
            EXPECT_LE(std::abs(p[i] - ref[i]), 1e-3 * se.standard_error[i]) << i;
        EXPECT_NEAR(lm.fitness, fitness(*points, ref_c), 1e-12 * lm.fitness);
    }
}

TEST(LeastSquares, StandardErrorsAreThoseOfThePerSampleJacobian)
{
    const Noisy n = noisy_poses();
    const Coefficients c = from_parameters(Gauge::kSymmetric, to_parameters(Gauge::kSymmetric, [&] {
        Coefficients t;
        t.K = n.truth.K();
        t.b = n.truth.b;
        return t;
    }()));
    Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(9, 9);
    double sq = 0;
    for (size_t i = 0; i < n.without_runs.size(); ++i) {
        const Eigen::VectorXd row = reference_row(c, n.without_runs.point(i));
        jtj += row * row.transpose();
        const double r = c.apply(n.without_runs.point(i)).norm() - 1;
        sq += r * r;
    }
    const auto samples = static_cast<double>(n.without_runs.size());
    const Eigen::MatrixXd cov = jtj.inverse() * (sq / (samples - 9));
    for (const FitPoints* points : { &n.with_runs, &n.without_runs }) {
        const ParameterErrors se = standard_errors(*points, Gauge::kSymmetric, c);
        EXPECT_EQ(se.rank, 9);
        for (int i = 0; i < 9; ++i)
            EXPECT_NEAR(se.standard_error[static_cast<size_t>(i)] / std::sqrt(cov(i, i)), 1.0, 1e-9) << i;
    }
}

TEST(LeastSquares, HeldParametersKeepTheirStartAndTheRestFit)
{
    const Noisy n = noisy_poses();
    std::vector<bool> free(9, true);
    free[6] = free[7] = false; // K_01, K_02
    const std::vector<double> start = to_parameters(Gauge::kSymmetric, n.start);
    const PolishResult lm = polish_levenberg_marquardt(n.with_runs, Gauge::kSymmetric, n.start, 100, free);
    const std::vector<double> p = to_parameters(Gauge::kSymmetric, lm.coefficients);
    // (to_parameters takes K's polar factor again, which rounds in the last bits)
    EXPECT_NEAR(p[6], start[6], 1e-12 * std::abs(start[6]));
    EXPECT_NEAR(p[7], start[7], 1e-12 * std::abs(start[7]));
    EXPECT_LT(lm.fitness, fitness(n.with_runs, n.start) / 10);
    const PolishResult all = polish_levenberg_marquardt(n.with_runs, Gauge::kSymmetric, n.start);
    EXPECT_GT(lm.fitness, all.fitness); // what holding costs
}

TEST(LeastSquares, AnalyticRowsEqualCentralDifferences)
{
    const Noisy n = noisy_poses();
    const std::vector<double> p = to_parameters(Gauge::kSymmetric, n.start);
    const Vec3 h = n.with_runs.point(1234);
    const std::vector<double> row = magnitude_gradient(Gauge::kSymmetric, n.start, h);
    ASSERT_EQ(row.size(), 9u);
    for (size_t k = 0; k < 9; ++k) {
        const double step = 1e-6 * std::max(std::abs(p[k]), k < 3 ? 1.0 : 1e-3);
        std::vector<double> hi = p, lo = p;
        hi[k] += step;
        lo[k] -= step;
        const double diff = (from_parameters(Gauge::kSymmetric, hi).apply(h).norm()
                                - from_parameters(Gauge::kSymmetric, lo).apply(h).norm())
            / (2 * step);
        EXPECT_NEAR(row[k], diff, 1e-6 * std::abs(diff) + 1e-9) << k;
    }
}

} // namespace
} // namespace acceld::calib
