// SPDX-License-Identifier: MIT
// Standard PSO as an optimiser: convergence, determinism per seed, bounds.
#include <gtest/gtest.h>

#include "calib/pso.h"

namespace acceld::calib {
namespace {

double shifted_sphere(std::span<const double> p)
{
    double s = 0;
    for (size_t i = 0; i < p.size(); ++i)
        s += (p[i] - 0.1 * static_cast<double>(i + 1)) * (p[i] - 0.1 * static_cast<double>(i + 1));
    return s;
}

Bounds box(size_t dim, double lo, double hi)
{
    return { std::vector<double>(dim, lo), std::vector<double>(dim, hi) };
}

TEST(Pso, FindsTheMinimumOfANineDimensionalBowl)
{
    const PsoResult r = minimize_pso(shifted_sphere, box(9, -2, 2), {}, 7);
    EXPECT_TRUE(r.stagnated);
    EXPECT_LT(r.best_value, 1e-10);
    for (size_t i = 0; i < 9; ++i)
        EXPECT_NEAR(r.best[i], 0.1 * static_cast<double>(i + 1), 1e-4);
    EXPECT_GT(r.iterations, 10);
    EXPECT_GE(r.evaluations, 50);
}

TEST(Pso, SameSeedSameResultOtherSeedOtherPath)
{
    const PsoResult a = minimize_pso(shifted_sphere, box(4, -1, 1), {}, 3);
    const PsoResult b = minimize_pso(shifted_sphere, box(4, -1, 1), {}, 3);
    const PsoResult c = minimize_pso(shifted_sphere, box(4, -1, 1), {}, 4);
    EXPECT_EQ(a.best, b.best);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_NE(a.best, c.best);
}

TEST(Pso, BestStaysInsideTheBoundsWhenTheOptimumIsOutside)
{
    // Minimum at 0.1 .. 0.3, box [0.5, 1]: the best is on the box's lower face.
    const PsoResult r = minimize_pso(shifted_sphere, box(3, 0.5, 1.0), {}, 11);
    for (double v : r.best) {
        EXPECT_GE(v, 0.5);
        EXPECT_LE(v, 1.0);
        EXPECT_NEAR(v, 0.5, 1e-3);
    }
}

TEST(Pso, StopsAtTheIterationLimit)
{
    PsoOptions o;
    o.max_iterations = 5;
    const PsoResult r = minimize_pso(shifted_sphere, box(9, -2, 2), o, 1);
    EXPECT_EQ(r.iterations, 5);
    EXPECT_FALSE(r.stagnated);
}

} // namespace
} // namespace acceld::calib
