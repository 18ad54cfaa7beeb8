// SPDX-License-Identifier: MIT
// The iio backend behind the same seam as the ADXL345's: SensorRuntime streaming from a device on a fake
// sysfs tree (tests/driver/fake_iio.h) as the event loop drives it, its STATUS and identity, and the
// rule that a calibration made on one device is never applied to another.
#include <gtest/gtest.h>
#include <poll.h>

#include "daemon/calibration_store.h"
#include "daemon/config.h"
#include "daemon/sensor_runtime.h"
#include "daemon/sensor_source.h"
#include "tests/driver/fake_iio.h"

namespace acceld::daemon {
namespace {

using driver::testing::FakeIio;

Config iio_config(const std::string& device, int rate_hz = 20)
{
    Config c;
    c.sensor.backend = SensorBackendKind::kIio;
    c.sensor.iio_device = device;
    c.sensor.rate_hz = rate_hz;
    return c;
}

// Two seconds of the daemon's loop at most, until `samples` output samples are in the ring.
void serve(SensorRuntime& runtime, uint64_t samples)
{
    MonotonicClock clock;
    const int64_t end = clock.now_ns() + 2 * kNsPerSecond;
    while (clock.now_ns() < end && runtime.ring().next_position() < samples) {
        pollfd p { runtime.fd(), POLLIN, 0 };
        ::poll(&p, 1, runtime.timeout_ms());
        runtime.service();
    }
}

TEST(IioBackend, StreamsThroughSensorRuntimeLikeTheAdxl345)
{
    FakeIio fake;
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452", "i2c-1");
    FakeIio::set(dir, "in_accel_scale", "0.009577");
    FakeIio::set(
        dir, "sampling_frequency_available", "1.560000 6.250000 12.500000 50.000000 100.000000 200.000000");
    FakeIio::set_raw(dir, 5, -7, 1024);
    const Config config = iio_config("mma8452");
    auto source = iio_sensor(config, IioRoots { fake.iio_root(), fake.dev_root() });
    ASSERT_TRUE(source.ok()) << source.error().message();
    auto runtime = SensorRuntime::create(config, std::move(*source));
    ASSERT_TRUE(runtime.ok()) << runtime.error().message();
    SensorRuntime& r = **runtime;
    serve(r, 4);
    ASSERT_GE(r.ring().next_position(), 4u) << r.status_json().dump();
    driver::Sample s;
    ASSERT_EQ(r.ring().read(r.ring().next_position() - 1, s), RingBuffer<driver::Sample>::ReadResult::kOk);
    EXPECT_EQ(s.counts[0], 5);
    EXPECT_EQ(s.counts[1], -7);
    EXPECT_EQ(s.counts[2], 1024);
    EXPECT_EQ(s.averaged, 5); // 20 Hz from 100 Hz polls, as the ADXL345 sampler averages
    EXPECT_EQ(r.state(), "streaming");
    EXPECT_FALSE(r.absent());
    EXPECT_EQ(r.native_hz(), 100);

    const nlohmann::json st = r.status_json();
    EXPECT_EQ(st["backend"], "iio");
    EXPECT_EQ(st["mode"], "sysfs");
    EXPECT_EQ(st["device"]["id"], "iio:device0");
    EXPECT_EQ(st["device"]["driver"], "mma8452");
    EXPECT_EQ(st["bus"], "i2c-1");
    EXPECT_EQ(st["address"], "0x1D");
    EXPECT_EQ(st["sampling_frequency"], 100);
    EXPECT_EQ(st["sampling_frequency_requested"], 100);
    EXPECT_EQ(st["scale"], "0.009577");
    EXPECT_NEAR(st["lsb_per_g"].get<double>(), 1024, 0.1);
    EXPECT_EQ(st["timestamps"], "read time");
    EXPECT_EQ(st["range_g"], 0); // no scan elements: the driver does not say its bits
    EXPECT_EQ(st["interrupt"], "timer 100 Hz");
    EXPECT_TRUE(st.contains("source"));

    const calib::SensorIdentity id = r.identity();
    EXPECT_EQ(id.iio_name, "mma8452");
    EXPECT_EQ(id.iio_scale, "0.009577");
    EXPECT_EQ(id.bus, "i2c-1");
    EXPECT_EQ(id.address, 0x1d);
    EXPECT_EQ(id.devid, -1);
    EXPECT_NEAR(id.lsb_per_g, 1024, 0.1);
}

TEST(IioBackend, ADeviceNotThereIsAbsentAndNamedAsConfigured)
{
    FakeIio fake;
    fake.add_device(0, "mma8452", "1-001d", "mma8452");
    const Config config = iio_config("adxl345");
    auto source = iio_sensor(config, IioRoots { fake.iio_root(), fake.dev_root() });
    ASSERT_TRUE(source.ok());
    auto runtime = SensorRuntime::create(config, std::move(*source));
    ASSERT_TRUE(runtime.ok());
    EXPECT_TRUE((*runtime)->absent());
    const nlohmann::json st = (*runtime)->status_json();
    EXPECT_NE(st["last_error"].get<std::string>().find("accelerometers found: mma8452"), std::string::npos)
        << st.dump();
    EXPECT_EQ((*runtime)->identity().iio_name, "adxl345");
    EXPECT_EQ((*runtime)->identity().iio_scale, ""); // not found: nothing to compare a calibration with yet
}

calib::SensorIdentity iio_id(
    const std::string& name, const std::string& scale, const std::string& bus = "i2c-1", int address = 0x53)
{
    calib::SensorIdentity id;
    id.bus = bus;
    id.address = address;
    id.devid = -1;
    id.range_g = 0;
    id.full_resolution = false;
    id.lsb_per_g = 256;
    id.iio_name = name;
    id.iio_scale = scale;
    return id;
}

TEST(IioIdentity, ACalibrationIsTiedToTheDeviceItsBusAndItsScale)
{
    const auto made = iio_id("adxl345", "0.038300");
    EXPECT_EQ(identity_mismatch(made, made), "");
    EXPECT_EQ(identity_mismatch(made, iio_id("mma8452", "0.009577")),
        "it was made on adxl345, this device is mma8452");
    EXPECT_EQ(identity_mismatch(made, iio_id("adxl345", "0.038300", "i2c-2")),
        "it was made on the adxl345 at i2c-1 0x53, this one is at i2c-2 0x53");
    EXPECT_EQ(identity_mismatch(made, iio_id("adxl345", "0.038300", "i2c-1", 0x1d)),
        "it was made on the adxl345 at i2c-1 0x53, this one is at i2c-1 0x1D");
    EXPECT_EQ(identity_mismatch(iio_id("mma8452", "0.009577"), iio_id("mma8452", "0.019154")),
        "it was made at in_accel_scale 0.009577, the driver now gives 0.019154");
    // Not found yet (no scale read): configured by name, the name is compared; by id or path, nothing
    // until it is found.
    EXPECT_EQ(identity_mismatch(made, iio_id("iio:device0", "")), "");
    EXPECT_EQ(identity_mismatch(made, iio_id("/sys/bus/iio/devices/iio:device0", "")), "");
    EXPECT_EQ(identity_mismatch(made, iio_id("adxl345", "", "")), "");
    EXPECT_EQ(
        identity_mismatch(made, iio_id("mma8452", "", "")), "it was made on adxl345, this device is mma8452");

    // One backend's calibration never goes to the other, even for the same part.
    calib::SensorIdentity i2c_dev;
    EXPECT_NE(identity_mismatch(i2c_dev, made).find("backend i2c-dev"), std::string::npos);
    EXPECT_NE(
        identity_mismatch(made, i2c_dev).find("through its kernel driver (backend iio)"), std::string::npos);
}

TEST(IioIdentity, TheStoreRefusesAnotherDevicesFileAndWithdrawsItOnceTheDeviceIsKnown)
{
    char tmpl[] = "/tmp/acceld-iio-store-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const std::string dir = tmpl;
    calib::CoefficientsFile f;
    f.sensor = iio_id("mma8452", "0.009577");
    f.sensor.lsb_per_g = 1024;
    f.created = "2026-12-14T00:00:00Z";
    f.method = "auto";
    f.coefficients.K = calib::Mat3::Identity() / 1024.0;
    ASSERT_TRUE(calib::save_coefficients(dir + "/calibration.json", f).ok());

    CalibrationStore store(dir);
    EXPECT_NE(store.load(iio_id("adxl345", "0.038300")).find("not applied: it was made on mma8452"),
        std::string::npos);
    EXPECT_FALSE(store.active());
    EXPECT_NE(store.load(iio_id("mma8452", "0.009577")).find("calibration loaded"), std::string::npos);
    EXPECT_TRUE(store.active());
    // Loaded before the device was found (as configured by iio:deviceN), withdrawn once it says what it is.
    EXPECT_NE(store.load(iio_id("iio:device0", "")).find("calibration loaded"), std::string::npos);
    EXPECT_FALSE(store.recheck(iio_id("mma8452", "0.038307")));
    EXPECT_FALSE(store.active());
    EXPECT_NE(
        store.load_report().find("withdrawn: it was made at in_accel_scale 0.009577"), std::string::npos);
    std::filesystem::remove_all(dir);
}

} // namespace
} // namespace acceld::daemon
