// SPDX-License-Identifier: MIT
// The health test: a two-sided Gaussian test of the mean |g| - 1 over each window of still time
// against the spread the calibration and the noise allow. See docs/NOISE.md for the numbers.
#include "calib/calibration_health.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace acceld::calib {
namespace {

// A pause longer than this between samples (a re-initialised sensor) closes the chunk.
constexpr double kMaxGapS = 1.0;

} // namespace

std::string_view verdict_name(HealthVerdict verdict)
{
    switch (verdict) {
    case HealthVerdict::kOk:
        return "ok";
    case HealthVerdict::kDrifted:
        return "drifted";
    case HealthVerdict::kUnknown:
        break;
    }
    return "unknown";
}

double two_sided_z(double alpha)
{
    alpha = std::clamp(alpha, 1e-300, 1.0);
    // P(|Z| > z) = erfc(z / sqrt 2), decreasing in z: bisection.
    double lo = 0, hi = 40;
    for (int i = 0; i < 200; ++i) {
        const double mid = 0.5 * (lo + hi);
        if (std::erfc(mid / std::numbers::sqrt2) > alpha)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

CalibrationHealth::CalibrationHealth(HealthOptions options)
    : options_(options)
{
    options_.chunk_s = std::max(options_.chunk_s, 2 * options_.detection.window_s);
    options_.window_s = std::max(options_.window_s, options_.detection.min_interval_s);
    capacity_ = static_cast<size_t>(std::ceil(options_.chunk_s * std::max(1.0, options_.max_rate_hz))) + 1;
    chunk_.source = "calibration health";
    chunk_.units = Units::kG;
    chunk_.t.reserve(capacity_);
    chunk_.h.reserve(capacity_);
    z_ = two_sided_z(options_.alpha);
}

void CalibrationHealth::start(double fit_residual_g, double t_s)
{
    running_ = true;
    fit_residual_g_ = std::isfinite(fit_residual_g) ? std::max(fit_residual_g, 0.0) : 0.0;
    systematic_g_ = std::max(fit_residual_g_, options_.systematic_floor_g);
    clear_chunk();
    clear_window();
    report_ = HealthReport {};
    report_.since_s = t_s;
    report_.expected_g = systematic_g_;
    report_.threshold_g = z_ * systematic_g_;
}

void CalibrationHealth::stop()
{
    running_ = false;
    clear_chunk();
    report_ = HealthReport {};
}

void CalibrationHealth::clear_chunk()
{
    chunk_.t.clear();
    chunk_.h.clear();
    chunk_samples_ = chunk_saturated_ = 0;
}

void CalibrationHealth::clear_window()
{
    window_still_s_ = window_sum_ = window_noise_ss_ = 0;
    window_n_ = window_noise_dof_ = 0;
}

std::optional<HealthChange> CalibrationHealth::add(double t_s, const Vec3& g, bool saturated)
{
    if (!running_ || !std::isfinite(t_s) || (!saturated && !g.allFinite()))
        return std::nullopt;
    std::optional<HealthChange> change;
    if (chunk_samples_ > 0) {
        const double last = chunk_last_s_;
        if (t_s <= last - kMaxGapS || t_s - last > kMaxGapS || t_s - chunk_first_s_ >= options_.chunk_s
            || chunk_.t.size() >= capacity_) {
            change = analyse_chunk();
            clear_chunk();
        } else if (t_s <= last) {
            return change; // a repeated time: the sample adds nothing the detector can place
        }
    }
    if (chunk_samples_ == 0)
        chunk_first_s_ = t_s;
    chunk_last_s_ = t_s;
    ++chunk_samples_;
    if (saturated) {
        ++chunk_saturated_;
        return change;
    }
    chunk_.t.push_back(t_s);
    chunk_.h.push_back(g);
    return change;
}

void CalibrationHealth::add_orientation(const Vec3& direction)
{
    const double min_cos = std::cos(options_.orientation_separation_deg * std::numbers::pi / 180.0);
    const auto count = static_cast<size_t>(report_.orientations);
    for (size_t i = 0; i < count; ++i)
        if (orientations_[i].dot(direction) >= min_cos)
            return;
    if (count < orientations_.size()) {
        orientations_[count] = direction;
        ++report_.orientations;
    }
}

std::optional<HealthChange> CalibrationHealth::analyse_chunk()
{
    if (static_cast<double>(chunk_saturated_)
        > options_.max_saturated_fraction * static_cast<double>(chunk_samples_)) {
        // Nothing to judge by, and the still time before it may not be this sensor's state any more.
        clear_window();
        report_.saturated = true;
        if (report_.verdict == HealthVerdict::kUnknown)
            return std::nullopt;
        const HealthVerdict before = report_.verdict;
        report_.verdict = HealthVerdict::kUnknown;
        report_.since_s = chunk_last_s_;
        return HealthChange { before, HealthVerdict::kUnknown, report_ };
    }
    report_.saturated = false;
    auto still = detect_static_intervals(chunk_, options_.detection);
    if (!still)
        return std::nullopt; // shorter than one detection window: nothing to learn from it
    const double rate = still->rate_hz;
    if (!(rate > 0))
        return std::nullopt;
    for (const StaticInterval& iv : still->intervals) {
        if (iv.spread.maxCoeff() > options_.max_still_std_g)
            continue;
        double sum = 0, ss = 0;
        for (size_t i = iv.begin; i < iv.end; ++i)
            sum += chunk_.h[i].norm() - 1.0;
        const double mean = sum / static_cast<double>(iv.end - iv.begin);
        for (size_t i = iv.begin; i < iv.end; ++i) {
            const double d = chunk_.h[i].norm() - 1.0 - mean;
            ss += d * d;
        }
        const size_t n = iv.end - iv.begin;
        const double seconds = static_cast<double>(n) / rate;
        window_sum_ += sum;
        window_n_ += n;
        window_noise_ss_ += ss;
        window_noise_dof_ += n - 1;
        window_still_s_ += seconds;
        report_.still_s += seconds;
        if (iv.mean.norm() > 0)
            add_orientation(iv.mean.normalized());
    }
    if (window_still_s_ < options_.window_s || window_n_ == 0)
        return std::nullopt;

    // One decision on the window: white noise of the still samples, plus the systematic allowance.
    const double residual = window_sum_ / static_cast<double>(window_n_);
    const double noise_var
        = window_noise_dof_ > 0 ? window_noise_ss_ / static_cast<double>(window_noise_dof_) : 0.0;
    // The fit's residual is its per-pose error and the noise of its samples in quadrature; the noise part
    // averaged out of the fit, so it is taken out here (the samples now are the same kind as the fit's).
    const double fit_systematic = std::sqrt(std::max(0.0, fit_residual_g_ * fit_residual_g_ - noise_var));
    systematic_g_ = std::max(fit_systematic, options_.systematic_floor_g);
    const double expected
        = std::sqrt(systematic_g_ * systematic_g_ + noise_var / static_cast<double>(window_n_));
    report_.residual_g = residual;
    report_.expected_g = expected;
    report_.threshold_g = z_ * expected;
    ++report_.decisions;
    clear_window();

    const HealthVerdict before = report_.verdict;
    HealthVerdict after = before;
    if (std::abs(residual) > report_.threshold_g)
        after = HealthVerdict::kDrifted;
    else if (before != HealthVerdict::kDrifted
        || std::abs(residual) <= options_.recover_fraction * report_.threshold_g)
        after = HealthVerdict::kOk;
    if (after == before)
        return std::nullopt;
    report_.verdict = after;
    report_.since_s = chunk_last_s_;
    return HealthChange { before, after, report_ };
}

} // namespace acceld::calib
