// SPDX-License-Identifier: MIT
// Configuration parsing: defaults, every key, and errors that name the key and the line.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/stat.h>

#include "daemon/config.h"

namespace acceld::daemon {
namespace {

TEST(Config, EmptyTextGivesTheDefaults)
{
    auto c = parse_config("", "acceld.toml");
    ASSERT_TRUE(c.ok()) << c.error().message();
    EXPECT_EQ(c->sensor.backend, SensorBackendKind::kI2cDev);
    EXPECT_EQ(c->sensor.iio_device, "");
    EXPECT_EQ(c->sensor.bus, "/dev/i2c-1");
    EXPECT_EQ(c->sensor.address, 0x53);
    EXPECT_EQ(c->sensor.rate_hz, 40);
    EXPECT_EQ(c->socket.path, "/run/acceld/acceld.sock");
    EXPECT_EQ(c->socket.max_clients, 64);
    EXPECT_EQ(c->socket.max_native_watchers, 4);
    EXPECT_EQ(c->state_dir, "/var/lib/acceld");
    EXPECT_DOUBLE_EQ(c->sensor.gravity, 9.80665);
    EXPECT_TRUE(c->sensor.mount.isIdentity());
}

TEST(Config, ReadsEveryTable)
{
    auto c = parse_config(R"(
[sensor]
bus = "/dev/i2c-3"
address = 0x1D
range_g = 4
full_resolution = false
rate_hz = 100
ring_capacity = 1024
mount_matrix = "0, 1, 0; -1, 0, 0; 0, 0, 1"
gravity = 9.81
realtime_priority = 0
[interrupt]
chip = "pinctrl-rp1"
line = "GPIO17"
pin = 2
[socket]
path = "/tmp/a.sock"
group = "acceld"
mode = "0640"
admin_group = "wheel"
max_clients = 8
max_line_bytes = 1024
client_queue_bytes = 65536
max_native_watchers = 0
[daemon]
state_dir = "/tmp/state"
log_level = "debug"
[calibration]
poses = 18
capture_s = 3
method = "pso"
[simulation]
seed = 7
move_s = 0.5
[alarm]
inclination_max = 12.5
pitch_max = 5
pitch_min = -4
roll_max = 3
roll_min = -3
hysteresis_deg = 1
hold_s = 0.5
clear_hold_s = 10
)",
        "acceld.toml");
    ASSERT_TRUE(c.ok()) << c.error().message();
    EXPECT_EQ(c->sensor.bus, "/dev/i2c-3");
    EXPECT_EQ(c->sensor.address, 0x1D);
    EXPECT_EQ(c->sensor.range_g, 4);
    EXPECT_FALSE(c->sensor.full_resolution);
    EXPECT_EQ(c->sensor.rate_hz, 100);
    EXPECT_EQ(c->sensor.ring_capacity, 1024u);
    EXPECT_EQ(c->sensor.realtime_priority, 0);
    EXPECT_EQ(c->sensor.mount(0, 1), 1.0);
    EXPECT_EQ(c->sensor.mount(1, 0), -1.0);
    EXPECT_EQ(c->interrupt.chip, "pinctrl-rp1");
    EXPECT_EQ(c->interrupt.pin, 2);
    EXPECT_EQ(c->socket.mode, 0640u);
    EXPECT_EQ(c->socket.admin_group, "wheel");
    EXPECT_EQ(c->socket.max_clients, 8);
    EXPECT_EQ(c->socket.max_native_watchers, 0);
    EXPECT_EQ(c->state_dir, "/tmp/state");
    EXPECT_EQ(c->log_level, LogLevel::kDebug);
    EXPECT_EQ(c->calibration.poses, 18);
    EXPECT_DOUBLE_EQ(c->calibration.capture_s, 3.0);
    EXPECT_EQ(c->calibration.method, "pso");
    EXPECT_EQ(c->simulation.seed, 7u);
    // The limits in the file's order of keys, whatever the order in the text.
    ASSERT_EQ(c->alarm.limits.size(), 5u);
    std::vector<std::string> names;
    for (const auto& l : c->alarm.limits)
        names.push_back(calib::limit_name(l));
    EXPECT_EQ(names,
        (std::vector<std::string> { "pitch_min", "pitch_max", "roll_min", "roll_max", "inclination_max" }));
    EXPECT_DOUBLE_EQ(c->alarm.limits[0].threshold_deg, -4.0);
    EXPECT_EQ(c->alarm.limits[0].bound, calib::LimitBound::kMin);
    EXPECT_DOUBLE_EQ(c->alarm.limits[4].threshold_deg, 12.5);
    EXPECT_EQ(c->alarm.limits[4].angle, calib::TiltAngle::kInclination);
    EXPECT_DOUBLE_EQ(c->alarm.hysteresis_deg, 1.0);
    EXPECT_DOUBLE_EQ(c->alarm.hold_s, 0.5);
    EXPECT_DOUBLE_EQ(c->alarm.clear_hold_s, 10.0);
}

TEST(Config, NoAlarmLimitByDefaultAndTheClearTimeFollowsTheHold)
{
    auto none = parse_config("", "acceld.toml");
    ASSERT_TRUE(none.ok());
    EXPECT_TRUE(none->alarm.limits.empty());
    EXPECT_DOUBLE_EQ(none->alarm.hysteresis_deg, 0.5);
    EXPECT_DOUBLE_EQ(none->alarm.hold_s, 2.0);
    EXPECT_DOUBLE_EQ(none->alarm.clear_hold_s, 2.0);
    auto c = parse_config("[alarm]\ninclination_max = 10\nhold_s = 7\n", "acceld.toml");
    ASSERT_TRUE(c.ok()) << c.error().message();
    ASSERT_EQ(c->alarm.limits.size(), 1u);
    EXPECT_DOUBLE_EQ(c->alarm.clear_hold_s, 7.0);
}

struct BadCase {
    const char* text;
    const char* expected; // a substring of the error
};

class ConfigErrors : public testing::TestWithParam<BadCase> { };

TEST_P(ConfigErrors, NameTheKeyAndTheLine)
{
    auto c = parse_config(GetParam().text, "acceld.toml");
    ASSERT_FALSE(c.ok());
    EXPECT_NE(c.error().message().find(GetParam().expected), std::string::npos) << c.error().message();
}

INSTANTIATE_TEST_SUITE_P(All, ConfigErrors,
    testing::Values(
        BadCase { "[sensor]\nrange_g = 3\n", "acceld.toml:2: sensor.range_g: must be 2, 4, 8 or 16" },
        BadCase {
            "[sensor]\n\nrate_hz = 5000\n", "acceld.toml:3: sensor.rate_hz: must be between 1 and 3200" },
        BadCase { "[sensor]\nbogus = 1\n", "acceld.toml:2: sensor.bogus: unknown key" },
        BadCase { "[sensorz]\n", "acceld.toml:1: sensorz: unknown key" },
        BadCase { "[sensor]\naddress = \"0x53\"\n", "acceld.toml:2: sensor.address: expected an integer" },
        BadCase { "[sensor]\naddress = 0x80\n", "acceld.toml:2: sensor.address: must be a 7-bit" },
        BadCase { "[sensor]\nrealtime_priority = 100\n",
            "acceld.toml:2: sensor.realtime_priority: must be a SCHED_FIFO priority" },
        BadCase { "[sensor]\nmount_matrix = \"1,0,0; 1,0,0; 0,0,1\"\n",
            "acceld.toml:2: sensor.mount_matrix: row 2 repeats row 1" },
        BadCase { "[socket]\nmax_clients = 0\n", "acceld.toml:2: socket.max_clients" },
        BadCase { "[socket]\nmax_native_watchers = 65\n",
            "acceld.toml:2: socket.max_native_watchers: must be between 0 and 64" },
        BadCase { "[socket]\nmode = \"999\"\n", "acceld.toml:2: socket.mode" },
        BadCase {
            "[socket]\npath = \"relative.sock\"\n", "acceld.toml:2: socket.path: must be an absolute path" },
        BadCase { "[daemon]\nlog_level = \"loud\"\n", "acceld.toml:2: daemon.log_level: unknown log level" },
        BadCase { "[sensor]\nfull_resolution = 1\n",
            "acceld.toml:2: sensor.full_resolution: expected true or false" },
        BadCase { "[sensor]\nbus = \n", "acceld.toml:2:" }, // toml++'s own parse error, with the line
        BadCase {
            "[interrupt]\nchip = \"gpiochip0\"\n", "interrupt.chip and interrupt.line must be set together" },
        BadCase { "sensor = 1\n", "acceld.toml:1: sensor: expected a table" },
        BadCase { "[calibration]\nseed = -1\n", "acceld.toml:2: calibration.seed: must not be negative" },
        BadCase { "[sensor]\n[d\xc3\xa9]\n", "acceld.toml:2: non-ASCII character" },
        // Caught by the check, with the names it takes, not later as "unknown method".
        BadCase { "[calibration]\nmethod = \"bogus\"\n",
            "acceld.toml:2: calibration.method: \"bogus\" is not a method (auto, pso, pso12, six-position)" },
        BadCase { "[calibration]\nmethod = \"\"\n", "calibration.method: \"\" is not a method" },
        BadCase { "[sensor]\nbackend = \"spi\"\n",
            "acceld.toml:2: sensor.backend: \"spi\" is not a backend (i2c-dev, iio)" },
        BadCase { "[sensor]\nbackend = \"iio\"\n", "sensor.backend = \"iio\" needs sensor.iio_device" },
        BadCase { "[sensor]\nbackend = \"iio\"\niio_device = \"\"\n",
            "acceld.toml:3: sensor.iio_device: must not be empty" },
        // Every session of the configured method must be able to end in a fit: pso and pso12 fit from 9.
        BadCase { "[calibration]\nmethod = \"pso\"\nposes = 6\n",
            "acceld.toml:3: calibration.poses: 6 is fewer than method pso fits from (9)" },
        BadCase { "[calibration]\nposes = 8\nmethod = \"pso12\"\n",
            "acceld.toml:2: calibration.poses: 8 is fewer than method pso12 fits from (9)" },
        // TOML's nan and inf are numbers; no setting takes them.
        BadCase { "[calibration]\ncapture_s = nan\n",
            "acceld.toml:2: calibration.capture_s: must be a finite number" },
        BadCase { "[socket]\nidle_timeout_s = inf\n",
            "acceld.toml:2: socket.idle_timeout_s: must be a finite number" },
        BadCase {
            "[simulation]\nmove_s = -nan\n", "acceld.toml:2: simulation.move_s: must be a finite number" },
        BadCase { "[alarm]\npitch_max = 90\n",
            "acceld.toml:2: alarm.pitch_max: must be between -90 and 90 degrees" },
        BadCase { "[alarm]\nroll_min = \"5\"\n", "acceld.toml:2: alarm.roll_min: expected a number" },
        BadCase { "[alarm]\ninclination_max = 0.3\n",
            "acceld.toml:2: alarm.inclination_max: leaves no room to clear: it clears at -0.2 degrees" },
        BadCase { "[alarm]\nhysteresis_deg = 20\n",
            "acceld.toml:2: alarm.hysteresis_deg: must be between 0 and 10" },
        BadCase { "[alarm]\nhold_s = -1\n", "acceld.toml:2: alarm.hold_s: must be between 0 and 3600 s" },
        BadCase {
            "[alarm]\npitch_min = 5\npitch_max = 5\n", "alarm.pitch_min must be below alarm.pitch_max" },
        BadCase { "[alarm]\ntilt_max = 5\n", "acceld.toml:2: alarm.tilt_max: unknown key" }));

// The two lines the i2c-dev backend's EBUSY error gives (a kernel driver owns the part) are a whole
// configuration for the iio backend; the i2c-dev keys stay as they were, unused.
TEST(Config, ReadsTheIioBackend)
{
    auto c = parse_config(
        "[sensor]\nbackend = \"iio\"\niio_device = \"adxl345\"\nrate_hz = 20\n", "acceld.toml");
    ASSERT_TRUE(c.ok()) << c.error().message();
    EXPECT_EQ(c->sensor.backend, SensorBackendKind::kIio);
    EXPECT_EQ(c->sensor.iio_device, "adxl345");
    EXPECT_EQ(c->sensor.rate_hz, 20);
    EXPECT_EQ(sensor_backend_name(c->sensor.backend), "iio");
    auto path = parse_config(
        "[sensor]\nbackend = \"iio\"\niio_device = \"/sys/bus/iio/devices/iio:device2\"\n", "acceld.toml");
    ASSERT_TRUE(path.ok()) << path.error().message();
    EXPECT_EQ(path->sensor.iio_device, "/sys/bus/iio/devices/iio:device2");
}

TEST(Config, ErrorsCutALongLine)
{
    const std::string huge(20u << 20, 'k');
    for (const std::string& text : { "[sensor]\n" + huge + " = 1\n",
             "[daemon]\nlog_level = \"" + huge + "\"\n", "[calibration]\nmethod = \"" + huge + "\"\n",
             "[sensor]\nmount_matrix = \"" + huge + ",0,0;0,1,0;0,0,1\"\n" }) {
        auto c = parse_config(text, "acceld.toml");
        ASSERT_FALSE(c.ok());
        EXPECT_LT(c.error().message().size(), 400u) << c.error().message().substr(0, 400);
        EXPECT_NE(c.error().message().find("acceld.toml:2:"), std::string::npos)
            << c.error().message().substr(0, 400);
    }
}

TEST(Config, AdministrationIsForTheAdminGroupByDefault)
{
    auto c = parse_config("", "acceld.toml");
    ASSERT_TRUE(c.ok());
    EXPECT_EQ(c->socket.admin_group, "acceld-admin");
    // Everyone only when asked for.
    auto open = parse_config("[socket]\nadmin_group = \"\"\n", "acceld.toml");
    ASSERT_TRUE(open.ok());
    EXPECT_EQ(open->socket.admin_group, "");
}

class ConfigFile : public testing::Test {
protected:
    void SetUp() override
    {
        char tmpl[] = "/tmp/acceld-config-test-XXXXXX";
        ASSERT_NE(::mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
    }
    void TearDown() override { std::filesystem::remove_all(dir_); }
    std::string dir_;
};

TEST_F(ConfigFile, ADirectoryIsAnErrorNotTheDefaults)
{
    auto c = load_config(dir_);
    ASSERT_FALSE(c.ok());
    EXPECT_EQ(c.error().code(), EISDIR);
    EXPECT_NE(c.error().message().find("a directory"), std::string::npos) << c.error().message();
}

TEST_F(ConfigFile, AFifoIsRefusedWithoutWaitingForAWriter)
{
    const std::string fifo = dir_ + "/acceld.toml";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    // Before the fix the open blocked for ever (ctest's timeout ends it).
    auto c = load_config(fifo);
    ASSERT_FALSE(c.ok());
    EXPECT_NE(c.error().message().find("a FIFO"), std::string::npos) << c.error().message();
}

TEST_F(ConfigFile, DevNullIsTheBuiltInDefaults)
{
    auto c = load_config("/dev/null");
    ASSERT_TRUE(c.ok()) << c.error().message();
    const Config defaults;
    EXPECT_EQ(c->sensor.rate_hz, defaults.sensor.rate_hz);
    EXPECT_EQ(c->socket.path, defaults.socket.path);
    EXPECT_EQ(c->state_dir, defaults.state_dir);
}

TEST_F(ConfigFile, DevZeroAndHugeFilesAreRefused)
{
    auto zero = load_config("/dev/zero");
    ASSERT_FALSE(zero.ok());
    EXPECT_NE(zero.error().message().find("character device"), std::string::npos) << zero.error().message();
    const std::string big = dir_ + "/big.toml";
    {
        std::ofstream out(big);
        const std::string comment = "# " + std::string(1000, 'x') + "\n";
        for (size_t i = 0; i < 2 * kMaxConfigBytes / comment.size(); ++i)
            out << comment;
    }
    auto huge = load_config(big);
    ASSERT_FALSE(huge.ok());
    EXPECT_EQ(huge.error().code(), EFBIG);
}

TEST(MountMatrix, AcceptsSignedPermutationsAndRotations)
{
    auto id = parse_mount_matrix("1, 0, 0; 0, 1, 0; 0, 0, 1");
    ASSERT_TRUE(id.ok());
    EXPECT_TRUE(id->isIdentity());
    auto perm = parse_mount_matrix("0, -1, 0; 1, 0, 0; 0, 0, 1");
    ASSERT_TRUE(perm.ok()) << perm.error().message();
    EXPECT_EQ((*perm)(0, 1), -1.0);
    auto flip = parse_mount_matrix("-1,0,0;0,1,0;0,0,1"); // a sign flip: still a signed permutation
    ASSERT_TRUE(flip.ok());
    const double c = std::cos(0.3), s = std::sin(0.3);
    char rot[200];
    std::snprintf(rot, sizeof rot, "%.17g, %.17g, 0; %.17g, %.17g, 0; 0, 0, 1", c, -s, s, c);
    auto r = parse_mount_matrix(rot);
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_NEAR((*r)(1, 0), s, 1e-12);
}

TEST(MountMatrix, RejectsWithANamedReason)
{
    auto expect = [](const char* text, const char* why) {
        auto m = parse_mount_matrix(text);
        ASSERT_FALSE(m.ok()) << text;
        EXPECT_NE(m.error().message().find(why), std::string::npos) << m.error().message();
    };
    expect("1, 0, 0; 0, 0, 1; 0, 0, 1", "row 3 repeats row 2");
    expect("1, 0, 0; -1, 0, 0; 0, 0, 1", "row 2 repeats row 1");
    expect("1, 0, 0; 0, 1, 0", "expected 3 rows");
    expect("1, 0; 0, 1, 0; 0, 0, 1", "row 1 has 2 numbers");
    expect("1, 0, 0, 0; 0, 1, 0; 0, 0, 1", "more than 3 numbers");
    expect("1, x, 0; 0, 1, 0; 0, 0, 1", "row 1, column 2");
    expect("2, 0, 0; 0, 1, 0; 0, 0, 1", "neither a signed permutation nor a rotation");
    expect("0.8, 0.6, 0; 0.6, -0.8, 0; 0, 0, 1", "reflection");
}

} // namespace
} // namespace acceld::daemon

