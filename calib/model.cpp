// SPDX-License-Identifier: MIT
// Model, fitness and data-driven starting point shared by every method.
#include "calib/model.h"

#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace acceld::calib {

Coefficients from_parameters(Gauge gauge, std::span<const double> p)
{
    Coefficients c;
    c.b = Vec3(p[0], p[1], p[2]);
    if (gauge == Gauge::kSymmetric) {
        c.K << p[3], p[6], p[7], p[6], p[4], p[8], p[7], p[8], p[5];
    } else {
        for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 3; ++col)
                c.K(r, col) = p[static_cast<size_t>(3 + 3 * r + col)];
    }
    return c;
}

std::vector<double> to_parameters(Gauge gauge, const Coefficients& c)
{
    std::vector<double> p { c.b.x(), c.b.y(), c.b.z() };
    if (gauge == Gauge::kSymmetric) {
        // Polar factor: the symmetric positive definite P with K^T K = P^2.
        Eigen::SelfAdjointEigenSolver<Mat3> eig(c.K.transpose() * c.K);
        const Mat3 P = eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().asDiagonal()
            * eig.eigenvectors().transpose();
        p.insert(p.end(), { P(0, 0), P(1, 1), P(2, 2), P(0, 1), P(0, 2), P(1, 2) });
    } else {
        for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 3; ++col)
                p.push_back(c.K(r, col));
    }
    return p;
}

std::vector<const char*> parameter_names(Gauge gauge)
{
    if (gauge == Gauge::kSymmetric)
        return { "b_x", "b_y", "b_z", "K_00", "K_11", "K_22", "K_01", "K_02", "K_12" };
    return { "b_x", "b_y", "b_z", "K_00", "K_01", "K_02", "K_10", "K_11", "K_12", "K_20", "K_21", "K_22" };
}

double FitPoints::total_weight() const
{
    double s = 0;
    for (double v : w)
        s += v;
    return s;
}

double fitness(const FitPoints& points, const Coefficients& c)
{
    const double k00 = c.K(0, 0), k01 = c.K(0, 1), k02 = c.K(0, 2);
    const double k10 = c.K(1, 0), k11 = c.K(1, 1), k12 = c.K(1, 2);
    const double k20 = c.K(2, 0), k21 = c.K(2, 1), k22 = c.K(2, 2);
    const double bx = c.b.x(), by = c.b.y(), bz = c.b.z();
    const double* x = points.x.data();
    const double* y = points.y.data();
    const double* z = points.z.data();
    const double* w = points.w.data();
    const size_t n = points.size();
    // Two partial sums, of the even and the odd points: the two lanes of one SSE2 or NEON register, in
    // Eigen's packets (a single sum would forbid that: floating-point addition is not associative). PSO
    // spends most of its time here.
    using Lanes = Eigen::Array2d;
    Lanes sum = Lanes::Zero(), wsum = Lanes::Zero();
    size_t i = 0;
    for (; i + 1 < n; i += 2) {
        const Lanes dx = Eigen::Map<const Lanes>(x + i) - bx;
        const Lanes dy = Eigen::Map<const Lanes>(y + i) - by;
        const Lanes dz = Eigen::Map<const Lanes>(z + i) - bz;
        const Lanes weight = Eigen::Map<const Lanes>(w + i);
        const Lanes gx = k00 * dx + k01 * dy + k02 * dz;
        const Lanes gy = k10 * dx + k11 * dy + k12 * dz;
        const Lanes gz = k20 * dx + k21 * dy + k22 * dz;
        const Lanes e = 1.0 - (gx * gx + gy * gy + gz * gz).sqrt();
        sum += weight * e * e;
        wsum += weight;
    }
    if (i < n) {
        const double dx = x[i] - bx, dy = y[i] - by, dz = z[i] - bz;
        const double gx = k00 * dx + k01 * dy + k02 * dz;
        const double gy = k10 * dx + k11 * dy + k12 * dz;
        const double gz = k20 * dx + k21 * dy + k22 * dz;
        const double e = 1.0 - std::sqrt(gx * gx + gy * gy + gz * gz);
        sum(0) += w[i] * e * e;
        wsum(0) += w[i];
    }
    const double total = wsum.sum();
    return total > 0 ? sum.sum() / total : 0.0;
}

