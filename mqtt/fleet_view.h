// SPDX-License-Identifier: MIT
// The fleet view behind `accelctl fleet`: every board under a topic pattern, from its retained
// availability and status and its latest tilt message. Pure: the caller feeds messages and the time.
// Any client of the broker may publish on these topics: a message that is not what a bridge sends is
// skipped (the board keeps what it showed) and counted, never taken in part or thrown about.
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
    // The largest payload taken: a bridge's status is under 2 KB.
    static constexpr size_t kMaxPayloadBytes = 64 * 1024;
    // Columns of a board id in the table (the JSON has it whole).
    static constexpr size_t kIdColumns = 40;

    // Takes one message; false when the topic is not a board's, or when the message is skipped.
    bool update(const std::string& topic, const std::string& payload, double now);

    // Messages on a board's topics that were skipped, and why the last one was ("" when none was).
    uint64_t skipped() const { return skipped_; }
    const std::string& last_skipped() const { return last_skipped_; }
    // "skipped 3 messages; the last: "acceld/x/tilt": pitch is "x", not a number from -90 to 90", or "".
    std::string skipped_summary() const;

    std::vector<BoardRow> rows() const;
    // A table for the terminal: id, online, pitch, roll, |g|, calibrated, age of the last tilt; ids cut
    // to kIdColumns with control characters shown as '?'; the skipped summary under it.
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
    // Why the message would be skipped, or "" when `b` took it.
    std::string take(BoardRow& b, const std::string& leaf, const std::string& payload, double now) const;

    std::string pattern_;
    size_t fixed_; // characters of the pattern's leading levels without wildcards, with their '/'
    std::map<std::string, BoardRow> boards_;
    uint64_t skipped_ = 0;
    std::string last_skipped_;
};

} // namespace acceld::mqtt
