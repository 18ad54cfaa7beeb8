// SPDX-License-Identifier: MIT
// See calibration_session.h.
#include "daemon/calibration_session.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

#include "calib/least_squares.h"

namespace acceld::daemon {
namespace {

std::string axis_name(int axis, double sign)
{
    return std::string(sign > 0 ? "+" : "-") + "XYZ"[axis];
}

std::string words_for(const Eigen::Vector3d& d)
{
    std::vector<std::string> up;
    for (int i = 0; i < 3; ++i) {
        if (std::abs(d[i]) > 1e-9)
            up.push_back(axis_name(i, d[i]));
    }
    if (up.size() == 1) {
        std::string s = "Lay the device on a face so that its " + up[0] + " axis points straight up";
        if (d.z() > 0.5)
            s += " (flat, face up)";
        else if (d.z() < -0.5)
            s += " (upside down)";
        return s + ", and keep it still.";
    }
    if (up.size() == 2) {
        return "Tilt the device 45 degrees between two faces so that its " + up[0] + " and " + up[1]
            + " axes both point upwards at 45 degrees, and keep it still.";
    }
    return "Stand the device on a corner so that its " + up[0] + ", " + up[1] + " and " + up[2]
        + " axes all point upwards, and keep it still.";
}

} // namespace

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b)
{
    const double c = a.normalized().dot(b.normalized());
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

const std::vector<PoseTarget>& standard_pose_targets()
{
    static const std::vector<PoseTarget> kTargets = [] {
        std::vector<Eigen::Vector3d> dirs
            = { { 0, 0, 1 }, { 0, 0, -1 }, { 1, 0, 0 }, { -1, 0, 0 }, { 0, 1, 0 }, { 0, -1, 0 } };
        // Edges: two axes at 45 degrees, the three planes in turn, so that the first six edges (the default
        // twelve poses) put two between each pair of axes and determine every cross term; then corners.
        const double s[2] = { 1, -1 };
        const int planes[3][2] = { { 0, 1 }, { 0, 2 }, { 1, 2 } };
        for (int k = 0; k < 4; ++k) {
            for (const auto& plane : planes) {
                Eigen::Vector3d v = Eigen::Vector3d::Zero();
                v[plane[0]] = s[k / 2];
                v[plane[1]] = s[k % 2];
                dirs.push_back(v.normalized());
            }
        }
        for (double sx : s) {
            for (double sy : s) {
                for (double sz : s)
                    dirs.push_back(Eigen::Vector3d(sx, sy, sz).normalized());
            }
        }
        std::vector<PoseTarget> targets;
        for (const auto& d : dirs)
            targets.push_back({ d, words_for(d) });
        return targets;
    }();
    return kTargets;
}

CalibrationSession::CalibrationSession(SessionOptions options)
    : options_(options)
    , covered_(standard_pose_targets().size(), false)
{
    options_.poses = std::clamp(options_.poses, 1, static_cast<int>(standard_pose_targets().size()));
    options_.min_poses = std::clamp(options_.min_poses, 1, options_.poses);
    estimate_.K = Eigen::Matrix3d::Identity() / options_.lsb_per_g;
    update_design();
}

namespace {

std::string seconds_text(int64_t ns)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f s", static_cast<double>(ns) / 1e9);
    return buf;
}

} // namespace

void CalibrationSession::sensor_lost(const std::string& why, std::vector<SessionProgress>& out)
{
    if (complete_ || lost_)
        return;
    discard_for_outage("The sensor is gone (" + why + ").", true, out);
    lost_ = true;
}

void CalibrationSession::discard_for_outage(
    const std::string& what, bool still_gone, std::vector<SessionProgress>& out)
{
    window_.clear();
    rejected_until_moved_ = false;
    std::string message = what;
    if (state_ == State::kCapturing) {
        state_ = State::kWaiting;
        current_ = CapturedPose {};
        message += " The capture of this orientation is discarded.";
    }
    message += still_gone ? " Waiting for it to come back." : " Again: " + instruction();
    out.push_back(progress("waiting", message, 0));
}

SessionProgress CalibrationSession::start(int64_t now_ns)
{
    start_ns_ = now_ns;
    std::string message = options_.free
        ? "Free calibration: hold the device still in as many different orientations as you can, a few "
          "seconds each."
        : options_.adaptive ? "Calibration: up to " + std::to_string(options_.poses) + " orientations, about "
            + std::to_string(static_cast<int>(std::lround(options_.capture_s)))
            + " s still in each, until every parameter's standard error meets its target."
                            : "Calibration: " + std::to_string(options_.poses) + " orientations, about "
            + std::to_string(static_cast<int>(std::lround(options_.capture_s))) + " s still in each.";
    return progress("waiting", message, 0);
}

