// SPDX-License-Identifier: MIT
// Tests of the register-level ADXL345 model: registers, rates, FIFO, interrupts, encodings, faults.
#include <cmath>
#include <thread>

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/timerfd.h>

#include "sim/simulated_adxl345.h"

namespace acceld::sim {
namespace {

using R = SimulatedAdxl345;
constexpr uint8_t kAddr = 0x53;
constexpr uint8_t kMeasure = 0x08;
constexpr uint8_t kDataReady = 0x80, kWatermark = 0x02, kOverrun = 0x01;
constexpr uint8_t kBypass = 0x00, kFifo = 0x40, kStream = 0x80, kTrigger = 0xC0;
constexpr int64_t kPeriod100Hz = 10'000'000;

// A constant specific force, not normalised, to exercise the encodings.
class ConstantForce final : public Motion {
public:
    explicit ConstantForce(Eigen::Vector3d f)
        : f_(f)
    {
    }
    Eigen::Vector3d specific_force_g(int64_t) const override { return f_; }
    bool is_static(int64_t) const override { return true; }

private:
    Eigen::Vector3d f_;
};

// Sample k (at k / odr seconds) reads x = k, y = -k, z = 100: the FIFO's order is visible.
std::shared_ptr<Replay> counting_replay(int n, double odr)
{
    std::vector<ReplayPoint> points;
    for (int k = 0; k <= n; ++k)
        points.push_back({ k / odr, Eigen::Vector3d(k, -k, 100) });
    return std::make_shared<Replay>(std::move(points));
}

bool readable(int fd)
{
    pollfd p { fd, POLLIN, 0 };
    return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN);
}

class SimulatedAdxl345Test : public ::testing::Test {
protected:
    void make(SimConfig config = {}) { sim = std::make_unique<SimulatedAdxl345>(clock, std::move(config)); }

    void write(uint8_t reg, uint8_t value)
    {
        const uint8_t tx[2] = { reg, value };
        ASSERT_TRUE(sim->transfer(kAddr, tx, {}).ok());
    }
    uint8_t read(uint8_t reg)
    {
        const uint8_t tx[1] = { reg };
        uint8_t rx[1] = { 0xAA };
        EXPECT_TRUE(sim->transfer(kAddr, tx, rx).ok());
        return rx[0];
    }
    std::array<int16_t, 3> read_xyz()
    {
        const uint8_t tx[1] = { R::kDatax0 };
        uint8_t rx[6] = {};
        EXPECT_TRUE(sim->transfer(kAddr, tx, rx).ok());
        std::array<int16_t, 3> v {};
        for (size_t i = 0; i < 3; ++i)
            v[i] = static_cast<int16_t>(rx[2 * i] | (rx[2 * i + 1] << 8));
        return v;
    }
    Eigen::Vector3d read_vector()
    {
        const auto v = read_xyz();
        return { static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2]) };
    }
    void advance(int64_t ns)
    {
        clock.advance_ns(ns);
        sim->update();
    }

    ManualClock clock { 1'000'000'000 };
    std::unique_ptr<SimulatedAdxl345> sim = std::make_unique<SimulatedAdxl345>(clock);
};

TEST_F(SimulatedAdxl345Test, ResetDefaults)
{
    EXPECT_EQ(read(R::kDevid), 0xE5);
    EXPECT_EQ(read(R::kBwRate), 0x0A);
    for (int reg = 0x01; reg < R::kRegisterCount; ++reg) {
        if (reg != R::kBwRate) {
            EXPECT_EQ(read(static_cast<uint8_t>(reg)), 0) << "register " << reg;
        }
    }
    EXPECT_DOUBLE_EQ(sim->odr_hz(), 100.0);
}

TEST_F(SimulatedAdxl345Test, ReadOnlyAndReservedRegistersIgnoreWrites)
{
    for (uint8_t reg :
        { uint8_t { R::kDevid }, uint8_t { 0x05 }, uint8_t { R::kActTapStatus }, uint8_t { R::kIntSource },
            uint8_t { 0x32 }, uint8_t { 0x35 }, uint8_t { R::kDataz1 }, uint8_t { R::kFifoStatus } }) {
        write(reg, 0x5A);
        EXPECT_EQ(read(reg), reg == R::kDevid ? 0xE5 : 0) << "register " << int { reg };
    }
    write(R::kIntEnable, 0x83);
    EXPECT_EQ(read(R::kIntEnable), 0x83);
}

