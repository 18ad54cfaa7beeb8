// SPDX-License-Identifier: MIT
// See client_commands.h. Human output by default (a live line on a terminal, a guided prompt with a
// progress bar for calibrate); --json prints the daemon's objects as they come, one a line.
#include "cli/client_commands.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "calib/coefficients_file.h"
#include "calib/physical_errors.h"
#include "cli/alarm_text.h"
#include "cli/client_session.h"
#include "cli/daemon_wait.h"
#include "cli/exit_codes.h"
#include "cli/level_command.h"
#include "cli/option_checks.h"
#include "protocol/client_connection.h"
#include "protocol/protocol.h"

namespace acceld::cli {

using json = nlohmann::json;
using protocol::ClientConnection;
using protocol::Request;

// A request with no fields but its command.
json request_for(Request::Cmd cmd)
{
    Request r;
    r.cmd = cmd;
    return protocol::request_object(r);
}

std::string socket_of(const ClientOptions& o)
{
    return o.socket.empty() ? protocol::default_socket_path() : o.socket;
}

Session open(const ClientOptions& o)
{
    Session s;
    auto c = ClientConnection::connect(socket_of(o));
    if (!c) {
        std::fprintf(stderr, "accelctl: %s\n", c.error().message().c_str());
        s.failure = c.error().code() == EAGAIN ? kExitTempFail : exit_code_for_connect(c.error());
        return s;
    }
    s.conn.emplace(std::move(*c));
    return s;
}

// Prints an ERROR object and returns its exit status.
int report_error(const json& j, const ClientOptions& o, const std::string& line)
{
    if (o.json)
        std::printf("%s\n", line.c_str());
    std::fprintf(stderr, "accelctl: %s\n", j.value("message", std::string("error")).c_str());
    return exit_code_for(j.value("code", std::string()));
}

int report_io(const Error& e)
{
    std::fprintf(stderr, "accelctl: %s\n", e.message().c_str());
    return e.code() == EINTR ? kExitInterrupted : kExitUnavailable;
}

// Sends `request` and waits for the first object of class `want` (or an ERROR).
int request(const ClientOptions& o, const json& req, const char* want, json& out)
{
    Session s = open(o);
    if (!s.conn)
        return s.failure;
    if (auto st = s.conn->send(req); !st)
        return report_io(st.error());
    for (;;) {
        auto j = s.conn->next(10000);
        if (!j)
            return report_io(j.error());
        const std::string cls = j->value("class", "");
        if (cls == "ERROR")
            return report_error(*j, o, s.conn->last_line());
        if (cls == want) {
            if (o.json)
                std::printf("%s\n", s.conn->last_line().c_str());
            out = std::move(*j);
            return kExitOk;
        }
    }
}

double num(const json& j, const char* key, size_t i)
{
    const auto it = j.find(key);
    if (it == j.end() || !it->is_array() || it->size() <= i || !(*it)[i].is_number())
        return NAN;
    return (*it)[i].get<double>();
}

double num(const json& j, const char* key)
{
    const auto it = j.find(key);
    return it != j.end() && it->is_number() ? it->get<double>() : NAN;
}

namespace {

std::string sample_text(const json& s, bool compact)
{
    const double gx = num(s, "g", 0), gy = num(s, "g", 1), gz = num(s, "g", 2);
    const double mag = std::sqrt(gx * gx + gy * gy + gz * gz);
    char buf[256];
    const bool cal = s.value("calibrated", false);
    if (compact) {
        std::snprintf(buf, sizeof buf, "pitch %+7.2f°  roll %+7.2f°  |g| %.4f g  %s", num(s, "pitch"),
            num(s, "roll"), mag, cal ? "calibrated" : "uncalibrated");
    } else {
        std::snprintf(buf, sizeof buf,
            "pitch %+.2f°  roll %+.2f°\ng     %+.4f %+.4f %+.4f g  (|g| %.4f g, %s)\nraw   %.1f %.1f %.1f "
            "counts",
            num(s, "pitch"), num(s, "roll"), gx, gy, gz, mag, cal ? "calibrated" : "uncalibrated",
            num(s, "raw", 0), num(s, "raw", 1), num(s, "raw", 2));
    }
    return buf;
}

int cmd_read(const ClientOptions& o)
{
    json s;
    const int rc = request(o, request_for(Request::Cmd::kRead), "SAMPLE", s);
    if (rc == kExitOk && !o.json)
        std::printf("%s\n", sample_text(s, false).c_str());
    return rc;
}

// With `alarms`, the ALARM objects alone: each limit's state, then each raise and clear (COUNT of them).
int cmd_watch(const ClientOptions& o, long count, double rate, bool raw, bool alarms)
{
    Session s = open(o);
    if (!s.conn)
        return s.failure;
    catch_interrupts();
    Request req;
    req.cmd = Request::Cmd::kWatch;
    req.raw = raw;
    req.rate_hz = rate > 0 ? rate : 0;
    req.alarms = alarms;
    req.samples = !alarms;
    if (auto st = s.conn->send(protocol::request_object(req)); !st)
        return report_io(st.error());
    const bool live = !o.json && !alarms && ::isatty(STDOUT_FILENO);
    // A sample is due every period of the rate asked for (the daemon's rate, at least 1 Hz, for 0):
    // silence for three periods beyond the usual reply margin is asked about with `status`, and only a
    // daemon that does not answer that either ends the watch. A daemon that answers is alive (the
    // sensor may be absent, or it stalled a while) and the watch goes on.
    const double period_s = req.rate_hz > 0 ? 1.0 / req.rate_hz : 1.0;
    const int wait_ms = static_cast<int>(std::min(kReplyTimeoutMs + 3000.0 * period_s, 3.0 * 86400e3));
    PatientWait wait(*s.conn, wait_ms);
    bool told_silence = false;
    // Alarms come when a limit is passed, perhaps never: silence asks only whether the daemon lives.
    const auto on_silence = [&](const json& status) -> Status {
        if (!told_silence && !alarms) {
            const std::string state = status["sensor"].value("state", std::string("unknown"));
            std::fprintf(stderr, "%saccelctl: no sample for %.0f s; acceld answers, the sensor is %s\n",
                live ? "\n" : "", wait_ms / 1000.0, state.c_str());
            told_silence = true;
        }
        return {};
    };
    long seen = 0;
    uint64_t dropped = 0;
    while (count <= 0 || seen < count) {
        auto j = wait.next(on_silence);
        if (!j) {
            if (interrupted() || j.error().code() == EINTR)
                break;
            if (live)
                std::printf("\n");
            return report_io(j.error());
        }
        const std::string cls = j->value("class", "");
        if (cls == "ERROR")
            return report_error(*j, o, s.conn->last_line());
        if (cls == "WATCH" && alarms && j->contains("alarms") && (*j)["alarms"].empty()) {
            std::fprintf(stderr, "accelctl: acceld has no tilt alarm limit ([alarm] in acceld.toml)\n");
            return kExitUnavailable;
        }
        if (cls == "ALARM") {
            seen += j->value("change", false) ? 1 : 0;
            std::printf("%s\n", o.json ? s.conn->last_line().c_str() : alarm_text(*j).c_str());
            std::fflush(stdout);
            continue;
        }
        if (cls != "SAMPLE")
            continue;
        told_silence = false;
        ++seen;
        dropped += j->value("dropped", 0u);
        if (o.json) {
            std::printf("%s\n", s.conn->last_line().c_str());
            std::fflush(stdout);
        } else if (live) {
            std::printf("\r%s  seq %llu   ", sample_text(*j, true).c_str(),
                static_cast<unsigned long long>(j->value("seq", 0ull)));
            std::fflush(stdout);
        } else {
            std::printf("%llu %.3f %.3f %.5f %.5f %.5f\n",
                static_cast<unsigned long long>(j->value("seq", 0ull)), num(*j, "pitch"), num(*j, "roll"),
                num(*j, "g", 0), num(*j, "g", 1), num(*j, "g", 2));
            std::fflush(stdout);
        }
        if (interrupted())
            break;
    }
    if (live)
        std::printf("\n");
    if (dropped > 0)
        std::fprintf(stderr, "accelctl: %llu samples dropped because this client read too slowly\n",
            static_cast<unsigned long long>(dropped));
    return kExitOk;
}

std::string hz(const json& j, const char* key)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g Hz", num(j, key));
    return buf;
}

// calibration.health in one line: the verdict, the residual against what is expected, the still time.
std::string health_text(const json& h)
{
    const std::string verdict = h.value("verdict", "unknown");
    const double still = num(h, "still_s");
    const int orientations = h.value("orientations", 0);
    char buf[320];
    if (verdict == "unknown" && h.value("saturated", false)) {
        std::snprintf(buf, sizeof buf,
            "unknown: the sensor is saturated (it reads at the end of its range), which says nothing about "
            "the calibration (%.0f s still so far)",
            still);
    } else if (verdict == "unknown") {
        std::snprintf(buf, sizeof buf,
            "unknown (%.0f s still so far, %d orientation%s; it needs a still window)", still, orientations,
            orientations == 1 ? "" : "s");
    } else {
        std::snprintf(buf, sizeof buf,
            "%s: |g| - 1 = %+.1f mg, expected within %.1f mg (%.0f s still, %d orientation%s)%s",
            verdict.c_str(), 1e3 * num(h, "residual_g"), 1e3 * num(h, "threshold_g"), still, orientations,
            orientations == 1 ? "" : "s",
            verdict == "drifted" ? "; the offset has moved since the calibration: run accelctl calibrate"
                                 : "");
    }
    return buf;
}

int cmd_status(const ClientOptions& o)
{
    json s;
    const int rc = request(o, request_for(Request::Cmd::kStatus), "STATUS", s);
    if (rc != kExitOk || o.json)
        return rc;
    const json& sen = s["sensor"];
    const json& cnt = sen["counters"];
    std::printf("acceld %s, up %.0f s\n", s.value("release", "?").c_str(), num(s, "uptime"));
    std::printf("sensor:      %s, %s\n", sen.value("state", "?").c_str(), sen.value("source", "").c_str());
    if (sen.value("backend", "") == "iio") {
        // Read through the kernel's driver: the mode, the rate asked and reached, what the driver took.
        std::printf(
            "rate:        %s asked, %s reached (%s, %g samples averaged at %s), %g LSB/g (scale %s)\n",
            hz(sen, "rate_hz").c_str(), hz(sen, "achieved_hz").c_str(), sen.value("mode", "?").c_str(),
            num(sen, "averaging"), hz(sen, "native_hz").c_str(), num(sen, "lsb_per_g"),
            sen.value("scale", "?").c_str());
        std::printf("device:      sampling_frequency %s, timestamps %s%s%s\n",
            hz(sen, "sampling_frequency").c_str(), sen.value("timestamps", "").c_str(),
            sen.value("sampling_frequency_note", "").empty() ? "" : "; ",
            sen.value("sampling_frequency_note", "").c_str());
        if (!sen.value("mode_note", "").empty())
            std::printf("mode:        %s\n", sen.value("mode_note", "").c_str());
    } else {
        std::printf("rate:        %s (device %s, %g samples averaged), +-%d g %s, %g LSB/g\n",
            hz(sen, "rate_hz").c_str(), hz(sen, "native_hz").c_str(), num(sen, "averaging"),
            sen.value("range_g", 0), sen.value("full_resolution", false) ? "full resolution" : "10-bit",
            num(sen, "lsb_per_g"));
        std::printf("device:      DEVID %s, interrupt %s\n",
            sen["devid"].is_string() ? sen["devid"].get<std::string>().c_str() : "unknown",
            sen.value("interrupt", "").c_str());
    }
    const json& cal = s["calibration"];
    if (cal.value("calibrated", false)) {
        std::printf("calibration: %s, made %s, residual %.4f g, %d poses\n", cal.value("method", "?").c_str(),
            cal.value("created", "?").c_str(), num(cal, "residual_g"), cal.value("poses", 0));
        if (cal.contains("health") && cal["health"].is_object())
            std::printf("health:      %s\n", health_text(cal["health"]).c_str());
    } else {
        std::printf("calibration: none (%s)\n", cal.value("report", "").c_str());
    }
    const json& cl = s["clients"];
    std::printf("clients:     %d connected, %d watching (max %d)\n", cl.value("connected", 0),
        cl.value("watching", 0), cl.value("max", 0));
    if (s.contains("admin") && s["admin"].is_object())
        std::printf("administer:  %s\n", s["admin"].value("who", std::string("?")).c_str());
    std::printf(
        "samples:     %llu published, %llu lost on the device, %llu gaps, %llu missed by the daemon\n",
        cnt.value("samples", 0ull), cnt.value("lost_device_samples", 0ull), cnt.value("gaps", 0ull),
        s["counters"].value("missed_by_daemon", 0ull));
    if (sen.value("backend", "") == "iio")
        std::printf("errors:      %llu read errors, %llu polls late, %llu re-inits\n",
            cnt.value("read_errors", 0ull), cnt.value("missed_polls", 0ull), cnt.value("reinits", 0ull));
    else
        std::printf(
            "errors:      %llu I2C errors (%llu retries, %llu failures), %llu overruns, %llu re-inits\n",
            cnt.value("i2c_errors", 0ull), cnt.value("i2c_retries", 0ull), cnt.value("i2c_failures", 0ull),
            cnt.value("overruns", 0ull), cnt.value("reinits", 0ull));
    std::printf("clients lost %llu messages for reading too slowly; %llu bad requests\n",
        s["counters"].value("dropped_messages", 0ull), s["counters"].value("bad_requests", 0ull));
    if (!sen.value("last_error", "").empty())
        std::printf("last error:  %s\n", sen.value("last_error", "").c_str());
    if (s["session"].value("running", false))
        std::printf("a calibration is running\n");
    for (const std::string& line : alarm_status_lines(s))
        std::printf("%s\n", line.c_str());
    return kExitOk;
}

void print_bar(double fraction, int pose, int poses, const std::string& state, bool tty)
{
    const int width = 30;
    const int filled = static_cast<int>(std::lround(std::clamp(fraction, 0.0, 1.0) * width));
    std::string bar(static_cast<size_t>(filled), '#');
    bar.append(static_cast<size_t>(width - filled), '-');
    char count[32] = "";
    if (poses > 0)
        std::snprintf(count, sizeof count, "  pose %d/%d", std::min(pose + 1, poses), poses);
    std::printf(
        "%s[%s] %3.0f%%%s  %-10s", tty ? "\r" : "", bar.c_str(), fraction * 100, count, state.c_str());
    if (!tty)
        std::printf("\n");
    std::fflush(stdout);
}

// Each parameter's standard error as a multiple of its target (<= 1: met), so that a person sees which
// one the next pose is for.
void print_standard_errors(const json& progress)
{
    const json& se = progress["standard_errors"];
    const json target = progress.value("error_targets", json::object());
    std::string worst;
    double worst_ratio = 0;
    std::printf("  standard error / target:");
    for (const auto& [name, value] : se.items()) {
        const double t = target.contains(name) ? target[name].get<double>() : 0;
        const double ratio = t > 0 ? value.get<double>() / t : 0;
        std::printf(" %s %.2f", name.c_str(), ratio);
        if (ratio > worst_ratio) {
            worst_ratio = ratio;
            worst = name;
        }
    }
    if (worst_ratio > 1)
        std::printf("  (%s not yet within its target)", worst.c_str());
    std::printf("\n");
}

int cmd_calibrate(
    const ClientOptions& o, const std::string& method, bool free, double duration, bool dry_run, int poses)
{
    Session s = open(o);
    if (!s.conn)
        return s.failure;
    catch_interrupts();
    Request req;
    req.cmd = Request::Cmd::kCalibrate;
    req.dry_run = dry_run;
    req.method = method;
    req.free = free;
    req.duration_s = duration > 0 ? duration : 0;
    req.poses = poses > 0 ? poses : 0;
    if (auto st = s.conn->send(protocol::request_object(req)); !st)
        return report_io(st.error());
    const bool tty = !o.json && ::isatty(STDOUT_FILENO);
    std::string last_instruction;
    bool bar_shown = false;
    bool cancel_sent = false;
    // A person may take minutes over a pose, and the daemon says nothing meanwhile: a silence is asked
    // about, and the wait goes on for as long as the daemon answers that its session runs. Only a daemon
    // that does not answer ends it.
    PatientWait wait(*s.conn, kReplyTimeoutMs);
    bool told_silence = false;
    const auto on_silence = [&](const json& status) -> Status {
        const json& session = status["session"];
        if (!session.value("running", false))
            return Error(ESRCH, "acceld answers, but runs no calibration any more");
        if (!told_silence && !cancel_sent) {
            const int wanted = session.value("poses", 0);
            char count[64] = "";
            if (!session.value("free", false) && wanted > 0)
                std::snprintf(count, sizeof count, "%d of %d poses captured",
                    session.value("poses_captured", 0), wanted);
            else
                std::snprintf(count, sizeof count, "%d poses captured", session.value("poses_captured", 0));
            std::fprintf(stderr,
                "%saccelctl: nothing from acceld for %.0f s; acceld answers: its calibration waits (%s, the "
                "sensor is %s)\n",
                bar_shown && tty ? "\n" : "", wait.quiet_s(), count,
                status["sensor"].value("state", std::string("unknown")).c_str());
            if (!o.json && !last_instruction.empty())
                std::printf("> %s\n", last_instruction.c_str());
            std::fflush(stdout);
            bar_shown = false;
            told_silence = true;
        }
        return {};
    };
    for (;;) {
        if (interrupted() && !cancel_sent) {
            // Ctrl-C: cancel the session on the daemon, then wait briefly for its confirmation.
            cancel_sent = true;
            if (bar_shown && tty)
                std::printf("\n");
            std::fprintf(stderr, "accelctl: cancelling the calibration\n");
            (void)s.conn->send(request_for(Request::Cmd::kCalibrateCancel));
        }
        auto j = cancel_sent ? s.conn->next(3000) : wait.next(on_silence);
        if (!j) {
            if (j.error().code() == EINTR)
                continue;
            if (cancel_sent)
                return kExitInterrupted;
            return report_io(j.error());
        }
        told_silence = false;
        const std::string cls = j->value("class", "");
        if (o.json && (cls == "PROGRESS" || cls == "CALIBRATION" || cls == "ERROR")) {
            std::printf("%s\n", s.conn->last_line().c_str());
            std::fflush(stdout);
        }
        if (cls == "ERROR") {
            if (bar_shown && tty)
                std::printf("\n");
            std::fprintf(stderr, "accelctl: %s\n", j->value("message", std::string("error")).c_str());
            return exit_code_for(j->value("code", std::string()));
        }
        if (cls == "PROGRESS") {
            const std::string state = j->value("state", "");
            if (state == "cancelled") {
                if (!o.json)
                    std::printf("%s%s\n", bar_shown && tty ? "\n" : "", j->value("message", "").c_str());
                return kExitInterrupted;
            }
            if (o.json)
                continue;
            const std::string message = j->value("message", "");
            const std::string instruction = j->value("instruction", "");
            const bool capturing_tick = state == "capturing" && message.rfind("Capturing", 0) == 0;
            if (!message.empty() && !capturing_tick) {
                std::printf("%s%s\n", bar_shown && tty ? "\n" : "", message.c_str());
                bar_shown = false;
            }
            if (state == "captured" && j->contains("standard_errors"))
                print_standard_errors(*j);
            if (!instruction.empty() && instruction != last_instruction && state != "fitting"
                && state != "done") {
                last_instruction = instruction;
                std::printf("%s> %s\n", bar_shown && tty ? "\n" : "", instruction.c_str());
                bar_shown = false;
            }
            if (tty || state != "capturing" || !capturing_tick) {
                print_bar(num(*j, "fraction"), j->value("pose", 0), j->value("poses", 0), state, tty);
                bar_shown = tty;
            }
            continue;
        }
        if (cls == "CALIBRATION") {
            if (o.json)
                return kExitOk;
            if (bar_shown && tty)
                std::printf("\n");
            const json& fit = (*j)["fit"];
            std::printf(
                "Calibration %s (%s): %d poses, std of |g| %.4f g before, %.4f g after, RMS(|g|-1) %.4f g\n",
                j->value("applied", false) ? "applied" : "computed (dry run, not applied)",
                fit.value("method", "?").c_str(), fit.value("poses", 0), num(fit, "mag_std_before_g"),
                num(fit, "mag_std_after_g"), num(fit, "rms_g"));
            std::printf("%s", calib::describe_standard_errors(fit).c_str());
            if (!j->value("path", "").empty())
                std::printf("Saved to %s\n", j->value("path", "").c_str());
            if (fit.contains("warnings")) {
                for (const auto& w : fit["warnings"])
                    std::printf("warning: %s\n", w.get<std::string>().c_str());
            }
            return kExitOk;
        }
    }
}

void print_calibration(const json& c)
{
    if (!c.value("calibrated", false)) {
        std::printf("uncalibrated: %s\n", c.value("report", "").c_str());
        return;
    }
    std::printf("calibration %s, method %s, made %s\n", c.value("path", "").c_str(),
        c.value("method", "?").c_str(), c.value("created", "?").c_str());
    const json& s = c["sensor"];
    if (s.contains("iio_name"))
        std::printf("sensor: %s through its kernel driver (iio) on %s, in_accel_scale %s\n",
            s.value("iio_name", "?").c_str(), s.value("bus", "?").c_str(), s.value("iio_scale", "?").c_str());
    else
        std::printf("sensor: %s at %s, DEVID %s, +-%d g %s\n", s.value("bus", "?").c_str(),
            s.value("address", "?").c_str(), s.value("devid", "?").c_str(), s.value("range_g", 0),
            s.value("full_resolution", false) ? "full resolution" : "10-bit");
    std::printf("residual %.4f g over %d samples in %d poses\n", num(c, "residual_g"), c.value("samples", 0),
        c.value("poses", 0));
    std::printf("g = K (h - b), h in counts:\n");
    for (size_t r = 0; r < 3; ++r) {
        std::printf("  K[%zu] = %+.6e %+.6e %+.6e    b[%zu] = %+.3f\n", r, c["matrix"][r][0].get<double>(),
            c["matrix"][r][1].get<double>(), c["matrix"][r][2].get<double>(), r, c["bias"][r].get<double>());
    }
    std::printf("%s", calib::describe_standard_errors(c).c_str());
}

int cmd_calibration(const ClientOptions& o, const std::string& action, const std::string& file)
{
    json c;
    if (action == "reset") {
        const int rc = request(o, request_for(Request::Cmd::kCalibrationReset), "CALIBRATION", c);
        if (rc == kExitOk && !o.json)
            std::printf("calibration reset: the daemon runs uncalibrated\n");
        return rc;
    }
    ClientOptions quiet = o;
    quiet.json = action == "show" && o.json;
    const int rc = request(quiet, request_for(Request::Cmd::kCalibration), "CALIBRATION", c);
    if (rc != kExitOk)
        return rc;
    if (action == "show") {
        if (!o.json)
            print_calibration(c);
        return kExitOk;
    }
    // export: the same file format the daemon keeps, loadable by `accelctl fit` users and the daemon.
    if (!c.value("calibrated", false)) {
        std::fprintf(stderr, "accelctl: the daemon has no calibration to export\n");
        return kExitUnavailable;
    }
    try {
        calib::CoefficientsFile f;
        const json& s = c.at("sensor");
        f.sensor.bus = s.at("bus").get<std::string>();
        // Null where unknown: a device read through its kernel driver, with its IIO name and scale.
        f.sensor.address
            = s.at("address").is_null() ? -1 : std::stoi(s.at("address").get<std::string>(), nullptr, 16);
        f.sensor.devid
            = s.at("devid").is_null() ? -1 : std::stoi(s.at("devid").get<std::string>(), nullptr, 16);
        f.sensor.iio_name = s.value("iio_name", "");
        f.sensor.iio_scale = s.value("iio_scale", "");
        f.sensor.range_g = s.at("range_g").get<int>();
        f.sensor.full_resolution = s.at("full_resolution").get<bool>();
        f.sensor.lsb_per_g = s.at("lsb_per_g").get<double>();
        f.created = c.at("created").get<std::string>();
        f.method = c.at("method").get<std::string>();
        f.residual_g = c.at("residual_g").get<double>();
        f.samples = c.at("samples").get<size_t>();
        f.poses = c.at("poses").get<size_t>();
        f.units = c.at("units").get<std::string>();
        for (int r = 0; r < 3; ++r) {
            for (int k = 0; k < 3; ++k)
                f.coefficients.K(r, k)
                    = c.at("matrix").at(static_cast<size_t>(r)).at(static_cast<size_t>(k)).get<double>();
            f.coefficients.b(r) = c.at("bias").at(static_cast<size_t>(r)).get<double>();
        }
        if (file == "-") {
            std::printf("%s", calib::to_json_text(f).c_str());
            return kExitOk;
        }
        if (auto st = calib::save_coefficients(file, f); !st) {
            std::fprintf(stderr, "accelctl: %s\n", st.error().message().c_str());
            return kExitCantCreate;
        }
    } catch (const std::exception& e) {
        std::fprintf(stderr, "accelctl: the daemon's CALIBRATION object is incomplete: %s\n", e.what());
        return kExitUnavailable;
    }
    if (!o.json)
        std::printf("exported to %s\n", file.c_str());
    return kExitOk;
}

} // namespace