int CalibrationSession::next_target() const
{
    if (options_.adaptive && !options_.free && adaptive_next_ >= 0
        && !covered_[static_cast<size_t>(adaptive_next_)])
        return adaptive_next_;
    const auto& targets = standard_pose_targets();
    for (size_t i = 0; i < targets.size(); ++i) {
        if (!covered_[i])
            return static_cast<int>(i);
    }
    return -1;
}

std::optional<Eigen::Vector3d> CalibrationSession::requested_direction() const
{
    const int t = next_target();
    if (t < 0 || complete_)
        return std::nullopt;
    return standard_pose_targets()[static_cast<size_t>(t)].direction;
}

std::string CalibrationSession::instruction() const
{
    if (complete_)
        return "Done: you may put the device back in place.";
    if (options_.free)
        return "Hold the device still in an orientation you have not used yet.";
    const int t = next_target();
    return t < 0 ? "" : standard_pose_targets()[static_cast<size_t>(t)].instruction;
}

SessionProgress CalibrationSession::progress(
    std::string state, std::string message, double capture_fraction) const
{
    SessionProgress p;
    p.state = std::move(state);
    p.pose = static_cast<int>(poses_.size());
    p.poses = options_.free ? 0 : options_.poses;
    if (options_.free) {
        const int64_t newest = window_.empty() ? start_ns_ : window_.back().mono_ns;
        p.fraction
            = std::clamp(static_cast<double>(newest - start_ns_) / (options_.duration_s * 1e9), 0.0, 1.0);
    } else {
        p.fraction
            = std::clamp((static_cast<double>(poses_.size()) + capture_fraction) / options_.poses, 0.0, 1.0);
    }
    p.instruction = instruction();
    p.message = std::move(message);
    if (!standard_errors_.empty()) {
        p.standard_errors = standard_errors_;
        p.error_targets = calib::error_targets_in_units(estimate_, options_.targets);
    }
    return p;
}

bool CalibrationSession::window_still(double* max_std_counts) const
{
    *max_std_counts = 0;
    if (window_.size() < 3)
        return false;
    const double span_s = static_cast<double>(window_.back().mono_ns - window_.front().mono_ns) / 1e9;
    const Eigen::Vector3d mean = window_mean();
    Eigen::Vector3d var = Eigen::Vector3d::Zero();
    for (const auto& s : window_) {
        const Eigen::Vector3d d = Eigen::Vector3d(s.counts[0], s.counts[1], s.counts[2]) - mean;
        var += d.cwiseProduct(d);
    }
    var /= static_cast<double>(window_.size() - 1);
    *max_std_counts = std::sqrt(var.maxCoeff());
    return span_s >= 0.8 * options_.still_window_s
        && *max_std_counts <= options_.still_threshold_g * options_.lsb_per_g;
}

Eigen::Vector3d CalibrationSession::window_mean() const
{
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& s : window_)
        sum += Eigen::Vector3d(s.counts[0], s.counts[1], s.counts[2]);
    return window_.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(window_.size()));
}