TEST_F(SimulatedAdxl345Test, MultiByteWritesAndReadsAutoIncrement)
{
    const uint8_t tx[4] = { R::kOfsx, 0x01, 0xFE, 0x7F };
    ASSERT_TRUE(sim->transfer(kAddr, tx, {}).ok());
    const uint8_t reg[1] = { R::kOfsx };
    uint8_t rx[3] = {};
    ASSERT_TRUE(sim->transfer(kAddr, reg, rx).ok());
    EXPECT_EQ(rx[0], 0x01);
    EXPECT_EQ(rx[1], 0xFE);
    EXPECT_EQ(rx[2], 0x7F);
    // A read with no register byte continues from the pointer.
    uint8_t next[1] = {};
    ASSERT_TRUE(sim->transfer(kAddr, {}, next).ok());
    EXPECT_EQ(next[0], 0); // DUR, 0x21
    EXPECT_EQ(sim->peek(R::kOfsy), 0xFE);
}

TEST_F(SimulatedAdxl345Test, MeasuresOnlyWithMeasureSet)
{
    advance(kNsPerSecond);
    EXPECT_EQ(sim->samples_generated(), 0u);
    EXPECT_EQ(read(R::kIntSource) & kDataReady, 0);
    write(R::kPowerCtl, kMeasure);
    advance(kNsPerSecond);
    EXPECT_EQ(sim->samples_generated(), 100u);
    EXPECT_NE(read(R::kIntSource) & kDataReady, 0);
    write(R::kPowerCtl, 0);
    advance(kNsPerSecond);
    EXPECT_EQ(sim->samples_generated(), 100u);
}

TEST_F(SimulatedAdxl345Test, OutputDataRateFollowsEveryBwRateCode)
{
    const double rates[16] = { 0.09765625, 0.1953125, 0.390625, 0.78125, 1.5625, 3.125, 6.25, 12.5, 25, 50,
        100, 200, 400, 800, 1600, 3200 };
    for (int code = 0; code < 16; ++code) {
        for (uint8_t low_power : { uint8_t { 0 }, uint8_t { 0x10 } }) {
            make();
            write(R::kBwRate, static_cast<uint8_t>(code | low_power));
            EXPECT_EQ(read(R::kBwRate), code | low_power);
            EXPECT_DOUBLE_EQ(sim->odr_hz(), rates[code]);
            write(R::kPowerCtl, kMeasure);
            // 40.96 s holds a whole number of periods at every rate; step in uneven slices.
            const int64_t total = 40'960'000'000;
            int64_t done = 0;
            for (int64_t step = 3'333'333'333; done + step < total; done += step)
                advance(step);
            advance(total - done);
            EXPECT_EQ(sim->samples_generated(), static_cast<uint64_t>(std::llround(40.96 * rates[code])))
                << "rate code " << code;
        }
    }
}

TEST_F(SimulatedAdxl345Test, SamplesAreDueAtExactTicks)
{
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz - 1);
    EXPECT_EQ(sim->samples_generated(), 0u);
    advance(1);
    EXPECT_EQ(sim->samples_generated(), 1u);
    // Changing the rate restarts the tick train from the write.
    write(R::kBwRate, 0x0F);
    advance(312'500 * 10);
    EXPECT_EQ(sim->samples_generated(), 11u);
}

TEST_F(SimulatedAdxl345Test, BypassHoldsTheNewestSampleAndFlagsOverrun)
{
    make({ .motion = counting_replay(100, 100.0) });
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    EXPECT_EQ(read(R::kIntSource), kDataReady);
    EXPECT_EQ(read_xyz()[0], 1);
    EXPECT_EQ(read(R::kIntSource), 0);
    advance(3 * kPeriod100Hz);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kOverrun);
    EXPECT_EQ(read(R::kFifoStatus), 0);
    const auto v = read_xyz();
    EXPECT_EQ(v[0], 4);
    EXPECT_EQ(v[1], -4);
    EXPECT_EQ(v[2], 100);
    EXPECT_EQ(read(R::kIntSource), 0);
    EXPECT_EQ(sim->samples_lost(), 2u);
}

TEST_F(SimulatedAdxl345Test, StreamKeepsTheNewest32AndPopsOnePerDataRead)
{
    make({ .motion = counting_replay(200, 100.0) });
    write(R::kFifoCtl, kStream | 16);
    write(R::kPowerCtl, kMeasure);
    advance(40 * kPeriod100Hz);
    EXPECT_EQ(read(R::kFifoStatus), 32);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kWatermark | kOverrun);
    EXPECT_EQ(sim->samples_lost(), 8u);
    EXPECT_EQ(read_xyz()[0], 9); // 1..8 were dropped
    EXPECT_EQ(read(R::kFifoStatus), 31);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kWatermark); // Overrun cleared by the data read
    for (int k = 10; k <= 24; ++k)
        EXPECT_EQ(read_xyz()[0], k);
    EXPECT_EQ(read(R::kFifoStatus), 16);
    EXPECT_EQ(read(R::kIntSource) & kWatermark, kWatermark);
    EXPECT_EQ(read_xyz()[0], 25);
    EXPECT_EQ(read(R::kIntSource), kDataReady); // below the watermark
    for (int k = 26; k <= 40; ++k)
        EXPECT_EQ(read_xyz()[0], k);
    EXPECT_EQ(read(R::kFifoStatus), 0);
    EXPECT_EQ(read(R::kIntSource), 0);
}

