// SPDX-License-Identifier: MIT
// Reads acceld.toml with toml++, turning every problem into an Error that names the key and the line.
#include "daemon/config.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <utility>
#include <vector>

#include <Eigen/LU>
#include <toml++/toml.h>

#include "calib/calibrator.h"
#include "common/regular_file.h"

namespace acceld::daemon {
namespace {

// A key or message from the file, short enough for an error line: a line may be megabytes long.
std::string cut(std::string_view text, size_t max_chars = 60)
{
    if (text.size() <= max_chars)
        return std::string(text);
    return std::string(text.substr(0, max_chars)) + "... (" + std::to_string(text.size()) + " bytes)";
}

std::string at(std::string_view origin, const toml::source_region& where)
{
    std::string s(origin);
    if (where.begin.line != 0)
        s += ":" + std::to_string(where.begin.line);
    return s;
}

// Reads one [table], remembering which keys were consumed so that the rest can be named as unknown.
class TableReader {
public:
    TableReader(const toml::table* table, std::string prefix, std::string_view origin)
        : table_(table)
        , prefix_(std::move(prefix))
        , origin_(origin)
    {
    }

    template <typename T> Status read(const char* key, T& out) { return read_checked(key, out); }

    template <typename T, typename Check> Status read(const char* key, T& out, Check check)
    {
        T value = out;
        if (auto s = read_checked(key, value); !s)
            return s;
        if (!found_)
            return {};
        if (std::string problem = check(value); !problem.empty())
            return Error(EINVAL, at(origin_, where_) + ": " + prefix_ + key + ": " + problem);
        out = value;
        return {};
    }

    Status finish() const
    {
        if (table_ == nullptr)
            return {};
        for (const auto& [k, v] : *table_) {
            if (!used_.count(std::string(k.str()))) {
                return Error(
                    EINVAL, at(origin_, k.source()) + ": " + prefix_ + cut(k.str()) + ": unknown key");
            }
        }
        return {};
    }

private:
    template <typename T> Status read_checked(const char* key, T& out)
    {
        found_ = false;
        if (table_ == nullptr)
            return {};
        used_.insert(key);
        const toml::node* node = table_->get(key);
        if (node == nullptr)
            return {};
        found_ = true;
        where_ = node->source();
        const std::string name = prefix_ + key;
        if constexpr (std::is_same_v<T, bool>) {
            if (auto v = node->value_exact<bool>()) {
                out = *v;
                return {};
            }
            return type_error(name, "true or false");
        } else if constexpr (std::is_same_v<T, std::string>) {
            if (auto v = node->value_exact<std::string>()) {
                out = *v;
                return {};
            }
            return type_error(name, "a string");
        } else if constexpr (std::is_floating_point_v<T>) {
            if (auto v = node->value<double>(); v && (node->is_floating_point() || node->is_integer())) {
                if (!std::isfinite(*v))
                    return Error(EINVAL, at(origin_, where_) + ": " + name + ": must be a finite number");
                out = static_cast<T>(*v);
                return {};
            }
            return type_error(name, "a number");
        } else {
            if (auto v = node->value_exact<int64_t>()) {
                if (!std::in_range<T>(*v)) {
                    return Error(EINVAL, at(origin_, where_) + ": " + name + ": out of range");
                }
                out = static_cast<T>(*v);
                return {};
            }
            return type_error(name, "an integer");
        }
    }

    Status type_error(const std::string& name, const char* wanted) const
    {
        return Error(EINVAL, at(origin_, where_) + ": " + name + ": expected " + wanted);
    }

