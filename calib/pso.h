// SPDX-License-Identifier: MIT
// Standard PSO (Bratton & Kennedy 2007): constriction, ring (lbest) topology, a swarm of 50.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "calib/model.h"

namespace acceld::calib {

struct PsoOptions {
    int swarm = 50;
    double chi = 0.72984; // constriction coefficient
    double c1 = 2.05; // cognitive
    double c2 = 2.05; // social
    int max_iterations = 5000;
    // Stagnation: stop when the best value has improved by less than
    // `stall_absolute + stall_relative * best` over the last `stall_iterations` iterations.
    int stall_iterations = 60;
    double stall_relative = 1e-9;
    double stall_absolute = 1e-13;
};

struct PsoResult {
    std::vector<double> best;
    double best_value = 0;
    int iterations = 0;
    long evaluations = 0;
    bool stagnated = false; // false: stopped at max_iterations
};

using Objective = std::function<double(std::span<const double>)>;

// Minimises `objective` within `bounds`. Positions start uniform in the box, velocities uniform in
// +-half the box width; velocities are clamped to the box width (Vmax = Xmax); a particle outside the
// box is not evaluated and keeps its personal best ("let them fly"). Updates are synchronous. The same
// seed gives the same result.
PsoResult minimize_pso(
    const Objective& objective, const Bounds& bounds, const PsoOptions& options, uint64_t seed);

} // namespace acceld::calib
