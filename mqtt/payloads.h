// SPDX-License-Identifier: MIT
// The bridge's topics and JSON payloads: tilt (the mean of the samples since the previous message),
// availability, status and the Home Assistant discovery configs. Pure functions, no I/O.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace acceld::mqtt {

struct Topics {
    explicit Topics(const std::string& prefix)
        : tilt(prefix + "/tilt")
        , availability(prefix + "/availability")
        , status(prefix + "/status")
        , alarm(prefix + "/alarm")
    {
    }
    std::string tilt;
    std::string availability;
    std::string status;
    std::string alarm;
};

inline constexpr const char* kOnline = "online";
inline constexpr const char* kOffline = "offline";

// The largest |g| a SAMPLE may carry per axis (the ADXL345 reads at most 16 g; beyond this a sample is
// not a reading, and summing it could overflow).
inline constexpr double kMaxG = 1000.0;

// Sums acceld SAMPLEs until the next message is due. The message carries the mean of g over the block,
// pitch and roll computed from that mean (the daemon's formulas), and the newest sample's seq and time.
// While a zero reference applies, SAMPLE's g is in the reference frame, so these angles are relative to
// it too: "reference" says so when every sample of the block had one.
class TiltAccumulator {
public:
    // Adds one SAMPLE object; false (and nothing added) when it lacks g, seq, time or mono, or one of
    // them (or "calibrated" or "reference") is of the wrong type or not a finite number in range.
    bool add(const nlohmann::json& sample);
    size_t count() const { return n_; }
    double newest_mono() const { return mono_; }
    // The payload of the samples so far, and a fresh block. Needs count() > 0.
    nlohmann::json take();

private:
    std::array<double, 3> sum_ {};
    size_t n_ = 0;
    bool all_calibrated_ = true;
    bool all_referenced_ = true;
    uint64_t seq_ = 0;
    double time_ = 0;
    double mono_ = 0;
};

// Decides when a tilt message is due, on the samples' own clock (their "mono"), not a timer that drifts
// against it: every 1/rate seconds, phase kept; after a pause the schedule starts again from the sample.
// Above the daemon's rate every sample is a message.
class RateGate {
public:
    explicit RateGate(double rate_hz)
        : period_(1.0 / rate_hz)
        , slack_(std::min(period_ / 4, 0.002))
    {
    }
    bool due(double sample_mono) const { return !started_ || sample_mono >= next_ - slack_; }
    void sent(double sample_mono)
    {
        next_ = started_ && sample_mono < next_ + period_ ? next_ + period_ : sample_mono + period_;
        started_ = true;
    }
    void reset() { started_ = false; }

private:
    double period_;
    double slack_;
    double next_ = 0;
    bool started_ = false;
};

// The text of a payload as published: nlohmann's dump(), except that a number is written as the
// shortest decimal that reads back as it (std::to_chars): dump() prints 0.41749 as 0.41749000000000003
// (Grisu2 is not always shortest), so the 5 decimals a value was rounded to would not show. Strings
// that are not UTF-8 are replaced, not thrown about.
std::string json_text(const nlohmann::json& j);

// pitch = atan2(-x, sqrt(y^2 + z^2)), roll = atan2(y, z), in degrees (docs/PROTOCOL.md).
double pitch_deg(const std::array<double, 3>& g);
double roll_deg(const std::array<double, 3>& g);
// The z axis's angle from vertical, atan2(sqrt(x^2 + y^2), z), in degrees (SAMPLE's "inclination").
double inclination_deg(const std::array<double, 3>& g);

struct DiscoveryConfig {
    std::string topic;
    nlohmann::json payload;
};

struct DeviceInfo {
    std::string client_id;
    std::string prefix;
    std::string discovery_prefix = "homeassistant";
    std::string sw_version;
};

// The client id as Home Assistant's discovery topics allow a node id: [a-zA-Z0-9_-], others become _,
// and then a hash of the client id follows ("pi.7" -> "pi_7_<8 hex>"), so that two client ids never
// share a node id by accident.
std::string discovery_node_id(const std::string& client_id);

// Home Assistant MQTT discovery: sensors pitch, roll, inclination, |g|, and binary_sensors "calibrated"
// and "tilt_alarm" (on while a tilt limit is raised, from <prefix>/alarm), all on one device, retained under
// <discovery_prefix>/<component>/<node id>/<object>/config.
std::vector<DiscoveryConfig> discovery_configs(const DeviceInfo& device);

} // namespace acceld::mqtt
