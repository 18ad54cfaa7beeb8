// SPDX-License-Identifier: MIT
// Levenberg-Marquardt polish of the fitness, and the parameters' standard errors from the Jacobian.
#pragma once

#include <vector>

#include "calib/model.h"

namespace acceld::calib {

struct PolishResult {
    Coefficients coefficients;
    double fitness = 0;
    int iterations = 0;
    bool converged = false;
};

// Minimises fitness(points, .) from `start` over the parameters of `gauge`. Residuals are
// sqrt(w_n / sum w) (|g_n| - 1), so their sum of squares is the paper's O(p).
// `free` (one flag per parameter, empty: all free) holds the others at their values in `start`.
PolishResult polish_levenberg_marquardt(const FitPoints& points, Gauge gauge, const Coefficients& start,
    int max_iterations = 100, const std::vector<bool>& free = {});

// d|K (h - b)|/dp at the raw point `h`, one entry per parameter of `gauge`: the row of the fit's Jacobian
// that a sample at h contributes (the design of poses weighs candidates by it).
std::vector<double> magnitude_gradient(Gauge gauge, const Coefficients& c, const Vec3& h);

struct ParameterErrors {
    std::vector<double> standard_error; // one per parameter of the gauge, sigma^2 (J^T J)^+
    int rank = 0; // numerical rank of the column-scaled Jacobian
    double sigma = 0; // residual standard deviation, g
    // Ratio of the largest to the smallest non-null eigenvalue of the column-scaled J^T J: large when the
    // poses leave a combination of parameters undetermined.
    double condition = 0;
};

// At the optimum `c`, over `points` taken as independent samples (weights ignored).
// Only the parameters flagged in `free` (empty: all) are estimated; held ones get a standard error of 0.
ParameterErrors standard_errors(
    const FitPoints& points, Gauge gauge, const Coefficients& c, const std::vector<bool>& free = {});

} // namespace acceld::calib
