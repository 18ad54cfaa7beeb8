// SPDX-License-Identifier: MIT
// See tilt_alarm.h. Times are the samples' own, in integer nanoseconds, so that a hold of 1 s at 40 Hz
// is reached by the 41st sample exactly, not one sample later through rounding.
#include "calib/tilt_alarm.h"

#include <cmath>

namespace acceld::calib {
namespace {

int64_t ns_of(double s)
{
    return static_cast<int64_t>(std::llround(s * 1e9));
}

} // namespace

std::string_view tilt_angle_name(TiltAngle angle)
{
    switch (angle) {
    case TiltAngle::kPitch:
        return "pitch";
    case TiltAngle::kRoll:
        return "roll";
    case TiltAngle::kInclination:
        return "inclination";
    }
    return "inclination";
}

double angle_of(const Tilt& tilt, TiltAngle angle)
{
    switch (angle) {
    case TiltAngle::kPitch:
        return tilt.pitch_deg;
    case TiltAngle::kRoll:
        return tilt.roll_deg;
    case TiltAngle::kInclination:
        return tilt.inclination_deg;
    }
    return tilt.inclination_deg;
}

std::string limit_name(const TiltLimit& limit)
{
    return std::string(tilt_angle_name(limit.angle)) + (limit.bound == LimitBound::kMax ? "_max" : "_min");
}

std::string_view alarm_state_name(AlarmState state)
{
    switch (state) {
    case AlarmState::kUnknown:
        return "unknown";
    case AlarmState::kClear:
        return "clear";
    case AlarmState::kRaised:
        return "raised";
    }
    return "unknown";
}

double clear_level_deg(const TiltLimit& limit, double hysteresis_deg)
{
    return limit.bound == LimitBound::kMax ? limit.threshold_deg - hysteresis_deg
                                           : limit.threshold_deg + hysteresis_deg;
}

TiltAlarm::TiltAlarm(TiltAlarmOptions options)
    : options_(std::move(options))
    , hold_ns_(ns_of(options_.hold_s - options_.sample_period_s / 4))
    , clear_hold_ns_(ns_of(options_.clear_hold_s - options_.sample_period_s / 4))
    , max_gap_ns_(ns_of(options_.max_gap_s))
{
    for (const TiltLimit& l : options_.limits) {
        LimitState state;
        state.limit = l;
        limits_.push_back(state);
    }
    changes_.reserve(limits_.size());
}

void TiltAlarm::restart_holds()
{
    for (LimitState& l : limits_)
        l.holding_since_ns.reset();
}

const std::vector<AlarmChange>& TiltAlarm::add(const AlarmSample& sample)
{
    changes_.clear();
    const bool gap = sample.after_gap
        || (previous_ns_ && (sample.t_ns < *previous_ns_ || sample.t_ns - *previous_ns_ > max_gap_ns_));
    previous_ns_ = sample.t_ns;
    last_ns_ = sample.t_ns;
    if (gap)
        restart_holds();
    for (size_t i = 0; i < limits_.size(); ++i) {
        const double value = angle_of(sample.tilt, limits_[i].limit.angle);
        if (sample.saturated || !std::isfinite(value)) {
            limits_[i].holding_since_ns.reset();
            continue;
        }
        step(i, sample, value);
    }
    return changes_;
}

void TiltAlarm::step(size_t index, const AlarmSample& sample, double value)
{
    LimitState& l = limits_[index];
    const bool max = l.limit.bound == LimitBound::kMax;
    const bool beyond = max ? value > l.limit.threshold_deg : value < l.limit.threshold_deg;
    const double clear_at = clear_level_deg(l.limit, options_.hysteresis_deg);
    const bool back_inside = max ? value < clear_at : value > clear_at;
    const AlarmState from = l.state;
    auto decide = [&](AlarmState to) {
        l.state = to;
        l.since_ns = sample.t_ns;
        l.seq = sample.seq;
        l.value_deg = value;
        l.holding_since_ns.reset();
        changes_.push_back(AlarmChange { index, from, to });
    };
    if (l.state == AlarmState::kUnknown) {
        // Known from the first sample of evidence; a raise still needs its hold, counted from here.
        l.state = AlarmState::kClear;
        l.since_ns = sample.t_ns;
        l.seq = sample.seq;
        l.value_deg = value;
    }
    const bool towards_other = l.state == AlarmState::kClear ? beyond : back_inside;
    if (!towards_other) {
        l.holding_since_ns.reset();
        if (from == AlarmState::kUnknown)
            changes_.push_back(AlarmChange { index, from, l.state });
        return;
    }
    if (!l.holding_since_ns)
        l.holding_since_ns = sample.t_ns;
    const int64_t held = sample.t_ns - *l.holding_since_ns;
    if (l.state == AlarmState::kClear && held >= hold_ns_) {
        ++l.raises;
        decide(AlarmState::kRaised);
    } else if (l.state == AlarmState::kRaised && held >= clear_hold_ns_) {
        ++l.clears;
        decide(AlarmState::kClear);
    } else if (from == AlarmState::kUnknown) {
        changes_.push_back(AlarmChange { index, from, l.state });
    }
}

} // namespace acceld::calib