    const toml::table* table_;
    std::string prefix_;
    std::string_view origin_;
    std::set<std::string> used_;
    bool found_ = false;
    toml::source_region where_ {};
};

std::string fmt_deg(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

std::string positive(double v)
{
    return v > 0 ? "" : "must be greater than 0 (got " + std::to_string(v) + ")";
}

// [alarm]: each limit is optional; a limit must leave room to clear inside the angle's range.
Result<AlarmConfig> parse_alarm(TableReader t, std::string_view origin)
{
    using calib::LimitBound;
    using calib::TiltAngle;
    AlarmConfig c;
    Status s;
    if (!(s = t.read("hysteresis_deg", c.hysteresis_deg,
              [](double v) { return v >= 0 && v <= 10 ? "" : "must be between 0 and 10 degrees"; })))
        return s.error();
    auto seconds = [](double v) { return v >= 0 && v <= 3600 ? "" : "must be between 0 and 3600 s"; };
    if (!(s = t.read("hold_s", c.hold_s, seconds)))
        return s.error();
    c.clear_hold_s = c.hold_s;
    if (!(s = t.read("clear_hold_s", c.clear_hold_s, seconds)))
        return s.error();
    struct Key {
        const char* name;
        TiltAngle angle;
        LimitBound bound;
        double lo, hi; // the angle's range, open at both ends
    };
    static constexpr Key kKeys[] = {
        { "pitch_min", TiltAngle::kPitch, LimitBound::kMin, -90, 90 },
        { "pitch_max", TiltAngle::kPitch, LimitBound::kMax, -90, 90 },
        { "roll_min", TiltAngle::kRoll, LimitBound::kMin, -180, 180 },
        { "roll_max", TiltAngle::kRoll, LimitBound::kMax, -180, 180 },
        { "inclination_max", TiltAngle::kInclination, LimitBound::kMax, 0, 180 },
    };
    const double h = c.hysteresis_deg;
    for (const Key& k : kKeys) {
        double v = std::numeric_limits<double>::quiet_NaN();
        if (!(s = t.read(k.name, v, [&](double x) {
                if (!(x > k.lo && x < k.hi))
                    return "must be between " + fmt_deg(k.lo) + " and " + fmt_deg(k.hi) + " degrees";
                // A raised limit clears at x -+ h: that must be an angle the device can reach.
                const double clear_at = k.bound == LimitBound::kMax ? x - h : x + h;
                if (!(clear_at > k.lo && clear_at < k.hi))
                    return std::string("leaves no room to clear: it clears at ") + fmt_deg(clear_at)
                        + " degrees (alarm.hysteresis_deg "
                        + (k.bound == LimitBound::kMax ? "below" : "above") + " it), outside " + fmt_deg(k.lo)
                        + ".." + fmt_deg(k.hi);
                return std::string();
            })))
            return s.error();
        if (!std::isnan(v))
            c.limits.push_back(calib::TiltLimit { k.angle, k.bound, v });
    }
    if (auto st = t.finish(); !st)
        return st.error();
    for (size_t i = 1; i < c.limits.size(); ++i) {
        const calib::TiltLimit& lo = c.limits[i - 1];
        const calib::TiltLimit& hi = c.limits[i];
        if (lo.angle == hi.angle && lo.bound == LimitBound::kMin && !(lo.threshold_deg < hi.threshold_deg))
            return Error(EINVAL,
                std::string(origin) + ": alarm." + calib::limit_name(lo) + " must be below alarm."
                    + calib::limit_name(hi));
    }
    return c;
}

} // namespace

Result<LogLevel> parse_log_level(std::string_view name)
{
    if (name == "error")
        return LogLevel::kError;
    if (name == "warning")
        return LogLevel::kWarning;
    if (name == "notice")
        return LogLevel::kNotice;
    if (name == "info")
        return LogLevel::kInfo;
    if (name == "debug")
        return LogLevel::kDebug;
    return Error(
        EINVAL, "unknown log level " + quoted_excerpt(name) + " (error, warning, notice, info, debug)");
}

std::string_view sensor_backend_name(SensorBackendKind kind)
{
    return kind == SensorBackendKind::kIio ? "iio" : "i2c-dev";
}

Result<SensorBackendKind> parse_sensor_backend(std::string_view name)
{
    if (name == "i2c-dev")
        return SensorBackendKind::kI2cDev;
    if (name == "iio")
        return SensorBackendKind::kIio;
    return Error(EINVAL, quoted_excerpt(name) + " is not a backend (i2c-dev, iio)");
}

std::string_view log_level_name(LogLevel level)
{
    switch (level) {
    case LogLevel::kError:
        return "error";
    case LogLevel::kWarning:
        return "warning";
    case LogLevel::kNotice:
        return "notice";
    case LogLevel::kInfo:
        return "info";
    case LogLevel::kDebug:
        return "debug";
    }
    return "info";
}

Result<Eigen::Matrix3d> parse_mount_matrix(std::string_view text)
{
    std::vector<std::string_view> rows;
    size_t start = 0;
    for (;;) {
        const size_t semi = text.find(';', start);
        rows.push_back(
            text.substr(start, semi == std::string_view::npos ? std::string_view::npos : semi - start));
        if (semi == std::string_view::npos)
            break;
        start = semi + 1;
    }
    if (rows.size() != 3)
        return Error(EINVAL, "expected 3 rows separated by ';', got " + std::to_string(rows.size()));
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) {
        std::string_view row = rows[static_cast<size_t>(r)];
        int c = 0;
        size_t pos = 0;
        while (pos <= row.size()) {
            const size_t comma = row.find(',', pos);
            std::string_view cell
                = row.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos);
            while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t'))
                cell.remove_prefix(1);
            while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t'))
                cell.remove_suffix(1);
            if (c >= 3)
                return Error(EINVAL, "row " + std::to_string(r + 1) + " has more than 3 numbers");
            if (!cell.empty() && cell.front() == '+')
                cell.remove_prefix(1);
            double v = 0;
            const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
            if (cell.empty() || ec != std::errc() || end != cell.data() + cell.size() || !std::isfinite(v)) {
                return Error(EINVAL,
                    "row " + std::to_string(r + 1) + ", column " + std::to_string(c + 1) + ": "
                        + quoted_excerpt(cell) + " is not a number");
            }
            m(r, c++) = v;
            if (comma == std::string_view::npos)
                break;
            pos = comma + 1;
        }
        if (c != 3)
            return Error(EINVAL,
                "row " + std::to_string(r + 1) + " has " + std::to_string(c) + " numbers, expected 3");
    }
    // A repeated row (the same sensor axis feeding two outputs) is the common mistake: name it.
    for (int r = 1; r < 3; ++r) {
        for (int q = 0; q < r; ++q) {
            const double cosine = m.row(r).dot(m.row(q)) / (m.row(r).norm() * m.row(q).norm() + 1e-300);
            if (std::abs(std::abs(cosine) - 1.0) < 1e-6) {
                return Error(EINVAL,
                    "row " + std::to_string(r + 1) + " repeats row " + std::to_string(q + 1)
                        + " (each sensor axis must be used exactly once)");
            }
        }
    }
    bool signed_permutation = true;
    for (int r = 0; r < 3; ++r) {
        int nonzero = 0;
        for (int c = 0; c < 3; ++c) {
            const double v = m(r, c);
            if (v == 1.0 || v == -1.0)
                ++nonzero;
            else if (v != 0.0)
                signed_permutation = false;
        }
        if (nonzero != 1)
            signed_permutation = false;
    }
    for (int c = 0; c < 3 && signed_permutation; ++c) {
        if (m.col(c).cwiseAbs().sum() != 1.0)
            signed_permutation = false;
    }
    if (signed_permutation)
        return m;
    const double orthonormality = (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (orthonormality > 1e-4) {
        return Error(EINVAL,
            "neither a signed permutation nor a rotation (rows are not orthonormal: M*M^T differs from I by "
                + std::to_string(orthonormality) + ")");
    }
    if (m.determinant() < 0)
        return Error(EINVAL, "a reflection (determinant -1), not a rotation");
    return m;
}

Result<Config> parse_config(std::string_view text, std::string_view origin)
{
    // toml++ 3.3.0 (Debian 12) reaches undefined behaviour on some non-ASCII bytes outside strings
    // (found by fuzzing; fixed upstream later), so the file is held to ASCII before it is parsed.
    for (size_t i = 0, line = 1; i < text.size(); ++i) {
        if (text[i] == '\n')
            ++line;
        else if (static_cast<unsigned char>(text[i]) >= 0x80)
            return Error(EINVAL,
                std::string(origin) + ":" + std::to_string(line)
                    + ": non-ASCII character (the file must be ASCII)");
    }
    toml::table root;
    try {
        root = toml::parse(text, origin);
    } catch (const toml::parse_error& e) {
        return Error(EINVAL, at(origin, e.source()) + ": " + cut(e.description(), 200));
    }

    Config cfg;
    static const std::set<std::string> kTables
        = { "sensor", "interrupt", "socket", "daemon", "calibration", "simulation", "level", "alarm" };
    for (const auto& [k, v] : root) {
        if (!kTables.count(std::string(k.str())))
            return Error(EINVAL, at(origin, k.source()) + ": " + cut(k.str()) + ": unknown key");
        if (!v.is_table())
            return Error(EINVAL, at(origin, k.source()) + ": " + cut(k.str()) + ": expected a table");
    }
    auto reader = [&](const char* name) {
        return TableReader(root[name].as_table(), std::string(name) + ".", origin);
    };

    Status s;
    {
        TableReader t = reader("sensor");
        auto& c = cfg.sensor;
        int64_t address = c.address;
        int64_t ring = static_cast<int64_t>(c.ring_capacity);
        std::string backend(sensor_backend_name(c.backend));
        if (!(s = t.read("backend", backend, [&](const std::string& v) {
                auto b = parse_sensor_backend(v);
                if (!b)
                    return b.error().message();
                c.backend = *b;
                return std::string();
            })))
            return s.error();
        if (!(s = t.read("iio_device", c.iio_device, [](const std::string& v) {
                return v.empty() ? "must not be empty (an IIO name such as \"adxl345\", \"iio:deviceN\" or a "
                                   "sysfs directory)"
                                 : "";
            })))
            return s.error();
        if (!(s = t.read(
                  "bus", c.bus, [](const std::string& v) { return v.empty() ? "must not be empty" : ""; })))
            return s.error();
        if (!(s = t.read("address", address, [](int64_t v) {
                return v >= 0x03 && v <= 0x77 ? "" : "must be a 7-bit I2C address in 0x03..0x77";
            })))
            return s.error();
        if (!(s = t.read("range_g", c.range_g, [](int v) {
                return v == 2 || v == 4 || v == 8 || v == 16 ? "" : "must be 2, 4, 8 or 16";
            })))
            return s.error();
        if (!(s = t.read("full_resolution", c.full_resolution)))
            return s.error();
        if (!(s = t.read("rate_hz", c.rate_hz,
                  [](double v) { return v >= 1.0 && v <= 3200.0 ? "" : "must be between 1 and 3200 Hz"; })))
            return s.error();
        if (!(s = t.read("ring_capacity", ring, [](int64_t v) {
                return v >= 64 && v <= (1 << 22) ? "" : "must be between 64 and 4194304 samples";
            })))
            return s.error();
        if (!(s = t.read("mount_matrix", c.mount_matrix, [&](const std::string& v) {
                auto m = parse_mount_matrix(v);
                if (!m)
                    return m.error().message();
                cfg.sensor.mount = *m;
                return std::string();
            })))
            return s.error();
        if (!(s = t.read("gravity", c.gravity, [](double v) {
                return v > 9.7 && v < 9.9 ? "" : "must be the local gravity in m/s^2 (9.7..9.9)";
            })))
            return s.error();
        if (!(s = t.read("realtime_priority", c.realtime_priority, [](int v) {
                return v >= 0 && v <= 99
                    ? ""
                    : "must be a SCHED_FIFO priority in 1..99, or 0 for normal scheduling";
            })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
        c.address = static_cast<uint8_t>(address);
        c.ring_capacity = static_cast<size_t>(ring);
        if (c.backend == SensorBackendKind::kIio && c.iio_device.empty())
            return Error(EINVAL,
                std::string(origin)
                    + ": sensor.backend = \"iio\" needs sensor.iio_device: the device's IIO name (such as "
                      "\"adxl345\"), \"iio:deviceN\" or its sysfs directory");
    }
    {
        TableReader t = reader("interrupt");
        auto& c = cfg.interrupt;
        if (!(s = t.read("chip", c.chip)) || !(s = t.read("line", c.line)))
            return s.error();
        if (!(s = t.read("pin", c.pin,
                  [](int v) { return v == 1 || v == 2 ? "" : "must be 1 (INT1) or 2 (INT2)"; })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
        if (c.chip.empty() != c.line.empty())
            return Error(
                EINVAL, std::string(origin) + ": interrupt.chip and interrupt.line must be set together");
    }
    {
        TableReader t = reader("socket");
        auto& c = cfg.socket;
        std::string mode = "0660";
        int64_t line = static_cast<int64_t>(c.max_line_bytes);
        int64_t queue = static_cast<int64_t>(c.client_queue_bytes);
        if (!(s = t.read("path", c.path, [](const std::string& v) {
                if (v.empty() || v.front() != '/')
                    return "must be an absolute path";
                return v.size() >= 108 ? "is longer than a Unix socket path may be (107)" : "";
            })))
            return s.error();
        if (!(s = t.read("group", c.group)) || !(s = t.read("admin_group", c.admin_group)))
            return s.error();
        if (!(s = t.read("mode", mode, [&](const std::string& v) {
                unsigned m = 0;
                const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), m, 8);
                if (v.empty() || ec != std::errc() || end != v.data() + v.size() || m > 0777)
                    return "must be an octal permission string such as \"0660\"";
                c.mode = m;
                return "";
            })))
            return s.error();
        if (!(s = t.read("max_clients", c.max_clients,
                  [](int v) { return v >= 1 && v <= 4096 ? "" : "must be between 1 and 4096"; })))
            return s.error();
        if (!(s = t.read("admin_reserve", c.admin_reserve, [&](int v) {
                return v >= 0 && v < c.max_clients ? "" : "must be between 0 and max_clients - 1";
            })))
            return s.error();
        if (!(s = t.read("idle_timeout_s", c.idle_timeout_s, [](double v) {
                return v == 0 || (v >= 1 && v <= 86400) ? "" : "must be 0 (never) or between 1 and 86400 s";
            })))
            return s.error();
        if (!(s = t.read("max_line_bytes", line, [](int64_t v) {
                return v >= 256 && v <= (1 << 20) ? "" : "must be between 256 and 1048576";
            })))
            return s.error();
        if (!(s = t.read("client_queue_bytes", queue, [](int64_t v) {
                return v >= 4096 && v <= (64 << 20) ? "" : "must be between 4096 and 67108864";
            })))
            return s.error();
        if (!(s = t.read("max_native_watchers", c.max_native_watchers,
                  [](int v) { return v >= 0 && v <= 64 ? "" : "must be between 0 and 64"; })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
        c.max_line_bytes = static_cast<size_t>(line);
        c.client_queue_bytes = static_cast<size_t>(queue);
    }
    {
        TableReader t = reader("daemon");
        std::string level(log_level_name(cfg.log_level));
        if (!(s = t.read("state_dir", cfg.state_dir, [](const std::string& v) {
                return !v.empty() && v.front() == '/' ? "" : "must be an absolute path";
            })))
            return s.error();
        if (!(s = t.read("log_level", level, [&](const std::string& v) {
                auto l = parse_log_level(v);
                if (!l)
                    return l.error().message();
                cfg.log_level = *l;
                return std::string();
            })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
    }
    {
        TableReader t = reader("calibration");
        auto& c = cfg.calibration;
        int64_t seed = static_cast<int64_t>(c.seed);
        if (!(s = t.read("method", c.method, [](const std::string& v) {
                return calib::parse_method(v)
                    ? std::string()
                    : quoted_excerpt(v) + " is not a method (auto, pso, pso12, six-position)";
            })))
            return s.error();
        // Every session of the configured method must be able to end in a fit.
        if (!(s = t.read("poses", c.poses, [&](int v) {
                if (v < 6 || v > 26)
                    return std::string("must be between 6 and 26");
                const size_t fewest = calib::minimum_poses(*calib::parse_method(c.method));
                if (static_cast<size_t>(v) < fewest)
                    return std::to_string(v) + " is fewer than method " + c.method + " fits from ("
                        + std::to_string(fewest) + "): raise it, or use method auto, which fits from "
                        + std::to_string(calib::minimum_poses(calib::Method::kAutomatic));
                return std::string();
            })))
            return s.error();
        if (!(s = t.read("capture_s", c.capture_s,
                  [](double v) { return v >= 0.2 && v <= 60 ? "" : "must be between 0.2 and 60 s"; })))
            return s.error();
        if (!(s = t.read("still_window_s", c.still_window_s,
                  [](double v) { return v >= 0.1 && v <= 10 ? "" : "must be between 0.1 and 10 s"; })))
            return s.error();
        if (!(s = t.read("health_window_s", c.health_window_s,
                  [](double v) { return v >= 5 && v <= 3600 ? "" : "must be between 5 and 3600 s"; })))
            return s.error();
        if (!(s = t.read("still_threshold_g", c.still_threshold_g, positive)))
            return s.error();
        if (!(s = t.read("min_separation_deg", c.min_separation_deg,
                  [](double v) { return v > 0 && v < 90 ? "" : "must be between 0 and 90 degrees"; })))
            return s.error();
        if (!(s = t.read("pose_tolerance_deg", c.pose_tolerance_deg,
                  [](double v) { return v > 0 && v <= 90 ? "" : "must be between 0 and 90 degrees"; })))
            return s.error();
        if (!(s = t.read("free_duration_s", c.free_duration_s, positive)))
            return s.error();
        if (!(s = t.read("seed", seed, [](int64_t v) { return v >= 0 ? "" : "must not be negative"; })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
        c.seed = static_cast<uint64_t>(seed);
    }
    {
        TableReader t = reader("simulation");
        auto& c = cfg.simulation;
        int64_t seed = static_cast<int64_t>(c.seed);
        if (!(s = t.read("seed", seed, [](int64_t v) { return v >= 0 ? "" : "must not be negative"; })))
            return s.error();
        if (!(s = t.read("move_s", c.move_s,
                  [](double v) { return v > 0 && v <= 30 ? "" : "must be between 0 and 30 s"; })))
            return s.error();
        const auto small_angle
            = [](double v) { return v >= -45 && v <= 45 ? "" : "must be between -45 and 45 degrees"; };
        if (!(s = t.read("mount_pitch_deg", c.mount_pitch_deg, small_angle))
            || !(s = t.read("mount_roll_deg", c.mount_roll_deg, small_angle))
            || !(s = t.read("surface_pitch_deg", c.surface_pitch_deg, small_angle))
            || !(s = t.read("surface_roll_deg", c.surface_roll_deg, small_angle)))
            return s.error();
        if (!(s = t.read("yaw_deg", c.yaw_deg, [](double v) {
                return v >= -360 && v <= 360 ? "" : "must be between -360 and 360 degrees";
            })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
        c.seed = static_cast<uint64_t>(seed);
    }
    {
        TableReader t = reader("level");
        auto& c = cfg.level;
        if (!(s = t.read("capture_s", c.capture_s,
                  [](double v) { return v >= 0.5 && v <= 600 ? "" : "must be between 0.5 and 600 s"; })))
            return s.error();
        if (!(s = t.read("max_surface_tilt_deg", c.max_surface_tilt_deg,
                  [](double v) { return v > 0 && v <= 45 ? "" : "must be between 0 and 45 degrees"; })))
            return s.error();
        if (!(s = t.finish()))
            return s.error();
    }
    if (auto a = parse_alarm(reader("alarm"), origin); !a)
        return a.error();
    else
        cfg.alarm = std::move(*a);
    return cfg;
}

int clients_within_descriptor_limit(int max_clients, uint64_t descriptor_limit)
{
    const uint64_t room
        = descriptor_limit > kDescriptorsBesideClients ? descriptor_limit - kDescriptorsBesideClients : 0;
    return static_cast<int>(std::clamp<uint64_t>(room, 1, static_cast<uint64_t>(std::max(max_clients, 1))));
}

Result<Config> load_config(const std::string& path)
{
    // Read without blocking and only from a regular file: a FIFO, a directory or /dev/zero is refused.
    // /dev/null is the usual "no settings file" (as for acceld-mqtt): the built-in defaults.
    if (path == "/dev/null")
        return parse_config("", path);
    auto text = read_regular_file(path, kMaxConfigBytes);
    if (!text)
        return text.error().with_context("configuration");
    return parse_config(*text, path);
}

} // namespace acceld::daemon
