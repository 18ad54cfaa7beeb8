// SPDX-License-Identifier: MIT
// The daemon's replies other than SAMPLE, ERROR and VERSION (protocol/protocol.h): WATCH, FAULT,
// PROGRESS, CALIBRATION, ALARM and STATUS, each built by one function here from plain values, so that the
// daemon decides what to say and this file alone decides how it looks on the wire.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calib/calibration_health.h"
#include "calib/calibrator.h"
#include "calib/coefficients_file.h"
#include "calib/steady_reading.h"
#include "calib/tilt_alarm.h"
#include "calib/tilt_reference.h"

namespace acceld::protocol {

// WATCH: the answer to watch (enable) and unwatch. A native watch (RAW lines) also says the device's
// rate and what its counts are: `native_hz` > 0.
struct NativeWatch {
    double native_hz = 0;
    double lsb_per_g = 0;
    int range_g = 0;
    bool full_resolution = true;
};
nlohmann::json watch_object(double rate_hz, bool raw);
nlohmann::json watch_object(const NativeWatch& native);
nlohmann::json unwatch_object();
// A watch that asked for alarms: `limits` names the configured tilt limits whose ALARM objects follow
// (empty: none is configured), added as "alarms" to the WATCH above; alarms alone (no SAMPLE stream)
// have their own WATCH.
void add_watch_alarms(nlohmann::json& watch, const std::vector<std::string>& limits);
nlohmann::json alarm_watch_object(const std::vector<std::string>& limits);

// ALARM: one tilt limit's state. `change` is true when it reports a raise or a clear as it happens,
// false when it states the state without a change (on subscribing; when it first becomes known).
struct AlarmReport {
    calib::TiltLimit limit;
    calib::AlarmState state = calib::AlarmState::kUnknown;
    bool change = false;
    // The sample that decided the state (not written while it is unknown).
    uint64_t seq = 0;
    double mono_s = 0;
    double unix_s = 0;
    double value_deg = 0;
};
nlohmann::json alarm_object(const AlarmReport& a);

// FAULT: a simulated fault was injected; a drift also says its axis (0..2) and offset.
struct DriftFault {
    int axis = 2;
    double offset_g = 0;
};
nlohmann::json fault_object(
    const std::string& fault, int count, std::optional<DriftFault> drift = std::nullopt);

// calibration.health in STATUS: the verdict of the calibration health monitor. `unix_offset_s` turns
// its sample times (CLOCK_MONOTONIC) into Unix time for "since".
nlohmann::json health_object(const calib::HealthReport& h, double unix_offset_s);

// PROGRESS: a calibration session's step.
struct Progress {
    std::string state; // "waiting", "capturing", "captured", "rejected", "fitting", "done", "failed", ...
    int pose = 0; // poses captured so far
    int poses = 0; // poses wanted (guided) or 0 (free)
    double fraction = 0; // 0..1 of the capture phase (rounded to 0.001 on the wire)
    std::string instruction;
    std::string message;
    // Each parameter's current standard error and target (same names and units as the fit's
    // standard_errors), once the poses captured determine every parameter; empty: not written.
    std::vector<const char*> parameter_names;
    std::vector<double> standard_errors;
    std::vector<double> error_targets;
};
nlohmann::json progress_object(const Progress& p);

// CALIBRATION: the coefficients in force (answer to calibration, calibration_reset, and part of
// STATUS) or the result of a session (with "applied", "dry_run" and the fit's figures).
struct CalibrationReply {
    bool calibrated = false; // coefficients are in force
    std::string path; // the file, or "" after a dry run
    const calib::CoefficientsFile* file = nullptr; // described; null: no coefficients
    std::optional<std::string> report; // the store's account of its file
    std::optional<bool> dry_run; // set after a session: "applied" is its negation
    const calib::CalibrationResult* fit = nullptr; // set after a session
};
nlohmann::json calibration_object(const CalibrationReply& c);
// The CALIBRATION object with what the change did to the zero reference, in words ("level"), when
// there is one to tell of.
nlohmann::json with_level_report(nlohmann::json calibration, const std::string& level_report);

// LEVEL: the zero reference in force (answer to level, level_clear, the end of a level session, and
// part of STATUS): how it was made, its offset (and surface tilt) with standard errors, its rotation and
// the raw captures it is computed from.
struct LevelSessionReport {
    bool running = false;
    std::string method;
    size_t placements_captured = 0;
};
struct LevelReply {
    bool applied = false; // a reference applies to the angles now
    std::string path; // state_dir/level.json
    std::string report; // the store's account, in words
    std::string method; // "relative", "level_surface", "reversal"; empty: none recorded
    std::string created;
    std::string made_under; // the calibration in force when it was captured, in words
    const calib::TiltReference* reference = nullptr; // as it applies now; null: none
    std::optional<bool> saved; // set at the end of a session
    std::optional<LevelSessionReport> session; // set in STATUS
};
nlohmann::json level_object(const LevelReply& l);

// STEADY: a steady reading (read with average_s): the window's mean angles with standard errors and
// the still verdict.
struct SteadyReply {
    double average_s = 0; // asked for
    calib::SteadyTilt tilt;
    bool calibrated = false;
    bool reference = false; // the angles are relative to the zero reference
    std::optional<calib::Tilt> frame; // with a reference: the device frame's angles of the same mean
    double mono_s = 0; // the window's first and last sample
    double end_mono_s = 0;
};
nlohmann::json steady_object(const SteadyReply& s);

// STATUS: the daemon's whole state. The sensor's own part is built by the sensor runtime from the
// driver's status (its fields are the driver's counters, one to one).
struct SessionReport {
    bool running = false;
    std::string state; // "capturing", "fitting", ...
    size_t poses_captured = 0;
    int poses = 0;
    bool free = false;
    bool dry_run = false;
    std::string method;
};
// A fit's "standard_errors" (fitted parameters only, by name) and "parameter_states" ("fitted", "held",
// "undetermined"), added to `j`: written the same in CALIBRATION's fit and in `accelctl fit --json`.
void add_parameter_errors(nlohmann::json& j, const calib::CalibrationResult& fit);

// STATUS "alarms": the [alarm] configuration and each limit's state.
struct AlarmLimitStatus {
    AlarmReport report;
    double clear_deg = 0; // where a raised limit clears
    double pending_s = 0; // a hold towards the other state in progress: seconds so far (0: none)
    uint64_t raises = 0;
    uint64_t clears = 0;
};
struct AlarmsStatus {
    double hysteresis_deg = 0;
    double hold_s = 0;
    double clear_hold_s = 0;
    std::vector<AlarmLimitStatus> limits;
};

struct StatusReport {
    double uptime_s = 0;
    bool simulated = false;
    int rate_hz = 0;
    nlohmann::json sensor;
    nlohmann::json calibration; // calibration_object() of the calibration in force
    nlohmann::json level; // level_object() of the zero reference
    SessionReport session;
    size_t clients_connected = 0;
    int clients_watching = 0;
    int clients_native = 0; // of those watching, the native (RAW) ones
    int clients_alarms = 0; // of those watching, the ones that asked for alarms
    int max_native_watchers = 0;
    int max_clients = 0;
    uint64_t clients_accepted = 0;
    uint64_t clients_refused = 0;
    uint64_t clients_idle_closed = 0;
    uint64_t accept_failures = 0; // accepts that failed for want of descriptors or memory
    // Who may administer (calibrate, cancel, reset, inject faults): root and admin_group's members;
    // everyone when admin_group is empty; root alone when the group does not exist.
    std::string admin_group;
    bool admin_group_exists = false;
    int admin_reserve = 0;
    double idle_timeout_s = 0;
    uint64_t published = 0;
    uint64_t missed_by_daemon = 0;
    uint64_t raw_published = 0; // device samples sent as RAW (each once, whatever the watchers)
    uint64_t raw_missed_by_daemon = 0; // device samples overwritten before the loop read them
    uint64_t dropped_messages = 0;
    uint64_t requests = 0;
    uint64_t bad_requests = 0;
    AlarmsStatus alarms;
    // The configuration in force.
    std::string bus;
    int range_g = 0;
    bool full_resolution = true;
    std::string mount_matrix;
    double gravity = 0;
    std::string socket;
    std::string state_dir;
    size_t client_queue_bytes = 0;
};
nlohmann::json status_object(const StatusReport& s);

} // namespace acceld::protocol
