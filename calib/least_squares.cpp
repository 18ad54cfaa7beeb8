// SPDX-License-Identifier: MIT
// Levenberg-Marquardt with analytic derivatives of |K (h - b)|, in fixed-size arithmetic.
//
// What is exact and what is not: the fitness and its gradient J^T r are sums over every sample of
// functions of |K (h - b)|, which is not linear in h, so they take one pass over the samples (a 3x3
// product, a square root and 13 sums each). The Gauss-Newton matrix J^T J only steers the steps: it comes
// from each pose's moments (count, mean, scatter) with the calibrated direction u held at the pose mean's,
// which is exact in the bias and to first order in the noise elsewhere. A step is taken only when the
// fitness over every sample falls, and the optimum is where the exact gradient vanishes, so the result is
// that of the per-sample normal equations; only the path to it differs. The standard errors take the
// exact J^T J, once.
#include "calib/least_squares.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace acceld::calib {
namespace {

using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;

template <int NP> using Vec = Eigen::Matrix<double, NP, 1>;
template <int NP> using Mat = Eigen::Matrix<double, NP, NP>;
// d|g|/dK (the K part of a Jacobian row) is linear in d = h - b for a given direction u: A(u) d.
template <int NP> using KRows = Eigen::Matrix<double, NP - 3, 3>;

template <int NP> constexpr Gauge gauge_of()
{
    return NP == 9 ? Gauge::kSymmetric : Gauge::kFull;
}

// A(u): symmetric gauge [K00 K11 K22 K01 K02 K12], d|g|/dK_jj = u_j d_j, d|g|/dK_jk = u_j d_k + u_k d_j;
// full gauge K_jk row-major, d|g|/dK_jk = u_j d_k.
template <int NP> KRows<NP> k_rows(const Vec3& u)
{
    KRows<NP> a = KRows<NP>::Zero();
    if constexpr (NP == 9) {
        for (int j = 0; j < 3; ++j)
            a(j, j) = u(j);
        a(3, 0) = u(1);
        a(3, 1) = u(0);
        a(4, 0) = u(2);
        a(4, 2) = u(0);
        a(5, 1) = u(2);
        a(5, 2) = u(1);
    } else {
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k)
                a(3 * j + k, k) = u(j);
    }
    return a;
}

// The Jacobian row at the raw point h: d|g|/dp. Returns |g|.
// Written out: the standard errors take a row per sample, and Eigen's small products are calls here.
template <int NP> double jacobian_row(const Coefficients& c, const Vec3& h, Vec<NP>& row)
{
    const Mat3& K = c.K;
    const double d0 = h(0) - c.b(0), d1 = h(1) - c.b(1), d2 = h(2) - c.b(2);
    const double g0 = K(0, 0) * d0 + K(0, 1) * d1 + K(0, 2) * d2;
    const double g1 = K(1, 0) * d0 + K(1, 1) * d1 + K(1, 2) * d2;
    const double g2 = K(2, 0) * d0 + K(2, 1) * d1 + K(2, 2) * d2;
    const double n = std::sqrt(g0 * g0 + g1 * g1 + g2 * g2);
    const double u0 = n > 0 ? g0 / n : 0.0, u1 = n > 0 ? g1 / n : 0.0, u2 = n > 0 ? g2 / n : 0.0;
    row(0) = -(K(0, 0) * u0 + K(1, 0) * u1 + K(2, 0) * u2);
    row(1) = -(K(0, 1) * u0 + K(1, 1) * u1 + K(2, 1) * u2);
    row(2) = -(K(0, 2) * u0 + K(1, 2) * u1 + K(2, 2) * u2);
    if constexpr (NP == 9) { // k_rows<9>(u) d
        row(3) = u0 * d0;
        row(4) = u1 * d1;
        row(5) = u2 * d2;
        row(6) = u1 * d0 + u0 * d1;
        row(7) = u2 * d0 + u0 * d2;
        row(8) = u2 * d1 + u1 * d2;
    } else { // k_rows<12>(u) d: u_j d_k, row-major
        const double u[3] = { u0, u1, u2 }, d[3] = { d0, d1, d2 };
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k)
                row(3 + 3 * j + k) = u[j] * d[k];
    }
    return n;
}

// The fitness and its gradient over every point: sum w r^2 / W and sum w r J / W, r = |g| - 1.
template <int NP> struct Evaluation {
    double fitness = 0;
    Vec<NP> gradient = Vec<NP>::Zero();
};

