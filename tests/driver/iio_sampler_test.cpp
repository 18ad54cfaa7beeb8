// SPDX-License-Identifier: MIT
// The IIO sampler on a fake sysfs tree (tests/driver/fake_iio.h), its code unchanged: sysfs polling at
// the configured rate with the same averaging as the ADXL345 sampler, the sampling frequency asked of
// the driver (and what happens when it refuses), buffered reading of the documented scan layout from a
// FIFO standing for /dev/iio:deviceN with the kernel's timestamps and the scans they say were lost, and
// the fallbacks and re-initialisations around both.
#include <chrono>
#include <thread>

#include <gtest/gtest.h>
#include <unistd.h>

#include "driver/iio_sampler.h"
#include "tests/driver/fake_iio.h"

namespace acceld::driver {
namespace {

using testing::FakeIio;
constexpr int64_t kMs = 1'000'000;

class IioSamplerTest : public ::testing::Test {
public:
    FakeIio fake;
    RingBuffer<Sample> ring { 1 << 12 };
    std::unique_ptr<IioSampler> sampler;
    uint64_t cursor = 0;

    IioSamplerConfig config(const std::string& device, int output_hz)
    {
        IioSamplerConfig c;
        c.device = device;
        c.sysfs_root = fake.iio_root();
        c.dev_root = fake.dev_root();
        c.output_hz = output_hz;
        return c;
    }
    void start(IioSamplerConfig c, const Clock& clock)
    {
        sampler = std::make_unique<IioSampler>(std::move(c), clock, ring);
        sampler->step(0);
    }
    // Steps the sampler as the daemon's loop does, for `ms` of real time.
    void run_for_ms(int ms)
    {
        const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
        while (std::chrono::steady_clock::now() < end)
            sampler->step(std::min(sampler->timeout_ms(), 20));
    }
    std::vector<Sample> take()
    {
        std::vector<Sample> out;
        Sample s;
        while (ring.read(cursor, s) == RingBuffer<Sample>::ReadResult::kOk) {
            out.push_back(s);
            ++cursor;
        }
        return out;
    }
    void write_scan(int fd, const std::vector<uint8_t>& scan)
    {
        ASSERT_EQ(::write(fd, scan.data(), scan.size()), 16);
    }
};

TEST_F(IioSamplerTest, PollsSysfsAtTheRateWithTheAdxl345SamplersAveraging)
{
    const std::string dir = fake.add_device(0, "adxl345");
    FakeIio::set_raw(dir, 10, -20, 256);
    FakeIio::set(dir, "sampling_frequency", "12.500000000");
    MonotonicClock clock;
    start(config("adxl345", 20), clock);
    const IioStatus st = sampler->status();
    ASSERT_EQ(st.state, SamplerState::kStreaming) << st.last_error;
    EXPECT_EQ(st.mode, IioMode::kSysfs);
    EXPECT_NE(st.mode_note.find("no buffer"), std::string::npos) << st.mode_note;
    // 20 Hz: 5 x 20 = 100 Hz is the smallest multiple the driver lists; asked for and in force.
    EXPECT_EQ(FakeIio::get(dir, "sampling_frequency"), "100");
    EXPECT_EQ(st.requested_frequency_hz, 100);
    EXPECT_EQ(st.sampling_frequency_hz, 100);
    EXPECT_EQ(st.frequency_note, "");
    EXPECT_EQ(st.plan.native_hz, 100);
    EXPECT_EQ(st.plan.averaging, 5);
    EXPECT_NEAR(st.lsb_per_g, 9.80665 / 0.0383, 1e-9);
    EXPECT_EQ(st.scale_text, "0.038300");
    EXPECT_EQ(st.timestamps, "read time");

    run_for_ms(600);
    const auto samples = take();
    ASSERT_GE(samples.size(), 5u);
    EXPECT_LE(samples.size(), 13u);
    for (const Sample& s : samples) {
        EXPECT_EQ(s.averaged, 5);
        EXPECT_EQ(s.counts[0], 10);
        EXPECT_EQ(s.counts[1], -20);
        EXPECT_EQ(s.counts[2], 256);
    }
    for (size_t i = 1; i < samples.size(); ++i)
        EXPECT_GT(samples[i].mono_ns, samples[i - 1].mono_ns);
    const IioStatus after = sampler->status();
    EXPECT_EQ(after.counters.samples, samples.size());
    EXPECT_GE(after.counters.device_samples, 5 * samples.size());
}

// in_accel_offset is added before the scale (IIO: value = (raw + offset) * scale), and an axis with a
// scale of its own is brought to the x axis' counts, so that one counts-per-g holds for all three.
TEST_F(IioSamplerTest, OffsetsAndPerAxisScalesGiveCountsOfOneScale)
{
    const std::string dir = fake.add_device(0, "bma180", "1-0040", "bma180");
    FakeIio::set(dir, "in_accel_offset", "2");
    FakeIio::set(dir, "in_accel_y_scale", "0.076600");
    FakeIio::set_raw(dir, 10, 10, 10);
    MonotonicClock clock;
    start(config("bma180", 20), clock);
    ASSERT_EQ(sampler->status().state, SamplerState::kStreaming) << sampler->status().last_error;
    run_for_ms(400);
    const auto samples = take();
    ASSERT_FALSE(samples.empty());
    EXPECT_DOUBLE_EQ(samples.back().counts[0], 12);
    EXPECT_DOUBLE_EQ(samples.back().counts[1], 24);
    EXPECT_DOUBLE_EQ(samples.back().counts[2], 12);
}

// A driver that refuses the rate (here the write fails as on a full device): the reason is said, the
// device's rate is then unknown, and acceld reads at rate_hz without averaging.
TEST_F(IioSamplerTest, ARefusedSamplingFrequencyIsSaidAndTheSamplesStillFlow)
{
    const std::string dir = fake.add_device(0, "adxl345");
    ::unlink((dir + "/sampling_frequency").c_str());
    ASSERT_EQ(::symlink("/dev/full", (dir + "/sampling_frequency").c_str()), 0);
    MonotonicClock clock;
    start(config("adxl345", 20), clock);
    const IioStatus st = sampler->status();
    ASSERT_EQ(st.state, SamplerState::kStreaming) << st.last_error;
    EXPECT_NE(st.frequency_note.find("not set to 100 Hz"), std::string::npos) << st.frequency_note;
    EXPECT_NE(st.frequency_note.find("No space left on device"), std::string::npos) << st.frequency_note;
    EXPECT_EQ(st.plan.averaging, 1);
    EXPECT_EQ(st.plan.native_hz, 20);
    run_for_ms(300);
    EXPECT_FALSE(take().empty());
}

TEST_F(IioSamplerTest, ADriverWithoutSamplingFrequencyIsReadAtTheRateAndSaysSo)
{
    const std::string dir = fake.add_device(0, "dmard10", "1-0018", "dmard10");
    ::unlink((dir + "/sampling_frequency").c_str());
    ::unlink((dir + "/sampling_frequency_available").c_str());
    MonotonicClock clock;
    start(config("dmard10", 20), clock);
    const IioStatus st = sampler->status();
    ASSERT_EQ(st.state, SamplerState::kStreaming) << st.last_error;
    EXPECT_NE(st.frequency_note.find("offers no sampling_frequency"), std::string::npos) << st.frequency_note;
    EXPECT_EQ(st.sampling_frequency_hz, 0);
    EXPECT_EQ(st.plan.averaging, 1);
}

// The documented buffer: scan elements enabled, length and watermark from the plan, the device's own
// data-ready trigger, monotonic timestamps; scans read from the character device (a FIFO here) and
// averaged with the kernel's times; a step in the timestamps counts the scans that never came.
TEST_F(IioSamplerTest, ReadsTheBufferWithTheKernelsTimestampsAndCountsLostScans)
{
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452");
    FakeIio::set(dir, "in_accel_scale", "0.009577");
    FakeIio::set(dir, "sampling_frequency", "50.000000");
    FakeIio::set(dir, "sampling_frequency_available",
        "1.560000 6.250000 12.500000 50.000000 100.000000 200.000000 400.000000 800.000000");
    fake.add_buffer(dir, "be:s12/16>>4");
    fake.add_trigger(0, "mma8452-dev0");
    const int writer = fake.open_chardev_writer(dir);
    ASSERT_GE(writer, 0);
    ManualClock clock;
    start(config("mma8452", 40), clock);
    const IioStatus st = sampler->status();
    ASSERT_EQ(st.state, SamplerState::kStreaming) << st.last_error << " / " << st.mode_note;
    ASSERT_EQ(st.mode, IioMode::kBuffer) << st.mode_note;
    EXPECT_EQ(FakeIio::get(dir, "sampling_frequency"), "200");
    EXPECT_EQ(FakeIio::get(dir, "scan_elements/in_accel_x_en"), "1");
    EXPECT_EQ(FakeIio::get(dir, "scan_elements/in_accel_z_en"), "1");
    EXPECT_EQ(FakeIio::get(dir, "scan_elements/in_timestamp_en"), "1");
    EXPECT_EQ(FakeIio::get(dir, "buffer/length"), "200"); // a second of scans
    EXPECT_EQ(FakeIio::get(dir, "buffer/watermark"), "5");
    EXPECT_EQ(FakeIio::get(dir, "trigger/current_trigger"), "mma8452-dev0");
    EXPECT_EQ(FakeIio::get(dir, "current_timestamp_clock"), "monotonic");
    EXPECT_EQ(FakeIio::get(dir, "buffer/enable"), "1");
    EXPECT_EQ(st.trigger, "mma8452-dev0");
    EXPECT_EQ(st.timestamps, "kernel (monotonic)");
    EXPECT_EQ(st.plan.averaging, 5);
    EXPECT_EQ(st.realbits, 12);
    EXPECT_EQ(st.full_scale_counts, 2048);
    EXPECT_NEAR(st.range_g, 2.0, 0.001);
    EXPECT_NEAR(st.lsb_per_g, 1024, 0.1);

    // Ten scans 5 ms apart, the second block 1024 higher on z; one and a half scans first, the rest after.
    const int64_t t0 = 5'000'000'000;
    std::vector<uint8_t> bytes;
    for (int i = 0; i < 10; ++i) {
        const auto s = testing::be12_scan(i, -i, i < 5 ? 0 : 1024, t0 + i * 5 * kMs);
        bytes.insert(bytes.end(), s.begin(), s.end());
    }
    ASSERT_EQ(::write(writer, bytes.data(), 24), 24);
    sampler->step(0);
    ASSERT_EQ(::write(writer, bytes.data() + 24, bytes.size() - 24), static_cast<ssize_t>(bytes.size() - 24));
    sampler->step(0);
    auto samples = take();
    ASSERT_EQ(samples.size(), 2u);
    EXPECT_EQ(samples[0].averaged, 5);
    EXPECT_DOUBLE_EQ(samples[0].counts[0], 2); // mean of 0..4
    EXPECT_DOUBLE_EQ(samples[0].counts[1], -2);
    EXPECT_DOUBLE_EQ(samples[0].counts[2], 0);
    EXPECT_EQ(samples[0].mono_ns, t0 + 4 * 5 * kMs); // the block's newest scan, as the kernel dated it
    EXPECT_DOUBLE_EQ(samples[1].counts[2], 1024);
    EXPECT_EQ(samples[1].mono_ns, t0 + 9 * 5 * kMs);
    EXPECT_EQ(samples[1].seq, samples[0].seq + 1);

    // Five scans missing (the kernel's buffer dropped them): one output sample's worth.
    for (int i = 15; i < 20; ++i)
        write_scan(writer, testing::be12_scan(0, 0, 1024, t0 + i * 5 * kMs));
    sampler->step(0);
    samples = take();
    ASSERT_EQ(samples.size(), 1u);
    EXPECT_EQ(samples[0].seq, 3u); // seq 2 was lost with the scans
    EXPECT_TRUE(samples[0].flags & Sample::kAfterGap);
    const IioStatus after = sampler->status();
    EXPECT_EQ(after.counters.lost_device_samples, 5u);
    EXPECT_EQ(after.counters.gaps, 1u);
    EXPECT_EQ(after.counters.device_samples, 15u);

    // The buffer is left as it was found.
    sampler.reset();
    EXPECT_EQ(FakeIio::get(dir, "buffer/enable"), "0");
    EXPECT_EQ(FakeIio::get(dir, "trigger/current_trigger"), "");
}

// A kernel that keeps CLOCK_REALTIME (no current_timestamp_clock): its times are moved onto the
// monotonic timeline.
TEST_F(IioSamplerTest, RealtimeTimestampsAreMovedOntoTheMonotonicClock)
{
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452");
    FakeIio::set(dir, "sampling_frequency_available", "50 100 200 400 800");
    fake.add_buffer(dir, "be:s12/16>>4", true);
    ::unlink((dir + "/current_timestamp_clock").c_str());
    const int writer = fake.open_chardev_writer(dir);
    MonotonicClock clock;
    start(config("mma8452", 40), clock);
    ASSERT_EQ(sampler->status().mode, IioMode::kBuffer) << sampler->status().mode_note;
    EXPECT_EQ(sampler->status().timestamps, "kernel (realtime, converted)");
    EXPECT_EQ(sampler->status().trigger, ""); // triggerless: a hardware FIFO fills the buffer
    timespec rt {};
    clock_gettime(CLOCK_REALTIME, &rt);
    const int64_t realtime = static_cast<int64_t>(rt.tv_sec) * kNsPerSecond + rt.tv_nsec;
    const int64_t mono = clock.now_ns();
    for (int i = 0; i < 5; ++i)
        write_scan(writer, testing::be12_scan(0, 0, 1024, realtime - (4 - i) * 5 * kMs));
    sampler->step(0);
    const auto samples = take();
    ASSERT_EQ(samples.size(), 1u);
    EXPECT_NEAR(static_cast<double>(samples[0].mono_ns), static_cast<double>(mono), 50e6);
}

TEST_F(IioSamplerTest, WithoutATriggerItPollsSysfsAndSaysWhy)
{
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452");
    fake.add_buffer(dir);
    MonotonicClock clock;
    start(config("mma8452", 20), clock);
    const IioStatus st = sampler->status();
    ASSERT_EQ(st.state, SamplerState::kStreaming) << st.last_error;
    EXPECT_EQ(st.mode, IioMode::kSysfs);
    EXPECT_NE(st.mode_note.find("no trigger"), std::string::npos) << st.mode_note;
    EXPECT_EQ(FakeIio::get(dir, "buffer/enable"), "0");
}

TEST_F(IioSamplerTest, ABufferAnotherProgramReadsIsLeftAlone)
{
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452");
    fake.add_buffer(dir);
    fake.add_trigger(0, "mma8452-dev0");
    FakeIio::set(dir, "buffer/enable", "1");
    MonotonicClock clock;
    start(config("mma8452", 20), clock);
    const IioStatus st = sampler->status();
    EXPECT_EQ(st.mode, IioMode::kSysfs);
    EXPECT_NE(st.mode_note.find("already enabled"), std::string::npos) << st.mode_note;
    sampler.reset();
    EXPECT_EQ(FakeIio::get(dir, "buffer/enable"), "1");
}

// A trigger that never fires: after the stuck-data window the sampler re-initialises, polling sysfs.
TEST_F(IioSamplerTest, ABufferThatStaysEmptyGivesWayToSysfsPolling)
{
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452");
    fake.add_buffer(dir);
    fake.add_trigger(0, "mma8452-dev0");
    ASSERT_GE(fake.open_chardev_writer(dir), 0);
    MonotonicClock clock;
    IioSamplerConfig c = config("mma8452", 20);
    c.stuck_after_ns = 150 * kMs;
    start(c, clock);
    ASSERT_EQ(sampler->status().mode, IioMode::kBuffer) << sampler->status().mode_note;
    for (int i = 0; i < 100 && sampler->status().mode != IioMode::kSysfs; ++i)
        run_for_ms(10);
    const IioStatus st = sampler->status();
    EXPECT_EQ(st.mode, IioMode::kSysfs);
    EXPECT_NE(st.mode_note.find("delivered no scans"), std::string::npos) << st.mode_note;
    EXPECT_EQ(st.counters.reinits_by_cause[static_cast<size_t>(ReinitCause::kStuckData)], 1u);
    EXPECT_EQ(FakeIio::get(dir, "buffer/enable"), "0");
}

// The scale is what the counts mean: changed under acceld, the device is configured again, and the
// new scale is the one in force.
TEST_F(IioSamplerTest, AChangedScaleReinitialisesWithTheNewScale)
{
    const std::string dir = fake.add_device(0, "mma8452", "1-001d", "mma8452");
    FakeIio::set(dir, "in_accel_scale", "0.009577");
    MonotonicClock clock;
    IioSamplerConfig c = config("mma8452", 20);
    c.verify_interval_ns = 30 * kMs;
    start(c, clock);
    ASSERT_EQ(sampler->status().state, SamplerState::kStreaming);
    FakeIio::set(dir, "in_accel_scale", "0.019154");
    run_for_ms(300);
    const IioStatus st = sampler->status();
    EXPECT_EQ(st.state, SamplerState::kStreaming);
    EXPECT_EQ(st.scale_text, "0.019154");
    EXPECT_NEAR(st.lsb_per_g, 512, 0.1);
    EXPECT_EQ(st.counters.reinits_by_cause[static_cast<size_t>(ReinitCause::kRegisterMismatch)], 1u);
    EXPECT_NE(st.last_error.find("changed from 0.009577 to 0.019154"), std::string::npos) << st.last_error;
}

// The driver unbound (the device gone from sysfs): absent, looked for again, and found again under
// another number once it is back.
TEST_F(IioSamplerTest, AVanishedDeviceIsAbsentAndFoundAgainByName)
{
    const std::string dir = fake.add_device(0, "adxl345");
    MonotonicClock clock;
    IioSamplerConfig c = config("adxl345", 20);
    c.verify_interval_ns = 20 * kMs;
    c.reprobe_interval_ns = 20 * kMs;
    start(c, clock);
    ASSERT_EQ(sampler->status().state, SamplerState::kStreaming);
    ::unlink((fake.iio_root() + "/iio:device0").c_str());
    run_for_ms(300);
    IioStatus st = sampler->status();
    EXPECT_EQ(st.state, SamplerState::kAbsent) << st.last_error;
    EXPECT_NE(st.last_error.find("no IIO accelerometer named \"adxl345\""), std::string::npos)
        << st.last_error;
    fake.add_device(1, "adxl345", "1-0053");
    run_for_ms(300);
    st = sampler->status();
    EXPECT_EQ(st.state, SamplerState::kStreaming) << st.last_error;
    EXPECT_EQ(st.device.id, "iio:device1");
    EXPECT_GE(st.counters.reinits, 1u);
}

TEST(IioSamplerConfigTest, RefusesWhatCanNeverStream)
{
    IioSamplerConfig c;
    c.device = "adxl345";
    c.output_hz = 0;
    EXPECT_FALSE(IioSampler::validate(c).ok());
    c.output_hz = 40;
    c.device.clear();
    EXPECT_FALSE(IioSampler::validate(c).ok());
}

} // namespace
} // namespace acceld::driver
