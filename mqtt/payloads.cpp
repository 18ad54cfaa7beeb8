// SPDX-License-Identifier: MIT
// See payloads.h.
#include "mqtt/payloads.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace acceld::mqtt {
namespace {

// v to `decimals` decimals as the double nearest that decimal, so that it prints as one ("0.99944",
// not "0.9994400000000001": round(v / 1e-5) * 1e-5 is not that double); -0 becomes 0.
double round_decimals(double v, int decimals)
{
    const double p = std::pow(10.0, decimals);
    return std::round(v * p) / p + 0.0;
}

bool finite_number(const nlohmann::json& j, double limit)
{
    return j.is_number() && std::isfinite(j.get<double>()) && std::abs(j.get<double>()) <= limit;
}

// [a-z0-9_] for an entity id: others become _, runs of _ one, none at the ends (Home Assistant's rule).
std::string slug(const std::string& s)
{
    std::string out;
    for (char c : s) {
        const char l = (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
        const bool ok = (l >= 'a' && l <= 'z') || (l >= '0' && l <= '9');
        if (ok)
            out += l;
        else if (!out.empty() && out.back() != '_')
            out += '_';
    }
    while (!out.empty() && out.back() == '_')
        out.pop_back();
    return out;
}

uint32_t fnv1a(const std::string& s)
{
    uint32_t h = 2166136261u;
    for (char c : s) {
        h ^= static_cast<uint8_t>(c);
        h *= 16777619u;
    }
    return h;
}

} // namespace

std::string json_text(const nlohmann::json& j)
{
    switch (j.type()) {
    case nlohmann::json::value_t::object: {
        std::string out = "{";
        for (auto it = j.begin(); it != j.end(); ++it) {
            if (out.size() > 1)
                out += ',';
            out += nlohmann::json(it.key()).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
            out += ':';
            out += json_text(it.value());
        }
        return out + "}";
    }
    case nlohmann::json::value_t::array: {
        std::string out = "[";
        for (const auto& v : j) {
            if (out.size() > 1)
                out += ',';
            out += json_text(v);
        }
        return out + "]";
    }
    case nlohmann::json::value_t::number_float: {
        const double v = j.get<double>() + 0.0; // no "-0"
        if (!std::isfinite(v))
            return "null";
        char buf[400];
        // Fixed notation for the sizes a payload holds (no exponent for 0.00001), general beyond.
        const auto r = std::abs(v) < 1e15 ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed)
                                          : std::to_chars(buf, buf + sizeof buf, v);
        std::string out(buf, r.ptr);
        // A whole number stays a float to a reader that cares ("1.0", as dump() writes it).
        if (out.find_first_of(".e") == std::string::npos)
            out += ".0";
        return out;
    }
    default:
        return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
}

double pitch_deg(const std::array<double, 3>& g)
{
    return std::atan2(-g[0], std::sqrt(g[1] * g[1] + g[2] * g[2])) * 180.0 / std::numbers::pi;
}

double roll_deg(const std::array<double, 3>& g)
{
    return std::atan2(g[1], g[2]) * 180.0 / std::numbers::pi;
}

double inclination_deg(const std::array<double, 3>& g)
{
    return std::atan2(std::hypot(g[0], g[1]), g[2]) * 180.0 / std::numbers::pi;
}

bool TiltAccumulator::add(const nlohmann::json& s)
{
    if (!s.is_object() || !s.contains("g") || !s.contains("seq") || !s.contains("time")
        || !s.contains("mono"))
        return false;
    const nlohmann::json& g = s["g"];
    const nlohmann::json& seq = s["seq"];
    const nlohmann::json& time = s["time"];
    const nlohmann::json& mono = s["mono"];
    // Every field checked for its type before it is read: value() and get() throw on a mismatch.
    if (!g.is_array() || g.size() != 3 || !seq.is_number_unsigned() || !finite_number(time, 1e12)
        || !finite_number(mono, 1e12))
        return false;
    const auto cal = s.find("calibrated");
    if (cal != s.end() && !cal->is_boolean())
        return false;
    const auto ref = s.find("reference");
    if (ref != s.end() && !ref->is_boolean())
        return false;
    std::array<double, 3> v {};
    for (size_t i = 0; i < 3; ++i) {
        if (!finite_number(g[i], kMaxG))
            return false;
        v[i] = g[i].get<double>();
    }
    for (size_t i = 0; i < 3; ++i)
        sum_[i] += v[i];
    ++n_;
    all_calibrated_ = all_calibrated_ && cal != s.end() && cal->get<bool>();
    all_referenced_ = all_referenced_ && ref != s.end() && ref->get<bool>();
    seq_ = seq.get<uint64_t>();
    time_ = time.get<double>();
    mono_ = mono.get<double>();
    return true;
}

nlohmann::json TiltAccumulator::take()
{
    std::array<double, 3> g {};
    for (size_t i = 0; i < 3; ++i)
        g[i] = n_ > 0 ? sum_[i] / static_cast<double>(n_) : 0.0;
    const double norm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    // Rounded to well below the sensor's noise (3.9 mg/LSB), so that payloads stay short.
    nlohmann::json j = {
        { "pitch", round_decimals(pitch_deg(g), 3) },
        { "roll", round_decimals(roll_deg(g), 3) },
        { "inclination", round_decimals(inclination_deg(g), 3) },
        { "g", { round_decimals(g[0], 5), round_decimals(g[1], 5), round_decimals(g[2], 5) } },
        { "g_norm", round_decimals(norm, 5) },
        { "calibrated", n_ > 0 && all_calibrated_ },
        { "reference", n_ > 0 && all_referenced_ },
        { "seq", seq_ },
        { "time", round_decimals(time_, 6) },
        { "samples", n_ },
    };
    *this = TiltAccumulator();
    return j;
}

std::string discovery_node_id(const std::string& client_id)
{
    std::string id = client_id;
    bool changed = false;
    for (char& c : id) {
        const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'
            || c == '-';
        if (!ok) {
            c = '_';
            changed = true;
        }
    }
    if (!changed)
        return id;
    // pi.7 and pi_7 must not share a node id (and with it topics, unique_ids and a device): a node id
    // that had to be changed carries a hash of the client id it came from.
    char hash[16];
    std::snprintf(hash, sizeof hash, "_%08x", fnv1a(client_id));
    return id + hash;
}

std::vector<DiscoveryConfig> discovery_configs(const DeviceInfo& d)
{
    const Topics topics(d.prefix);
    const std::string node = discovery_node_id(d.client_id);
    const nlohmann::json device = {
        { "identifiers", { "acceld_" + node } },
        { "name", "acceld " + d.client_id },
        { "manufacturer", "acceld" },
        { "model", "ADXL345 tilt sensor" },
        { "sw_version", d.sw_version },
    };
    const nlohmann::json origin = { { "name", "acceld-mqtt" }, { "sw_version", d.sw_version } };
    // default_entity_id (Home Assistant 2025.10; object_id, which it replaces, stops working in 2026.4)
    // is a whole entity id: the component, a dot and a slug.
    auto base = [&](const std::string& component, const std::string& object, const std::string& name) {
        return nlohmann::json {
            { "name", name },
            { "unique_id", "acceld_" + node + "_" + object },
            { "default_entity_id", component + "." + slug("acceld_" + node + "_" + object) },
            { "state_topic", topics.tilt },
            { "availability_topic", topics.availability },
            { "payload_available", kOnline },
            { "payload_not_available", kOffline },
            { "device", device },
            { "origin", origin },
        };
    };
    std::vector<DiscoveryConfig> out;
    auto sensor = [&](const std::string& object, const std::string& name, const std::string& field,
                      const std::string& unit, const std::string& icon) {
        nlohmann::json p = base("sensor", object, name);
        p["value_template"] = "{{ value_json." + field + " }}";
        p["unit_of_measurement"] = unit;
        p["state_class"] = "measurement";
        p["suggested_display_precision"] = unit == "g" ? 3 : 2;
        p["icon"] = icon;
        out.push_back({ d.discovery_prefix + "/sensor/" + node + "/" + object + "/config", p });
    };
    sensor("pitch", "Pitch", "pitch", "°", "mdi:angle-acute");
    sensor("roll", "Roll", "roll", "°", "mdi:angle-acute");
    sensor("inclination", "Inclination", "inclination", "°", "mdi:angle-acute");
    sensor("g_norm", "|g|", "g_norm", "g", "mdi:arrow-collapse-down");
    nlohmann::json cal = base("binary_sensor", "calibrated", "Calibrated");
    cal["value_template"] = "{{ 'ON' if value_json.calibrated else 'OFF' }}";
    cal["payload_on"] = "ON";
    cal["payload_off"] = "OFF";
    cal["entity_category"] = "diagnostic";
    out.push_back({ d.discovery_prefix + "/binary_sensor/" + node + "/calibrated/config", cal });
    // On while any tilt limit of acceld's [alarm] is raised; the limits' states as attributes.
    nlohmann::json alarm = base("binary_sensor", "tilt_alarm", "Tilt alarm");
    alarm["state_topic"] = topics.alarm;
    alarm["value_template"] = "{{ 'ON' if value_json.state == 'raised' else 'OFF' }}";
    alarm["payload_on"] = "ON";
    alarm["payload_off"] = "OFF";
    alarm["device_class"] = "problem";
    alarm["json_attributes_topic"] = topics.alarm;
    out.push_back({ d.discovery_prefix + "/binary_sensor/" + node + "/tilt_alarm/config", alarm });
    return out;
}

} // namespace acceld::mqtt
