// SPDX-License-Identifier: MIT
// End-to-end through the iio backend: the real acceld, configured with backend = "iio" and the sysfs
// directory of a device on a fake tree (tests/driver/fake_iio.h), talked to over its socket. The test
// plays the sensor in the device's raw attributes (noisy, as a part is, following the poses a guided
// calibration asks for); the calibration is saved with the device's identity and refused by another.
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <thread>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "calib/coefficients_file.h"
#include "test_daemon.h"
#include "tests/driver/fake_iio.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;
using driver::testing::FakeIio;

// Writes the raw attributes of a fake device every few milliseconds: the pose in counts plus a count
// of noise, fixed width and in place (acceld keeps the files open and reads them again at offset 0).
class RawPlayer {
public:
    RawPlayer(std::string dir, std::array<int, 3> pose)
        : dir_(std::move(dir))
        , pose_(pose)
        , thread_([this] { run(); })
    {
    }
    ~RawPlayer()
    {
        stop_ = true;
        thread_.join();
    }
    void set(std::array<int, 3> pose)
    {
        std::lock_guard lock(mutex_);
        pose_ = pose;
    }

private:
    void run()
    {
        std::mt19937 rng(345);
        std::uniform_int_distribution<int> noise(-1, 1);
        int fds[3];
        for (int a = 0; a < 3; ++a)
            fds[a] = ::open((dir_ + "/in_accel_" + "xyz"[a] + "_raw").c_str(), O_WRONLY | O_CLOEXEC);
        while (!stop_) {
            std::array<int, 3> pose;
            {
                std::lock_guard lock(mutex_);
                pose = pose_;
            }
            for (int a = 0; a < 3; ++a) {
                char text[16];
                const int n
                    = std::snprintf(text, sizeof text, "%7d\n", pose[static_cast<size_t>(a)] + noise(rng));
                [[maybe_unused]] const ssize_t w = ::pwrite(fds[a], text, static_cast<size_t>(n), 0);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(4));
        }
        for (int fd : fds)
            ::close(fd);
    }

    std::string dir_;
    std::mutex mutex_;
    std::array<int, 3> pose_;
    std::atomic<bool> stop_ { false };
    std::thread thread_;
};

std::string iio_config(const std::string& device)
{
    return "[sensor]\nbackend = \"iio\"\niio_device = \"" + device
        + "\"\nrate_hz = 20\n[calibration]\ncapture_s = 1.2\nstill_window_s = 0.4\n";
}

// "Lay the device on a face so that its -X axis points straight up ..." -> (-256, 0, 0).
std::optional<std::array<int, 3>> pose_asked(const std::string& instruction, int counts_per_g)
{
    const size_t at = instruction.find(" axis points straight up");
    if (at == std::string::npos || at < 2)
        return std::nullopt;
    const int sign = instruction[at - 2] == '-' ? -1 : 1;
    const int axis = instruction[at - 1] - 'X';
    if (axis < 0 || axis > 2)
        return std::nullopt;
    std::array<int, 3> pose { 0, 0, 0 };
    pose[static_cast<size_t>(axis)] = sign * counts_per_g;
    return pose;
}

std::optional<json> status_of(TestDaemon& d)
{
    TestClient c(d.socket());
    c.send({ { "cmd", "status" } });
    return c.next_of("STATUS");
}

