// SPDX-License-Identifier: MIT
// The socket protocol (docs/PROTOCOL.md): one JSON object a line each way, every object with a
// "class". Requests: parsed strictly here (the daemon) and written here (accelctl). Replies: SAMPLE,
// ERROR and VERSION here, the others in protocol/replies.h; each object has one writer. No I/O here.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace acceld::protocol {

inline constexpr int kProtocolMajor = 1;
inline constexpr int kProtocolMinor = 0;

// Machine-readable reasons in ERROR objects; accelctl maps them to exit codes.
enum class ErrorCode {
    kBadRequest, // not JSON, not an object, a field of the wrong type or value
    kUnknownCommand,
    kLineTooLong,
    kBusy, // a calibration is already running
    kPermission, // the peer may not do this (socket.admin_group)
    kUnavailable, // no sample yet, the sensor is absent, nothing to cancel
    kFailed, // the request was fine but the work failed (a fit refused, a save failed)
    kTooManyClients,
};
std::string_view error_code_name(ErrorCode code);

// The slowest watch: one sample a day. 0 asks for the full rate.
inline constexpr double kMinWatchRateHz = 1.0 / 86400;

struct Request {
    enum class Cmd {
        kRead,
        kWatch,
        kUnwatch,
        kStatus,
        kVersion,
        kCalibration,
        kCalibrationReset,
        kCalibrate,
        kCalibrateCancel,
        kSimulateFault,
        kLevel, // the zero reference in force
        kLevelZero, // make one (a session: PROGRESS, then LEVEL)
        kLevelClear,
        kLevelCancel,
    };
    Cmd cmd = Cmd::kRead;
    // read: a steady reading over this many seconds (STEADY); 0: the latest sample (SAMPLE)
    double average_s = 0;
    // watch
    double rate_hz = 0; // 0: every sample
    bool raw = false; // uncalibrated g
    bool native = false; // RAW lines: every device sample at the native rate, unaveraged
    bool alarms = false; // ALARM objects too: each tilt limit's state now, then each change
    bool samples = true; // false: no SAMPLE stream (alarms only)
    // calibrate: the fit's method, empty: the configured default; level_zero: "relative" (the
    // default), "level_surface" or "reversal"
    std::string method;
    bool free = false;
    double duration_s = 0; // free mode; 0: the configured default
    bool dry_run = false;
    int poses = 0; // 0: the configured default
    // simulate_fault
    std::string fault; // nack, timeout, reset, devid, stuck, vanish, clear
    int count = 0; // nack, timeout: that many transfers; 0: until "clear"
    int axis = 2; // drift: 0 x, 1 y, 2 z
    double offset_g = 0; // drift: the offset's change, g
};

struct RequestError {
    ErrorCode code;
    std::string message;
};

std::variant<Request, RequestError> parse_request(std::string_view line);

// The command's name on the wire ("calibration_reset").
std::string_view cmd_name(Request::Cmd cmd);
// The request as a client sends it: "cmd" and the fields that differ from their defaults, so that
// parse_request(request_object(r).dump()) gives r back.
nlohmann::json request_object(const Request& r);

// A steady read's bounds (seconds).
inline constexpr double kMinAverageS = 0.1;
inline constexpr double kMaxAverageS = 3600;

// One reading ready to publish.
struct Reading {
    uint64_t seq = 0;
    double mono_s = 0;
    double unix_s = 0;
    std::array<double, 3> raw {};
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    double pitch_deg = 0;
    double roll_deg = 0;
    double inclination_deg = 0;
    // A zero reference applies: pitch, roll, inclination (and g) are relative to it, and the device
    // frame's own angles follow.
    bool reference = false;
    double frame_pitch_deg = 0;
    double frame_roll_deg = 0;
    double frame_inclination_deg = 0;
    bool calibrated = false;
    std::string_view health; // the calibration's health verdict, on calibrated samples; empty: none
    uint16_t averaged = 0;
    uint16_t flags = 0;
};

// Appends a SAMPLE object WITHOUT its closing "}\n", so that a per-client "dropped" field can still
// be added by close_sample(); `gravity` converts g to the "ms2" field.
void append_sample_open(std::string& out, const Reading& r, double gravity);
// Closes a SAMPLE or a RAW object, adding "dropped" when this client lost messages since its last one.
void close_sample(std::string& out, uint64_t dropped);

// One device sample, unaveraged, at the device's native rate (a RAW object).
struct RawReading {
    uint64_t seq = 0; // device sample number; a jump means device samples were lost
    double mono_s = 0;
    double unix_s = 0;
    std::array<int, 3> raw {}; // counts, sensor frame
    double rate_hz = 0; // the device's output data rate
    double lsb_per_g = 0; // counts per g at the configured range and resolution
    uint16_t flags = 0; // as Reading::flags: 1 saturated, 2 after a gap
};

// Appends a RAW object WITHOUT its closing "}\n", like append_sample_open; close_sample() closes it.
void append_raw_open(std::string& out, const RawReading& r);

std::string to_line(const nlohmann::json& object); // compact, with the newline
std::string error_line(ErrorCode code, std::string_view message);
nlohmann::json version_object();

} // namespace acceld::protocol