bool CalibrationSession::feed(const driver::Sample& sample, std::vector<SessionProgress>& out)
{
    if (complete_)
        return true;
    if (!window_.empty()) {
        const int64_t dt = sample.mono_ns - window_.back().mono_ns;
        // Samples stopped for longer than a few periods: the sensor was gone (unplugged, re-powered,
        // re-initialised), and what was held before may not be what is held now.
        if (dt > std::max<int64_t>(kMinOutageNs, 4 * typical_period_ns_))
            discard_for_outage("The sensor sent nothing for " + seconds_text(dt) + ".", false, out);
        else if (dt > 0)
            typical_period_ns_ = dt;
    }
    if (lost_) {
        lost_ = false;
        out.push_back(progress("waiting", "The sensor is back. " + instruction(), 0));
    }
    window_.push_back(sample);
    const int64_t window_ns = static_cast<int64_t>(options_.still_window_s * 1e9);
    while (window_.size() > 1 && window_.back().mono_ns - window_.front().mono_ns > window_ns)
        window_.pop_front();
    const int64_t now = sample.mono_ns;

    if (options_.free && static_cast<double>(now - start_ns_) >= options_.duration_s * 1e9) {
        complete_ = true;
        state_ = State::kDone;
        out.push_back(progress(
            "captured", "Time is up: " + std::to_string(poses_.size()) + " orientations captured.", 0));
        return true;
    }
    if (now < hold_off_until_ns_)
        return false;

    double max_std = 0;
    const bool still = window_still(&max_std);
    if (state_ == State::kWaiting) {
        if (!still) {
            rejected_until_moved_ = false;
            return false;
        }
        if (rejected_until_moved_)
            return false;
        const Eigen::Vector3d dir = window_mean().normalized();
        for (size_t i = 0; i < poses_.size(); ++i) {
            const double a = angle_deg(dir, poses_[i].mean_counts);
            if (a < options_.min_separation_deg) {
                rejected_until_moved_ = true;
                char buf[160];
                std::snprintf(buf, sizeof buf,
                    "This orientation is only %.0f degrees from orientation %zu captured before; turn the "
                    "device "
                    "further.",
                    a, i + 1);
                out.push_back(progress("rejected", buf, 0));
                return false;
            }
        }
        int target = -1;
        if (!options_.free) {
            double best = 1e9;
            const auto& targets = standard_pose_targets();
            for (size_t i = 0; i < targets.size(); ++i) {
                const double a = angle_deg(dir, targets[i].direction);
                if (!covered_[i] && a < best) {
                    best = a;
                    target = static_cast<int>(i);
                }
            }
            if (best > options_.pose_tolerance_deg) {
                rejected_until_moved_ = true;
                char buf[160];
                std::snprintf(buf, sizeof buf,
                    "This is not one of the orientations still needed (the nearest is %.0f degrees away).",
                    best);
                out.push_back(progress("rejected", buf, 0));
                return false;
            }
        }
        current_ = CapturedPose {};
        current_.target = target;
        current_target_ = target;
        capture_start_ns_ = now;
        last_reported_percent_ = 0;
        state_ = State::kCapturing;
        out.push_back(progress("capturing", "Still: capturing, keep the device still.", 0));
        return false;
    }

    // Capturing: a move spoils the pose (a looser bound than the start, so noise alone never does).
    if (!still && max_std > 2 * options_.still_threshold_g * options_.lsb_per_g) {
        state_ = State::kWaiting;
        out.push_back(progress("waiting", "The device moved during the capture; hold it still.", 0));
        return false;
    }
    current_.t_s.push_back(static_cast<double>(sample.mono_ns) / 1e9);
    current_.counts.emplace_back(sample.counts[0], sample.counts[1], sample.counts[2]);
    const double elapsed = static_cast<double>(now - capture_start_ns_) / 1e9;
    const double frac = std::clamp(elapsed / options_.capture_s, 0.0, 1.0);
    if (elapsed < options_.capture_s) {
        const int percent = static_cast<int>(frac * 100);
        if (percent / 25 > last_reported_percent_ / 25) {
            last_reported_percent_ = percent;
            out.push_back(progress("capturing", "Capturing, keep the device still.", frac));
        }
        return false;
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& c : current_.counts)
        sum += c;
    current_.mean_counts = sum / static_cast<double>(current_.counts.size());
    if (current_target_ >= 0)
        covered_[static_cast<size_t>(current_target_)] = true;
    else {
        // Free mode: mark the nearest standard pose so the simulator moves on to another one.
        const auto& targets = standard_pose_targets();
        size_t nearest = 0;
        for (size_t i = 1; i < targets.size(); ++i) {
            if (angle_deg(current_.mean_counts, targets[i].direction)
                < angle_deg(current_.mean_counts, targets[nearest].direction))
                nearest = i;
        }
        covered_[nearest] = true;
    }
    poses_.push_back(std::move(current_));
    current_ = CapturedPose {};
    rejected_until_moved_ = true;
    state_ = State::kWaiting;
    ++request_generation_;
    update_design();
    if (!options_.free && options_.adaptive && static_cast<int>(poses_.size()) >= options_.min_poses
        && !standard_errors_.empty() && calib::meets_targets(estimate_, standard_errors_, options_.targets)) {
        complete_ = true;
        state_ = State::kDone;
        out.push_back(progress("captured",
            "All " + std::to_string(poses_.size())
                + " orientations captured: every standard error meets its target.",
            0));
        return true;
    }
    if (!options_.free && (static_cast<int>(poses_.size()) >= options_.poses || next_target() < 0)) {
        complete_ = true;
        state_ = State::kDone;
        out.push_back(
            progress("captured", "All " + std::to_string(poses_.size()) + " orientations captured.", 0));
        return true;
    }
    out.push_back(progress("captured", "Orientation " + std::to_string(poses_.size()) + " captured.", 0));
    return false;
}