TEST_F(SimulatedAdxl345Test, OnlyAReadThroughDataz1PopsAnEntry)
{
    make({ .motion = counting_replay(100, 100.0) });
    write(R::kFifoCtl, kStream);
    write(R::kPowerCtl, kMeasure);
    advance(3 * kPeriod100Hz);
    const uint8_t reg[1] = { R::kDatax0 };
    uint8_t two[2] = {};
    ASSERT_TRUE(sim->transfer(kAddr, reg, two).ok());
    EXPECT_EQ(two[0], 1);
    EXPECT_EQ(read(R::kFifoStatus), 3);
    // Reading INT_SOURCE through FIFO_STATUS spans DATAZ1: it pops, like a data read.
    const uint8_t from_source[1] = { R::kIntSource };
    uint8_t ten[10] = {};
    ASSERT_TRUE(sim->transfer(kAddr, from_source, ten).ok());
    EXPECT_EQ(ten[2], 1); // DATAX0
    EXPECT_EQ(ten[9], 3); // FIFO_STATUS read before the pop completes
    EXPECT_EQ(read(R::kFifoStatus), 2);
}

TEST_F(SimulatedAdxl345Test, FifoModeStopsWhenFull)
{
    make({ .motion = counting_replay(200, 100.0) });
    write(R::kFifoCtl, kFifo | 31);
    write(R::kPowerCtl, kMeasure);
    advance(30 * kPeriod100Hz);
    EXPECT_EQ(read(R::kIntSource), kDataReady);
    advance(kPeriod100Hz);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kWatermark);
    advance(100 * kPeriod100Hz);
    EXPECT_EQ(read(R::kFifoStatus), 32);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kWatermark | kOverrun);
    EXPECT_EQ(sim->samples_lost(), 99u);
    for (int k = 1; k <= 32; ++k)
        EXPECT_EQ(read_xyz()[0], k); // the first 32, in order
    EXPECT_EQ(read(R::kFifoStatus), 0);
    // It collects again once there is room.
    advance(kPeriod100Hz);
    EXPECT_EQ(read(R::kFifoStatus), 1);
    EXPECT_EQ(read_xyz()[0], 132);
}

TEST_F(SimulatedAdxl345Test, TriggerModeWithoutATriggerActsAsStream)
{
    make({ .motion = counting_replay(100, 100.0) });
    write(R::kFifoCtl, kTrigger | 8);
    write(R::kPowerCtl, kMeasure);
    advance(34 * kPeriod100Hz);
    EXPECT_EQ(read(R::kFifoStatus), 32);
    EXPECT_EQ(read_xyz()[0], 3);
}

TEST_F(SimulatedAdxl345Test, ChangingTheFifoModeEmptiesIt)
{
    write(R::kFifoCtl, kStream);
    write(R::kPowerCtl, kMeasure);
    advance(10 * kPeriod100Hz);
    EXPECT_EQ(read(R::kFifoStatus), 10);
    write(R::kFifoCtl, kStream | 5); // watermark only: the FIFO is kept
    EXPECT_EQ(read(R::kFifoStatus), 10);
    write(R::kFifoCtl, kBypass);
    EXPECT_EQ(read(R::kFifoStatus), 0);
    write(R::kFifoCtl, kStream);
    EXPECT_EQ(read(R::kFifoStatus), 0);
}

TEST_F(SimulatedAdxl345Test, ReadingIntSourceDoesNotClearDataInterrupts)
{
    write(R::kPowerCtl, kMeasure);
    advance(2 * kPeriod100Hz);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kOverrun);
    EXPECT_EQ(read(R::kIntSource), kDataReady | kOverrun);
    (void)read_xyz();
    EXPECT_EQ(read(R::kIntSource), 0);
}

