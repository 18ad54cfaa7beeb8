// SPDX-License-Identifier: MIT
// See alarm_text.h. Every field is read defensively: a missing or mistyped one prints as "?", never
// throws.
#include "cli/alarm_text.h"

#include <cmath>
#include <cstdio>
#include <ctime>

namespace acceld::cli {
namespace {

using json = nlohmann::json;

std::string str(const json& j, const char* key)
{
    const auto it = j.find(key);
    return it != j.end() && it->is_string() ? it->get<std::string>() : std::string("?");
}

double num(const json& j, const char* key)
{
    const auto it = j.find(key);
    return it != j.end() && it->is_number() ? it->get<double>() : NAN;
}

// Local time of a Unix time, to the second.
std::string local_time(double unix_s)
{
    if (!std::isfinite(unix_s))
        return "?";
    const auto t = static_cast<std::time_t>(unix_s);
    std::tm tm {};
    char buf[32];
    if (::localtime_r(&t, &tm) == nullptr || std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm) == 0)
        return "?";
    return buf;
}

// "pitch +5.12° beyond +5.00°" (raised), "pitch +4.31°, limit +5.00°" (otherwise).
std::string angle_text(const json& a, bool beyond)
{
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s %+.2f°%s %+.2f°", str(a, "angle").c_str(), num(a, "value"),
        beyond ? " beyond" : ", limit", num(a, "threshold"));
    return buf;
}

} // namespace

std::string alarm_text(const json& a)
{
    const std::string limit = str(a, "limit");
    const std::string state = str(a, "state");
    const bool raised = state == "raised";
    if (state == "unknown")
        return limit + ": unknown (no sample yet)";
    if (a.value("change", false))
        return local_time(num(a, "time")) + "  " + limit + (raised ? " raised: " : " cleared: ")
            + angle_text(a, raised);
    return limit + ": " + state + " since " + local_time(num(a, "time")) + " (" + angle_text(a, false) + ")";
}

std::vector<std::string> alarm_status_lines(const json& status)
{
    std::vector<std::string> lines;
    const auto it = status.find("alarms");
    if (it == status.end() || !it->is_object())
        return lines;
    const json& al = *it;
    const json limits = al.value("limits", json::array());
    if (!limits.is_array() || limits.empty()) {
        lines.push_back("alarms:      none configured ([alarm] in acceld.toml)");
        return lines;
    }
    char buf[160];
    std::snprintf(buf, sizeof buf,
        "alarms:      hysteresis %g°, raised after %g s beyond, cleared after %g s back inside",
        num(al, "hysteresis_deg"), num(al, "hold_s"), num(al, "clear_hold_s"));
    lines.push_back(buf);
    for (const json& l : limits) {
        if (!l.is_object())
            continue;
        std::string line = "  " + alarm_text(l);
        const double pending = num(l, "pending_s");
        if (pending > 0) {
            std::snprintf(buf, sizeof buf, "; %s for %.1f s",
                str(l, "state") == "raised" ? "back inside" : "beyond", pending);
            line += buf;
        }
        std::snprintf(
            buf, sizeof buf, "; raised %.0f, cleared %.0f times", num(l, "raises"), num(l, "clears"));
        lines.push_back(line + buf);
    }
    return lines;
}

} // namespace acceld::cli
