// SPDX-License-Identifier: MIT
// accelctl's words for the tilt alarms: an ALARM object as one line (`accelctl watch --alarms`) and the
// STATUS "alarms" section (`accelctl status`).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace acceld::cli {

// "2026-01-02 12:03:04  pitch_max raised: pitch +5.12° beyond +5.00°" for a change; the state without
// a change ("pitch_max: clear (pitch +0.20°, limit +5.00°)") for the states told on subscribing.
std::string alarm_text(const nlohmann::json& alarm);

// The lines `accelctl status` prints for STATUS "alarms" (none when the daemon has no such section).
std::vector<std::string> alarm_status_lines(const nlohmann::json& status);

} // namespace acceld::cli
