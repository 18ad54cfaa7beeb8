// SPDX-License-Identifier: MIT
// See tilt_alarms.h. An ALARM is a control line (never dropped, unlike a SAMPLE to a slow watcher): a
// raise must not be lost to a full queue. It goes out before the SAMPLE that decided it (the loop's
// observer runs before the watchers), with that sample's seq.
#include "daemon/tilt_alarms.h"

#include <algorithm>
#include <cstdio>

#include "common/clock.h"
#include "daemon/log.h"

namespace acceld::daemon {
namespace {

using calib::AlarmState;

std::string change_text(
    const calib::LimitState& l, const calib::AlarmChange& c, const calib::TiltAlarmOptions& o)
{
    const std::string name = calib::limit_name(l.limit);
    const char* angle = calib::tilt_angle_name(l.limit.angle).data();
    char buf[256];
    if (c.to == AlarmState::kRaised)
        std::snprintf(buf, sizeof buf, "tilt alarm %s raised: %s %+.2f degrees, beyond %+.2f for %g s",
            name.c_str(), angle, l.value_deg, l.limit.threshold_deg, o.hold_s);
    else if (c.from == AlarmState::kRaised)
        std::snprintf(buf, sizeof buf, "tilt alarm %s cleared: %s %+.2f degrees, back inside %+.2f for %g s",
            name.c_str(), angle, l.value_deg, calib::clear_level_deg(l.limit, o.hysteresis_deg),
            o.clear_hold_s);
    else
        std::snprintf(buf, sizeof buf, "tilt alarm %s: clear (%s %+.2f degrees, limit %+.2f)", name.c_str(),
            angle, l.value_deg, l.limit.threshold_deg);
    return buf;
}

} // namespace

calib::TiltAlarmOptions tilt_alarm_options(const Config& config)
{
    calib::TiltAlarmOptions o;
    o.limits = config.alarm.limits;
    o.hysteresis_deg = config.alarm.hysteresis_deg;
    o.hold_s = config.alarm.hold_s;
    o.clear_hold_s = config.alarm.clear_hold_s;
    o.sample_period_s = 1.0 / std::max(1, config.sensor.rate_hz);
    // Two samples missing in a row are a gap (one lost block is flagged by the driver itself).
    o.max_gap_s = 2.5 * o.sample_period_s;
    return o;
}

TiltAlarms::TiltAlarms(
    const Config& config, const CalibrationStore& store, const Fanout& fanout, ClientTable& clients)
    : store_(store)
    , fanout_(fanout)
    , clients_(clients)
    , alarm_(tilt_alarm_options(config))
{
}

std::vector<std::string> TiltAlarms::limit_names() const
{
    std::vector<std::string> names;
    for (const calib::LimitState& l : alarm_.limits())
        names.push_back(calib::limit_name(l.limit));
    return names;
}

bool TiltAlarms::on_sample(const driver::Sample& s)
{
    if (!configured())
        return false;
    // A new calibration (or none) puts the angles in another frame: a hold begun in the old one does
    // not count. Compared by identity and creation time, as the health watch does: no allocation.
    const calib::CoefficientsFile* file = store_.active();
    if (!frame_known_ || file != frame_file_ || (file && file->created != frame_created_)) {
        if (frame_known_)
            alarm_.restart_holds();
        frame_known_ = true;
        frame_file_ = file;
        frame_created_ = file ? file->created : std::string();
    }
    const protocol::Reading r = fanout_.reading(s, true, 0);
    calib::AlarmSample a;
    a.t_ns = s.mono_ns;
    a.seq = s.seq;
    a.tilt = calib::Tilt { r.pitch_deg, r.roll_deg, r.inclination_deg };
    a.saturated = (s.flags & driver::Sample::kSaturated) != 0;
    a.after_gap = (s.flags & driver::Sample::kAfterGap) != 0;
    bool changed = false;
    for (const calib::AlarmChange& c : alarm_.add(a)) {
        announce(c);
        changed = changed || c.from != AlarmState::kUnknown || c.to == AlarmState::kRaised;
    }
    return changed;
}

// Logged once here; sent to every alarm watcher. The state becoming known is no event: it is logged
// at info and told with "change":false, so that a client never reads it as a clear.
void TiltAlarms::announce(const calib::AlarmChange& c)
{
    const calib::LimitState& l = alarm_.limits()[c.index];
    const std::string text = change_text(l, c, alarm_.options());
    const bool event = c.from != AlarmState::kUnknown || c.to == AlarmState::kRaised;
    if (c.to == AlarmState::kRaised)
        log::warning(text);
    else if (event)
        log::notice(text);
    else
        log::info(text);
    const std::string line
        = protocol::to_line(protocol::alarm_object(report_of(c.index, event, unix_offset_ns())));
    clients_.for_each([&](Client& client) {
        if (client.watching && client.alarms && !client.dead)
            clients_.send_control(client, line);
    });
}

void TiltAlarms::send_states(Client& c)
{
    const int64_t offset = unix_offset_ns();
    for (size_t i = 0; i < alarm_.limits().size(); ++i)
        clients_.send_control(c, protocol::to_line(protocol::alarm_object(report_of(i, false, offset))));
}

void TiltAlarms::frame_changed()
{
    alarm_.restart_holds();
}

protocol::AlarmReport TiltAlarms::report_of(size_t index, bool change, int64_t unix_offset) const
{
    const calib::LimitState& l = alarm_.limits()[index];
    protocol::AlarmReport r;
    r.limit = l.limit;
    r.state = l.state;
    r.change = change;
    r.seq = l.seq;
    r.mono_s = static_cast<double>(l.since_ns) / 1e9;
    r.unix_s = static_cast<double>(l.since_ns + unix_offset) / 1e9;
    r.value_deg = l.value_deg;
    return r;
}

protocol::AlarmsStatus TiltAlarms::report() const
{
    const calib::TiltAlarmOptions& o = alarm_.options();
    protocol::AlarmsStatus st;
    st.hysteresis_deg = o.hysteresis_deg;
    st.hold_s = o.hold_s;
    st.clear_hold_s = o.clear_hold_s;
    const int64_t offset = unix_offset_ns();
    for (size_t i = 0; i < alarm_.limits().size(); ++i) {
        const calib::LimitState& l = alarm_.limits()[i];
        protocol::AlarmLimitStatus one;
        one.report = report_of(i, false, offset);
        one.clear_deg = calib::clear_level_deg(l.limit, o.hysteresis_deg);
        if (l.holding_since_ns)
            one.pending_s = static_cast<double>(alarm_.last_ns() - *l.holding_since_ns) / 1e9;
        one.raises = l.raises;
        one.clears = l.clears;
        st.limits.push_back(one);
    }
    return st;
}

std::string TiltAlarms::raised() const
{
    std::string names;
    for (const calib::LimitState& l : alarm_.limits()) {
        if (l.state == AlarmState::kRaised)
            names += (names.empty() ? "" : ", ") + calib::limit_name(l.limit);
    }
    return names;
}

} // namespace acceld::daemon