TEST(IioEndToEnd, CalibratesADeviceThroughItsKernelDriverAndRefusesTheCalibrationOnAnother)
{
    FakeIio fake;
    const std::string adxl = fake.add_device(0, "adxl345", "1-0053", "adxl345_i2c", "i2c-1");
    const std::string mma = fake.add_device(1, "mma8452", "1-001d", "mma8452", "i2c-1");
    FakeIio::set(mma, "in_accel_scale", "0.009577");
    FakeIio::set(adxl, "sampling_frequency", "12.500000000");
    RawPlayer player(adxl, { 0, 0, 256 });

    TestDaemon d({}, iio_config(adxl));
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::optional<json> st;
    for (int i = 0; i < 100; ++i) {
        st = status_of(d);
        if (st && (*st)["sensor"]["state"] == "streaming" && (*st)["sensor"]["counters"]["samples"] > 0)
            break;
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(st) << d.log();
    const json& sensor = (*st)["sensor"];
    ASSERT_EQ(sensor["state"], "streaming") << sensor.dump(1) << d.log();
    EXPECT_EQ(sensor["backend"], "iio");
    EXPECT_EQ(sensor["mode"], "sysfs");
    EXPECT_EQ(sensor["device"]["name"], "adxl345");
    EXPECT_EQ(sensor["sampling_frequency"], 100);
    EXPECT_EQ(sensor["averaging"], 5);
    EXPECT_EQ(FakeIio::get(adxl, "sampling_frequency"), "100");

    // The readings: counts from the device, g from the driver's scale.
    TestClient c(d.socket());
    c.send({ { "cmd", "read" } });
    auto sample = c.next_of("SAMPLE");
    ASSERT_TRUE(sample) << d.log();
    EXPECT_NEAR((*sample)["raw"][2].get<double>(), 256, 1.5);
    EXPECT_NEAR((*sample)["g"][2].get<double>(), 256 * 0.0383 / 9.80665, 0.01);

    // A guided calibration of six faces, the player following each instruction.
    TestClient owner(d.socket());
    owner.send({ { "cmd", "calibrate" }, { "poses", 6 } });
    std::optional<json> result;
    std::string progress; // what the session said, for a failure
    for (int i = 0; i < 2000 && !result; ++i) {
        auto p = owner.next(60000);
        ASSERT_TRUE(p) << progress << d.log();
        if (p->value("class", "") == "ERROR")
            FAIL() << *p << progress << d.log();
        if (p->value("class", "") == "CALIBRATION")
            result = p;
        else if (auto pose = pose_asked(p->value("instruction", ""), 256))
            player.set(*pose);
        if (p->value("state", "") != "capturing")
            progress += p->dump() + "\n";
    }
    ASSERT_TRUE(result) << progress;
    EXPECT_TRUE((*result)["applied"].get<bool>()) << *result << progress;
    EXPECT_EQ((*result)["sensor"]["iio_name"], "adxl345") << *result;
    EXPECT_EQ((*result)["sensor"]["iio_scale"], "0.038300");
    EXPECT_EQ((*result)["sensor"]["bus"], "i2c-1");
    EXPECT_EQ((*result)["sensor"]["address"], "0x53");
    EXPECT_TRUE((*result)["sensor"]["devid"].is_null()) << *result;
    auto file = calib::load_coefficients(d.state_dir() + "/calibration.json");
    ASSERT_TRUE(file.ok()) << file.error().message();
    EXPECT_EQ(file->sensor.iio_name, "adxl345");
    EXPECT_NEAR(file->coefficients.K(2, 2) * 256, 1.0, 0.02);

    // The same state directory with the other device: its file is kept, not applied.
    ASSERT_EQ(d.stop(), 0);
    TestDaemon other(d.dir(), {}, iio_config(mma));
    ASSERT_TRUE(other.wait_ready()) << other.log();
    auto other_status = status_of(other);
    ASSERT_TRUE(other_status);
    const json& cal = (*other_status)["calibration"];
    EXPECT_FALSE(cal["calibrated"].get<bool>()) << cal;
    EXPECT_NE(cal["report"].get<std::string>().find("it was made on adxl345, this device is mma8452"),
        std::string::npos)
        << cal;
    EXPECT_TRUE(std::filesystem::exists(other.state_dir() + "/calibration.json"));
}

TEST(IioEndToEnd, ADeviceThatIsNotThereIsReportedAbsentAndTheDaemonServes)
{
    FakeIio fake;
    fake.add_device(0, "mma8452", "1-001d", "mma8452");
    TestDaemon d({}, iio_config(fake.iio_root() + "/iio:device7"));
    ASSERT_TRUE(d.wait_ready()) << d.log();
    auto st = status_of(d);
    ASSERT_TRUE(st);
    EXPECT_EQ((*st)["sensor"]["state"], "absent");
    EXPECT_NE((*st)["sensor"]["last_error"].get<std::string>().find("no IIO device at"), std::string::npos)
        << (*st)["sensor"];
    TestClient c(d.socket());
    c.send({ { "cmd", "read" } });
    auto e = c.next_of("ERROR");
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["code"], "unavailable");
}

} // namespace
} // namespace acceld::test