template <int NP> Evaluation<NP> evaluate(const FitPoints& points, const Coefficients& c, double wsum)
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
    // r J = (r / |g|) [-K^T g ; g d^T]: the sums of s g and s g d^T (s = w r / |g|) are all it needs.
    double f = 0, sgx = 0, sgy = 0, sgz = 0;
    double gxx = 0, gxy = 0, gxz = 0, gyx = 0, gyy = 0, gyz = 0, gzx = 0, gzy = 0, gzz = 0;
    for (size_t i = 0; i < n; ++i) {
        const double dx = x[i] - bx, dy = y[i] - by, dz = z[i] - bz;
        const double gx = k00 * dx + k01 * dy + k02 * dz;
        const double gy = k10 * dx + k11 * dy + k12 * dz;
        const double gz = k20 * dx + k21 * dy + k22 * dz;
        const double m = std::sqrt(gx * gx + gy * gy + gz * gz);
        const double r = m - 1.0;
        f += w[i] * r * r;
        const double s = m > 0 ? w[i] * r / m : 0.0;
        const double sx = s * gx, sy = s * gy, sz = s * gz;
        sgx += sx;
        sgy += sy;
        sgz += sz;
        gxx += sx * dx;
        gxy += sx * dy;
        gxz += sx * dz;
        gyx += sy * dx;
        gyy += sy * dy;
        gyz += sy * dz;
        gzx += sz * dx;
        gzy += sz * dy;
        gzz += sz * dz;
    }
    Evaluation<NP> e;
    const double inv = wsum > 0 ? 1.0 / wsum : 0.0;
    e.fitness = f * inv;
    e.gradient.template head<3>() = -(c.K.transpose() * Vec3(sgx, sgy, sgz)) * inv;
    Mat3 G;
    G << gxx, gxy, gxz, gyx, gyy, gyz, gzx, gzy, gzz;
    G *= inv;
    if constexpr (NP == 9) {
        e.gradient.template tail<6>() << G(0, 0), G(1, 1), G(2, 2), G(0, 1) + G(1, 0), G(0, 2) + G(2, 0),
            G(1, 2) + G(2, 1);
    } else {
        for (int j = 0; j < 3; ++j)
            for (int k = 0; k < 3; ++k)
                e.gradient(3 + 3 * j + k) = G(j, k);
    }
    return e;
}

// One pose's samples: weight, mean and scatter about the mean. They do not depend on the parameters.
struct RunMoments {
    double weight = 0;
    Vec3 mean = Vec3::Zero();
    Mat3 scatter = Mat3::Zero();
};

std::vector<RunMoments> run_moments(const FitPoints& points)
{
    std::vector<RunMoments> out;
    const size_t n = points.size();
    size_t begin = 0;
    auto add = [&](size_t end) {
        if (end <= begin)
            return;
        RunMoments m;
        Vec3 sum = Vec3::Zero();
        for (size_t i = begin; i < end; ++i) {
            m.weight += points.w[i];
            sum += points.w[i] * points.point(i);
        }
        if (m.weight > 0) {
            m.mean = sum / m.weight;
            for (size_t i = begin; i < end; ++i) {
                const Vec3 e = points.point(i) - m.mean;
                m.scatter += points.w[i] * e * e.transpose();
            }
            out.push_back(m);
        }
        begin = end;
    };
    if (points.runs.empty()) {
        for (size_t i = 0; i < n; ++i)
            add(i + 1);
    } else {
        for (size_t end : points.runs)
            add(std::min(end, n));
        add(n);
    }
    return out;
}

// The Gauss-Newton matrix from the runs' moments, u held at each run mean's direction: the rows are
// affine in the sample, so a run's sum of r r^T is its count times the mean's plus A(u) C A(u)^T.
template <int NP>
Mat<NP> gauss_newton(const std::vector<RunMoments>& runs, const Coefficients& c, double wsum)
{
    Mat<NP> jtj = Mat<NP>::Zero();
    Vec<NP> row;
    for (const RunMoments& m : runs) {
        const double n = jacobian_row<NP>(c, m.mean, row);
        jtj.noalias() += m.weight * row * row.transpose();
        if (n > 0) {
            const KRows<NP> a = k_rows<NP>(c.K * (m.mean - c.b) / n);
            jtj.template bottomRightCorner<NP - 3, NP - 3>().noalias() += a * m.scatter * a.transpose();
        }
    }
    return wsum > 0 ? Mat<NP>(jtj / wsum) : jtj;
}

// Held parameters: their rows and columns of the normal equations become the identity's, their gradient 0.
template <int NP> void hold(const std::vector<bool>& free, Mat<NP>& jtj, Vec<NP>& gradient)
{
    for (size_t i = 0; i < free.size() && i < static_cast<size_t>(NP); ++i) {
        if (free[i])
            continue;
        const auto k = static_cast<Eigen::Index>(i);
        jtj.row(k).setZero();
        jtj.col(k).setZero();
        jtj(k, k) = 1;
        gradient(k) = 0;
    }
}