InitialEstimate estimate_from_data(const FitPoints& points)
{
    InitialEstimate est;
    const size_t n = points.size();
    const double wsum = points.total_weight();
    Vec3 mean = Vec3::Zero();
    for (size_t i = 0; i < n; ++i)
        mean += points.w[i] * points.point(i);
    mean /= wsum > 0 ? wsum : 1.0;

    auto mean_radius = [&](const Vec3& centre) {
        double r = 0;
        for (size_t i = 0; i < n; ++i)
            r += points.w[i] * (points.point(i) - centre).norm();
        return r / (wsum > 0 ? wsum : 1.0);
    };

    // Algebraic ellipsoid fit on centred, scaled points (counts with a 32768 offset would be
    // ill-conditioned otherwise): x'Ax + 2 v'x = 1 in 9 unknowns, weighted least squares.
    double spread = mean_radius(mean);
    if (!(spread > 0))
        spread = 1;
    if (n >= 9) {
        Eigen::MatrixXd D(static_cast<Eigen::Index>(n), 9);
        Eigen::VectorXd rhs(static_cast<Eigen::Index>(n));
        for (size_t i = 0; i < n; ++i) {
            const Vec3 q = (points.point(i) - mean) / spread;
            const double sw = std::sqrt(points.w[i]);
            const auto r = static_cast<Eigen::Index>(i);
            D.row(r) << q.x() * q.x(), q.y() * q.y(), q.z() * q.z(), 2 * q.x() * q.y(), 2 * q.x() * q.z(),
                2 * q.y() * q.z(), 2 * q.x(), 2 * q.y(), 2 * q.z();
            D.row(r) *= sw;
            rhs(r) = sw;
        }
        const Eigen::JacobiSVD<Eigen::MatrixXd> svd(D, Eigen::ComputeThinU | Eigen::ComputeThinV);
        const auto& sv = svd.singularValues();
        if (sv(8) > 1e-6 * sv(0)) {
            const Eigen::VectorXd a = svd.solve(rhs);
            Mat3 A;
            A << a(0), a(3), a(4), a(3), a(1), a(5), a(4), a(5), a(2);
            const Vec3 v(a(6), a(7), a(8));
            const Vec3 c = -A.ldlt().solve(v);
            const double k = 1.0 + c.dot(A * c);
            Eigen::SelfAdjointEigenSolver<Mat3> eig(A / k);
            if (k > 0 && eig.eigenvalues().minCoeff() > 0) {
                // (x - c)' (A / k) (x - c) = 1: K = sqrt(A / k), undone from the scaling.
                const Mat3 P = eig.eigenvectors() * eig.eigenvalues().cwiseSqrt().asDiagonal()
                    * eig.eigenvectors().transpose();
                est.centre = mean + spread * c;
                est.coefficients.K = P / spread;
                est.coefficients.b = est.centre;
                est.radius = mean_radius(est.centre);
                est.from_ellipsoid = std::isfinite(est.radius) && est.coefficients.K.allFinite();
            }
        }
    }
    if (!est.from_ellipsoid) {
        est.centre = mean;
        est.radius = spread;
        est.coefficients.K = Mat3::Identity() / spread;
        est.coefficients.b = mean;
    }
    return est;
}

Bounds search_bounds(Gauge gauge, const InitialEstimate& estimate)
{
    // Widths: the bias within 0.25 g of the estimate, scale factors within 25 %, cross terms within
    // 0.15 (the paper's own cross terms reach 0.075).
    const std::vector<double> start = to_parameters(gauge, estimate.coefficients);
    const double r = estimate.radius;
    const double s = 1.0 / r;
    Bounds bounds;
    for (size_t i = 0; i < start.size(); ++i) {
        double half = 0;
        if (i < 3)
            half = 0.25 * r;
        else if (gauge == Gauge::kSymmetric)
            half = i < 6 ? 0.25 * s : 0.15 * s;
        else
            half = (i - 3) % 4 == 0 ? 0.25 * s : 0.15 * s;
        bounds.lower.push_back(start[i] - half);
        bounds.upper.push_back(start[i] + half);
    }
    return bounds;
}

} // namespace acceld::calib