TEST_F(SimulatedAdxl345Test, DataReadyLineRisesOncePerUnreadSample)
{
    write(R::kIntEnable, kDataReady);
    write(R::kPowerCtl, kMeasure);
    SimulatedInterruptLine& int1 = sim->int_line(1);
    SimulatedInterruptLine& int2 = sim->int_line(2);
    EXPECT_EQ(int1.name(), "simulated INT1");
    EXPECT_FALSE(readable(int1.fd()));
    const int64_t start = clock.now_ns();
    advance(kPeriod100Hz);
    EXPECT_TRUE(int1.level());
    EXPECT_TRUE(readable(int1.fd()));
    EXPECT_FALSE(readable(int2.fd()));
    auto edge = int1.consume();
    ASSERT_TRUE(edge.ok());
    ASSERT_TRUE(edge->has_value());
    EXPECT_EQ(**edge, start + kPeriod100Hz);
    EXPECT_FALSE(readable(int1.fd()));
    // Unread data keeps the pin high: no further edge however many samples arrive.
    advance(5 * kPeriod100Hz);
    EXPECT_FALSE(readable(int1.fd()));
    EXPECT_EQ(int1.edge_count(), 1u);
    auto none = int1.consume();
    ASSERT_TRUE(none.ok());
    EXPECT_FALSE(none->has_value());
    (void)read_xyz();
    EXPECT_FALSE(int1.level());
    advance(kPeriod100Hz);
    EXPECT_TRUE(readable(int1.fd()));
    EXPECT_EQ(int1.edge_count(), 2u);
    edge = int1.consume();
    ASSERT_TRUE(edge.ok());
    EXPECT_EQ(edge->value_or(0), start + 7 * kPeriod100Hz);
}

TEST_F(SimulatedAdxl345Test, IntMapRoutesWatermarkToInt2)
{
    write(R::kFifoCtl, kStream | 10);
    write(R::kIntEnable, kWatermark | kOverrun);
    write(R::kIntMap, kWatermark); // watermark on INT2, overrun on INT1
    write(R::kPowerCtl, kMeasure);
    SimulatedInterruptLine& int1 = sim->int_line(1);
    SimulatedInterruptLine& int2 = sim->int_line(2);
    advance(9 * kPeriod100Hz);
    EXPECT_FALSE(int2.level());
    advance(kPeriod100Hz);
    EXPECT_TRUE(int2.level());
    EXPECT_TRUE(readable(int2.fd()));
    EXPECT_FALSE(int1.level());
    // Draining below the watermark drops the pin; the next watermark is a new edge.
    (void)read_xyz();
    EXPECT_FALSE(int2.level());
    advance(kPeriod100Hz);
    EXPECT_EQ(int2.edge_count(), 2u);
    advance(30 * kPeriod100Hz);
    EXPECT_TRUE(int1.level()); // overrun
    EXPECT_EQ(int1.edge_count(), 1u);
}

TEST_F(SimulatedAdxl345Test, EnablingAnAlreadySetSourceIsAnEdge)
{
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    EXPECT_FALSE(sim->int_line(1).level());
    write(R::kIntEnable, kDataReady);
    EXPECT_TRUE(sim->int_line(1).level());
    EXPECT_TRUE(readable(sim->int_line(1).fd()));
}

TEST_F(SimulatedAdxl345Test, IntInvertMakesThePinActiveLow)
{
    write(R::kDataFormat, 0x20);
    EXPECT_TRUE(sim->int_line(1).level()); // idle high
    write(R::kIntEnable, kDataReady);
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    EXPECT_FALSE(sim->int_line(1).level());
}

struct FormatCase {
    uint8_t format;
    std::array<int16_t, 3> expected;
};

TEST_F(SimulatedAdxl345Test, DataFormatEncodingsForEveryRangeResolutionAndJustify)
{
    // h = 256 f = (384, -192, 819.2) counts at full resolution.
    const FormatCase cases[] = {
        { 0x00, { 384, -192, 511 } }, // +-2 g, 10 bit: z clips
        { 0x01, { 192, -96, 410 } }, // +-4 g, 10 bit
        { 0x02, { 96, -48, 205 } }, // +-8 g
        { 0x03, { 48, -24, 102 } }, // +-16 g
        { 0x08, { 384, -192, 511 } }, // full resolution +-2 g: 10 bits
        { 0x09, { 384, -192, 819 } }, // full resolution +-4 g: 11 bits
        { 0x0A, { 384, -192, 819 } },
        { 0x0B, { 384, -192, 819 } },
        { 0x04, { 384 * 64, -192 * 64, 511 * 64 } }, // left justified: MSB aligned
        { 0x07, { 48 * 64, -24 * 64, 102 * 64 } },
        { 0x0C, { 384 * 64, -192 * 64, 511 * 64 } },
        { 0x0D, { 384 * 32, -192 * 32, 819 * 32 } },
        { 0x0E, { 384 * 16, -192 * 16, 819 * 16 } },
        { 0x0F, { 384 * 8, -192 * 8, 819 * 8 } },
    };
    for (const auto& c : cases) {
        make({ .motion = std::make_shared<ConstantForce>(Eigen::Vector3d(1.5, -0.75, 3.2)) });
        write(R::kDataFormat, c.format);
        write(R::kPowerCtl, kMeasure);
        advance(kPeriod100Hz);
        EXPECT_EQ(read_xyz(), c.expected) << "DATA_FORMAT " << int { c.format };
    }
    // Little-endian two's complement on the wire.
    make({ .motion = std::make_shared<ConstantForce>(Eigen::Vector3d(1.5, -0.75, 3.2)) });
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    EXPECT_EQ(sim->peek(0x34), 0x40);
    EXPECT_EQ(sim->peek(0x35), 0xFF);
    EXPECT_EQ(sim->peek(0x32), 0x80);
    EXPECT_EQ(sim->peek(0x33), 0x01);
}