// The estimate, the standard errors and (adaptive) the next pose, from the captures so far.
void CalibrationSession::update_design()
{
    // Noise of one sample along gravity, pooled over the captures; at least the quantisation's
    // (1/sqrt(12) LSB), so that noise-free counts do not promise infinite precision.
    double var = 0, n = 0;
    for (const auto& p : poses_) {
        const Eigen::Vector3d u = p.mean_counts.normalized();
        for (const auto& c : p.counts) {
            const double d = (c - p.mean_counts).dot(u);
            var += d * d;
        }
        n += static_cast<double>(p.counts.size()) - 1;
    }
    const double sigma_counts = std::max(n > 0 ? std::sqrt(var / n) : 1.0, 1 / std::sqrt(12.0));
    sigma_g_ = sigma_counts / options_.lsb_per_g;

    // The estimate: nominal until nine poses determine the fit, then the fit of the capture means.
    calib::FitPoints means;
    for (const auto& p : poses_)
        means.add(p.mean_counts, static_cast<double>(p.counts.size()));
    const auto information = [&](const calib::Coefficients& c) {
        Eigen::MatrixXd f = Eigen::MatrixXd::Zero(9, 9);
        for (const auto& p : poses_)
            f += calib::pose_information(
                c, c.apply(p.mean_counts).normalized(), static_cast<double>(p.counts.size()), sigma_g_);
        return f;
    };
    Eigen::MatrixXd info = information(estimate_);
    if (calib::design_standard_errors(info)) {
        const calib::PolishResult lm
            = calib::polish_levenberg_marquardt(means, calib::Gauge::kSymmetric, estimate_, 50);
        if (lm.coefficients.K.allFinite() && lm.coefficients.b.allFinite())
            estimate_ = lm.coefficients;
        info = information(estimate_);
    }
    standard_errors_ = calib::design_standard_errors(info).value_or(std::vector<double> {});

    if (!options_.adaptive || options_.free)
        return;
    // The six faces first: they fix the frame's rotation (which |g| cannot see) and bias and scale; then
    // the pose that shrinks the covariance most.
    adaptive_next_ = -1;
    for (int f = 0; f < 6 && adaptive_next_ < 0; ++f)
        if (!covered_[static_cast<size_t>(f)])
            adaptive_next_ = f;
    if (adaptive_next_ >= 0)
        return;
    std::vector<Eigen::Vector3d> dirs;
    for (const auto& t : standard_pose_targets())
        dirs.push_back(t.direction);
    std::vector<bool> available(covered_.size());
    for (size_t i = 0; i < covered_.size(); ++i)
        available[i] = !covered_[i];
    const double period_s = typical_period_ns_ > 0 ? static_cast<double>(typical_period_ns_) / 1e9 : 0.01;
    adaptive_next_ = calib::next_pose(options_.criterion, info, estimate_, dirs, available,
        options_.capture_s / period_s, sigma_g_, options_.targets);
}

calib::Recording session_recording(const std::vector<CapturedPose>& poses, int rate_hz)
{
    calib::Recording rec;
    rec.source = "calibration session";
    rec.units = calib::Units::kCounts;
    const double period = 1.0 / std::max(1, rate_hz);
    // The session knows which pose each capture is: the fit takes the captures as they are and names the
    // faces from what was asked for, instead of detecting and recognising them again.
    const bool known = !poses.empty()
        && std::all_of(poses.begin(), poses.end(), [](const CapturedPose& p) { return p.target >= 0; });
    for (const auto& pose : poses) {
        if (known && !pose.counts.empty())
            rec.known_poses.push_back({ rec.h.size(), rec.h.size() + pose.counts.size(),
                standard_pose_targets()[static_cast<size_t>(pose.target)].direction });
        for (const auto& h : pose.counts) {
            rec.t.push_back(static_cast<double>(rec.h.size()) * period);
            rec.h.push_back(h);
        }
    }
    return rec;
}

calib::CalibrationOptions session_fit_options(calib::Method method, uint64_t seed, double capture_s,
    double lsb_per_g, int full_scale_counts, size_t poses)
{
    calib::CalibrationOptions opts;
    opts.method = method;
    opts.seed = seed;
    opts.nominal_per_g = lsb_per_g;
    opts.raw_offset = Eigen::Vector3d::Zero();
    opts.detection.window_s = std::min(1.0, capture_s / 3);
    opts.detection.min_interval_s = capture_s / 2;
    // The sampler's own test (driver::Sampler::add_device_sample): a count at either end of the range.
    opts.detection.saturation_low = -full_scale_counts;
    opts.detection.saturation_high = full_scale_counts - 1;
    // The fewest poses each method fits from stay the engine's (calib::minimum_poses): a session's result
    // is accepted on the terms of `accelctl fit`'s, never on easier ones.
    // The session's poses are a design (faces, then edges or the D-optimal pose), not a guess: the count
    // a recording should have to generalise does not apply; the standard errors say what these determine.
    opts.recommended_poses = std::min(opts.recommended_poses, std::max<size_t>(poses, 9));
    return opts;
}

} // namespace acceld::daemon
