// SPDX-License-Identifier: MIT
// I2cDevice: retries, their bound and backoff, counters, and the context errors carry.
#include <deque>
#include <vector>

#include <gtest/gtest.h>

#include "driver/i2c_device.h"
#include "sim/simulated_adxl345.h"

namespace acceld::driver {
namespace {

// A bus that fails with the queued errno values, then succeeds with zeros.
class ScriptedBus final : public I2cBus {
public:
    std::deque<int> failures;
    int transfers = 0;
    Status transfer(uint8_t, std::span<const uint8_t>, std::span<uint8_t> rx) override
    {
        ++transfers;
        if (!failures.empty()) {
            const int code = failures.front();
            failures.pop_front();
            return Error(code, "bus says no");
        }
        for (uint8_t& b : rx)
            b = 0;
        return {};
    }
    const std::string& name() const override { return name_; }

private:
    std::string name_ = "/dev/i2c-1";
};

TEST(I2cDeviceTest, TransientErrorsAreRetriedWithGrowingBackoff)
{
    ScriptedBus bus;
    bus.failures = { EREMOTEIO, ETIMEDOUT };
    std::vector<int64_t> sleeps;
    I2cDevice device(bus, 0x53, RetryPolicy { 4, 1000, 3 }, [&](int64_t ns) { sleeps.push_back(ns); });
    uint8_t out[6];
    ASSERT_TRUE(device.read_registers(0x32, out).ok());
    EXPECT_EQ(bus.transfers, 3);
    EXPECT_EQ(sleeps, (std::vector<int64_t> { 1000, 3000 }));
    EXPECT_EQ(device.counters().errors, 2u);
    EXPECT_EQ(device.counters().retries, 2u);
    EXPECT_EQ(device.counters().failures, 0u);
}

TEST(I2cDeviceTest, RetriesAreBoundedAndTheErrorSaysWhatWhere)
{
    ScriptedBus bus;
    bus.failures = { EREMOTEIO, EIO, EREMOTEIO, EREMOTEIO };
    I2cDevice device(bus, 0x53, RetryPolicy { 3, 10, 2 }, [](int64_t) {});
    uint8_t out[6];
    auto status = device.read_registers(0x32, out);
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(bus.transfers, 3);
    EXPECT_EQ(status.error().code(), EREMOTEIO);
    EXPECT_EQ(status.error().message(), "read 6 bytes at 0x32 from 0x53 on /dev/i2c-1: Remote I/O error");
    EXPECT_EQ(device.counters().errors, 3u);
    EXPECT_EQ(device.counters().retries, 2u);
    EXPECT_EQ(device.counters().failures, 1u);
}

TEST(I2cDeviceTest, PermanentErrorsAreNotRetried)
{
    ScriptedBus bus;
    bus.failures = { EOPNOTSUPP };
    I2cDevice device(bus, 0x53, RetryPolicy { 5, 10, 2 }, [](int64_t) {});
    auto status = device.write_register(0x2D, 0x08);
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(bus.transfers, 1);
    EXPECT_EQ(status.error().code(), EOPNOTSUPP);
    EXPECT_EQ(status.error().message().rfind("write 1 byte at 0x2d to 0x53 on /dev/i2c-1: ", 0), 0u);
}

// Where sysfs names no driver for the address (as here, no such client), the hint is the general one;
// with a driver bound it names the driver and the IIO device (IioDevice.TheEbusyHint..., and the
// real-kernel test).
TEST(I2cDeviceTest, BusyAddressHintsAtAKernelDriverAndTheIioBackend)
{
    ScriptedBus bus;
    bus.failures = { EBUSY };
    I2cDevice device(bus, 0x53, RetryPolicy {}, [](int64_t) {});
    auto devid = device.read_register(0x00);
    ASSERT_FALSE(devid.ok());
    EXPECT_EQ(devid.error().message(),
        "read 1 byte at 0x00 from 0x53 on /dev/i2c-1: Device or resource busy (is a kernel driver bound to "
        "this address? acceld reads a part a kernel driver owns with [sensor] backend = \"iio\" and "
        "iio_device = \"<its IIO name>\" (docs/IIO.md))");
}

TEST(I2cDeviceTest, EagainIsTransient)
{
    EXPECT_TRUE(is_transient_i2c_error(EAGAIN));
    EXPECT_TRUE(is_transient_i2c_error(EIO));
    EXPECT_TRUE(is_transient_i2c_error(ETIMEDOUT));
    EXPECT_TRUE(is_transient_i2c_error(EREMOTEIO));
    EXPECT_FALSE(is_transient_i2c_error(ENODEV));
    EXPECT_FALSE(is_transient_i2c_error(EINVAL));
}

TEST(I2cDeviceTest, NackBurstOnTheSimulatorWithinTheBoundIsAbsorbed)
{
    ManualClock clock;
    sim::SimulatedAdxl345 sim(clock);
    I2cDevice device(sim, 0x53, RetryPolicy { 3, 100, 2 }, [](int64_t) {});
    sim.inject_nack(2);
    auto devid = device.read_register(0x00);
    ASSERT_TRUE(devid.ok()) << devid.error().message();
    EXPECT_EQ(*devid, 0xE5);
    EXPECT_EQ(device.counters().retries, 2u);

    sim.inject_nack(3);
    auto failed = device.read_register(0x00);
    ASSERT_FALSE(failed.ok());
    EXPECT_EQ(failed.error().message(), "read 1 byte at 0x00 from 0x53 on simulated: Remote I/O error");
    auto after = device.read_register(0x00);
    EXPECT_TRUE(after.ok());
}

TEST(I2cDeviceTest, AttemptsBelowOneMeanOneAttempt)
{
    ScriptedBus bus;
    bus.failures = { EIO, EIO };
    I2cDevice device(bus, 0x53, RetryPolicy { 0, 10, 2 }, [](int64_t) {});
    EXPECT_FALSE(device.read_register(0).ok());
    EXPECT_EQ(bus.transfers, 1);
}

} // namespace
} // namespace acceld::driver
