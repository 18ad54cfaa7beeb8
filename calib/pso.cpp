// SPDX-License-Identifier: MIT
// Standard PSO on a box, with a portable seeded generator so results repeat across platforms.
#include "calib/pso.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace acceld::calib {
namespace {

// splitmix64: small, fast, and the same sequence everywhere (std distributions are not portable).
class Random {
public:
    explicit Random(uint64_t seed)
        : state_(seed)
    {
    }
    double uniform()
    {
        state_ += 0x9E3779B97F4A7C15ull;
        uint64_t z = state_;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        z ^= z >> 31;
        return static_cast<double>(z >> 11) * 0x1.0p-53;
    }

private:
    uint64_t state_;
};

} // namespace

PsoResult minimize_pso(
    const Objective& objective, const Bounds& bounds, const PsoOptions& options, uint64_t seed)
{
    const size_t dim = bounds.lower.size();
    const auto n = static_cast<size_t>(std::max(options.swarm, 3));
    Random rng(seed);
    std::vector<double> width(dim);
    for (size_t d = 0; d < dim; ++d)
        width[d] = bounds.upper[d] - bounds.lower[d];

    std::vector<double> x(n * dim), v(n * dim), p(n * dim), pf(n);
    PsoResult result;
    for (size_t i = 0; i < n; ++i) {
        for (size_t d = 0; d < dim; ++d) {
            x[i * dim + d] = bounds.lower[d] + rng.uniform() * width[d];
            v[i * dim + d] = (rng.uniform() - 0.5) * width[d];
        }
        pf[i] = objective(std::span<const double>(&x[i * dim], dim));
        ++result.evaluations;
    }
    p = x;
    auto best_index
        = [&]() { return static_cast<size_t>(std::min_element(pf.begin(), pf.end()) - pf.begin()); };
    std::vector<double> history; // best value per iteration, for the stagnation test
    history.reserve(static_cast<size_t>(options.max_iterations) + 1);
    history.push_back(pf[best_index()]);
    std::vector<size_t> neighbour_best(n);

    int iteration = 0;
    for (; iteration < options.max_iterations; ++iteration) {
        // Ring topology: each particle follows the best of itself and its two neighbours, all read
        // before any moves (synchronous update).
        for (size_t i = 0; i < n; ++i) {
            const size_t left = (i + n - 1) % n, right = (i + 1) % n;
            size_t l = i;
            if (pf[left] < pf[l])
                l = left;
            if (pf[right] < pf[l])
                l = right;
            neighbour_best[i] = l;
        }
        for (size_t i = 0; i < n; ++i) {
            const size_t l = neighbour_best[i];
            bool inside = true;
            for (size_t d = 0; d < dim; ++d) {
                const size_t k = i * dim + d;
                double vel = options.chi
                    * (v[k] + options.c1 * rng.uniform() * (p[k] - x[k])
                        + options.c2 * rng.uniform() * (p[l * dim + d] - x[k]));
                vel = std::clamp(vel, -width[d], width[d]);
                v[k] = vel;
                x[k] += vel;
                inside = inside && x[k] >= bounds.lower[d] && x[k] <= bounds.upper[d];
            }
            if (!inside)
                continue;
            const double f = objective(std::span<const double>(&x[i * dim], dim));
            ++result.evaluations;
            if (f < pf[i]) {
                pf[i] = f;
                std::copy_n(&x[i * dim], dim, &p[i * dim]);
            }
        }
        const double best = pf[best_index()];
        history.push_back(best);
        const auto stall = static_cast<size_t>(options.stall_iterations);
        if (history.size() > stall) {
            const double before = history[history.size() - 1 - stall];
            if (before - best <= options.stall_absolute + options.stall_relative * std::abs(best)) {
                result.stagnated = true;
                ++iteration;
                break;
            }
        }
    }
    const size_t b = best_index();
    result.best.assign(p.begin() + static_cast<std::ptrdiff_t>(b * dim),
        p.begin() + static_cast<std::ptrdiff_t>((b + 1) * dim));
    result.best_value = pf[b];
    result.iterations = iteration;
    return result;
}

} // namespace acceld::calib
