// SPDX-License-Identifier: MIT
// Fuzzes the configuration parser (daemon/config.h parse_config) with the text of an acceld.toml.
// Properties: nothing escapes as an exception, every error names the file, and an accepted
// configuration holds only values inside the documented ranges, with a mount matrix that parses back
// to the one stored.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "daemon/config.h"
#include "fuzz/fuzz_check.h"

namespace {

constexpr std::string_view kOrigin = "fuzz.toml";

// toml++ 3.3.0 (Debian 12) reaches __builtin_unreachable() in is_non_ascii_horizontal_whitespace() for
// many non-ASCII characters (upstream issues #190 and #295). Setting ACCELD_FUZZ_CONFIG_ASCII_ONLY=1
// skips non-ASCII inputs so that a long run can explore the rest; tools/fuzz.sh never sets it.
const bool kAsciiOnly = [] {
    const char* v = std::getenv("ACCELD_FUZZ_CONFIG_ASCII_ONLY");
    return v != nullptr && std::string_view(v) == "1";
}();

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    if (kAsciiOnly && std::any_of(text.begin(), text.end(), [](char c) { return (c & 0x80) != 0; }))
        return 0;
    const auto parsed = acceld::daemon::parse_config(text, kOrigin);
    if (!parsed) {
        const std::string& message = parsed.error().message();
        FUZZ_CHECK(message.starts_with(kOrigin), message);
        FUZZ_CHECK(message.size() > kOrigin.size(), message);
        FUZZ_CHECK(parsed.error().code() == EINVAL, message);
        return 0;
    }
    const acceld::daemon::Config& c = *parsed;

    FUZZ_CHECK(!c.sensor.bus.empty(), text);
    FUZZ_CHECK(c.sensor.address >= 0x03 && c.sensor.address <= 0x77, text);
    FUZZ_CHECK(
        c.sensor.range_g == 2 || c.sensor.range_g == 4 || c.sensor.range_g == 8 || c.sensor.range_g == 16,
        text);
    FUZZ_CHECK(c.sensor.rate_hz >= 1 && c.sensor.rate_hz <= 3200, text);
    FUZZ_CHECK(c.sensor.ring_capacity >= 64 && c.sensor.ring_capacity <= (size_t { 1 } << 22), text);
    FUZZ_CHECK(c.sensor.gravity > 9.7 && c.sensor.gravity < 9.9, text);
    const auto mount = acceld::daemon::parse_mount_matrix(c.sensor.mount_matrix);
    FUZZ_CHECK(mount.ok(), c.sensor.mount_matrix);
    FUZZ_CHECK(*mount == c.sensor.mount, c.sensor.mount_matrix);

    FUZZ_CHECK(c.interrupt.chip.empty() == c.interrupt.line.empty(), text);
    FUZZ_CHECK(c.interrupt.pin == 1 || c.interrupt.pin == 2, text);

    FUZZ_CHECK(!c.socket.path.empty() && c.socket.path.front() == '/' && c.socket.path.size() < 108, text);
    FUZZ_CHECK(c.socket.mode <= 0777, text);
    FUZZ_CHECK(c.socket.max_clients >= 1 && c.socket.max_clients <= 4096, text);
    FUZZ_CHECK(c.socket.max_line_bytes >= 256 && c.socket.max_line_bytes <= (size_t { 1 } << 20), text);
    FUZZ_CHECK(
        c.socket.client_queue_bytes >= 4096 && c.socket.client_queue_bytes <= (size_t { 64 } << 20), text);

    FUZZ_CHECK(!c.state_dir.empty() && c.state_dir.front() == '/', text);
    FUZZ_CHECK(acceld::daemon::parse_log_level(acceld::daemon::log_level_name(c.log_level)).ok(), text);

    const auto& cal = c.calibration;
    FUZZ_CHECK(cal.poses >= 6 && cal.poses <= 26, text);
    FUZZ_CHECK(cal.capture_s >= 0.2 && cal.capture_s <= 60, text);
    FUZZ_CHECK(cal.still_window_s >= 0.1 && cal.still_window_s <= 10, text);
    FUZZ_CHECK(cal.still_threshold_g > 0, text);
    FUZZ_CHECK(cal.min_separation_deg > 0 && cal.min_separation_deg < 90, text);
    FUZZ_CHECK(cal.pose_tolerance_deg > 0 && cal.pose_tolerance_deg <= 90, text);
    FUZZ_CHECK(cal.free_duration_s > 0, text);
    FUZZ_CHECK(!cal.method.empty(), text);

    FUZZ_CHECK(c.simulation.move_s > 0 && c.simulation.move_s <= 30, text);
    return 0;
}
