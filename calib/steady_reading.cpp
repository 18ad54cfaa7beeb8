// SPDX-License-Identifier: MIT
// See steady_reading.h.
#include "calib/steady_reading.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace acceld::calib {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
// A creep is judged on at least this many effectively independent samples.
constexpr double kMinCreepSamples = 12;

// The two-sided critical value of Student's t with `dof` degrees of freedom at the false-alarm
// probability of `z` standard normal deviations: the Cornish-Fisher expansion (Abramowitz and Stegun
// 26.7.5), within one per cent of the exact value from 10 degrees of freedom on (at 5 deviations).
double student_t_critical(double z, double dof)
{
    const double z2 = z * z;
    const double z3 = z2 * z, z5 = z3 * z2, z7 = z5 * z2, z9 = z7 * z2;
    return z + (z3 + z) / (4 * dof) + (5 * z5 + 16 * z3 + 3 * z) / (96 * dof * dof)
        + (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * dof * dof * dof)
        + (79 * z9 + 776 * z7 + 1482 * z5 - 1920 * z3 - 945 * z) / (92160 * dof * dof * dof * dof);
}

} // namespace

SeriesStatistics series_statistics(std::span<const double> x, double window_factor)
{
    SeriesStatistics s;
    s.n = x.size();
    if (s.n == 0)
        return s;
    double sum = 0;
    for (double v : x)
        sum += v;
    s.mean = sum / static_cast<double>(s.n);
    std::vector<double> d(x.begin(), x.end());
    double c0 = 0;
    for (double& v : d) {
        v -= s.mean;
        c0 += v * v;
    }
    c0 /= static_cast<double>(s.n);
    s.variance = c0;
    s.effective_n = static_cast<double>(s.n);
    if (s.n < 3 || c0 <= 0) {
        s.standard_error = s.n < 2 ? 0 : std::sqrt(c0 / static_cast<double>(s.n - 1));
        return s;
    }
    // Sokal's windowing: sum the autocorrelation out to the first lag M that is at least c times the
    // sum so far; beyond it the estimated correlations are mostly noise.
    double tau = 1;
    size_t m = 0;
    const size_t max_lag = s.n / 2;
    while (m < max_lag) {
        ++m;
        double c = 0;
        for (size_t i = 0; i + m < s.n; ++i)
            c += d[i] * d[i + m];
        tau += 2 * (c / static_cast<double>(s.n)) / c0;
        if (static_cast<double>(m) >= window_factor * tau)
            break;
    }
    // A sum of noisy correlations may come out below what any series allows; keep the estimate usable.
    tau = std::clamp(tau, 0.1, static_cast<double>(s.n) / 3);
    s.tau = tau;
    s.window = m;
    s.effective_n = static_cast<double>(s.n) / tau;
    s.standard_error = std::sqrt(c0 * tau / (static_cast<double>(s.n) - tau));
    return s;
}

SteadyAccumulator::SteadyAccumulator(StillOptions options)
    : options_(options)
{
    // Even, so that merging pairs leaves no block over.
    options_.max_blocks = std::max<size_t>(options_.max_blocks, 16) & ~size_t { 1 };
    blocks_.reserve(options_.max_blocks);
}

void SteadyAccumulator::add(const Vec3& v, int64_t t_ns)
{
    if (n_ == 0) {
        first_ns_ = t_ns;
        window_start_ns_ = t_ns;
    }
    last_ns_ = t_ns;
    ++n_;
    sum_ += v;

    partial_sum_ += v;
    if (++partial_n_ == block_size_) {
        if (blocks_.size() == options_.max_blocks)
            merge_blocks();
        if (partial_n_ == block_size_) { // merge_blocks() doubled the size: the block goes on filling
            blocks_.push_back(partial_sum_ / static_cast<double>(block_size_));
            partial_sum_.setZero();
            partial_n_ = 0;
        }
    }

    if (static_cast<double>(t_ns - window_start_ns_) >= options_.window_s * 1e9 && window_n_ > 0)
        close_window();
    if (window_n_ == 0)
        window_start_ns_ = t_ns;
    window_sum_ += v;
    window_sq_ += v.cwiseProduct(v);
    ++window_n_;
}

void SteadyAccumulator::merge_blocks()
{
    for (size_t i = 0; i + 1 < blocks_.size(); i += 2)
        blocks_[i / 2] = (blocks_[i] + blocks_[i + 1]) / 2;
    blocks_.resize(blocks_.size() / 2);
    block_size_ *= 2;
}