TEST_F(SimulatedAdxl345Test, SaturatesAtTheEndsOfTheRange)
{
    make({ .motion = std::make_shared<ConstantForce>(Eigen::Vector3d(40, -40, 0)) });
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    const auto v = read_xyz();
    EXPECT_EQ(v[0], 4095);
    EXPECT_EQ(v[1], -4096);
}

TEST_F(SimulatedAdxl345Test, SelfTestDeflectionIsWithinTheDatasheetLimits)
{
    // Full resolution at +-16 g keeps the deflected z (1 g + 400 LSB) inside the range.
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    const Eigen::Vector3d off = read_vector();
    write(R::kDataFormat, 0x8B);
    advance(kPeriod100Hz);
    const Eigen::Vector3d delta = read_vector() - off;
    EXPECT_EQ(delta, Eigen::Vector3d(250, -250, 400));
    // Datasheet limits at 2.5 V, widened by the 3.3 V factors (1.77 x/y, 1.47 z).
    EXPECT_GE(delta.x(), 50);
    EXPECT_LE(delta.x(), 540 * 1.77);
    EXPECT_LE(delta.y(), -50);
    EXPECT_GE(delta.y(), -540 * 1.77);
    EXPECT_GE(delta.z(), 75);
    EXPECT_LE(delta.z(), 875 * 1.47);
    // The same deflection in g at +-16 g, 10 bit.
    write(R::kDataFormat, 0x83);
    advance(kPeriod100Hz);
    const Eigen::Vector3d st16 = read_vector();
    write(R::kDataFormat, 0x03);
    advance(kPeriod100Hz);
    EXPECT_TRUE((st16 - read_vector()).isApprox(Eigen::Vector3d(31, -31, 50), 0.05));
}

TEST_F(SimulatedAdxl345Test, OffsetRegistersAdd15Point6MilliGPerLsb)
{
    write(R::kDataFormat, 0x0B);
    write(R::kOfsx, 5);
    write(R::kOfsz, static_cast<uint8_t>(-3));
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    EXPECT_EQ(read_xyz(), (std::array<int16_t, 3> { 20, 0, 256 - 12 }));
}

TEST_F(SimulatedAdxl345Test, IdealSensorAtRestReadsOneG)
{
    make({ .motion = std::make_shared<StillMotion>(pose_attitude(35, -120)) });
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    for (int i = 0; i < 20; ++i) {
        advance(kPeriod100Hz);
        const Eigen::Vector3d h = read_vector();
        EXPECT_NEAR(h.norm() / 256.0, 1.0, 0.004);
        EXPECT_NEAR(pitch_deg_of(h), 35, 0.3);
        EXPECT_NEAR(roll_deg_of(h), -120, 0.3);
    }
}

TEST_F(SimulatedAdxl345Test, NoiseAtTheRegistersMatchesTheDatasheet)
{
    for (uint8_t code : { uint8_t { 0x0A }, uint8_t { 0x0C } }) {
        make({ .motion = std::make_shared<StillMotion>(pose_attitude(10, 20)),
            .error_model = ErrorModel::paper_like(8),
            .seed = 99 });
        write(R::kBwRate, code);
        write(R::kDataFormat, 0x0B);
        write(R::kPowerCtl, kMeasure);
        const int64_t period = code == 0x0A ? kPeriod100Hz : kPeriod100Hz / 4;
        const int n = 20000;
        Eigen::Vector3d sum = Eigen::Vector3d::Zero(), sum_sq = Eigen::Vector3d::Zero();
        for (int i = 0; i < n; ++i) {
            advance(period);
            const Eigen::Vector3d h = read_vector();
            sum += h;
            sum_sq += h.cwiseAbs2();
        }
        const Eigen::Vector3d mean = sum / n;
        const Eigen::Vector3d rms = (sum_sq / n - mean.cwiseAbs2()).cwiseSqrt();
        const double factor = code == 0x0A ? 1.0 : 2.0; // sqrt(400 / 100)
        const auto expected
            = [&](double sigma) { return std::sqrt(sigma * sigma * factor * factor + 1.0 / 12); };
        EXPECT_NEAR(rms.x(), expected(0.75), 0.05 * factor) << int { code };
        EXPECT_NEAR(rms.y(), expected(0.75), 0.05 * factor);
        EXPECT_NEAR(rms.z(), expected(1.1), 0.06 * factor);
    }
}

