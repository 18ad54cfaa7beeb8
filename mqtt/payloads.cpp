// SPDX-License-Identifier: MIT
// See payloads.h.
#include "mqtt/payloads.h"

#include <cmath>
#include <numbers>

namespace acceld::mqtt {
namespace {

double round_to(double v, double step)
{
    return std::round(v / step) * step;
}

} // namespace

double pitch_deg(const std::array<double, 3>& g)
{
    return std::atan2(-g[0], std::sqrt(g[1] * g[1] + g[2] * g[2])) * 180.0 / std::numbers::pi;
}

double roll_deg(const std::array<double, 3>& g)
{
    return std::atan2(g[1], g[2]) * 180.0 / std::numbers::pi;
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
    if (!g.is_array() || g.size() != 3 || !seq.is_number_unsigned() || !time.is_number() || !mono.is_number())
        return false;
    std::array<double, 3> v {};
    for (size_t i = 0; i < 3; ++i) {
        if (!g[i].is_number())
            return false;
        v[i] = g[i].get<double>();
    }
    for (size_t i = 0; i < 3; ++i)
        sum_[i] += v[i];
    ++n_;
    all_calibrated_ = all_calibrated_ && s.value("calibrated", false);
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
        { "pitch", round_to(pitch_deg(g), 0.001) },
        { "roll", round_to(roll_deg(g), 0.001) },
        { "g", { round_to(g[0], 1e-5), round_to(g[1], 1e-5), round_to(g[2], 1e-5) } },
        { "g_norm", round_to(norm, 1e-5) },
        { "calibrated", n_ > 0 && all_calibrated_ },
        { "seq", seq_ },
        { "time", round_to(time_, 1e-6) },
        { "samples", n_ },
    };
    *this = TiltAccumulator();
    return j;
}

std::string discovery_node_id(const std::string& client_id)
{
    std::string id = client_id;
    for (char& c : id) {
        const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_'
            || c == '-';
        if (!ok)
            c = '_';
    }
    return id;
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
    auto base = [&](const std::string& object, const std::string& name) {
        return nlohmann::json {
            { "name", name },
            { "unique_id", "acceld_" + node + "_" + object },
            { "object_id", "acceld_" + node + "_" + object },
            { "state_topic", topics.tilt },
            { "availability_topic", topics.availability },
            { "payload_available", kOnline },
            { "payload_not_available", kOffline },
            { "device", device },
        };
    };
    std::vector<DiscoveryConfig> out;
    auto sensor = [&](const std::string& object, const std::string& name, const std::string& field,
                      const std::string& unit, const std::string& icon) {
        nlohmann::json p = base(object, name);
        p["value_template"] = "{{ value_json." + field + " }}";
        p["unit_of_measurement"] = unit;
        p["state_class"] = "measurement";
        p["suggested_display_precision"] = unit == "g" ? 3 : 2;
        p["icon"] = icon;
        out.push_back({ d.discovery_prefix + "/sensor/" + node + "/" + object + "/config", p });
    };
    sensor("pitch", "Pitch", "pitch", "°", "mdi:angle-acute");
    sensor("roll", "Roll", "roll", "°", "mdi:angle-acute");
    sensor("g_norm", "|g|", "g_norm", "g", "mdi:arrow-collapse-down");
    nlohmann::json cal = base("calibrated", "Calibrated");
    cal["value_template"] = "{{ 'ON' if value_json.calibrated else 'OFF' }}";
    cal["payload_on"] = "ON";
    cal["payload_off"] = "OFF";
    cal["entity_category"] = "diagnostic";
    out.push_back({ d.discovery_prefix + "/binary_sensor/" + node + "/calibrated/config", cal });
    return out;
}

} // namespace acceld::mqtt
