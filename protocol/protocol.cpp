// SPDX-License-Identifier: MIT
// See protocol.h. Samples are formatted by hand (they are the hot path: one string per sample shared
// by every watcher); everything else goes through nlohmann::json.
#include "protocol/protocol.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <set>

namespace acceld::protocol {
namespace {

using json = nlohmann::json;

// The commands and their names on the wire, read by parse_request and written by request_object.
constexpr std::pair<const char*, Request::Cmd> kCommands[] = {
    { "read", Request::Cmd::kRead },
    { "watch", Request::Cmd::kWatch },
    { "unwatch", Request::Cmd::kUnwatch },
    { "status", Request::Cmd::kStatus },
    { "version", Request::Cmd::kVersion },
    { "calibration", Request::Cmd::kCalibration },
    { "calibration_reset", Request::Cmd::kCalibrationReset },
    { "calibrate", Request::Cmd::kCalibrate },
    { "calibrate_cancel", Request::Cmd::kCalibrateCancel },
    { "simulate_fault", Request::Cmd::kSimulateFault },
    { "level", Request::Cmd::kLevel },
    { "level_zero", Request::Cmd::kLevelZero },
    { "level_clear", Request::Cmd::kLevelClear },
    { "level_cancel", Request::Cmd::kLevelCancel },
};

RequestError bad(std::string message)
{
    return RequestError { ErrorCode::kBadRequest, std::move(message) };
}

// Every field a command accepts; anything else is a mistake worth naming.
const std::set<std::string>& fields_of(Request::Cmd cmd)
{
    static const std::set<std::string> kCmdOnly = { "cmd" };
    static const std::set<std::string> kWatch = { "cmd", "rate_hz", "raw", "native", "alarms", "samples" };
    static const std::set<std::string> kCalibrate
        = { "cmd", "method", "free", "duration", "dry_run", "poses" };
    static const std::set<std::string> kSimulateFault = { "cmd", "fault", "count", "axis", "offset_g" };
    static const std::set<std::string> kRead = { "cmd", "average_s" };
    static const std::set<std::string> kLevelZero = { "cmd", "method" };
    switch (cmd) {
    case Request::Cmd::kRead:
        return kRead;
    case Request::Cmd::kLevelZero:
        return kLevelZero;
    case Request::Cmd::kWatch:
        return kWatch;
    case Request::Cmd::kCalibrate:
        return kCalibrate;
    case Request::Cmd::kSimulateFault:
        return kSimulateFault;
    default:
        return kCmdOnly;
    }
}

std::string fmt_g(double v)
{
    char buf[48];
    const int n = std::snprintf(buf, sizeof buf, "%g", v);
    return std::string(buf, n > 0 ? static_cast<size_t>(n) : 0);
}

// JSON has no NaN or infinity; a non-finite value (never expected) is published as null.
void append_number(std::string& out, int decimals, double v)
{
    if (!std::isfinite(v)) {
        out += "null";
        return;
    }
    // to_chars rounds exactly as printf's %.*f does, at a fraction of the cost of the stdio machinery.
    char buf[48];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed, decimals);
    if (ec == std::errc()) {
        out.append(buf, end);
        return;
    }
    // Too long for fixed notation (|v| past about 1e40): the shortest exact form, with an exponent,
    // rather than nothing, which made "g":[,,].
    const auto [end2, ec2] = std::to_chars(buf, buf + sizeof buf, v);
    if (ec2 == std::errc())
        out.append(buf, end2);
    else
        out += "null";
}

// The shortest form that reads back exactly (6.25, 200, 256): for the few values that are not measured.
void append_shortest(std::string& out, double v)
{
    char buf[48];
    const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
    if (!std::isfinite(v) || ec != std::errc())
        out += "null";
    else
        out.append(buf, end);
}

} // namespace

std::string_view error_code_name(ErrorCode code)
{
    switch (code) {
    case ErrorCode::kBadRequest:
        return "bad_request";
    case ErrorCode::kUnknownCommand:
        return "unknown_command";
    case ErrorCode::kLineTooLong:
        return "line_too_long";
    case ErrorCode::kBusy:
        return "busy";
    case ErrorCode::kPermission:
        return "permission";
    case ErrorCode::kUnavailable:
        return "unavailable";
    case ErrorCode::kFailed:
        return "failed";
    case ErrorCode::kTooManyClients:
        return "too_many_clients";
    }
    return "failed";
}