namespace {

double window_std(const Vec3& sum, const Vec3& sq, size_t n)
{
    if (n < 2)
        return 0;
    const double k = static_cast<double>(n);
    double worst = 0;
    for (int i = 0; i < 3; ++i)
        worst = std::max(worst, std::max(0.0, (sq[i] - sum[i] * sum[i] / k) / (k - 1)));
    return std::sqrt(worst);
}

} // namespace

void SteadyAccumulator::close_window()
{
    max_window_std_ = std::max(max_window_std_, window_std(window_sum_, window_sq_, window_n_));
    window_sum_.setZero();
    window_sq_.setZero();
    window_n_ = 0;
}

double SteadyAccumulator::span_s() const
{
    return n_ == 0 ? 0 : static_cast<double>(last_ns_ - first_ns_) / 1e9;
}

Vec3 SteadyAccumulator::mean() const
{
    return n_ == 0 ? Vec3(Vec3::Zero()) : Vec3(sum_ / static_cast<double>(n_));
}

SeriesStatistics SteadyAccumulator::along(const Vec3& w) const
{
    const Vec3 m = mean();
    std::vector<double> y;
    y.reserve(blocks_.size());
    for (const auto& b : blocks_)
        y.push_back(w.dot(b - m));
    SeriesStatistics s = series_statistics(y);
    s.mean += w.dot(m);
    return s;
}

Vec3 SteadyAccumulator::axis_standard_errors() const
{
    Vec3 se;
    for (int i = 0; i < 3; ++i)
        se[i] = along(Vec3::Unit(i)).standard_error;
    return se;
}

StillVerdict SteadyAccumulator::still() const
{
    StillVerdict v;
    v.max_window_std = max_window_std_;
    if (window_n_ >= 5)
        v.max_window_std = std::max(v.max_window_std, window_std(window_sum_, window_sq_, window_n_));
    char buf[200];
    if (v.max_window_std > options_.threshold) {
        v.still = false;
        std::snprintf(buf, sizeof buf,
            "the device moved: a standard deviation of %.3g within %.2g s, above the still threshold %.3g",
            v.max_window_std, options_.window_s, options_.threshold);
        v.why = buf;
    }
    // A creep: the slope of a straight line through the window, judged against its own standard error.
    const size_t m = blocks_.size();
    if (m < 16)
        return v;
    const double centre = (static_cast<double>(m) - 1) / 2;
    double su2 = 0;
    for (size_t i = 0; i < m; ++i)
        su2 += (static_cast<double>(i) - centre) * (static_cast<double>(i) - centre);
    double worst_z = 0;
    double worst_critical = 0;
    Vec3 drift = Vec3::Zero();
    Vec3 drift_var = Vec3::Zero();
    std::vector<double> residuals(m);
    for (int axis = 0; axis < 3; ++axis) {
        double mean = 0, slope_num = 0;
        for (size_t i = 0; i < m; ++i)
            mean += blocks_[i][axis];
        mean /= static_cast<double>(m);
        for (size_t i = 0; i < m; ++i)
            slope_num += (static_cast<double>(i) - centre) * (blocks_[i][axis] - mean);
        const double slope = slope_num / su2;
        double ss = 0;
        for (size_t i = 0; i < m; ++i) {
            residuals[i] = blocks_[i][axis] - mean - slope * (static_cast<double>(i) - centre);
            ss += residuals[i] * residuals[i];
        }
        // The residuals' autocorrelation time: correlated noise makes a slope that much less certain
        // (var = sigma^2 tau / sum u^2). Below one is what a short series of independent samples
        // gives by chance, not what a filter or averaging makes: it would only make the slope overconfident.
        const double tau = std::max(1.0, series_statistics(residuals).tau);
        const double effective_n = static_cast<double>(m) / tau;
        const double sigma2 = ss / static_cast<double>(m - 2);
        const double span = static_cast<double>(m - 1);
        drift[axis] = slope * span;
        drift_var[axis] = sigma2 * tau / su2 * span * span;
        // Too few independent samples to tell a creep from the noise's own slow wander: not judged.
        if (effective_n < kMinCreepSamples || drift_var[axis] <= 0)
            continue;
        if (std::abs(drift[axis]) <= options_.drift_floor)
            continue;
        // The slope's error is itself estimated from the window: with few effective samples it may come
        // out small by chance. Student's t for the same false-alarm probability as drift_sigmas
        // standard errors of a known error allows for that.
        const double critical = student_t_critical(options_.drift_sigmas, effective_n - 2);
        const double z = std::abs(drift[axis]) / std::sqrt(drift_var[axis]);
        if (z / critical > (worst_critical > 0 ? worst_z / worst_critical : 0)) {
            worst_z = z;
            worst_critical = critical;
        }
    }
    v.drift = drift.norm();
    v.drift_se = std::sqrt(drift_var.sum());
    if (worst_critical > 0 && worst_z > worst_critical && v.still) {
        v.still = false;
        std::snprintf(buf, sizeof buf,
            "the device moved: its mean shifted by %.3g over the window, %.0f times the standard error",
            v.drift, worst_z);
        v.why = buf;
    }
    return v;
}

