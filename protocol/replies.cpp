// SPDX-License-Identifier: MIT
// See replies.h. Every object is an nlohmann::json object (keys sorted on output), so the order in which
// fields are set here never shows on the wire.
#include "protocol/replies.h"

#include <cmath>
#include <cstdio>

namespace acceld::protocol {
namespace {

using json = nlohmann::json;

std::string hex(int v)
{
    char buf[8];
    std::snprintf(buf, sizeof buf, "0x%02X", v & 0xFF);
    return buf;
}

// The sensor a file belongs to: address and DEVID in hex, null where unknown (a device read through its
// kernel driver), which also gives its IIO name and scale.
json sensor_fields(const calib::SensorIdentity& s)
{
    json j = { { "bus", s.bus }, { "address", s.address >= 0 ? json(hex(s.address)) : json(nullptr) },
        { "devid", s.devid >= 0 ? json(hex(s.devid)) : json(nullptr) }, { "range_g", s.range_g },
        { "full_resolution", s.full_resolution }, { "lsb_per_g", s.lsb_per_g } };
    if (!s.iio_name.empty()) {
        j["iio_name"] = s.iio_name;
        j["iio_scale"] = s.iio_scale;
    }
    return j;
}

// The coefficient file's fields as CALIBRATION carries them (addresses and DEVID in hex).
json file_fields(const calib::CoefficientsFile& f)
{
    const auto& K = f.coefficients.K;
    const auto& b = f.coefficients.b;
    json j = {
        { "method", f.method },
        { "created", f.created },
        { "residual_g", f.residual_g },
        { "samples", f.samples },
        { "poses", f.poses },
        { "units", f.units },
        { "matrix",
            { { K(0, 0), K(0, 1), K(0, 2) }, { K(1, 0), K(1, 1), K(1, 2) }, { K(2, 0), K(2, 1), K(2, 2) } } },
        { "bias", { b.x(), b.y(), b.z() } },
        { "sensor", sensor_fields(f.sensor) },
    };
    if (!f.standard_errors.empty())
        j["standard_errors_physical"] = calib::physical_errors_json(f.standard_errors);
    return j;
}

// Name -> value for the parameters that have one (as accelctl fit --json writes them).
json named(const std::vector<const char*>& names, const std::vector<double>& values)
{
    json out = json::object();
    for (size_t i = 0; i < names.size() && i < values.size(); ++i)
        out[names[i]] = values[i];
    return out;
}

} // namespace

void add_parameter_errors(json& j, const calib::CalibrationResult& fit)
{
    // Standard errors of the fitted parameters only; every parameter's state, and why any was held.
    json se = json::object();
    json states = json::object();
    for (size_t i = 0; i < fit.parameter_names.size() && i < fit.standard_errors.size(); ++i) {
        const auto state
            = i < fit.parameter_states.size() ? fit.parameter_states[i] : calib::ParameterState::kFitted;
        states[fit.parameter_names[i]] = calib::parameter_state_name(state);
        if (state == calib::ParameterState::kFitted)
            se[fit.parameter_names[i]] = fit.standard_errors[i];
    }
    j["standard_errors"] = se;
    j["parameter_states"] = states;
    j["standard_errors_physical"] = calib::physical_errors_json(calib::physical_standard_errors(fit));
}

namespace {

json fit_fields(const calib::CalibrationResult& fit)
{
    json j = { { "method", calib::method_name(fit.method) }, { "rms_g", fit.rms }, { "fitness", fit.fitness },
        { "mag_std_before_g", fit.mag_std_before }, { "mag_std_after_g", fit.mag_std_after },
        { "poses", fit.poses }, { "faces", fit.faces_found }, { "rotation_aligned", fit.rotation_aligned },
        { "static_samples", fit.static_samples }, { "iterations", fit.iterations },
        { "elapsed_s", fit.elapsed_s }, { "warnings", fit.warnings } };
    add_parameter_errors(j, fit);
    j["condition"] = fit.parameter_condition;
    j["held_reason"] = fit.held_reason;
    return j;
}

} // namespace

json watch_object(double rate_hz, bool raw)
{
    return { { "class", "WATCH" }, { "enable", true }, { "rate_hz", rate_hz }, { "raw", raw } };
}

json watch_object(const NativeWatch& n)
{
    return { { "class", "WATCH" }, { "enable", true }, { "native", true }, { "native_hz", n.native_hz },
        { "lsb_per_g", n.lsb_per_g }, { "range_g", n.range_g }, { "full_resolution", n.full_resolution } };
}

json unwatch_object()
{
    return { { "class", "WATCH" }, { "enable", false } };
}

void add_watch_alarms(json& watch, const std::vector<std::string>& limits)
{
    watch["alarms"] = limits;
}

json alarm_watch_object(const std::vector<std::string>& limits)
{
    return { { "class", "WATCH" }, { "enable", true }, { "samples", false }, { "alarms", limits } };
}

namespace {

double rounded_to(double v, double scale)
{
    return std::round(v * scale) / scale;
}

// A limit's fields as ALARM and STATUS "alarms" both give them.
json alarm_fields(const AlarmReport& a)
{
    json j = { { "limit", calib::limit_name(a.limit) }, { "angle", calib::tilt_angle_name(a.limit.angle) },
        { "threshold", a.limit.threshold_deg }, { "state", calib::alarm_state_name(a.state) } };
    if (a.state != calib::AlarmState::kUnknown) {
        j["seq"] = a.seq;
        j["time"] = rounded_to(a.unix_s, 1e6);
        j["mono"] = rounded_to(a.mono_s, 1e6);
        j["value"] = rounded_to(a.value_deg, 1e3);
    }
    return j;
}

} // namespace

json alarm_object(const AlarmReport& a)
{
    json j = alarm_fields(a);
    j["class"] = "ALARM";
    j["change"] = a.change;
    return j;
}

json fault_object(const std::string& fault, int count, std::optional<DriftFault> drift)
{
    json j = { { "class", "FAULT" }, { "fault", fault }, { "count", count } };
    if (drift) {
        j["axis"] = std::string(1, static_cast<char>('x' + drift->axis));
        j["offset_g"] = drift->offset_g;
    }
    return j;
}

json health_object(const calib::HealthReport& h, double unix_offset_s)
{
    auto rounded = [](double v) { return std::round(v * 1e6) / 1e6; };
    json j = { { "verdict", calib::verdict_name(h.verdict) },
        { "residual_g", h.residual_g ? json(rounded(*h.residual_g)) : json(nullptr) },
        { "expected_g", rounded(h.expected_g) }, { "threshold_g", rounded(h.threshold_g) },
        { "still_s", std::round(h.still_s * 10) / 10 }, { "orientations", h.orientations },
        { "since", std::round((h.since_s + unix_offset_s) * 1000) / 1000 }, { "windows", h.decisions },
        { "saturated", h.saturated } };
    return j;
}

json progress_object(const Progress& p)
{
    json j = { { "class", "PROGRESS" }, { "state", p.state }, { "pose", p.pose }, { "poses", p.poses },
        { "fraction", std::round(p.fraction * 1000) / 1000 }, { "instruction", p.instruction },
        { "message", p.message } };
    if (!p.standard_errors.empty()) {
        j["standard_errors"] = named(p.parameter_names, p.standard_errors);
        j["error_targets"] = named(p.parameter_names, p.error_targets);
    }
    return j;
}

json calibration_object(const CalibrationReply& c)
{
    json j = { { "class", "CALIBRATION" }, { "calibrated", c.calibrated }, { "path", c.path } };
    if (c.report)
        j["report"] = *c.report;
    if (c.dry_run) {
        j["applied"] = !*c.dry_run;
        j["dry_run"] = *c.dry_run;
    }
    if (c.file)
        j.update(file_fields(*c.file));
    if (c.fit)
        j["fit"] = fit_fields(*c.fit);
    return j;
}

namespace {

json angles_fields(const calib::TiltAngles& a)
{
    return { { "pitch", a.pitch_deg }, { "roll", a.roll_deg }, { "pitch_se", a.pitch_se_deg },
        { "roll_se", a.roll_se_deg } };
}

} // namespace

json level_object(const LevelReply& l)
{
    json j = { { "class", "LEVEL" }, { "reference", l.applied }, { "path", l.path }, { "report", l.report } };
    if (l.saved)
        j["saved"] = *l.saved;
    if (l.session) {
        j["session"] = { { "running", l.session->running } };
        if (l.session->running) {
            j["session"]["method"] = l.session->method;
            j["session"]["placements_captured"] = l.session->placements_captured;
        }
    }
    if (!l.method.empty()) {
        j["method"] = l.method;
        j["created"] = l.created;
        j["made_under"] = l.made_under;
    }
    if (const calib::TiltReference* r = l.reference) {
        j["offset"] = angles_fields(r->offset);
        if (r->surface) {
            j["surface"] = angles_fields(*r->surface);
            j["placements_apart"] = r->placements_apart_deg;
        }
        const auto& m = r->rotation;
        j["rotation"]
            = { { m(0, 0), m(0, 1), m(0, 2) }, { m(1, 0), m(1, 1), m(1, 2) }, { m(2, 0), m(2, 1), m(2, 2) } };
        json captures = json::array();
        for (const auto& c : r->captures)
            captures.push_back(
                { { "mean_counts", { c.mean_counts.x(), c.mean_counts.y(), c.mean_counts.z() } },
                    { "se_counts", { c.se_counts.x(), c.se_counts.y(), c.se_counts.z() } },
                    { "samples", c.samples }, { "duration_s", c.duration_s } });
        j["captures"] = captures;
    }
    return j;
}

json steady_object(const SteadyReply& s)
{
    const calib::SteadyTilt& t = s.tilt;
    json j = { { "class", "STEADY" }, { "average_s", s.average_s }, { "duration_s", t.span_s },
        { "samples", t.samples }, { "effective_samples", t.effective_samples }, { "mono", s.mono_s },
        { "end_mono", s.end_mono_s }, { "pitch", t.tilt.pitch_deg }, { "roll", t.tilt.roll_deg },
        { "inclination", t.tilt.inclination_deg }, { "pitch_se", t.pitch_se_deg },
        { "roll_se", t.roll_se_deg }, { "inclination_se", t.inclination_se_deg },
        { "g", { t.mean_g.x(), t.mean_g.y(), t.mean_g.z() } }, { "calibrated", s.calibrated },
        { "reference", s.reference }, { "still", t.verdict.still } };
    if (!t.verdict.still)
        j["message"] = t.verdict.why;
    if (s.frame) {
        j["frame_pitch"] = s.frame->pitch_deg;
        j["frame_roll"] = s.frame->roll_deg;
        j["frame_inclination"] = s.frame->inclination_deg;
    }
    return j;
}

json with_level_report(json calibration, const std::string& level_report)
{
    if (!level_report.empty())
        calibration["level"] = level_report;
    return calibration;
}

json status_object(const StatusReport& s)
{
    json calibration = s.calibration;
    calibration.erase("class");
    json level = s.level;
    if (level.is_object())
        level.erase("class");
    json session = { { "running", s.session.running } };
    if (s.session.running) {
        session["state"] = s.session.state;
        session["poses_captured"] = s.session.poses_captured;
        session["poses"] = s.session.poses;
        session["free"] = s.session.free;
        session["dry_run"] = s.session.dry_run;
        session["method"] = s.session.method;
    }
    // In words too, since that is what a person reading `accelctl status` needs.
    const std::string who = s.admin_group.empty() ? "anyone who can connect"
        : s.admin_group_exists                    ? "root and the members of " + s.admin_group
                                                  : "root only (no group named " + s.admin_group + ")";
    json admin = { { "group", s.admin_group }, { "group_exists", s.admin_group_exists }, { "who", who },
        { "reserved_slots", s.admin_reserve } };
    json alarms = { { "hysteresis_deg", s.alarms.hysteresis_deg }, { "hold_s", s.alarms.hold_s },
        { "clear_hold_s", s.alarms.clear_hold_s }, { "raised", json::array() }, { "limits", json::array() } };
    for (const AlarmLimitStatus& l : s.alarms.limits) {
        json one = alarm_fields(l.report);
        one["clear_at"] = l.clear_deg;
        one["pending_s"] = rounded_to(l.pending_s, 1e3);
        one["raises"] = l.raises;
        one["clears"] = l.clears;
        if (l.report.state == calib::AlarmState::kRaised)
            alarms["raised"].push_back(one["limit"]);
        alarms["limits"].push_back(std::move(one));
    }
    return {
        { "class", "STATUS" },
        { "release", ACCELD_VERSION },
        { "uptime", s.uptime_s },
        { "simulated", s.simulated },
        { "rate_hz", s.rate_hz },
        { "sensor", s.sensor },
        { "clients",
            { { "connected", s.clients_connected }, { "watching", s.clients_watching },
                { "native_watching", s.clients_native }, { "alarm_watching", s.clients_alarms },
                { "max_native", s.max_native_watchers }, { "max", s.max_clients },
                { "accepted", s.clients_accepted }, { "refused", s.clients_refused },
                { "idle_closed", s.clients_idle_closed }, { "accept_failures", s.accept_failures } } },
        { "admin", admin },
        { "counters",
            { { "published", s.published }, { "missed_by_daemon", s.missed_by_daemon },
                { "raw_published", s.raw_published }, { "raw_missed_by_daemon", s.raw_missed_by_daemon },
                { "dropped_messages", s.dropped_messages }, { "requests", s.requests },
                { "bad_requests", s.bad_requests } } },
        { "calibration", calibration },
        { "level", level },
        { "session", session },
        { "alarms", alarms },
        { "config",
            { { "bus", s.bus }, { "address", s.sensor.contains("address") ? s.sensor["address"] : json("") },
                { "range_g", s.range_g }, { "full_resolution", s.full_resolution }, { "rate_hz", s.rate_hz },
                { "mount_matrix", s.mount_matrix }, { "gravity", s.gravity }, { "socket", s.socket },
                { "state_dir", s.state_dir }, { "max_clients", s.max_clients },
                { "idle_timeout_s", s.idle_timeout_s }, { "client_queue_bytes", s.client_queue_bytes } } },
    };
}

} // namespace acceld::protocol
