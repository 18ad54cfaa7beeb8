// SPDX-License-Identifier: MIT
// See fleet_view.h.
#include "mqtt/fleet_view.h"

#include <cmath>
#include <cstdio>

namespace acceld::mqtt {
namespace {

std::vector<std::string> split(const std::string& s)
{
    std::vector<std::string> out;
    size_t start = 0;
    for (;;) {
        const size_t slash = s.find('/', start);
        out.push_back(s.substr(start, slash - start));
        if (slash == std::string::npos)
            return out;
        start = slash + 1;
    }
}

} // namespace

Result<FleetView> FleetView::create(const std::string& pattern)
{
    if (pattern.empty() || pattern.find('#') != std::string::npos || pattern.back() == '/')
        return Error(
            EINVAL, "prefix pattern " + pattern + ": use levels and + (acceld/+), not # or a trailing /");
    size_t fixed = 0;
    for (const auto& level : split(pattern)) {
        if (level.find('+') != std::string::npos) {
            if (level != "+")
                return Error(EINVAL, "prefix pattern " + pattern + ": + must stand alone in its level");
            break;
        }
        fixed += level.size() + 1;
    }
    if (fixed > pattern.size())
        fixed = 0; // no wildcard: one board, shown by its full prefix
    return FleetView(pattern, fixed);
}

std::vector<std::string> FleetView::subscriptions() const
{
    return { pattern_ + "/tilt", pattern_ + "/availability", pattern_ + "/status" };
}

bool FleetView::matches(const std::string& prefix) const
{
    const auto p = split(pattern_);
    const auto t = split(prefix);
    if (p.size() != t.size())
        return false;
    for (size_t i = 0; i < p.size(); ++i) {
        if (p[i] != "+" && p[i] != t[i])
            return false;
    }
    return true;
}

bool FleetView::update(const std::string& topic, const std::string& payload, double now)
{
    const size_t slash = topic.rfind('/');
    if (slash == std::string::npos)
        return false;
    const std::string prefix = topic.substr(0, slash);
    const std::string leaf = topic.substr(slash + 1);
    if ((leaf != "tilt" && leaf != "availability" && leaf != "status") || !matches(prefix))
        return false;
    BoardRow& b = boards_[prefix];
    b.prefix = prefix;
    b.id = prefix.substr(std::min(fixed_, prefix.size()));
    if (leaf == "availability") {
        b.availability = payload.empty() ? "unknown" : payload; // empty: the retained topic was cleared
        return true;
    }
    const auto j = nlohmann::json::parse(payload, nullptr, false);
    if (!j.is_object())
        return false;
    if (leaf == "status") {
        b.status = j;
        return true;
    }
    b.has_tilt = true;
    b.pitch = j.value("pitch", 0.0);
    b.roll = j.value("roll", 0.0);
    if (j.contains("g_norm") && j["g_norm"].is_number()) {
        b.g_norm = j["g_norm"].get<double>();
    } else if (j.contains("g") && j["g"].is_array() && j["g"].size() == 3) {
        double s = 0;
        for (const auto& v : j["g"])
            s += v.is_number() ? v.get<double>() * v.get<double>() : 0;
        b.g_norm = std::sqrt(s);
    }
    b.calibrated = j.value("calibrated", false);
    b.seq = j.value("seq", uint64_t { 0 });
    b.sample_time = j.value("time", 0.0);
    b.received = now;
    return true;
}

std::vector<BoardRow> FleetView::rows() const
{
    std::vector<BoardRow> out;
    for (const auto& [k, v] : boards_)
        out.push_back(v);
    return out;
}

std::string FleetView::table(double now) const
{
    size_t width = 5;
    for (const auto& [k, b] : boards_)
        width = std::max(width, b.id.size());
    std::string out;
    char line[512];
    std::snprintf(line, sizeof line, "%-*s  %-7s  %8s  %8s  %7s  %-10s  %6s\n", static_cast<int>(width),
        "BOARD", "ONLINE", "PITCH", "ROLL", "|g|", "CALIBRATED", "AGE");
    out += line;
    for (const auto& [k, b] : boards_) {
        const char* online = b.availability == "online" ? "yes" : b.availability == "offline" ? "no" : "?";
        if (b.has_tilt) {
            const double age = now - b.received;
            char age_s[32];
            if (age < 100)
                std::snprintf(age_s, sizeof age_s, "%.1fs", age);
            else
                std::snprintf(age_s, sizeof age_s, "%.0fs", age);
            std::snprintf(line, sizeof line, "%-*s  %-7s  %+8.2f  %+8.2f  %7.4f  %-10s  %6s\n",
                static_cast<int>(width), b.id.c_str(), online, b.pitch, b.roll, b.g_norm,
                b.calibrated ? "yes" : "no", age_s);
        } else {
            std::snprintf(line, sizeof line, "%-*s  %-7s  %8s  %8s  %7s  %-10s  %6s\n",
                static_cast<int>(width), b.id.c_str(), online, "-", "-", "-", "-", "-");
        }
        out += line;
    }
    return out;
}

nlohmann::json FleetView::to_json(double now) const
{
    nlohmann::json out = nlohmann::json::array();
    for (const auto& [k, b] : boards_) {
        nlohmann::json j = {
            { "id", b.id },
            { "prefix", b.prefix },
            { "availability", b.availability },
            { "online", b.availability == "online" },
            { "status", b.status },
        };
        if (b.has_tilt) {
            j["pitch"] = b.pitch;
            j["roll"] = b.roll;
            j["g_norm"] = b.g_norm;
            j["calibrated"] = b.calibrated;
            j["seq"] = b.seq;
            j["time"] = b.sample_time;
            j["age_s"] = std::round((now - b.received) * 1000.0) / 1000.0;
        } else {
            j["age_s"] = nullptr;
        }
        out.push_back(j);
    }
    return out;
}

} // namespace acceld::mqtt
