// SPDX-License-Identifier: MIT
// See alarm_payload.h.
#include "mqtt/alarm_payload.h"

#include <array>
#include <cmath>

namespace acceld::mqtt {
namespace {

// The limit keys of [alarm] (calib/tilt_alarm.h) and the angle each watches.
constexpr std::array<std::pair<const char*, const char*>, 5> kLimits { {
    { "pitch_min", "pitch" },
    { "pitch_max", "pitch" },
    { "roll_min", "roll" },
    { "roll_max", "roll" },
    { "inclination_max", "inclination" },
} };

const char* angle_of(const std::string& name)
{
    for (const auto& [limit, angle] : kLimits) {
        if (name == limit)
            return angle;
    }
    return nullptr;
}

bool finite_in(const nlohmann::json& j, double limit)
{
    return j.is_number() && std::isfinite(j.get<double>()) && std::abs(j.get<double>()) <= limit;
}

double round3(double v)
{
    return std::round(v * 1000.0) / 1000.0 + 0.0;
}

} // namespace

bool AlarmBoard::set_limits(const nlohmann::json& names)
{
    if (!names.is_array() || names.size() > kLimits.size())
        return false;
    std::map<std::string, Limit> fresh;
    for (const auto& n : names) {
        if (!n.is_string() || angle_of(n.get<std::string>()) == nullptr)
            return false;
        fresh[n.get<std::string>()].angle = angle_of(n.get<std::string>());
    }
    limits_ = std::move(fresh);
    known_ = true;
    return true;
}

bool AlarmBoard::add(const nlohmann::json& a)
{
    if (!a.is_object())
        return false;
    const auto limit = a.find("limit");
    const auto state = a.find("state");
    const auto threshold = a.find("threshold");
    if (limit == a.end() || !limit->is_string() || state == a.end() || !state->is_string()
        || threshold == a.end() || !finite_in(*threshold, 180))
        return false;
    const auto it = limits_.find(limit->get<std::string>());
    const std::string s = state->get<std::string>();
    if (it == limits_.end() || (s != "raised" && s != "clear" && s != "unknown"))
        return false;
    const auto value = a.find("value");
    const auto time = a.find("time");
    const bool has_value = value != a.end();
    if ((has_value && !finite_in(*value, 180)) || (time != a.end() && !finite_in(*time, 1e12)))
        return false;
    Limit& l = it->second;
    l.threshold = threshold->get<double>();
    l.state = s;
    l.has_value = has_value;
    l.value = has_value ? value->get<double>() : 0;
    l.time = time != a.end() ? time->get<double>() : 0;
    return true;
}

void AlarmBoard::clear()
{
    limits_.clear();
    known_ = false;
}

nlohmann::json AlarmBoard::payload() const
{
    nlohmann::json raised = nlohmann::json::array();
    nlohmann::json limits = nlohmann::json::object();
    bool unknown = !known_;
    for (const auto& [name, l] : limits_) {
        nlohmann::json j = { { "angle", l.angle }, { "threshold", l.threshold }, { "state", l.state } };
        if (l.has_value) {
            j["value"] = round3(l.value);
            j["time"] = std::round(l.time * 1e6) / 1e6;
        }
        limits[name] = std::move(j);
        if (l.state == "raised")
            raised.push_back(name);
        unknown = unknown || l.state == "unknown";
    }
    const char* state = !raised.empty() ? "raised" : unknown ? "unknown" : "clear";
    return { { "state", state }, { "raised", std::move(raised) }, { "limits", std::move(limits) } };
}

} // namespace acceld::mqtt