StillWindow::StillWindow(double window_s, double threshold)
    : window_s_(window_s)
    , threshold_(threshold)
{
}

void StillWindow::add(const Vec3& v, int64_t t_ns)
{
    // Drops what fell out of the window; the vector is compacted now and then, not on every sample.
    const auto window_ns = static_cast<int64_t>(window_s_ * 1e9);
    while (head_ < samples_.size() && t_ns - samples_[head_].t_ns > window_ns)
        ++head_;
    if (head_ > 64 && head_ * 2 > samples_.size()) {
        samples_.erase(samples_.begin(), samples_.begin() + static_cast<std::ptrdiff_t>(head_));
        head_ = 0;
    }
    samples_.push_back({ v, t_ns });
}

void StillWindow::clear()
{
    samples_.clear();
    head_ = 0;
}

double StillWindow::max_std() const
{
    const size_t n = samples_.size() - head_;
    if (n < 2)
        return 0;
    Vec3 mean = Vec3::Zero();
    for (size_t i = head_; i < samples_.size(); ++i)
        mean += samples_[i].v;
    mean /= static_cast<double>(n);
    Vec3 var = Vec3::Zero();
    for (size_t i = head_; i < samples_.size(); ++i)
        var += (samples_[i].v - mean).cwiseAbs2();
    return std::sqrt(var.maxCoeff() / static_cast<double>(n - 1));
}

bool StillWindow::still() const
{
    if (samples_.size() - head_ < 3)
        return false;
    const double span = static_cast<double>(samples_.back().t_ns - samples_[head_].t_ns) / 1e9;
    return span >= 0.8 * window_s_ && max_std() <= threshold_;
}

Mat3 tilt_jacobian(const Vec3& g)
{
    const double x = g.x(), y = g.y(), z = g.z();
    const double n2 = g.squaredNorm();
    const double r = std::hypot(y, z); // pitch's denominator
    const double h = std::hypot(x, y); // the inclination's horizontal part
    Mat3 j = Mat3::Zero();
    if (n2 <= 0)
        return j;
    if (r > 0)
        j.row(0) << -r / n2, x * y / (r * n2), x * z / (r * n2);
    if (r > 0)
        j.row(1) << 0, z / (r * r), -y / (r * r);
    if (h > 0)
        j.row(2) << x * z / (h * n2), y * z / (h * n2), -h / n2;
    return j * kRadToDeg;
}

SteadyTilt steady_tilt(const SteadyAccumulator& g_window)
{
    SteadyTilt t;
    t.samples = g_window.count();
    t.span_s = g_window.span_s();
    t.mean_g = g_window.mean();
    t.tilt = tilt_of(t.mean_g);
    t.verdict = g_window.still();
    if (t.samples == 0)
        return t;
    const Mat3 j = tilt_jacobian(t.mean_g);
    const SeriesStatistics pitch = g_window.along(j.row(0).transpose());
    t.pitch_se_deg = pitch.standard_error;
    t.pitch_tau = pitch.tau * static_cast<double>(g_window.block_size());
    t.effective_samples = static_cast<double>(t.samples) / t.pitch_tau;
    t.roll_se_deg = g_window.along(j.row(1).transpose()).standard_error;
    // Straight up the inclination has no direction to linearise along: the tilt's own scatter.
    t.inclination_se_deg = j.row(2).squaredNorm() > 0
        ? g_window.along(j.row(2).transpose()).standard_error
        : std::hypot(t.pitch_se_deg, t.roll_se_deg) / std::numbers::sqrt2;
    return t;
}

} // namespace acceld::calib