TEST_F(SimulatedAdxl345Test, TrueCalibrationRecoversTheTruthFromRegisters)
{
    const ErrorModel model = ErrorModel::paper_like(17);
    const auto motion = std::make_shared<StillMotion>(pose_attitude(-30, 60));
    make({ .motion = motion, .error_model = model, .seed = 3 });
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    const int n = 2000;
    for (int i = 0; i < n; ++i) {
        advance(kPeriod100Hz);
        mean += read_vector();
    }
    mean /= n;
    const Eigen::Vector3d g = model.true_K() * (mean - model.true_b());
    EXPECT_NEAR((g - motion->specific_force_g(0)).norm(), 0.0, 0.001);
    // Uncalibrated, the error model's bias and scale are plainly visible.
    EXPECT_GT((mean / 256.0 - motion->specific_force_g(0)).norm(), 0.01);
}

TEST_F(SimulatedAdxl345Test, InjectedNacksAndTimeoutsFailAndChangeNothing)
{
    sim->inject_nack(2);
    sim->inject_timeouts(1);
    const uint8_t tx[2] = { R::kOfsx, 7 };
    auto first = sim->transfer(kAddr, tx, {});
    ASSERT_FALSE(first.ok());
    EXPECT_EQ(first.error().code(), EREMOTEIO);
    EXPECT_EQ(sim->transfer(kAddr, tx, {}).error().code(), EREMOTEIO);
    auto timed_out = sim->transfer(kAddr, tx, {});
    ASSERT_FALSE(timed_out.ok());
    EXPECT_EQ(timed_out.error().code(), ETIMEDOUT);
    EXPECT_EQ(sim->peek(R::kOfsx), 0);
    ASSERT_TRUE(sim->transfer(kAddr, tx, {}).ok());
    EXPECT_EQ(sim->peek(R::kOfsx), 7);
}

TEST_F(SimulatedAdxl345Test, AWrongAddressIsNacked)
{
    const uint8_t tx[1] = { R::kDevid };
    uint8_t rx[1] = {};
    auto status = sim->transfer(0x1D, tx, rx);
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(status.error().code(), EREMOTEIO);
}

TEST_F(SimulatedAdxl345Test, ResetDeviceRestoresDefaultsAndStopsMeasuring)
{
    write(R::kBwRate, 0x0D);
    write(R::kDataFormat, 0x0B);
    write(R::kFifoCtl, kStream | 4);
    write(R::kIntEnable, kWatermark);
    write(R::kPowerCtl, kMeasure);
    advance(kNsPerSecond / 100);
    EXPECT_GT(read(R::kFifoStatus), 0);
    EXPECT_TRUE(sim->int_line(1).level());
    sim->reset_device();
    EXPECT_EQ(sim->peek(R::kBwRate), 0x0A);
    for (uint8_t reg :
        { R::kPowerCtl, R::kDataFormat, R::kFifoCtl, R::kIntEnable, R::kFifoStatus, R::kIntSource })
        EXPECT_EQ(sim->peek(reg), 0) << int { reg };
    EXPECT_FALSE(sim->int_line(1).level());
    const uint64_t before = sim->samples_generated();
    advance(kNsPerSecond);
    EXPECT_EQ(sim->samples_generated(), before);
}

TEST_F(SimulatedAdxl345Test, WrongDevid)
{
    sim->set_devid(0x00);
    EXPECT_EQ(read(R::kDevid), 0x00);
    sim->reset_device();
    EXPECT_EQ(read(R::kDevid), 0x00);
    sim->set_devid(0xE5);
    EXPECT_EQ(read(R::kDevid), 0xE5);
}

TEST_F(SimulatedAdxl345Test, StuckOutputFreezesWhileSamplesKeepComing)
{
    make({ .motion = std::make_shared<Tumble>(Eigen::Vector3d(90, 45, 0)) });
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    const auto frozen = read_xyz();
    sim->set_stuck(true);
    for (int i = 0; i < 50; ++i) {
        advance(kPeriod100Hz);
        EXPECT_EQ(read(R::kIntSource) & kDataReady, kDataReady);
        EXPECT_EQ(read_xyz(), frozen);
    }
    sim->set_stuck(false);
    advance(kPeriod100Hz);
    EXPECT_NE(read_xyz(), frozen);
}

