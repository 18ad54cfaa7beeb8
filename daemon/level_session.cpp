// SPDX-License-Identifier: MIT
// See level_session.h.
#include "daemon/level_session.h"

#include <algorithm>
#include <cstdio>

namespace acceld::daemon {
namespace {

std::string seconds_text(double s)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.1f s", s);
    return buf;
}

} // namespace

LevelSession::LevelSession(LevelSessionOptions options)
    : options_(options)
    , window_(options.still_window_s, options.still_threshold_g * options.lsb_per_g)
{
}

int LevelSession::placements() const
{
    return options_.method == calib::ZeroMethod::kReversal ? 2 : 1;
}

calib::StillOptions LevelSession::capture_options() const
{
    calib::StillOptions o;
    o.window_s = options_.still_window_s;
    o.threshold = options_.still_threshold_g * options_.lsb_per_g;
    // A creep of a twentieth of the still threshold (0.03 degrees at the defaults) spoils a capture
    // however precise the mean.
    o.drift_floor = o.threshold / 20;
    return o;
}

std::string LevelSession::instruction() const
{
    switch (state_) {
    case State::kDone:
        return "Done.";
    case State::kAwaitingTurn:
        return "Turn the device half a turn (180 degrees) about the vertical, on the same spot, the same "
               "face "
               "down, and keep it still.";
    case State::kWaiting:
    case State::kCapturing:
        break;
    }
    switch (options_.method) {
    case calib::ZeroMethod::kRelative:
        return "Keep the device still as it is: this orientation becomes pitch = roll = 0.";
    case calib::ZeroMethod::kLevelSurface:
        return "Stand the device on a surface known to be level and keep it still.";
    case calib::ZeroMethod::kReversal:
        return captures_.empty() ? "Stand the device on the surface, mark where it stands, and keep it still."
                                 : "Keep the device still, turned half a turn on the same spot.";
    }
    return "";
}

LevelProgress LevelSession::progress(std::string state, std::string message, double capture_fraction) const
{
    LevelProgress p;
    p.state = std::move(state);
    p.placement = static_cast<int>(captures_.size());
    p.placements = placements();
    p.fraction = std::clamp(
        (static_cast<double>(captures_.size()) + capture_fraction) / static_cast<double>(placements()), 0.0,
        1.0);
    p.instruction = instruction();
    p.message = std::move(message);
    return p;
}

LevelProgress LevelSession::start() const
{
    std::string what;
    switch (options_.method) {
    case calib::ZeroMethod::kRelative:
        what = "Relative zero";
        break;
    case calib::ZeroMethod::kLevelSurface:
        what = "Zero on a level surface";
        break;
    case calib::ZeroMethod::kReversal:
        what = "Reversal zero: two placements half a turn apart on the same spot";
        break;
    }
    return progress("waiting", what + ", " + seconds_text(options_.capture_s) + " still in each placement.");
}

void LevelSession::back_to_waiting(const std::string& message, std::vector<LevelProgress>& out)
{
    state_ = State::kWaiting;
    capture_.reset();
    window_.clear();
    out.push_back(progress("waiting", message));
}

void LevelSession::hold_off_until(int64_t t_ns)
{
    hold_off_until_ns_ = t_ns;
    moved_ = true;
}

void LevelSession::sensor_lost(const std::string& why, std::vector<LevelProgress>& out)
{
    if (state_ == State::kDone)
        return;
    const bool capturing = state_ == State::kCapturing;
    window_.clear();
    if (capturing)
        back_to_waiting("The sensor is gone (" + why + "); the capture is discarded. Waiting for it.", out);
}

void LevelSession::retake_second(const std::string& why, std::vector<LevelProgress>& out)
{
    if (captures_.size() < 2)
        return;
    captures_.pop_back();
    moved_ = false;
    state_ = State::kAwaitingTurn;
    capture_.reset();
    window_.clear();
    ++request_generation_;
    out.push_back(progress("rejected", "The second placement is refused: " + why + "."));
}

bool LevelSession::feed(const driver::Sample& sample, std::vector<LevelProgress>& out)
{
    if (state_ == State::kDone)
        return true;
    const int64_t now = sample.mono_ns;
    if (last_ns_ >= 0) {
        const int64_t dt = now - last_ns_;
        // Samples stopped for longer than a few periods: what was held may not be what is held now.
        if (dt > std::max<int64_t>(kMinOutageNs, 4 * typical_period_ns_)) {
            window_.clear();
            if (state_ == State::kCapturing)
                back_to_waiting("The sensor sent nothing for " + seconds_text(static_cast<double>(dt) / 1e9)
                        + "; the capture is discarded. " + instruction(),
                    out);
        } else if (dt > 0) {
            typical_period_ns_ = dt;
        }
    }
    last_ns_ = now;
    if (now < hold_off_until_ns_) {
        window_.clear();
        return false;
    }
    const Eigen::Vector3d h(sample.counts[0], sample.counts[1], sample.counts[2]);
    window_.add(h, now);
    const bool still = window_.still();
    const double threshold = options_.still_threshold_g * options_.lsb_per_g;

    switch (state_) {
    case State::kDone:
        return true;
    case State::kAwaitingTurn:
        // The second placement needs the device seen moving (or turned by the simulator) first: the
        // same orientation read again is no reversal.
        if (!still && window_.size() >= 3 && window_.max_std() > threshold)
            moved_ = true;
        if (!moved_ || !still)
            return false;
        state_ = State::kWaiting;
        [[fallthrough]];
    case State::kWaiting:
        if (!still)
            return false;
        state_ = State::kCapturing;
        capture_.emplace(capture_options());
        last_quarter_ = 0;
        out.push_back(progress("capturing",
            "Still: capturing placement " + std::to_string(captures_.size() + 1)
                + ", keep the device still."));
        capture_->add(h, now);
        return false;
    case State::kCapturing:
        break;
    }

    // Capturing: a move spoils it (a looser bound than the start, so that noise alone never does).
    if (!still && window_.max_std() > 2 * threshold) {
        back_to_waiting("The device moved during the capture; hold it still. " + instruction(), out);
        return false;
    }
    capture_->add(h, now);
    const double period_s = static_cast<double>(typical_period_ns_) / 1e9;
    const double elapsed = capture_->span_s() + period_s;
    const double frac = std::clamp(elapsed / options_.capture_s, 0.0, 1.0);
    if (elapsed < options_.capture_s) {
        if (const int quarter = static_cast<int>(frac * 4); quarter > last_quarter_) {
            last_quarter_ = quarter;
            out.push_back(progress("capturing", "Capturing, keep the device still.", frac));
        }
        return false;
    }
    const calib::StillVerdict verdict = capture_->still();
    if (!verdict.still) {
        back_to_waiting(
            "The capture is refused: " + verdict.why + ". Keep the device still. " + instruction(), out);
        return false;
    }
    captures_.push_back(
        { capture_->mean(), capture_->axis_standard_errors(), capture_->count(), capture_->span_s() });
    capture_.reset();
    window_.clear();
    if (static_cast<int>(captures_.size()) == placements()) {
        state_ = State::kDone;
        out.push_back(progress("captured", "Placement " + std::to_string(captures_.size()) + " captured."));
        return true;
    }
    state_ = State::kAwaitingTurn;
    moved_ = false;
    ++request_generation_;
    out.push_back(progress("turn", "Placement 1 captured."));
    return false;
}

} // namespace acceld::daemon