// A gain below this fraction of the fitness is rounding in the sums, not progress: about
// 1e-4 of a standard error in each parameter at 36,000 samples.
constexpr double kRelativeGain = 1e-12;

template <int NP>
PolishResult polish(
    const FitPoints& points, const Coefficients& start, int max_iterations, const std::vector<bool>& free)
{
    constexpr Gauge gauge = gauge_of<NP>();
    PolishResult out;
    std::vector<double> p = to_parameters(gauge, start);
    Coefficients c = from_parameters(gauge, p);
    const double wsum = points.total_weight();
    const std::vector<RunMoments> runs = run_moments(points);
    Evaluation<NP> e = evaluate<NP>(points, c, wsum);
    Mat<NP> jtj = gauss_newton<NP>(runs, c, wsum);
    hold<NP>(free, jtj, e.gradient);
    double lambda = 1e-3;
    for (int it = 0; it < max_iterations; ++it) {
        out.iterations = it + 1;
        bool improved = false;
        for (int attempt = 0; attempt < 12 && !improved; ++attempt) {
            Mat<NP> a = jtj;
            for (int i = 0; i < NP; ++i)
                a(i, i) += lambda * std::max(jtj(i, i), 1e-300);
            const Vec<NP> step = a.ldlt().solve(-e.gradient);
            // What the quadratic model promises; at the first attempt (least damping) nothing measurable
            // means the optimum.
            const double predicted = -(e.gradient.dot(step) + 0.5 * step.dot(jtj * step));
            if (attempt == 0 && !(predicted > kRelativeGain * e.fitness)) {
                out.converged = true;
                out.coefficients = c;
                out.fitness = e.fitness;
                return out;
            }
            std::vector<double> trial = p;
            for (int i = 0; i < NP; ++i)
                trial[static_cast<size_t>(i)] += step(i);
            const Coefficients tc = from_parameters(gauge, trial);
            Evaluation<NP> te = evaluate<NP>(points, tc, wsum);
            if (std::isfinite(te.fitness) && te.fitness < e.fitness) {
                const double gain = e.fitness - te.fitness;
                const double prev = e.fitness;
                p = std::move(trial);
                c = tc;
                e = te;
                lambda = std::max(lambda / 10, 1e-12);
                improved = true;
                jtj = gauss_newton<NP>(runs, c, wsum);
                hold<NP>(free, jtj, e.gradient);
                if (gain <= kRelativeGain * prev + 1e-300) {
                    out.converged = true;
                    out.coefficients = c;
                    out.fitness = e.fitness;
                    return out;
                }
            } else {
                lambda *= 10;
            }
        }
        if (!improved) {
            out.converged = true; // no step lowers the fitness: at the optimum to rounding
            break;
        }
    }
    out.coefficients = c;
    out.fitness = e.fitness;
    return out;
}

// Exact J^T J / N and the mean squared residual over every point (weights ignored): one fixed-size row
// per point and its outer product.
template <int NP>
void exact_normal_matrix(const FitPoints& points, const Coefficients& c, MatX& jtj, double& mean_sq)
{
    Mat<NP> sum = Mat<NP>::Zero();
    Vec<NP> row;
    double sq = 0;
    const size_t n = points.size();
    for (size_t i = 0; i < n; ++i) {
        const double m = jacobian_row<NP>(c, points.point(i), row);
        sq += (m - 1) * (m - 1);
        sum.noalias() += row * row.transpose();
    }
    const double inv = n > 0 ? 1.0 / static_cast<double>(n) : 0.0;
    jtj = sum * inv;
    mean_sq = sq * inv;
}

} // namespace

PolishResult polish_levenberg_marquardt(const FitPoints& points, Gauge gauge, const Coefficients& start,
    int max_iterations, const std::vector<bool>& free)
{
    return gauge == Gauge::kSymmetric ? polish<9>(points, start, max_iterations, free)
                                      : polish<12>(points, start, max_iterations, free);
}

std::vector<double> magnitude_gradient(Gauge gauge, const Coefficients& c, const Vec3& h)
{
    if (gauge == Gauge::kSymmetric) {
        Vec<9> row;
        jacobian_row<9>(c, h, row);
        return { row.data(), row.data() + row.size() };
    }
    Vec<12> row;
    jacobian_row<12>(c, h, row);
    return { row.data(), row.data() + row.size() };
}

ParameterErrors standard_errors(
    const FitPoints& points, Gauge gauge, const Coefficients& c, const std::vector<bool>& free)
{
    ParameterErrors out;
    const int all = parameter_count(gauge);
    MatX full;
    double mean_sq = 0;
    if (gauge == Gauge::kSymmetric)
        exact_normal_matrix<9>(points, c, full, mean_sq);
    else
        exact_normal_matrix<12>(points, c, full, mean_sq);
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