TEST_F(SimulatedAdxl345Test, ADriftMovesTheOffsetAtOnceOrAlongARamp)
{
    // Flat, perfect, noise-free at 256 LSB/g: z reads 256 in bypass mode.
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    advance(kPeriod100Hz);
    EXPECT_EQ(read_vector(), Eigen::Vector3d(0, 0, 256));
    sim->set_drift(Eigen::Vector3d(0, 0, 0.02)); // 20 mg on z: 5.12 counts
    advance(kPeriod100Hz);
    EXPECT_EQ(read_vector(), Eigen::Vector3d(0, 0, 261));
    EXPECT_NEAR(sim->drift_g().z(), 0.02, 1e-12);
    // Back to zero over 1 s: half way after 0.5 s.
    sim->set_drift(Eigen::Vector3d::Zero(), 1.0);
    advance(50 * kPeriod100Hz);
    EXPECT_NEAR(sim->drift_g().z(), 0.01, 1e-9);
    EXPECT_EQ(read_vector(), Eigen::Vector3d(0, 0, 259)); // 256 + 2.56, rounded
    advance(60 * kPeriod100Hz);
    EXPECT_EQ(read_vector(), Eigen::Vector3d(0, 0, 256));
    EXPECT_EQ(sim->drift_g(), Eigen::Vector3d::Zero());
}

TEST_F(SimulatedAdxl345Test, AnAbsentDeviceNacksEverythingUntilItReturns)
{
    write(R::kOfsy, 9);
    sim->set_present(false);
    const uint8_t tx[1] = { R::kDevid };
    uint8_t rx[1] = {};
    auto status = sim->transfer(kAddr, tx, rx);
    ASSERT_FALSE(status.ok());
    EXPECT_EQ(status.error().code(), EREMOTEIO);
    sim->set_present(true);
    EXPECT_EQ(read(R::kDevid), 0xE5);
    EXPECT_EQ(read(R::kOfsy), 9);
}

TEST_F(SimulatedAdxl345Test, MoveToRotatesSmoothlyToANewStillPose)
{
    write(R::kDataFormat, 0x0B);
    write(R::kPowerCtl, kMeasure);
    advance(kNsPerSecond);
    sim->move_to(Eigen::Vector3d(2, 0, 0), 1.0);
    EXPECT_TRUE(sim->current_specific_force().isApprox(Eigen::Vector3d::UnitZ()));
    clock.advance_ns(kNsPerSecond / 2);
    const Eigen::Vector3d mid = sim->current_specific_force();
    EXPECT_NEAR(mid.x(), std::sqrt(0.5), 1e-9);
    EXPECT_NEAR(mid.z(), std::sqrt(0.5), 1e-9);
    advance(kNsPerSecond);
    EXPECT_TRUE(sim->current_specific_force().isApprox(Eigen::Vector3d::UnitX()));
    EXPECT_EQ(read_xyz(), (std::array<int16_t, 3> { 256, 0, 0 }));
}

TEST_F(SimulatedAdxl345Test, SetMotionStartsTheNewMotionNow)
{
    clock.advance_ns(5 * kNsPerSecond);
    sim->set_motion(std::make_shared<PoseSequence>(
        std::vector<Eigen::Vector3d> { -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitX() },
        PoseSequence::Options { 1.0, 1.0, false, 0.0, 1 }));
    EXPECT_TRUE(sim->current_specific_force().isApprox(-Eigen::Vector3d::UnitY()));
    clock.advance_ns(3 * kNsPerSecond);
    EXPECT_TRUE(sim->current_specific_force().isApprox(Eigen::Vector3d::UnitX()));
}

TEST_F(SimulatedAdxl345Test, ReplayedCountsAreOutputAsTheyAre)
{
    make({ .motion = counting_replay(10, 50.0), .error_model = ErrorModel::paper_like(2) });
    write(R::kBwRate, 0x0A); // 100 Hz: each 50 Hz point is held for two samples
    write(R::kPowerCtl, kMeasure);
    std::vector<int16_t> xs;
    for (int i = 0; i < 8; ++i) {
        advance(kPeriod100Hz);
        xs.push_back(read_xyz()[0]);
    }
    EXPECT_EQ(xs, (std::vector<int16_t> { 0, 1, 1, 2, 2, 3, 3, 4 }));
}

TEST_F(SimulatedAdxl345Test, ConcurrentTransfersAndMotionChangesAreSafe)
{
    write(R::kFifoCtl, kStream);
    write(R::kPowerCtl, kMeasure);
    std::atomic<bool> failed { false };
    std::thread sampler([&] {
        for (int i = 0; i < 2000; ++i) {
            clock.advance_ns(kPeriod100Hz);
            const uint8_t tx[1] = { R::kDatax0 };
            uint8_t rx[6] = {};
            if (!sim->transfer(kAddr, tx, rx).ok())
                failed = true;
        }
    });
    for (int i = 0; i < 500; ++i) {
        sim->move_to(calibration_poses(26)[static_cast<size_t>(i % 26)], 0.1);
        if (i % 50 == 0)
            sim->set_motion(std::make_shared<Tumble>());
        (void)sim->int_line(1).consume();
    }
    sampler.join();
    EXPECT_FALSE(failed);
    EXPECT_EQ(sim->samples_generated(), 2000u);
}