namespace acceld::daemon {
namespace {

// config/acceld.toml documents every key with its default: parsing it must give the built-in defaults.
TEST(Config, ShippedFileHoldsTheDefaults)
{
    auto shipped = load_config(ACCELD_SOURCE_DIR "/config/acceld.toml");
    ASSERT_TRUE(shipped.ok()) << shipped.error().message();
    const Config d;
    EXPECT_EQ(shipped->sensor.backend, d.sensor.backend);
    EXPECT_EQ(shipped->sensor.iio_device, d.sensor.iio_device);
    EXPECT_EQ(shipped->sensor.bus, d.sensor.bus);
    EXPECT_EQ(shipped->sensor.address, d.sensor.address);
    EXPECT_EQ(shipped->sensor.range_g, d.sensor.range_g);
    EXPECT_EQ(shipped->sensor.full_resolution, d.sensor.full_resolution);
    EXPECT_EQ(shipped->sensor.rate_hz, d.sensor.rate_hz);
    EXPECT_EQ(shipped->sensor.ring_capacity, d.sensor.ring_capacity);
    EXPECT_EQ(shipped->sensor.mount_matrix, d.sensor.mount_matrix);
    EXPECT_EQ(shipped->sensor.gravity, d.sensor.gravity);
    EXPECT_EQ(shipped->sensor.realtime_priority, d.sensor.realtime_priority);
    EXPECT_EQ(shipped->interrupt.chip, d.interrupt.chip);
    EXPECT_EQ(shipped->interrupt.pin, d.interrupt.pin);
    EXPECT_EQ(shipped->socket.path, d.socket.path);
    EXPECT_EQ(shipped->socket.mode, d.socket.mode);
    EXPECT_EQ(shipped->socket.admin_group, d.socket.admin_group);
    EXPECT_EQ(shipped->socket.max_clients, d.socket.max_clients);
    EXPECT_EQ(shipped->socket.max_line_bytes, d.socket.max_line_bytes);
    EXPECT_EQ(shipped->socket.client_queue_bytes, d.socket.client_queue_bytes);
    EXPECT_EQ(shipped->socket.max_native_watchers, d.socket.max_native_watchers);
    EXPECT_EQ(shipped->state_dir, d.state_dir);
    EXPECT_EQ(shipped->log_level, d.log_level);
    EXPECT_EQ(shipped->calibration.poses, d.calibration.poses);
    EXPECT_EQ(shipped->calibration.capture_s, d.calibration.capture_s);
    EXPECT_EQ(shipped->calibration.still_threshold_g, d.calibration.still_threshold_g);
    EXPECT_EQ(shipped->calibration.min_separation_deg, d.calibration.min_separation_deg);
    EXPECT_EQ(shipped->calibration.method, d.calibration.method);
    EXPECT_EQ(shipped->simulation.move_s, d.simulation.move_s);
    EXPECT_EQ(shipped->alarm.limits.size(), d.alarm.limits.size());
    EXPECT_EQ(shipped->alarm.hysteresis_deg, d.alarm.hysteresis_deg);
    EXPECT_EQ(shipped->alarm.hold_s, d.alarm.hold_s);
    EXPECT_EQ(shipped->alarm.clear_hold_s, d.alarm.clear_hold_s);
    EXPECT_EQ(shipped->level.capture_s, d.level.capture_s);
    EXPECT_EQ(shipped->level.max_surface_tilt_deg, d.level.max_surface_tilt_deg);
}

TEST(Config, LevelAndTheSimulatedPlacement)
{
    auto c = parse_config(
        "[level]\ncapture_s = 5\nmax_surface_tilt_deg = 2\n[simulation]\nmount_pitch_deg = 2.0\n"
        "surface_roll_deg = 0.3\nyaw_deg = 180\n",
        "acceld.toml");
    ASSERT_TRUE(c.ok()) << c.error().message();
    EXPECT_EQ(c->level.capture_s, 5);
    EXPECT_EQ(c->level.max_surface_tilt_deg, 2);
    EXPECT_EQ(c->simulation.mount_pitch_deg, 2.0);
    EXPECT_EQ(c->simulation.surface_roll_deg, 0.3);
    EXPECT_EQ(c->simulation.yaw_deg, 180);
    auto bad = parse_config("[level]\ncapture_s = 0.1\n", "acceld.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.error().message().find("level.capture_s"), std::string::npos) << bad.error().message();
    EXPECT_FALSE(parse_config("[simulation]\nsurface_pitch_deg = 60\n", "acceld.toml").ok());
    EXPECT_FALSE(parse_config("[level]\nspeed = 1\n", "acceld.toml").ok());
}

} // namespace
} // namespace acceld::daemon

namespace acceld::daemon {
namespace {

TEST(Config, ClientsAreFittedUnderTheDescriptorLimit)
{
    // max_clients = 2000 under systemd's default 1024: accept(2) failed past the limit and the
    // clients beyond it got no answer.
    EXPECT_EQ(clients_within_descriptor_limit(2000, 1024), 1024 - kDescriptorsBesideClients);
    EXPECT_EQ(clients_within_descriptor_limit(64, 1024), 64);
    EXPECT_EQ(clients_within_descriptor_limit(64, 64 + kDescriptorsBesideClients), 64);
    EXPECT_EQ(clients_within_descriptor_limit(64, 32), 1);
    EXPECT_EQ(clients_within_descriptor_limit(4096, 8192), 4096);
}

} // namespace
} // namespace acceld::daemon