std::variant<Request, RequestError> parse_request(std::string_view line)
{
    json j;
    try {
        j = json::parse(line);
    } catch (const json::exception& e) { // parse_error, and out_of_range for numbers beyond a double
        return bad(std::string("not valid JSON: ") + e.what());
    }
    if (!j.is_object())
        return bad("a request is a JSON object such as {\"cmd\":\"read\"}");
    const auto cmd_it = j.find("cmd");
    if (cmd_it == j.end())
        return bad("missing \"cmd\"");
    if (!cmd_it->is_string())
        return bad("\"cmd\" must be a string");
    const std::string name = cmd_it->get<std::string>();
    Request r;
    bool known = false;
    for (const auto& [n, c] : kCommands) {
        if (name == n) {
            r.cmd = c;
            known = true;
        }
    }
    if (!known) {
        std::string list;
        for (const auto& [n, c] : kCommands)
            list += (list.empty() ? "" : ", ") + std::string(n);
        return RequestError { ErrorCode::kUnknownCommand,
            "unknown command \"" + name + "\" (known: " + list + ")" };
    }
    const auto& allowed = fields_of(r.cmd);
    for (const auto& [key, value] : j.items()) {
        if (!allowed.count(key))
            return bad("unknown field \"" + key + "\" for " + name);
    }
    auto number = [&](const char* key, double& out, double lo, double hi) -> std::optional<RequestError> {
        const auto it = j.find(key);
        if (it == j.end())
            return std::nullopt;
        if (!it->is_number())
            return bad(std::string("\"") + key + "\" must be a number");
        const double v = it->get<double>();
        if (!(v >= lo && v <= hi))
            return bad(std::string("\"") + key + "\" must be between " + fmt_g(lo) + " and " + fmt_g(hi));
        out = v;
        return std::nullopt;
    };
    auto boolean = [&](const char* key, bool& out) -> std::optional<RequestError> {
        const auto it = j.find(key);
        if (it == j.end())
            return std::nullopt;
        if (!it->is_boolean())
            return bad(std::string("\"") + key + "\" must be true or false");
        out = it->get<bool>();
        return std::nullopt;
    };
    if (r.cmd == Request::Cmd::kRead) {
        if (auto e = number("average_s", r.average_s, kMinAverageS, kMaxAverageS))
            return *e;
    }
    if (r.cmd == Request::Cmd::kLevelZero) {
        r.method = "relative";
        if (const auto it = j.find("method"); it != j.end()) {
            if (!it->is_string() || (*it != "relative" && *it != "level_surface" && *it != "reversal"))
                return bad("\"method\" must be \"relative\", \"level_surface\" or \"reversal\"");
            r.method = it->get<std::string>();
        }
    }
    if (r.cmd == Request::Cmd::kWatch) {
        if (auto e = number("rate_hz", r.rate_hz, 0.0, 3200.0))
            return *e;
        // 0 is the full rate; below kMinWatchRateHz the period 1e9 / rate_hz overflows an int64_t
        // (1e-10 Hz streamed at the full rate, through undefined behaviour).
        if (r.rate_hz > 0 && r.rate_hz < kMinWatchRateHz)
            return bad(
                "\"rate_hz\" must be 0 (the full rate) or between " + fmt_g(kMinWatchRateHz) + " and 3200");
        if (auto e = boolean("raw", r.raw))
            return *e;
        if (auto e = boolean("native", r.native))
            return *e;
        // Device samples are counts, every one of them: decimating them would alias the noise they are
        // wanted for, and they have no calibrated form.
        if (r.native && (j.contains("rate_hz") || j.contains("raw")))
            return bad("\"native\" streams every device sample in counts: it takes neither \"rate_hz\" nor "
                       "\"raw\"");
        if (auto e = boolean("alarms", r.alarms))
            return *e;
        if (auto e = boolean("samples", r.samples))
            return *e;
        if (r.native && j.contains("samples"))
            return bad(
                "\"samples\" turns the SAMPLE stream off, which \"native\" replaces: give one of them");
        if (!r.samples && !r.alarms)
            return bad("\"samples\":false leaves nothing to watch: add \"alarms\":true for the alarms alone");
        if (!r.samples && (j.contains("rate_hz") || j.contains("raw")))
            return bad("\"rate_hz\" and \"raw\" shape the SAMPLE stream, which \"samples\":false turns off");
    }
    if (r.cmd == Request::Cmd::kCalibrate) {
        if (const auto it = j.find("method"); it != j.end()) {
            if (!it->is_string() || it->get<std::string>().empty())
                return bad("\"method\" must be a non-empty string");
            r.method = it->get<std::string>();
        }
        if (auto e = boolean("free", r.free))
            return *e;
        if (auto e = boolean("dry_run", r.dry_run))
            return *e;
        if (auto e = number("duration", r.duration_s, 1.0, 3600.0))
            return *e;
        double poses = 0;
        if (auto e = number("poses", poses, 6.0, 26.0))
            return *e;
        if (poses != std::floor(poses))
            return bad("\"poses\" must be a whole number");
        r.poses = static_cast<int>(poses);
        if (r.duration_s > 0 && !r.free)
            return bad("\"duration\" applies to free mode only (add \"free\":true)");
    }
    if (r.cmd == Request::Cmd::kSimulateFault) {
        static const char* const kFaults[]
            = { "nack", "timeout", "reset", "devid", "stuck", "vanish", "drift", "clear" };
        const auto it = j.find("fault");
        if (it == j.end() || !it->is_string())
            return bad("\"fault\" must be one of nack, timeout, reset, devid, stuck, vanish, drift, clear");
        r.fault = it->get<std::string>();
        if (std::find(std::begin(kFaults), std::end(kFaults), r.fault) == std::end(kFaults))
            return bad("unknown fault \"" + r.fault
                + "\" (nack, timeout, reset, devid, stuck, vanish, drift, clear)");
        double count = 0;
        if (auto e = number("count", count, 1.0, 1e6))
            return *e;
        if (count != std::floor(count))
            return bad("\"count\" must be a whole number");
        if (count > 0 && r.fault != "nack" && r.fault != "timeout")
            return bad("\"count\" applies to nack and timeout only");
        r.count = static_cast<int>(count);
        const bool drift = r.fault == "drift";
        if (!drift && (j.contains("axis") || j.contains("offset_g")))
            return bad("\"axis\" and \"offset_g\" apply to drift only");
        if (drift) {
            const auto axis = j.find("axis");
            if (axis == j.end() || !axis->is_string() || (*axis != "x" && *axis != "y" && *axis != "z"))
                return bad("drift needs \"axis\": \"x\", \"y\" or \"z\"");
            r.axis = axis->get<std::string>()[0] - 'x';
            if (!j.contains("offset_g"))
                return bad("drift needs \"offset_g\" (g, -1..1)");
            if (auto e = number("offset_g", r.offset_g, -1.0, 1.0))
                return *e;
        }
    }
    return r;
}