TEST(SimulatedAdxl345RealTime, TimerDrivenLineWakesAPollAtTheNextEdge)
{
    const MonotonicClock clock;
    SimulatedAdxl345 sim(clock);
    const uint8_t rate[2] = { R::kBwRate, 0x0C }; // 400 Hz
    const uint8_t enable[2] = { R::kIntEnable, kDataReady };
    const uint8_t measure[2] = { R::kPowerCtl, kMeasure };
    ASSERT_TRUE(sim.transfer(kAddr, rate, {}).ok());
    ASSERT_TRUE(sim.transfer(kAddr, enable, {}).ok());
    ASSERT_TRUE(sim.transfer(kAddr, measure, {}).ok());
    SimulatedInterruptLine& line = sim.int_line(1);
    for (int i = 0; i < 3; ++i) {
        pollfd p { line.fd(), POLLIN, 0 };
        ASSERT_EQ(::poll(&p, 1, 5000), 1);
        const auto edge = line.consume();
        ASSERT_TRUE(edge.ok());
        ASSERT_TRUE(edge->has_value());
        EXPECT_LE(**edge, clock.now_ns());
        const uint8_t tx[1] = { R::kDatax0 };
        uint8_t rx[6] = {};
        ASSERT_TRUE(sim.transfer(kAddr, tx, rx).ok());
        EXPECT_FALSE(line.level());
    }
}

// CLOCK_MONOTONIC shifted by a fixed offset: a real-time clock (so the lines are timer driven) whose
// predicted edges lie far enough ahead that their timers are still pending when inspected.
class ShiftedMonotonicClock final : public Clock {
public:
    explicit ShiftedMonotonicClock(int64_t shift_ns)
        : shift_ns_(shift_ns)
    {
    }
    int64_t now_ns() const override { return MonotonicClock().now_ns() + shift_ns_; }

private:
    int64_t shift_ns_;
};

double armed_in_s(int fd)
{
    itimerspec spec {};
    timerfd_gettime(fd, &spec);
    return static_cast<double>(spec.it_value.tv_sec) + static_cast<double>(spec.it_value.tv_nsec) * 1e-9;
}

TEST(SimulatedAdxl345RealTime, TimerIsArmedForThePredictedEdgeNotEveryTick)
{
    // Edges predicted 1000 s (plus the ticks to the event) ahead of CLOCK_MONOTONIC.
    const ShiftedMonotonicClock clock(1000 * kNsPerSecond);
    SimulatedAdxl345 sim(clock);
    const uint8_t rate[2] = { R::kBwRate, 0x06 }; // 6.25 Hz: a 160 ms period leaves wide margins
    const uint8_t fifo[2] = { R::kFifoCtl, static_cast<uint8_t>(kStream | 16) };
    const uint8_t enable[2] = { R::kIntEnable, kWatermark };
    const uint8_t map[2] = { R::kIntMap, kWatermark };
    const uint8_t measure[2] = { R::kPowerCtl, kMeasure };
    for (const auto* tx : { rate, fifo, enable, map, measure })
        ASSERT_TRUE(sim.transfer(kAddr, std::span<const uint8_t>(tx, 2), {}).ok());
    SimulatedInterruptLine& int2 = sim.int_line(2);
    // Watermark 16 at 6.25 Hz: one wake-up 2.56 s after measurement starts, none per sample.
    const double watermark_in = armed_in_s(int2.fd()) - 1000.0;
    EXPECT_GT(watermark_in, 1.0);
    EXPECT_LE(watermark_in, 2.56);
    EXPECT_EQ(armed_in_s(sim.int_line(1).fd()), 0.0); // nothing routed to INT1: disarmed
    EXPECT_FALSE(readable(int2.fd()));
    // Routing DATA_READY to INT1 arms it for the next sample instead.
    const uint8_t both[2] = { R::kIntEnable, static_cast<uint8_t>(kWatermark | kDataReady) };
    ASSERT_TRUE(sim.transfer(kAddr, both, {}).ok());
    const double data_ready_in = armed_in_s(sim.int_line(1).fd()) - 1000.0;
    EXPECT_GT(data_ready_in, 0.0);
    EXPECT_LE(data_ready_in, 0.16);
}

} // namespace
} // namespace acceld::sim
