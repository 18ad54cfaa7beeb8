// SPDX-License-Identifier: MIT
// The ADXL345 driver against the simulated device: probe, register tables, bursts, FIFO, INT_SOURCE,
// self-test and scale factors.
#include <cerrno>

#include <gtest/gtest.h>

#include "driver/adxl345.h"
#include "sim/simulated_adxl345.h"
#include "tests/driver/sim_fixture.h"

namespace acceld::driver {
namespace {

using adxl345::Register;
using testing::RecordingBus;

uint8_t reg(Register r)
{
    return adxl345::address_of(r);
}

class Adxl345Test : public ::testing::Test {
protected:
    ManualClock clock;
    sim::SimulatedAdxl345 sim { clock };
    RecordingBus bus { sim };
    Adxl345 device { bus, 0x53, clock, RetryPolicy { 3, 1000, 2 }, testing::advancing_sleep(clock, sim) };

    void advance_ms(int ms)
    {
        clock.advance_ns(int64_t { ms } * 1'000'000);
        sim.update();
    }
};

TEST_F(Adxl345Test, ProbeReadsDevid)
{
    auto devid = device.probe();
    ASSERT_TRUE(devid.ok()) << devid.error().message();
    EXPECT_EQ(*devid, 0xE5);
    ASSERT_EQ(bus.transfers.size(), 1u);
    EXPECT_EQ(bus.transfers[0].tx, (std::vector<uint8_t> { 0x00 }));
    EXPECT_EQ(bus.transfers[0].rx_size, 1u);
}

TEST_F(Adxl345Test, ProbeOfAnotherDeviceSaysWhatWasReadWhere)
{
    sim.set_devid(0x00);
    auto devid = device.probe();
    ASSERT_FALSE(devid.ok());
    EXPECT_EQ(devid.error().code(), ENODEV);
    EXPECT_EQ(
        devid.error().message(), "DEVID at 0x00 of 0x53 on simulated reads 0x00, expected 0xE5 (an ADXL345)");
}

TEST_F(Adxl345Test, ProbeOfAnAbsentDeviceIsANackAfterRetries)
{
    sim.set_present(false);
    auto devid = device.probe();
    ASSERT_FALSE(devid.ok());
    EXPECT_EQ(devid.error().code(), EREMOTEIO);
    EXPECT_EQ(devid.error().message(), "read 1 byte at 0x00 from 0x53 on simulated: Remote I/O error");
    EXPECT_EQ(bus.transfers.size(), 3u);
    EXPECT_EQ(device.device().counters().retries, 2u);
}

TEST_F(Adxl345Test, ProbeAtTheWrongAddressFails)
{
    Adxl345 other(bus, 0x1D, clock, RetryPolicy { 1, 0, 1 }, nullptr);
    auto devid = other.probe();
    ASSERT_FALSE(devid.ok());
    EXPECT_EQ(devid.error().message(), "read 1 byte at 0x00 from 0x1d on simulated: Remote I/O error");
}

struct TableCase {
    Adxl345Config config;
    uint8_t bw_rate, data_format, fifo_ctl, int_map, int_enable, power_ctl;
};

TEST_F(Adxl345Test, RegisterTableForEachConfiguration)
{
    std::vector<TableCase> cases;
    {
        Adxl345Config c; // defaults: +-2 g full res, 100 Hz, stream 16, Watermark+Overrun on INT1
        cases.push_back({ c, 0x0A, 0x08, 0x90, 0x00, 0x03, 0x08 });
    }
    {
        Adxl345Config c;
        c.range_g = 16;
        c.full_resolution = false;
        c.rate_code = 0xB;
        c.watermark = 10;
        c.pin = InterruptPin::kInt2;
        cases.push_back({ c, 0x0B, 0x03, 0x8A, 0x03, 0x03, 0x08 });
    }
    {
        Adxl345Config c;
        c.range_g = 4;
        c.rate_code = 0xF;
        c.low_power = true;
        c.fifo_mode = FifoMode::kBypass;
        c.interrupt = DataInterrupt::kDataReady;
        c.overrun_interrupt = false;
        c.pin = InterruptPin::kInt2;
        cases.push_back({ c, 0x1F, 0x09, 0x00, 0x80, 0x80, 0x08 });
    }
    {
        Adxl345Config c;
        c.range_g = 8;
        c.interrupt = DataInterrupt::kNone;
        c.measure = false;
        cases.push_back({ c, 0x0A, 0x0A, 0x90, 0x00, 0x00, 0x00 });
    }
    for (const TableCase& tc : cases) {
        bus.transfers.clear();
        ASSERT_TRUE(device.configure(tc.config).ok());
        EXPECT_EQ(sim.peek(reg(Register::BW_RATE)), tc.bw_rate);
        EXPECT_EQ(sim.peek(reg(Register::DATA_FORMAT)), tc.data_format);
        EXPECT_EQ(sim.peek(reg(Register::FIFO_CTL)), tc.fifo_ctl);
        EXPECT_EQ(sim.peek(reg(Register::INT_MAP)), tc.int_map);
        EXPECT_EQ(sim.peek(reg(Register::INT_ENABLE)), tc.int_enable);
        EXPECT_EQ(sim.peek(reg(Register::POWER_CTL)), tc.power_ctl);
        // Standby and interrupts off first, bypass to clear the FIFO, measurement last.
        const auto writes = bus.writes();
        ASSERT_GE(writes.size(), 4u);
        EXPECT_EQ(writes[0], std::make_pair(reg(Register::POWER_CTL), uint8_t { 0 }));
        EXPECT_EQ(writes[1], std::make_pair(reg(Register::INT_ENABLE), uint8_t { 0 }));
        EXPECT_EQ(writes[2], std::make_pair(reg(Register::FIFO_CTL), uint8_t { 0 }));
        EXPECT_EQ(writes.back(), std::make_pair(reg(Register::POWER_CTL), tc.power_ctl));
        ASSERT_TRUE(device.config().has_value());
        EXPECT_EQ(*device.config(), tc.config);
    }
}

TEST_F(Adxl345Test, InvalidConfigurationsWriteNothing)
{
    Adxl345Config bad_range;
    bad_range.range_g = 3;
    Adxl345Config bad_rate;
    bad_rate.rate_code = 0x10;
    Adxl345Config bad_watermark;
    bad_watermark.watermark = 0;
    Adxl345Config watermark_in_bypass;
    watermark_in_bypass.fifo_mode = FifoMode::kBypass;
    for (const auto& c : { bad_range, bad_rate, bad_watermark, watermark_in_bypass }) {
        auto status = device.configure(c);
        ASSERT_FALSE(status.ok());
        EXPECT_EQ(status.error().code(), EINVAL);
    }
    EXPECT_TRUE(bus.writes().empty());
    EXPECT_EQ(register_table(bad_range).error().message(), "range +-3 g is not one of 2, 4, 8, 16");
}

TEST_F(Adxl345Test, VerifyNoticesARegisterThatLostItsValue)
{
    ASSERT_TRUE(device.configure(Adxl345Config {}).ok());
    ASSERT_TRUE(device.verify().ok());
    sim.reset_device();
    auto status = device.verify();
    ASSERT_FALSE(status.ok());
    EXPECT_TRUE(device.register_mismatch());
    EXPECT_EQ(status.error().message(), "DATA_FORMAT (0x31) of 0x53 on simulated reads 0x00, expected 0x08");
}

TEST_F(Adxl345Test, OneSampleIsOneSixByteBurst)
{
    Adxl345Config c;
    c.fifo_mode = FifoMode::kBypass;
    c.interrupt = DataInterrupt::kNone;
    ASSERT_TRUE(device.configure(c).ok());
    advance_ms(20);
    bus.transfers.clear();
    auto sample = device.read_sample();
    ASSERT_TRUE(sample.ok());
    ASSERT_EQ(bus.transfers.size(), 1u);
    EXPECT_EQ(bus.transfers[0].tx, (std::vector<uint8_t> { 0x32 }));
    EXPECT_EQ(bus.transfers[0].rx_size, 6u);
    // The ideal simulated sensor lies flat: 0, 0, +1 g at 256 LSB/g.
    EXPECT_EQ(sample->counts, (std::array<int16_t, 3> { 0, 0, 256 }));
}

TEST_F(Adxl345Test, DecodesLittleEndianTwosComplement)
{
    const uint8_t bytes[6] = { 0x00, 0x01, 0xFF, 0xFF, 0x00, 0xF0 };
    const RawSample s = decode_sample(std::span<const uint8_t, 6>(bytes));
    EXPECT_EQ(s.counts, (std::array<int16_t, 3> { 256, -1, -4096 }));
}

TEST_F(Adxl345Test, FifoDrainReadsEveryEntryWithOneBurstEach)
{
    ASSERT_TRUE(device.configure(Adxl345Config {}).ok()); // 100 Hz stream
    advance_ms(105);
    auto entries = device.fifo_entries();
    ASSERT_TRUE(entries.ok());
    EXPECT_EQ(*entries, 10);
    std::array<RawSample, 32> out {};
    bus.transfers.clear();
    auto read = device.read_fifo(static_cast<size_t>(*entries), out);
    ASSERT_TRUE(read.ok());
    EXPECT_EQ(*read, 10u);
    EXPECT_EQ(bus.transfers.size(), 10u);
    for (const auto& t : bus.transfers)
        EXPECT_EQ(t.rx_size, 6u);
    for (size_t i = 0; i < 10; ++i)
        EXPECT_EQ(out[i].counts[2], 256);
    EXPECT_EQ(*device.fifo_entries(), 0);
    EXPECT_EQ(device.overruns(), 0u);
}

// The datasheet's 5 us from the end of one data read to the next FIFO read, waited through the injected
// sleep; a device that pops at once (the simulated ADXL345 in the daemon) may be read with no gap.
TEST(Adxl345GapTest, FifoReadsAreFiveMicrosecondsApartUnlessTheGapIsZero)
{
    for (const int64_t gap : { adxl345::kFifoReadGapNs, int64_t { 0 } }) {
        ManualClock clock;
        sim::SimulatedAdxl345 sim { clock };
        RecordingBus bus { sim, &clock };
        int sleeps = 0;
        auto sleep = testing::advancing_sleep(clock, sim);
        Adxl345 device { bus, 0x53, clock, RetryPolicy {}, [&](int64_t ns) {
                            ++sleeps;
                            sleep(ns);
                        } };
        device.set_fifo_read_gap_ns(gap);
        ASSERT_TRUE(device.configure(Adxl345Config {}).ok());
        clock.advance_ns(105'000'000);
        sim.update();
        std::array<RawSample, 32> out {};
        bus.transfers.clear();
        sleeps = 0;
        ASSERT_EQ(*device.read_fifo(10, out), 10u);
        ASSERT_EQ(bus.transfers.size(), 10u);
        for (size_t i = 1; i < bus.transfers.size(); ++i)
            EXPECT_EQ(bus.transfers[i].at_ns - bus.transfers[i - 1].at_ns, gap) << "gap " << gap << ", entry " << i;
        EXPECT_EQ(sleeps, gap > 0 ? 9 : 0);
        EXPECT_EQ(out[9].counts[2], 256);
    }
}

TEST_F(Adxl345Test, OverrunIsCountedFromIntSource)
{
    ASSERT_TRUE(device.configure(Adxl345Config {}).ok());
    advance_ms(500); // 50 samples into a 32-entry FIFO
    EXPECT_EQ(*device.fifo_entries(), 32);
    auto source = device.read_int_source();
    ASSERT_TRUE(source.ok());
    EXPECT_TRUE(*source & adxl345::interrupt::OVERRUN);
    EXPECT_TRUE(*source & adxl345::interrupt::WATERMARK);
    EXPECT_EQ(device.overruns(), 1u);
}

TEST_F(Adxl345Test, SelfTestPassesWithinTheDatasheetLimits)
{
    Adxl345Config previous;
    previous.rate_code = 0xB;
    ASSERT_TRUE(device.configure(previous).ok());
    auto result = device.self_test(SelfTestOptions { 3.3, 16 });
    ASSERT_TRUE(result.ok()) << result.error().message();
    EXPECT_TRUE(result->pass);
    // The simulator deflects by about +250, -250, +400 LSB.
    EXPECT_NEAR(result->delta[0], 250, 3);
    EXPECT_NEAR(result->delta[1], -250, 3);
    EXPECT_NEAR(result->delta[2], 400, 3);
    EXPECT_NEAR(result->min[0], 88.5, 1e-9);
    EXPECT_NEAR(result->max[2], 875 * 1.47, 1e-9);
    EXPECT_EQ(sim.peek(reg(Register::DATA_FORMAT)) & adxl345::data_format::SELF_TEST, 0);
    ASSERT_TRUE(device.config().has_value());
    EXPECT_EQ(*device.config(), previous); // restored
    EXPECT_EQ(sim.peek(reg(Register::BW_RATE)), 0x0B);
}

TEST_F(Adxl345Test, SelfTestFailsWhenTheDeflectionIsMissing)
{
    sim::SimConfig config;
    config.self_test_g = Eigen::Vector3d::Zero();
    sim::SimulatedAdxl345 dead(clock, config);
    Adxl345 dut(dead, 0x53, clock, RetryPolicy {}, testing::advancing_sleep(clock, dead));
    auto result = dut.self_test(SelfTestOptions { 2.5, 8 });
    ASSERT_TRUE(result.ok());
    EXPECT_FALSE(result->pass);
    EXPECT_EQ(result->axis_pass, (std::array<bool, 3> { false, false, false }));
    EXPECT_FALSE(dut.config().has_value()); // left in standby
}

TEST(Adxl345LimitsTest, SelfTestLimitsScaleWithSupply)
{
    std::array<double, 3> min {}, max {};
    self_test_limits(2.5, min, max);
    EXPECT_EQ(min, (std::array<double, 3> { 50, -540, 75 }));
    EXPECT_EQ(max, (std::array<double, 3> { 540, -50, 875 }));
    self_test_limits(3.3, min, max);
    EXPECT_NEAR(min[0], 50 * 1.77, 1e-9);
    EXPECT_NEAR(max[1], -50 * 1.77, 1e-9);
    EXPECT_NEAR(min[2], 75 * 1.47, 1e-9);
    self_test_limits(2.9, min, max); // half way: x1.385 and x1.235
    EXPECT_NEAR(max[0], 540 * 1.385, 1e-9);
    EXPECT_NEAR(max[2], 875 * 1.235, 1e-9);
}

TEST(Adxl345ScaleTest, CountsPerGForEveryRangeAndResolution)
{
    for (int range : { 2, 4, 8, 16 })
        EXPECT_EQ(lsb_per_g(range, true), 256.0);
    EXPECT_EQ(lsb_per_g(2, false), 256.0);
    EXPECT_EQ(lsb_per_g(4, false), 128.0);
    EXPECT_EQ(lsb_per_g(8, false), 64.0);
    EXPECT_EQ(lsb_per_g(16, false), 32.0);
    EXPECT_EQ(full_scale_counts(16, true), 4096);
    EXPECT_EQ(full_scale_counts(2, true), 512);
    EXPECT_EQ(full_scale_counts(16, false), 512);
}

} // namespace
} // namespace acceld::driver
