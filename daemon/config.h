// SPDX-License-Identifier: MIT
// acceld's configuration: the TOML file (config/acceld.toml documents every key), validated into a
// struct with every default in one place, and the iio-style mount matrix.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "calib/tilt_alarm.h"
#include "common/status.h"

namespace acceld::daemon {

enum class LogLevel { kError = 3, kWarning = 4, kNotice = 5, kInfo = 6, kDebug = 7 };

// How the daemon reads the sensor: the ADXL345's registers through /dev/i2c-N, or any accelerometer the
// kernel drives, through its Industrial I/O device (docs/IIO.md).
enum class SensorBackendKind { kI2cDev, kIio };
std::string_view sensor_backend_name(SensorBackendKind kind); // "i2c-dev", "iio"
Result<SensorBackendKind> parse_sensor_backend(std::string_view name);

struct SensorConfig {
    SensorBackendKind backend = SensorBackendKind::kI2cDev;
    // backend "iio": the device by its IIO name ("adxl345"), "iio:deviceN", or its sysfs directory.
    std::string iio_device;
    std::string bus = "/dev/i2c-1";
    uint8_t address = 0x53;
    int range_g = 2;
    bool full_resolution = true;
    int rate_hz = 40; // output samples per second, 1..3200
    size_t ring_capacity = 4096;
    std::string mount_matrix = "1, 0, 0; 0, 1, 0; 0, 0, 1";
    Eigen::Matrix3d mount = Eigen::Matrix3d::Identity();
    double gravity = 9.80665; // m/s^2 per g, for the "ms2" field
    int realtime_priority
        = 10; // SCHED_FIFO priority of the event loop when the FIFO's room needs it, 1..99; 0: never
};

struct InterruptConfig {
    std::string chip; // path, name or label of the gpiochip; empty: no pin wired, FIFO polled on a timer
    std::string line; // offset ("17") or line name ("GPIO17")
    int pin = 1; // the ADXL345 pin wired to that line: 1 (INT1) or 2 (INT2)
};

struct SocketConfig {
    std::string path = "/run/acceld/acceld.sock";
    std::string group; // group given the socket (chgrp); empty: leave as created
    unsigned mode = 0660;
    // Root and the members of this group may calibrate, cancel, reset and inject faults. A group that
    // does not exist: root only. Empty, when set so on purpose (a single-user setup): anyone who can
    // connect.
    std::string admin_group = "acceld-admin";
    int max_clients = 64;
    // Slots of max_clients only root and the administrators may take, so that one user holding every
    // other slot cannot lock them out.
    int admin_reserve = 4;
    // A client that neither watches nor owns the calibration and sends nothing for this long is closed,
    // freeing its slot; 0: never.
    double idle_timeout_s = 300;
    size_t max_line_bytes = 4096;
    size_t client_queue_bytes = 256 * 1024;
    // Clients that may watch the device samples at the native rate (watch "native") at once; 0: none.
    int max_native_watchers = 4;
};

struct CalibrationConfig {
    int poses = 12;
    double capture_s = 2.5;
    double still_window_s = 0.5;
    double still_threshold_g = 0.01;
    double min_separation_deg = 20.0;
    double pose_tolerance_deg = 30.0;
    double free_duration_s = 60.0;
    double health_window_s = 30.0; // still time per decision of the calibration health test
    std::string method = "auto";
    uint64_t seed = 1;
};

struct SimulationConfig {
    uint64_t seed = 1;
    double move_s = 1.0; // how long the simulated device takes to turn to a requested pose
    // The "level" scenario's placement (sim::Placement): the board's mounting offset, the surface's
    // tilt and the device's turn on it, degrees.
    double mount_pitch_deg = 0;
    double mount_roll_deg = 0;
    double surface_pitch_deg = 0;
    double surface_roll_deg = 0;
    double yaw_deg = 0;
};

// The zero reference (docs/LEVEL.md).
struct LevelConfig {
    double capture_s = 10; // still time captured in each placement
    // The reversal refuses two placements further apart than twice this: not a half turn on the same
    // spot of one surface.
    double max_surface_tilt_deg = 5;
};

// [alarm]: tilt limits on the angles SAMPLE reports (calib/tilt_alarm.h, docs/LEVEL.md).
struct AlarmConfig {
    // In the file's order: pitch_min, pitch_max, roll_min, roll_max, inclination_max; those set.
    std::vector<calib::TiltLimit> limits;
    double hysteresis_deg = 0.5;
    double hold_s = 2.0;
    double clear_hold_s = 2.0; // hold_s when not set
};

struct Config {
    SensorConfig sensor;
    InterruptConfig interrupt;
    SocketConfig socket;
    CalibrationConfig calibration;
    SimulationConfig simulation;
    LevelConfig level;
    AlarmConfig alarm;
    std::string state_dir = "/var/lib/acceld";
    LogLevel log_level = LogLevel::kInfo;
};

// Parses TOML text; `origin` names it in errors ("acceld.toml:12: sensor.range_g: ...").
Result<Config> parse_config(std::string_view text, std::string_view origin);

// Descriptors the daemon holds besides its clients: the listening socket, signalfd, timers, eventfd, the
// bus, the gpiochip, the journal, the calibration file being read, and a spare to refuse a client with.
inline constexpr int kDescriptorsBesideClients = 32;

// How many clients fit under a descriptor limit (RLIMIT_NOFILE): `max_clients`, or fewer, at least 1.
int clients_within_descriptor_limit(int max_clients, uint64_t descriptor_limit);

// A configuration is a few kilobytes; past this it is not one (a log, a recording, /dev/zero).
inline constexpr size_t kMaxConfigBytes = 1u << 20;

// Reads and parses the file at `path`: a regular file of at most kMaxConfigBytes.
Result<Config> load_config(const std::string& path);

// "x1, y1, z1; x2, y2, z2; x3, y3, z3" (iio's mount matrix): three rows of three numbers, accepted when
// they form a signed permutation (each sensor axis used once) or a rotation (orthonormal, det +1).
Result<Eigen::Matrix3d> parse_mount_matrix(std::string_view text);

Result<LogLevel> parse_log_level(std::string_view name);
std::string_view log_level_name(LogLevel level);

} // namespace acceld::daemon
