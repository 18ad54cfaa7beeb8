// SPDX-License-Identifier: MIT
// Levenberg-Marquardt on the normal equations with analytic derivatives of |K (h - b)|.
#include "calib/least_squares.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace acceld::calib {
namespace {

using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;

// d|g|/dp for one point, into `row` (size of the gauge); returns |g|.
double jacobian_row(Gauge gauge, const Coefficients& c, const Vec3& h, VecX& row)
{
    const Vec3 d = h - c.b;
    const Vec3 g = c.K * d;
    const double n = g.norm();
    const Vec3 u = n > 0 ? Vec3(g / n) : Vec3::Zero();
    row.head<3>() = -(c.K.transpose() * u);
    if (gauge == Gauge::kSymmetric) {
        row(3) = u(0) * d(0);
        row(4) = u(1) * d(1);
        row(5) = u(2) * d(2);
        row(6) = u(0) * d(1) + u(1) * d(0);
        row(7) = u(0) * d(2) + u(2) * d(0);
        row(8) = u(1) * d(2) + u(2) * d(1);
    } else {
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k)
                row(3 + 3 * j + k) = u(j) * d(k);
    }
    return n;
}

void normal_equations(const FitPoints& points, Gauge gauge, const Coefficients& c, bool weighted, MatX& jtj,
    VecX& jtr, double& sum_sq)
{
    const int np = parameter_count(gauge);
    jtj.setZero(np, np);
    jtr.setZero(np);
    sum_sq = 0;
    VecX row(np);
    const double wsum = weighted ? points.total_weight() : static_cast<double>(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
        const double w = (weighted ? points.w[i] : 1.0) / wsum;
        const double n = jacobian_row(gauge, c, points.point(i), row);
        const double r = n - 1.0;
        jtj.selfadjointView<Eigen::Lower>().rankUpdate(row, w);
        jtr += w * r * row;
        sum_sq += w * r * r;
    }
    jtj = jtj.selfadjointView<Eigen::Lower>();
}

} // namespace

namespace {

// Held parameters: their rows and columns of the normal equations become the identity's, their gradient 0.
void hold(const std::vector<bool>& free, MatX& jtj, VecX& jtr)
{
    for (size_t i = 0; i < free.size(); ++i) {
        if (free[i])
            continue;
        const auto k = static_cast<Eigen::Index>(i);
        jtj.row(k).setZero();
        jtj.col(k).setZero();
        jtj(k, k) = 1;
        jtr(k) = 0;
    }
}

} // namespace

PolishResult polish_levenberg_marquardt(const FitPoints& points, Gauge gauge, const Coefficients& start,
    int max_iterations, const std::vector<bool>& free)
{
    PolishResult out;
    std::vector<double> p = to_parameters(gauge, start);
    const int np = parameter_count(gauge);
    Coefficients c = from_parameters(gauge, p);
    MatX jtj;
    VecX jtr;
    double f = 0;
    normal_equations(points, gauge, c, true, jtj, jtr, f);
    hold(free, jtj, jtr);
    double lambda = 1e-3;
    for (int it = 0; it < max_iterations; ++it) {
        out.iterations = it + 1;
        bool improved = false;
        for (int attempt = 0; attempt < 12 && !improved; ++attempt) {
            MatX a = jtj;
            for (int i = 0; i < np; ++i)
                a(i, i) += lambda * std::max(jtj(i, i), 1e-300);
            const VecX step = a.ldlt().solve(-jtr);
            std::vector<double> trial = p;
            for (int i = 0; i < np; ++i)
                trial[static_cast<size_t>(i)] += step(i);
            const Coefficients tc = from_parameters(gauge, trial);
            const double tf = fitness(points, tc);
            if (std::isfinite(tf) && tf <= f) {
                const double gain = f - tf;
                p = std::move(trial);
                c = tc;
                lambda = std::max(lambda / 10, 1e-12);
                improved = true;
                const double prev = f;
                normal_equations(points, gauge, c, true, jtj, jtr, f);
                hold(free, jtj, jtr);
                if (gain <= 1e-15 * prev + 1e-30) {
                    out.converged = true;
                    out.coefficients = c;
                    out.fitness = f;
                    return out;
                }
            } else {
                lambda *= 10;
            }
        }
        if (!improved) {
            out.converged = true; // no step lowers the fitness: at the optimum to machine precision
            break;
        }
    }
    out.coefficients = c;
    out.fitness = f;
    return out;
}

std::vector<double> magnitude_gradient(Gauge gauge, const Coefficients& c, const Vec3& h)
{
    VecX row(parameter_count(gauge));
    jacobian_row(gauge, c, h, row);
    return { row.data(), row.data() + row.size() };
}

ParameterErrors standard_errors(
    const FitPoints& points, Gauge gauge, const Coefficients& c, const std::vector<bool>& free)
{
    ParameterErrors out;
    const int all = parameter_count(gauge);
    MatX full;
    VecX jtr_full;
    double mean_sq = 0;
    normal_equations(points, gauge, c, false, full, jtr_full, mean_sq);
    std::vector<int> index;
    for (int i = 0; i < all; ++i)
        if (free.empty() || free[static_cast<size_t>(i)])
            index.push_back(i);
    const int np = static_cast<int>(index.size());
    MatX jtj(np, np);
    for (int r = 0; r < np; ++r)
        for (int col = 0; col < np; ++col)
            jtj(r, col) = full(index[static_cast<size_t>(r)], index[static_cast<size_t>(col)]);
    const auto n = static_cast<double>(points.size());
    // Equilibrate so that the rank does not depend on the units of b and K.
    VecX scale(np);
    for (int i = 0; i < np; ++i)
        scale(i) = jtj(i, i) > 0 ? 1.0 / std::sqrt(jtj(i, i)) : 1.0;
    const MatX scaled = scale.asDiagonal() * jtj * scale.asDiagonal();
    Eigen::SelfAdjointEigenSolver<MatX> eig(scaled);
    const VecX ev = eig.eigenvalues();
    double top = 0;
    for (int i = 0; i < np; ++i)
        top = std::max(top, ev(i));
    VecX inv = VecX::Zero(np);
    double smallest = top;
    for (int i = 0; i < np; ++i) {
        if (ev(i) > 1e-10 * top) {
            inv(i) = 1.0 / ev(i);
            smallest = std::min(smallest, ev(i));
            ++out.rank;
        }
    }
    out.condition = smallest > 0 ? top / smallest : std::numeric_limits<double>::infinity();
    const MatX pinv = scale.asDiagonal() * eig.eigenvectors() * inv.asDiagonal()
        * eig.eigenvectors().transpose() * scale.asDiagonal();
    const double dof = std::max(1.0, n - out.rank);
    const double sigma2 = mean_sq * n / dof;
    out.sigma = std::sqrt(sigma2);
    // jtj is the mean over samples, so the covariance is sigma^2 (n jtj)^+.
    out.standard_error.assign(static_cast<size_t>(all), 0.0);
    for (int i = 0; i < np; ++i)
        out.standard_error[static_cast<size_t>(index[static_cast<size_t>(i)])]
            = std::sqrt(std::max(0.0, sigma2 * pinv(i, i) / n));
    return out;
}

} // namespace acceld::calib
