// SPDX-License-Identifier: MIT
// The calibration model g = K (h - b), the paper's fitness, and the parameter vectors the optimisers move.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace acceld::calib {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

// g = K (h - b): h raw, b in raw units, K in g per raw unit, |g| = 1 at rest.
struct Coefficients {
    Mat3 K = Mat3::Identity();
    Vec3 b = Vec3::Zero();
    Vec3 apply(const Vec3& h) const { return K * (h - b); }
};

// How K is parameterised. `symmetric`: K = K^T, 6 + 3 = 9 parameters, the rotation gauge fixed to the
// polar factor (no rotation relative to the sensor axes). `full`: the paper's 12 parameters, of which
// the fitness determines only 9 (any rotation R K scores the same).
enum class Gauge { kSymmetric, kFull };
constexpr int parameter_count(Gauge gauge)
{
    return gauge == Gauge::kSymmetric ? 9 : 12;
}

// Layout: symmetric [b0 b1 b2 K00 K11 K22 K01 K02 K12]; full [b0 b1 b2 K00 K01 K02 K10 ... K22].
Coefficients from_parameters(Gauge gauge, std::span<const double> p);
// For the symmetric gauge K is first replaced by its polar factor sqrt(K^T K), which scores the same.
std::vector<double> to_parameters(Gauge gauge, const Coefficients& c);
// Names of the parameters in the same order ("b_x", "K_01", ...).
std::vector<const char*> parameter_names(Gauge gauge);

// Weighted points, stored by axis so that the fitness loop vectorises. A raw sample has weight 1; an
// interval mean has the interval's sample count.
struct FitPoints {
    std::vector<double> x, y, z, w;
    // Where each run of samples of one still pose ends (indices, ascending). Levenberg-Marquardt steers by
    // the runs' moments; empty: every point is its own run. Runs never change a result, only how fast
    // it is reached.
    std::vector<size_t> runs;
    size_t size() const { return x.size(); }
    void end_run() { runs.push_back(size()); }
    void reserve(size_t n)
    {
        x.reserve(n);
        y.reserve(n);
        z.reserve(n);
        w.reserve(n);
    }
    void add(const Vec3& h, double weight)
    {
        x.push_back(h.x());
        y.push_back(h.y());
        z.push_back(h.z());
        w.push_back(weight);
    }
    double total_weight() const;
    Vec3 point(size_t i) const { return { x[i], y[i], z[i] }; }
};

// The paper's fitness O(p) = sum w_n (1 - |K (h_n - b)|)^2 / sum w_n, with |g_ref| = 1 g.
double fitness(const FitPoints& points, const Coefficients& c);

// A first estimate from the data alone, in any units: the algebraic ellipsoid fit when the points span
// enough directions, else the centroid and the mean radius. `radius` is the mean distance of the points
// from `centre` (raw units per g).
struct InitialEstimate {
    Coefficients coefficients;
    Vec3 centre = Vec3::Zero();
    double radius = 1;
    bool from_ellipsoid = false;
};
InitialEstimate estimate_from_data(const FitPoints& points);

// Search box for the optimisers, centred on the initial estimate and sized from the data's radius.
struct Bounds {
    std::vector<double> lower, upper;
};
Bounds search_bounds(Gauge gauge, const InitialEstimate& estimate);

} // namespace acceld::calib
