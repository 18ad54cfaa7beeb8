// SPDX-License-Identifier: MIT
// The fleet view behind `accelctl fleet`: every board under a topic pattern, from its retained
// availability and status and its latest tilt message. Pure: the caller feeds messages and the time.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/status.h"

namespace acceld::mqtt {

struct BoardRow {
    std::string id; // the board's prefix, less the pattern's fixed leading levels
    std::string prefix;
    std::string availability = "unknown";
    bool has_tilt = false;
    double pitch = 0, roll = 0, g_norm = 0;
    bool calibrated = false;
    uint64_t seq = 0;
    double sample_time = 0; // the tilt's "time" (Unix s)
    double received = -1; // when the last tilt arrived (the caller's clock, s)
    nlohmann::json status = nlohmann::json::object();
};

class FleetView {
public:
    // `pattern` matches the boards' prefixes: "acceld/+" (the default prefix on every host). MQTT's + may
    // stand for any level; # is refused (a board's topics end in /tilt, /availability, /status).
    static Result<FleetView> create(const std::string& pattern);

    std::vector<std::string> subscriptions() const;
    // Takes one message; false when the topic is not a board's.
    bool update(const std::string& topic, const std::string& payload, double now);

    std::vector<BoardRow> rows() const;
    // A table for the terminal: id, online, pitch, roll, |g|, calibrated, age of the last tilt.
    std::string table(double now) const;
    // [{"id":...,"prefix":...,"online":true,"pitch":...,"roll":...,"g_norm":...,"calibrated":...,
    //   "seq":...,"time":...,"age_s":...,"status":{...}}, ...]
    nlohmann::json to_json(double now) const;

private:
    explicit FleetView(std::string pattern, size_t fixed_levels_chars)
        : pattern_(std::move(pattern))
        , fixed_(fixed_levels_chars)
    {
    }
    bool matches(const std::string& prefix) const;

    std::string pattern_;
    size_t fixed_; // characters of the pattern's leading levels without wildcards, with their '/'
    std::map<std::string, BoardRow> boards_;
};

} // namespace acceld::mqtt
