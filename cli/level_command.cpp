// SPDX-License-Identifier: MIT
// See level_command.h. The session's PROGRESS objects are printed as the calibration's are: what just
// happened, then what to do next; --json prints the daemon's objects one a line.
#include "cli/level_command.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <memory>

#include "cli/client_session.h"
#include "cli/exit_codes.h"

namespace acceld::cli {
namespace {

using json = nlohmann::json;
using protocol::Request;

void print_angles(const char* what, const json& a)
{
    std::printf("%s pitch %+.3f° ± %.3f°, roll %+.3f° ± %.3f°\n", what, num(a, "pitch"), num(a, "pitch_se"),
        num(a, "roll"), num(a, "roll_se"));
}

void print_level(const json& l)
{
    if (!l.value("reference", false)) {
        std::printf("no zero reference applies: %s\n", l.value("report", "").c_str());
        return;
    }
    const std::string method = l.value("method", "?");
    std::printf("zero reference: %s, made %s (under %s)\n", method.c_str(), l.value("created", "?").c_str(),
        l.value("made_under", "?").c_str());
    if (l.contains("offset"))
        print_angles(method == "relative" ? "zero orientation:" : "mounting offset:", l["offset"]);
    if (l.contains("surface"))
        print_angles("surface tilt:    ", l["surface"]);
    std::printf("pitch and roll are relative to it; %s\n", l.value("report", "").c_str());
}

int cmd_level_show(const ClientOptions& o)
{
    json l;
    const int rc = request(o, request_for(Request::Cmd::kLevel), "LEVEL", l);
    if (rc == kExitOk && !o.json)
        print_level(l);
    return rc;
}

int cmd_level_clear(const ClientOptions& o)
{
    json l;
    const int rc = request(o, request_for(Request::Cmd::kLevelClear), "LEVEL", l);
    if (rc == kExitOk && !o.json)
        std::printf("zero reference cleared: angles are the device frame's\n");
    return rc;
}

int cmd_level_zero(const ClientOptions& o, const std::string& method)
{
    Session s = open(o);
    if (!s.conn)
        return s.failure;
    catch_interrupts();
    Request req;
    req.cmd = Request::Cmd::kLevelZero;
    req.method = method;
    if (auto st = s.conn->send(protocol::request_object(req)); !st)
        return report_io(st.error());
    std::string last_instruction;
    bool cancel_sent = false;
    for (;;) {
        if (interrupted() && !cancel_sent) {
            cancel_sent = true;
            std::fprintf(stderr, "accelctl: cancelling the level session\n");
            (void)s.conn->send(request_for(Request::Cmd::kLevelCancel));
        }
        // A person may take minutes to turn the device.
        auto j = s.conn->next(cancel_sent ? 3000 : 600000);
        if (!j) {
            if (j.error().code() == EINTR)
                continue;
            return cancel_sent ? kExitInterrupted : report_io(j.error());
        }
        const std::string cls = j->value("class", "");
        if (o.json && (cls == "PROGRESS" || cls == "LEVEL" || cls == "ERROR")) {
            std::printf("%s\n", s.conn->last_line().c_str());
            std::fflush(stdout);
        }
        if (cls == "ERROR")
            return report_error(*j, ClientOptions { o.socket, false }, s.conn->last_line());
        if (cls == "LEVEL") {
            if (!o.json)
                print_level(*j);
            return kExitOk;
        }
        if (cls != "PROGRESS")
            continue;
        const std::string state = j->value("state", "");
        if (state == "cancelled") {
            if (!o.json)
                std::printf("%s\n", j->value("message", "").c_str());
            return kExitInterrupted;
        }
        if (o.json)
            continue;
        const std::string message = j->value("message", "");
        const std::string instruction = j->value("instruction", "");
        if (!message.empty())
            std::printf("%s  [%3.0f%%]\n", message.c_str(), num(*j, "fraction") * 100);
        if (!instruction.empty() && instruction != last_instruction && state != "done") {
            last_instruction = instruction;
            std::printf("> %s\n", instruction.c_str());
        }
        std::fflush(stdout);
    }
}

} // namespace

int cmd_steady_read(const ClientOptions& o, double average_s)
{
    Session s = open(o);
    if (!s.conn)
        return s.failure;
    Request req;
    req.cmd = Request::Cmd::kRead;
    req.average_s = average_s;
    if (auto st = s.conn->send(protocol::request_object(req)); !st)
        return report_io(st.error());
    for (;;) {
        auto j = s.conn->next(static_cast<int>(average_s * 1000) + 15000);
        if (!j)
            return report_io(j.error());
        const std::string cls = j->value("class", "");
        if (cls == "ERROR")
            return report_error(*j, o, s.conn->last_line());
        if (cls != "STEADY")
            continue;
        const bool still = j->value("still", false);
        if (o.json) {
            std::printf("%s\n", s.conn->last_line().c_str());
        } else {
            std::printf("pitch %+.3f° ± %.3f°  roll %+.3f° ± %.3f°  inclination %.3f° ± %.3f°\n",
                num(*j, "pitch"), num(*j, "pitch_se"), num(*j, "roll"), num(*j, "roll_se"),
                num(*j, "inclination"), num(*j, "inclination_se"));
            std::printf("%.1f s, %d samples (%.0f independent), %s%s%s\n", num(*j, "duration_s"),
                j->value("samples", 0), num(*j, "effective_samples"),
                j->value("calibrated", false) ? "calibrated" : "uncalibrated",
                j->value("reference", false) ? ", relative to the zero reference" : "",
                still ? ", still" : "");
            if (!still)
                std::printf("NOT STILL: %s; read again\n", j->value("message", "").c_str());
        }
        return still ? kExitOk : kExitTempFail;
    }
}

void add_level_commands(CLI::App& app, ClientOptions& o, int& exit_code)
{
    auto* level = app.add_subcommand("level", "the zero reference: show it, make one (zero) or clear it");
    level->add_flag("--json", o.json, "print the daemon's objects");
    level->require_subcommand(0, 1);
    auto* zero = level->add_subcommand("zero", "make the zero reference (administrators)");
    auto surface = std::make_shared<bool>(false);
    auto reversal = std::make_shared<bool>(false);
    auto* s_opt
        = zero->add_flag("--level-surface", *surface, "the device stands on a surface known to be level");
    auto* r_opt = zero->add_flag("--reversal", *reversal,
        "two placements half a turn apart on the same spot: the mounting offset and the surface's tilt");
    s_opt->excludes(r_opt);
    zero->add_flag("--json", o.json, "print the PROGRESS and LEVEL objects");
    zero->callback([&o, &exit_code, surface, reversal] {
        exit_code = cmd_level_zero(o, *reversal ? "reversal" : *surface ? "level_surface" : "relative");
    });
    auto* clear = level->add_subcommand("clear", "remove the zero reference (administrators)");
    clear->add_flag("--json", o.json, "print the LEVEL object");
    clear->callback([&o, &exit_code] { exit_code = cmd_level_clear(o); });
    level->callback([&o, &exit_code, level] {
        if (level->get_subcommands().empty())
            exit_code = cmd_level_show(o);
    });
}

} // namespace acceld::cli