void add_client_commands(CLI::App& app, ClientOptions& o, int& exit_code)
{
    app.add_option(
        "--socket", o.socket, "acceld's socket (default $ACCELD_SOCKET or /run/acceld/acceld.sock)");
    app.add_flag("--json", o.json, "print the daemon's objects as newline-delimited JSON");

    auto* read = app.add_subcommand("read", "print the latest calibrated sample, or a steady reading");
    auto average = std::make_shared<double>(0);
    read->add_option("--average", *average,
            "a steady reading: the mean over SECONDS of samples with standard errors, and whether the "
            "device stayed still")
        ->check(number_in(protocol::kMinAverageS, protocol::kMaxAverageS));
    read->add_flag("--json", o.json, "print the SAMPLE (or STEADY) object");
    read->callback(
        [&o, &exit_code, average] { exit_code = *average > 0 ? cmd_steady_read(o, *average) : cmd_read(o); });

    auto* watch = app.add_subcommand("watch", "stream samples until Ctrl-C (or COUNT samples)");
    auto count = std::make_shared<long>(0);
    auto rate = std::make_shared<double>(0);
    auto raw = std::make_shared<bool>(false);
    auto alarms = std::make_shared<bool>(false);
    watch
        ->add_option(
            "-n,--count", *count, "stop after COUNT samples (with --alarms: COUNT raises and clears)")
        ->check(whole_number_in(0, std::numeric_limits<long>::max()));
    watch->add_option("--rate", *rate, "decimate to HZ samples per second")->check(number_in(0, 3200));
    watch->add_flag("--raw", *raw, "uncalibrated g (raw counts / LSB per g)");
    watch->add_flag("--alarms", *alarms,
        "the tilt alarms instead of samples: each limit's state, then each raise and clear");
    watch->add_flag("--json", o.json, "print the SAMPLE (or ALARM) objects");
    watch->callback([&o, &exit_code, count, rate, raw, alarms] {
        if (*alarms && (*rate > 0 || *raw)) {
            std::fprintf(stderr, "accelctl: --alarms prints no samples: it takes neither --rate nor --raw\n");
            exit_code = kExitUsage;
            return;
        }
        exit_code = cmd_watch(o, *count, *rate, *raw, *alarms);
    });

    auto* status = app.add_subcommand("status", "sensor state, configuration, counters and calibration");
    status->add_flag("--json", o.json, "print the STATUS object");
    status->callback([&] { exit_code = cmd_status(o); });

    auto* cal
        = app.add_subcommand("calibrate", "calibrate: follow the instructions, one orientation at a time");
    auto method = std::make_shared<std::string>();
    auto free = std::make_shared<bool>(false);
    auto duration = std::make_shared<double>(0);
    auto dry = std::make_shared<bool>(false);
    auto poses = std::make_shared<int>(0);
    cal->add_option("--method", *method, "auto (default), pso, pso12 or six-position");
    cal->add_flag("--free", *free, "collect whatever still orientations you make for --duration seconds");
    cal->add_option("--duration", *duration, "free mode: seconds to collect")->check(number_in(1, 3600));
    cal->add_flag("--dry-run", *dry, "compute the calibration without applying or saving it");
    cal->add_option("--poses", *poses,
           "guided mode: exactly this many orientations (6-26); without it the session "
           "adapts, asking until every standard error meets its target")
        ->check(whole_number_in(6, 26));
    cal->add_flag("--json", o.json, "print the PROGRESS and CALIBRATION objects");
    cal->callback([&o, &exit_code, method, free, duration, dry, poses, cal] {
        if (*duration > 0 && !*free) {
            std::fprintf(stderr, "accelctl: --duration needs --free\n");
            exit_code = kExitUsage;
            return;
        }
        (void)cal;
        exit_code = cmd_calibrate(o, *method, *free, *duration, *dry, *poses);
    });

    add_level_commands(app, o, exit_code);

    auto* show = app.add_subcommand("calibration", "show, reset or export the calibration in force");
    auto action = std::make_shared<std::string>("show");
    auto file = std::make_shared<std::string>();
    show->add_option("action", *action, "show (default), reset or export")
        ->check(CLI::IsMember({ "show", "reset", "export" }));
    show->add_option("file", *file, "export: the file to write (- for standard output)");
    show->add_flag("--json", o.json, "print the CALIBRATION object");
    show->callback([&o, &exit_code, action, file] {
        if (*action == "export" && file->empty()) {
            std::fprintf(stderr, "accelctl: calibration export needs a FILE (or -)\n");
            exit_code = kExitUsage;
            return;
        }
        if (*action != "export" && !file->empty()) {
            std::fprintf(stderr, "accelctl: only export takes a FILE\n");
            exit_code = kExitUsage;
            return;
        }
        exit_code = cmd_calibration(o, *action, *file);
    });
}

} // namespace acceld::cli
