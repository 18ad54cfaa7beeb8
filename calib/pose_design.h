// SPDX-License-Identifier: MIT
// The design of calibration poses: the information each still pose gives about the nine parameters of
// the symmetric fit, the standard errors a set of poses leaves, and the D-optimal next pose. Pure and
// deterministic (ties go to the first candidate).
#pragma once

#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "calib/model.h"

namespace acceld::calib {

// What the standard errors must reach, in physical terms: bias in g, scale factors and cross terms
// relative to the mean scale (0.001 = 0.1 %, or 1 mrad of axis misalignment).
struct ErrorTargets {
    double bias_g = 0.001;
    double scale = 0.001;
    double cross = 0.001;
};

// The symmetric gauge's nine parameters ([b0 b1 b2 K00 K11 K22 K01 K02 K12], model.h) in physical units
// at `c`: bias standard errors times the mean scale (g), K's divided by it (relative).
std::vector<double> relative_errors(const Coefficients& c, const std::vector<double>& standard_errors);
// The targets in the fit's own units at `c` (counts for b, g per count for K), one per parameter.
std::vector<double> error_targets_in_units(const Coefficients& c, const ErrorTargets& targets);
bool meets_targets(
    const Coefficients& c, const std::vector<double>& standard_errors, const ErrorTargets& targets);

// Fisher information about the nine parameters from `samples` independent samples at the pose whose
// specific force is along `direction` (sensor frame), with white noise of `sigma_g` (g) on |g|: the
// raw point is h = b + K^-1 u, its Jacobian row r, and the information (samples / sigma^2) r r^T.
Eigen::MatrixXd pose_information(
    const Coefficients& c, const Eigen::Vector3d& direction, double samples, double sigma_g);

// Standard errors sqrt(diag(F^-1)) of the nine parameters, or nullopt while F leaves a combination of
// them undetermined (fewer than nine independent poses).
std::optional<std::vector<double>> design_standard_errors(const Eigen::MatrixXd& information);

// The candidate (index into `candidates`, among those `available`) whose pose maximises
// det(P + F + F_k): the D-optimal next pose. P is a weak prior (bias 1 g, K 100 %), so that the choice
// is defined before nine poses determine every parameter: it then fills the directions of parameter space
// that F leaves empty. Returns -1 when none is available.
int d_optimal_next(const Eigen::MatrixXd& information, const Coefficients& c,
    const std::vector<Eigen::Vector3d>& candidates, const std::vector<bool>& available, double samples,
    double sigma_g);

// How the next pose is chosen, each measure taken on the information in units of the targets (a
// standard error of 1 is one target) with the same weak prior as d_optimal_next:
//   kDOptimal   the largest det (the joint confidence ellipsoid's volume, the generalised variance);
//   kAOptimal   the smallest trace of the covariance (the sum of the squared errors);
//   kEOptimal   the largest smallest eigenvalue (the worst combination of the parameters);
//   kWorstError the smallest worst standard error of one parameter, sqrt(max diag F^-1).
// kEOptimal and kWorstError need F to determine every parameter: while no candidate completes it, they
// rank by the trace (as kAOptimal), and a candidate that completes it beats one that does not.
enum class PoseCriterion { kDOptimal, kAOptimal, kEOptimal, kWorstError };
std::string_view pose_criterion_name(PoseCriterion criterion); // "d-optimal", "a-optimal", ...
std::optional<PoseCriterion> parse_pose_criterion(std::string_view name);

// The adaptive session's criterion: of the four, the one that reached the fixed twelve's worst standard
// error in the fewest poses over 20 simulated sensors (bench/pose_design_bench.cpp, docs/CALIBRATION.md).
inline constexpr PoseCriterion kDefaultPoseCriterion = PoseCriterion::kWorstError;

// The candidate (index into `candidates`, among those `available`) that the criterion ranks best; -1 when
// none is available. Deterministic: a candidate must win by a relative margin, ties go to the first.
int next_pose(PoseCriterion criterion, const Eigen::MatrixXd& information, const Coefficients& c,
    const std::vector<Eigen::Vector3d>& candidates, const std::vector<bool>& available, double samples,
    double sigma_g, const ErrorTargets& targets = {});

} // namespace acceld::calib
