// SPDX-License-Identifier: MIT
// See fleet_view.h.
#include "mqtt/fleet_view.h"

#include <cmath>
#include <cstdio>

#include "mqtt/text.h"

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

using nlohmann::json;

// Beyond this |g| per axis a message carries no reading (the ADXL345 reads at most 16 g).
constexpr double kMaxAxisG = 1000.0;

// A value of a payload, short, for a message.
std::string excerpt(const json& v)
{
    return printable(v.dump(-1, ' ', false, json::error_handler_t::replace), 30);
}

std::string number_text(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

// Why `j[key]` is not a finite number from lo to hi ("" when it is one).
std::string not_number(const json& j, const char* key, double lo, double hi)
{
    const auto it = j.find(key);
    if (it == j.end())
        return std::string(key) + " is missing";
    if (it->is_number() && std::isfinite(it->get<double>()) && it->get<double>() >= lo
        && it->get<double>() <= hi)
        return {};
    return std::string(key) + " is " + excerpt(*it) + ", not a number from " + number_text(lo) + " to "
        + number_text(hi);
}

// `s` padded with spaces to `width` columns.
std::string padded(std::string s, size_t width)
{
    const size_t w = display_width(s);
    if (w < width)
        s.append(width - w, ' ');
    return s;
}

std::string board_id_cell(const BoardRow& b)
{
    return printable(b.id, FleetView::kIdColumns);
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
    const auto found = boards_.find(prefix);
    // A retained topic cleared (an empty payload) for a board not seen: nothing to show.
    if (found == boards_.end() && payload.empty() && leaf != "tilt")
        return false;
    BoardRow fresh;
    BoardRow& b = found != boards_.end() ? found->second : fresh;
    if (const std::string why = take(b, leaf, payload, now); !why.empty()) {
        ++skipped_;
        last_skipped_ = quote(topic) + ": " + why;
        return false;
    }
    if (found == boards_.end()) {
        fresh.prefix = prefix;
        fresh.id = prefix.substr(std::min(fixed_, prefix.size()));
        boards_.emplace(prefix, std::move(fresh));
    }
    return true;
}

std::string FleetView::take(
    BoardRow& b, const std::string& leaf, const std::string& payload, double now) const
{
    if (payload.size() > kMaxPayloadBytes)
        return std::to_string(payload.size()) + " bytes, more than " + std::to_string(kMaxPayloadBytes);
    if (leaf == "availability") {
        if (payload.empty()) { // the retained topic was cleared
            b.availability = "unknown";
            return {};
        }
        if (payload != "online" && payload != "offline")
            return "availability is " + quote(payload, 30) + ", not online or offline";
        b.availability = payload;
        return {};
    }
    if (leaf == "status" && payload.empty()) {
        b.status = json::object();
        return {};
    }
    json j = json::parse(payload, nullptr, false);
    if (!j.is_object())
        return payload.empty() ? "empty, not a JSON object" : "not a JSON object";
    if (leaf == "status") {
        b.status = std::move(j);
        return {};
    }
    // Every field checked before any is taken: a message is shown whole or not at all.
    for (const auto& why : { not_number(j, "pitch", -90, 90), not_number(j, "roll", -180, 180) }) {
        if (!why.empty())
            return why;
    }
    double g_norm = 0;
    if (j.contains("g_norm")) {
        if (auto why = not_number(j, "g_norm", 0, kMaxAxisG * std::sqrt(3.0)); !why.empty())
            return why;
        g_norm = j["g_norm"].get<double>();
    } else if (j.contains("g")) {
        const json& g = j["g"];
        if (!g.is_array() || g.size() != 3)
            return "g is " + excerpt(g) + ", not an array of 3 numbers";
        double s = 0;
        for (size_t i = 0; i < 3; ++i) {
            if (!g[i].is_number() || !std::isfinite(g[i].get<double>())
                || std::abs(g[i].get<double>()) > kMaxAxisG)
                return "g is " + excerpt(g) + ", not 3 numbers from -" + number_text(kMaxAxisG) + " to "
                    + number_text(kMaxAxisG);
            s += g[i].get<double>() * g[i].get<double>();
        }
        g_norm = std::sqrt(s);
    }
    if (j.contains("calibrated") && !j["calibrated"].is_boolean())
        return "calibrated is " + excerpt(j["calibrated"]) + ", not true or false";
    // A seq below 0 would read as 18446744073709551611 in a uint64_t.
    if (j.contains("seq") && !j["seq"].is_number_unsigned())
        return "seq is " + excerpt(j["seq"]) + ", not a whole number from 0";
    if (j.contains("time")) {
        if (auto why = not_number(j, "time", 0, 1e11); !why.empty())
            return why;
    }
    b.has_tilt = true;
    b.pitch = j["pitch"].get<double>();
    b.roll = j["roll"].get<double>();
    b.g_norm = g_norm;
    b.calibrated = j.value("calibrated", false);
    b.seq = j.value("seq", uint64_t { 0 });
    b.sample_time = j.value("time", 0.0);
    b.received = now;
    return {};
}

std::string FleetView::skipped_summary() const
{
    if (skipped_ == 0)
        return {};
    return "skipped " + std::to_string(skipped_) + (skipped_ == 1 ? " message" : " messages")
        + " that no bridge sends; the last: " + last_skipped_;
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
        width = std::max(width, display_width(board_id_cell(b)));
    std::string out;
    char line[256];
    std::snprintf(line, sizeof line, "  %-7s  %8s  %8s  %7s  %-10s  %6s\n", "ONLINE", "PITCH", "ROLL", "|g|",
        "CALIBRATED", "AGE");
    out += padded("BOARD", width) + line;
    for (const auto& [k, b] : boards_) {
        const char* online = b.availability == "online" ? "yes" : b.availability == "offline" ? "no" : "?";
        if (b.has_tilt) {
            const double age = now - b.received;
            char age_s[32];
            if (age < 100)
                std::snprintf(age_s, sizeof age_s, "%.1fs", age);
            else
                std::snprintf(age_s, sizeof age_s, "%.0fs", age);
            std::snprintf(line, sizeof line, "  %-7s  %+8.2f  %+8.2f  %7.4f  %-10s  %6s\n", online, b.pitch,
                b.roll, b.g_norm, b.calibrated ? "yes" : "no", age_s);
        } else {
            std::snprintf(
                line, sizeof line, "  %-7s  %8s  %8s  %7s  %-10s  %6s\n", online, "-", "-", "-", "-", "-");
        }
        out += padded(board_id_cell(b), width) + line;
    }
    if (skipped_ > 0)
        out += printable(skipped_summary(), 200) + "\n";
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