std::string_view cmd_name(Request::Cmd cmd)
{
    for (const auto& [name, c] : kCommands) {
        if (c == cmd)
            return name;
    }
    return "read";
}

nlohmann::json request_object(const Request& r)
{
    json j = { { "cmd", cmd_name(r.cmd) } };
    switch (r.cmd) {
    case Request::Cmd::kRead:
        if (r.average_s > 0)
            j["average_s"] = r.average_s;
        break;
    case Request::Cmd::kLevelZero:
        j["method"] = r.method.empty() ? "relative" : r.method;
        break;
    case Request::Cmd::kWatch:
        if (r.alarms)
            j["alarms"] = true;
        if (r.native) {
            j["native"] = true;
            break;
        }
        if (!r.samples) {
            j["samples"] = false;
            break;
        }
        j["raw"] = r.raw;
        if (r.rate_hz > 0)
            j["rate_hz"] = r.rate_hz;
        break;
    case Request::Cmd::kCalibrate:
        j["dry_run"] = r.dry_run;
        if (!r.method.empty())
            j["method"] = r.method;
        if (r.free) {
            j["free"] = true;
            if (r.duration_s > 0)
                j["duration"] = r.duration_s;
        }
        if (r.poses > 0)
            j["poses"] = r.poses;
        break;
    case Request::Cmd::kSimulateFault:
        j["fault"] = r.fault;
        if (r.count > 0)
            j["count"] = r.count;
        if (r.fault == "drift") {
            j["axis"] = std::string(1, static_cast<char>('x' + r.axis));
            j["offset_g"] = r.offset_g;
        }
        break;
    default:
        break;
    }
    return j;
}

