// SPDX-License-Identifier: MIT
// See pose_design.h.
#include "calib/pose_design.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "calib/least_squares.h"

namespace acceld::calib {
namespace {

constexpr int kParameters = 9;
using Mat9 = Eigen::Matrix<double, kParameters, kParameters>;
using Vec9 = Eigen::Matrix<double, kParameters, 1>;

// One g per count: the mean of K's diagonal.
double mean_scale(const Coefficients& c)
{
    return std::abs(c.K.diagonal().mean());
}

// Per parameter, the size of one physical unit in the fit's units (1 g of bias in counts, K's scale).
Eigen::VectorXd units_of(const Coefficients& c)
{
    const double k = mean_scale(c);
    Eigen::VectorXd u(kParameters);
    u << 1 / k, 1 / k, 1 / k, k, k, k, k, k, k;
    return u;
}

} // namespace

std::vector<double> relative_errors(const Coefficients& c, const std::vector<double>& standard_errors)
{
    const Eigen::VectorXd u = units_of(c);
    std::vector<double> out(standard_errors.size());
    for (size_t i = 0; i < standard_errors.size() && i < kParameters; ++i)
        out[i] = standard_errors[i] / u(static_cast<Eigen::Index>(i));
    return out;
}

std::vector<double> error_targets_in_units(const Coefficients& c, const ErrorTargets& t)
{
    const Eigen::VectorXd u = units_of(c);
    std::vector<double> out(kParameters);
    for (int i = 0; i < kParameters; ++i)
        out[static_cast<size_t>(i)] = u(i) * (i < 3 ? t.bias_g : i < 6 ? t.scale : t.cross);
    return out;
}

bool meets_targets(const Coefficients& c, const std::vector<double>& standard_errors, const ErrorTargets& t)
{
    const std::vector<double> target = error_targets_in_units(c, t);
    if (standard_errors.size() != target.size())
        return false;
    for (size_t i = 0; i < target.size(); ++i)
        if (!(standard_errors[i] <= target[i]))
            return false;
    return true;
}

Eigen::MatrixXd pose_information(
    const Coefficients& c, const Eigen::Vector3d& direction, double samples, double sigma_g)
{
    const Vec3 h = c.b + c.K.inverse() * direction.normalized();
    const std::vector<double> g = magnitude_gradient(Gauge::kSymmetric, c, h);
    const Eigen::Map<const Eigen::VectorXd> r(g.data(), kParameters);
    return (samples / (sigma_g * sigma_g)) * r * r.transpose();
}

std::optional<std::vector<double>> design_standard_errors(const Eigen::MatrixXd& information)
{
    if (information.rows() != kParameters || information.cols() != kParameters)
        return std::nullopt;
    const Mat9 f = information;
    // Equilibrated, so that the rank test does not depend on the units of b and K.
    Vec9 s;
    for (int i = 0; i < kParameters; ++i) {
        if (!(f(i, i) > 0))
            return std::nullopt;
        s(i) = 1 / std::sqrt(f(i, i));
    }
    const Mat9 scaled = s.asDiagonal() * f * s.asDiagonal();
    const Eigen::SelfAdjointEigenSolver<Mat9> eig(scaled);
    const Vec9 ev = eig.eigenvalues();
    double lo = ev(0), hi = ev(0);
    for (int i = 1; i < kParameters; ++i) {
        lo = std::min(lo, ev(i));
        hi = std::max(hi, ev(i));
    }
    if (!(lo > 1e-9 * hi))
        return std::nullopt;
    const Mat9 inv = s.asDiagonal() * eig.eigenvectors() * ev.cwiseInverse().asDiagonal()
        * eig.eigenvectors().transpose() * s.asDiagonal();
    std::vector<double> se(kParameters);
    for (int i = 0; i < kParameters; ++i)
        se[static_cast<size_t>(i)] = std::sqrt(std::max(0.0, inv(i, i)));
    return se;
}

int d_optimal_next(const Eigen::MatrixXd& information, const Coefficients& c,
    const std::vector<Eigen::Vector3d>& candidates, const std::vector<bool>& available, double samples,
    double sigma_g)
{
    return next_pose(PoseCriterion::kDOptimal, information, c, candidates, available, samples, sigma_g);
}

std::string_view pose_criterion_name(PoseCriterion criterion)
{
    switch (criterion) {
    case PoseCriterion::kDOptimal:
        return "d-optimal";
    case PoseCriterion::kAOptimal:
        return "a-optimal";
    case PoseCriterion::kEOptimal:
        return "e-optimal";
    case PoseCriterion::kWorstError:
        break;
    }
    return "worst-error";
}

std::optional<PoseCriterion> parse_pose_criterion(std::string_view name)
{
    for (PoseCriterion c : { PoseCriterion::kDOptimal, PoseCriterion::kAOptimal, PoseCriterion::kEOptimal,
             PoseCriterion::kWorstError })
        if (name == pose_criterion_name(c))
            return c;
    return std::nullopt;
}

int next_pose(PoseCriterion criterion, const Eigen::MatrixXd& information, const Coefficients& c,
    const std::vector<Eigen::Vector3d>& candidates, const std::vector<bool>& available, double samples,
    double sigma_g, const ErrorTargets& targets)
{
    // In physical units (D = diag(units)) with the prior there: 1 g of bias, 100 % of scale. The D-optimal
    // choice does not depend on units; the others are taken in units of the targets.
    const Eigen::VectorXd u = units_of(c);
    Vec9 t;
    t << targets.bias_g, targets.bias_g, targets.bias_g, targets.scale, targets.scale, targets.scale,
        targets.cross, targets.cross, targets.cross;
    const Mat9 base = Mat9::Identity() + Mat9(u.asDiagonal() * information * u.asDiagonal());
    // Score: higher is better; `complete` (every parameter determined) ranks first where it matters.
    struct Score {
        bool complete = false;
        double value = -std::numeric_limits<double>::infinity();
    };
    const bool needs_complete
        = criterion == PoseCriterion::kEOptimal || criterion == PoseCriterion::kWorstError;
    int best = -1;
    Score best_score;
    for (size_t k = 0; k < candidates.size(); ++k) {
        if (k < available.size() && !available[k])
            continue;
        const Eigen::MatrixXd fk = pose_information(c, candidates[k], samples, sigma_g);
        const Mat9 m = base + Mat9(u.asDiagonal() * fk * u.asDiagonal());
        Score score;
        if (criterion == PoseCriterion::kDOptimal) {
            const Eigen::LLT<Mat9> llt(m);
            if (llt.info() != Eigen::Success)
                continue;
            score.value = 2 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
        } else {
            const Mat9 mt = t.asDiagonal() * m * t.asDiagonal();
            const Eigen::LLT<Mat9> llt(mt);
            if (llt.info() != Eigen::Success)
                continue;
            const Mat9 cov = llt.solve(Mat9::Identity());
            score.complete = needs_complete && design_standard_errors(information + fk).has_value();
            if (criterion == PoseCriterion::kAOptimal || !score.complete)
                score.value = -cov.trace();
            else if (criterion == PoseCriterion::kEOptimal)
                score.value
                    = Eigen::SelfAdjointEigenSolver<Mat9>(mt, Eigen::EigenvaluesOnly).eigenvalues()(0);
            else
                score.value = -cov.diagonal().maxCoeff();
        }
        // A relative margin keeps the choice deterministic across rounding: a candidate must win clearly.
        const bool better = best < 0 || (score.complete && !best_score.complete)
            || (score.complete == best_score.complete
                && score.value > best_score.value + 1e-9 * std::abs(best_score.value));
        if (better) {
            best_score = score;
            best = static_cast<int>(k);
        }
    }
    return best;
}

} // namespace acceld::calib