namespace {

// The start every streamed line shares: its class, sequence number and both clocks.
void append_stream_head(std::string& out, const char* cls, uint64_t seq, double unix_s, double mono_s)
{
    out += "{\"class\":\"";
    out += cls;
    out += "\",\"seq\":";
    out += std::to_string(seq);
    out += ",\"time\":";
    append_number(out, 6, unix_s);
    out += ",\"mono\":";
    append_number(out, 6, mono_s);
}

} // namespace

void append_sample_open(std::string& out, const Reading& r, double gravity)
{
    append_stream_head(out, "SAMPLE", r.seq, r.unix_s, r.mono_s);
    out += ",\"raw\":[";
    for (size_t i = 0; i < 3; ++i) {
        if (i)
            out += ',';
        append_number(out, 2, r.raw[i]);
    }
    out += "],\"g\":[";
    for (int i = 0; i < 3; ++i) {
        if (i)
            out += ',';
        append_number(out, 5, r.g[i]);
    }
    out += "],\"ms2\":[";
    for (int i = 0; i < 3; ++i) {
        if (i)
            out += ',';
        append_number(out, 4, r.g[i] * gravity);
    }
    out += "],\"pitch\":";
    append_number(out, 3, r.pitch_deg);
    out += ",\"roll\":";
    append_number(out, 3, r.roll_deg);
    out += ",\"inclination\":";
    append_number(out, 3, r.inclination_deg);
    out += ",\"reference\":";
    out += r.reference ? "true" : "false";
    if (r.reference) {
        out += ",\"frame_pitch\":";
        append_number(out, 3, r.frame_pitch_deg);
        out += ",\"frame_roll\":";
        append_number(out, 3, r.frame_roll_deg);
        out += ",\"frame_inclination\":";
        append_number(out, 3, r.frame_inclination_deg);
    }
    out += ",\"calibrated\":";
    out += r.calibrated ? "true" : "false";
    if (!r.health.empty()) {
        out += ",\"health\":\"";
        out += r.health;
        out += '"';
    }
    out += ",\"averaged\":";
    out += std::to_string(r.averaged);
    if (r.flags & 1u)
        out += ",\"saturated\":true";
    if (r.flags & 2u)
        out += ",\"gap\":true";
}

void append_raw_open(std::string& out, const RawReading& r)
{
    append_stream_head(out, "RAW", r.seq, r.unix_s, r.mono_s);
    out += ",\"raw\":[";
    for (size_t i = 0; i < 3; ++i) {
        if (i)
            out += ',';
        out += std::to_string(r.raw[i]);
    }
    out += "],\"rate_hz\":";
    append_shortest(out, r.rate_hz);
    out += ",\"lsb_per_g\":";
    append_shortest(out, r.lsb_per_g);
    if (r.flags & 1u)
        out += ",\"saturated\":true";
    if (r.flags & 2u)
        out += ",\"gap\":true";
}

void close_sample(std::string& out, uint64_t dropped)
{
    if (dropped > 0) {
        out += ",\"dropped\":";
        out += std::to_string(dropped);
    }
    out += "}\n";
}

std::string to_line(const nlohmann::json& object)
{
    // Replace rather than throw on invalid UTF-8 (a message may quote a client's bytes).
    std::string s = object.dump(-1, ' ', false, json::error_handler_t::replace);
    s.push_back('\n');
    return s;
}

std::string error_line(ErrorCode code, std::string_view message)
{
    return to_line({ { "class", "ERROR" }, { "code", error_code_name(code) }, { "message", message } });
}

nlohmann::json version_object()
{
    return { { "class", "VERSION" }, { "release", ACCELD_VERSION }, { "proto_major", kProtocolMajor },
        { "proto_minor", kProtocolMinor } };
}

} // namespace acceld::protocol
