// SPDX-License-Identifier: MIT
// The sampler state machine against the simulated ADXL345 on a ManualClock: streaming and block
// averaging, timestamps and sequence numbers over FIFO batches, FIFO drains under scheduling delays,
// overruns, and re-initialisation after every injected fault.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <poll.h>

#include "driver/sampler.h"
#include "sim/simulated_adxl345.h"
#include "tests/driver/sim_fixture.h"

namespace acceld::driver {
namespace {

constexpr int64_t kMs = 1'000'000;

class SamplerTest : public ::testing::Test {
public:
    ManualClock clock;
    sim::SimulatedAdxl345 sim { clock, testing::noisy_level() };
    testing::RecordingBus bus { sim, &clock };
    RingBuffer<Sample> ring { 1 << 14 };
    std::unique_ptr<Sampler> sampler;
    uint64_t cursor = 0;

    SamplerConfig base_config()
    {
        SamplerConfig config;
        config.sleep = testing::advancing_sleep(clock, sim);
        return config;
    }
    void start(SamplerConfig config)
    {
        sampler = std::make_unique<Sampler>(bus, std::move(config), clock, ring, &sim.int_line(1));
        sampler->step(0);
    }
    void start() { start(base_config()); }

    // Advances simulated time in steps of `step_ns`, letting the sampler service the device.
    void run_for(int64_t ns, int64_t step_ns = 5 * kMs)
    {
        for (int64_t t = 0; t < ns; t += step_ns) {
            clock.advance_ns(step_ns);
            sim.update();
            sampler->step(0);
        }
    }
    // Runs until the sampler streams again; returns the simulated time that took (or -1).
    int64_t run_until_streaming(int64_t limit_ns)
    {
        const int64_t start_ns = clock.now_ns();
        for (int64_t t = 0; t <= limit_ns; t += 5 * kMs) {
            if (sampler->state() == SamplerState::kStreaming)
                return clock.now_ns() - start_ns;
            clock.advance_ns(5 * kMs);
            sim.update();
            sampler->step(0);
        }
        return -1;
    }
    std::vector<Sample> take_samples()
    {
        std::vector<Sample> out;
        Sample s;
        while (ring.read(cursor, s) == RingBuffer<Sample>::ReadResult::kOk) {
            out.push_back(s);
            ++cursor;
        }
        return out;
    }
    uint64_t reinits(ReinitCause cause) const
    {
        return sampler->status().counters.reinits_by_cause[static_cast<size_t>(cause)];
    }
    // Streams a while, then checks samples keep coming after the fault cleared.
    void expect_streaming_resumes()
    {
        take_samples();
        run_for(500 * kMs);
        const auto after = take_samples();
        EXPECT_GE(after.size(), 18u);
        EXPECT_EQ(sampler->state(), SamplerState::kStreaming);
    }
};

TEST_F(SamplerTest, StreamsFortyHertzFromTwoHundredAveragedByFive)
{
    start();
    EXPECT_EQ(sampler->state(), SamplerState::kStreaming);
    run_for(2 * kNsPerSecond);
    const auto samples = take_samples();
    ASSERT_GE(samples.size(), 78u);
    ASSERT_LE(samples.size(), 80u);
    for (size_t i = 0; i < samples.size(); ++i) {
        EXPECT_EQ(samples[i].seq, i);
        EXPECT_EQ(samples[i].averaged, 5);
        EXPECT_EQ(samples[i].flags, 0);
        EXPECT_NEAR(samples[i].counts[2], 256, 3);
        EXPECT_NEAR(samples[i].counts[0], 0, 3);
    }
    const SamplerStatus status = sampler->status();
    EXPECT_STREQ(status.state_name, "streaming");
    EXPECT_EQ(status.devid, std::optional<uint8_t>(0xE5));
    EXPECT_EQ(status.plan.rate_code, 0xB);
    EXPECT_DOUBLE_EQ(status.plan.native_hz, 200);
    EXPECT_EQ(status.plan.output_hz, 40);
    EXPECT_DOUBLE_EQ(status.plan.averaging, 5);
    EXPECT_EQ(status.plan.watermark, 5);
    EXPECT_EQ(status.range_g, 2);
    EXPECT_TRUE(status.full_resolution);
    EXPECT_DOUBLE_EQ(status.lsb_per_g, 256);
    EXPECT_EQ(status.last_sample_ns, samples.back().mono_ns);
    EXPECT_EQ(status.counters.output_samples, samples.size());
    EXPECT_EQ(status.counters.reinits, 0u);
    EXPECT_EQ(status.counters.overruns, 0u);
    EXPECT_EQ(status.interrupt_name, sim.int_line(1).name());
    EXPECT_GT(status.counters.interrupts, 70u); // a watermark interrupt per output sample
    // The register table written for 40 Hz: 200 Hz, stream mode with watermark 5.
    EXPECT_EQ(sim.peek(0x2C), 0x0B);
    EXPECT_EQ(sim.peek(0x38), 0x80 | 5);
    EXPECT_EQ(sim.peek(0x2E), 0x03);
}

TEST_F(SamplerTest, OutputIsTheExactMeanOfEachBlockOfFiveDeviceSamples)
{
    start();
    bus.transfers.clear();
    run_for(kNsPerSecond);
    std::vector<std::array<int, 3>> device;
    for (const auto& t : bus.transfers)
        if (t.ok && t.tx == std::vector<uint8_t> { 0x32 } && t.rx.size() == 6) {
            std::array<int, 3> v {};
            for (size_t a = 0; a < 3; ++a)
                v[a] = static_cast<int16_t>(t.rx[2 * a] | (t.rx[2 * a + 1] << 8));
            device.push_back(v);
        }
    const auto samples = take_samples();
    ASSERT_GE(samples.size(), 38u);
    ASSERT_GE(device.size(), samples.size() * 5);
    bool any_difference_from_raw = false;
    for (size_t i = 0; i < samples.size(); ++i)
        for (size_t a = 0; a < 3; ++a) {
            double sum = 0;
            for (size_t k = 0; k < 5; ++k)
                sum += device[5 * i + k][a];
            EXPECT_DOUBLE_EQ(samples[i].counts[a], sum / 5) << i << " " << a;
            any_difference_from_raw = any_difference_from_raw || samples[i].counts[a] != device[5 * i][a];
        }
    EXPECT_TRUE(any_difference_from_raw); // noise is present, so averaging did something
}

TEST_F(SamplerTest, TimestampsAreSteadyAndMonotonicOverFifoBatches)
{
    start();
    std::mt19937 rng(42);
    std::uniform_int_distribution<int64_t> delay(1, 120); // ms between services
    for (int i = 0; i < 60; ++i)
        run_for(delay(rng) * kMs, delay(rng) * kMs);
    const auto samples = take_samples();
    ASSERT_GT(samples.size(), 100u);
    for (size_t i = 1; i < samples.size(); ++i) {
        EXPECT_EQ(samples[i].seq, samples[i - 1].seq + 1);
        const int64_t dt = samples[i].mono_ns - samples[i - 1].mono_ns;
        EXPECT_GT(dt, 0);
        EXPECT_NEAR(static_cast<double>(dt), 25e6, 0.05e6) << i; // 25 ms within 50 us
        EXPECT_LE(samples[i].mono_ns, clock.now_ns());
    }
    EXPECT_EQ(sampler->status().counters.lost_device_samples, 0u);
}

TEST_F(SamplerTest, NoDeviceSampleLostAcrossDelaysUpToTheFifoDepth)
{
    start();
    // The watermark interrupt comes at 5 entries; the 32-entry FIFO then has room for 27 more,
    // 135 ms at 200 Hz. Answer every interrupt after a random latency of up to 130 ms.
    std::mt19937 rng(7);
    std::uniform_int_distribution<int64_t> latency(0, 130);
    for (int i = 0; i < 80; ++i) {
        while (!sim.int_line(1).level()) {
            clock.advance_ns(kMs);
            sim.update();
        }
        clock.advance_ns(latency(rng) * kMs);
        sim.update();
        sampler->step(0);
    }
    const SamplerStatus status = sampler->status();
    EXPECT_EQ(status.counters.overruns, 0u);
    EXPECT_EQ(status.counters.lost_device_samples, 0u);
    EXPECT_EQ(sim.samples_lost(), 0u);
    EXPECT_EQ(
        status.counters.device_samples + static_cast<uint64_t>(sim.fifo_entries()), sim.samples_generated());
    const auto samples = take_samples();
    for (size_t i = 0; i < samples.size(); ++i) {
        EXPECT_EQ(samples[i].seq, i);
        EXPECT_EQ(samples[i].flags & Sample::kAfterGap, 0);
    }
}

TEST_F(SamplerTest, BlocksComeBackInStepWithTheInterruptsAfterALateService)
{
    start();
    run_for(500 * kMs, kMs);
    // One late service: 7 entries instead of the watermark's 5, so a block is left 2/5 full.
    while (!sim.int_line(1).level()) {
        clock.advance_ns(kMs);
        sim.update();
    }
    clock.advance_ns(11 * kMs);
    sim.update();
    sampler->step(0);
    take_samples();
    const uint64_t polls_before = sampler->status().counters.block_polls;
    // From then on every output sample must be read soon after its last device sample: the age of a
    // sample when it reaches the ring, at a 1 ms step, stays within the step and the poll margin.
    int64_t worst = 0;
    size_t seen = 0;
    for (int i = 0; i < 1000; ++i) {
        clock.advance_ns(kMs);
        sim.update();
        sampler->step(0);
        for (const Sample& s : take_samples()) {
            if (seen++ >= 2) // the first two may predate the realignment
                worst = std::max(worst, clock.now_ns() - s.mono_ns);
        }
    }
    EXPECT_GE(seen, 38u);
    EXPECT_LE(worst, 3 * kMs) << "a sample waited " << worst / 1e6 << " ms in the FIFO";
    const SamplerStatus status = sampler->status();
    EXPECT_GE(status.counters.block_polls, polls_before + 1);
    EXPECT_LE(status.counters.block_polls, polls_before + 3); // once in step, interrupts suffice
    EXPECT_EQ(status.counters.lost_device_samples, 0u);
}

TEST_F(SamplerTest, OverrunBeyondTheFifoIsCountedAndTheGapFlagged)
{
    start();
    run_for(kNsPerSecond);
    const auto before = take_samples();
    ASSERT_FALSE(before.empty());
    clock.advance_ns(400 * kMs); // 80 device samples into a 32-entry FIFO
    sim.update();
    sampler->step(0);
    run_for(200 * kMs);
    const SamplerStatus status = sampler->status();
    EXPECT_GE(status.counters.overruns, 1u);
    EXPECT_NEAR(
        static_cast<double>(status.counters.lost_device_samples), static_cast<double>(sim.samples_lost()), 2);
    EXPECT_GE(sim.samples_lost(), 40u);
    const auto after = take_samples();
    ASSERT_FALSE(after.empty());
    EXPECT_TRUE(after.front().flags & Sample::kAfterGap);
    const uint64_t jump = after.front().seq - before.back().seq - 1;
    EXPECT_NEAR(static_cast<double>(jump), static_cast<double>(sim.samples_lost()) / 5, 1.5);
    EXPECT_EQ(status.counters.gaps, 1u);
    for (size_t i = 1; i < after.size(); ++i) {
        EXPECT_EQ(after[i].seq, after[i - 1].seq + 1);
        EXPECT_GT(after[i].mono_ns, after[i - 1].mono_ns);
    }
    EXPECT_GT(after.front().mono_ns, before.back().mono_ns);
    EXPECT_EQ(sampler->state(), SamplerState::kStreaming);
}

std::vector<DeviceSample> take_device_samples(const RingBuffer<DeviceSample>& ring, uint64_t& cursor)
{
    std::vector<DeviceSample> out;
    DeviceSample d;
    while (ring.read(cursor, d) == RingBuffer<DeviceSample>::ReadResult::kOk) {
        out.push_back(d);
        ++cursor;
    }
    return out;
}

TEST_F(SamplerTest, DeviceTapPublishesEveryDeviceSampleBeforeAveraging)
{
    RingBuffer<DeviceSample> device_ring { 1 << 14 };
    uint64_t device_cursor = 0;
    start();
    run_for(kNsPerSecond);
    // Off by default: nothing is published per device sample until asked.
    EXPECT_EQ(device_ring.next_position(), 0u);
    take_samples();
    sampler->tap_device_samples(&device_ring);
    run_for(2 * kNsPerSecond);
    const auto device = take_device_samples(device_ring, device_cursor);
    const auto output = take_samples();
    // 2 s at the native 200 Hz, give or take the FIFO batch in flight at either end.
    ASSERT_GE(device.size(), 390u);
    ASSERT_LE(device.size(), 410u);
    for (size_t i = 1; i < device.size(); ++i) {
        ASSERT_EQ(device[i].seq, device[i - 1].seq + 1);
        EXPECT_NEAR(static_cast<double>(device[i].mono_ns - device[i - 1].mono_ns), 5e6, 0.25e6);
        EXPECT_EQ(device[i].flags, 0);
    }
    // Unaveraged: each output sample is the mean of the five device samples ending at its time.
    size_t matched = 0;
    for (const Sample& s : output) {
        const auto it = std::find_if(
            device.begin(), device.end(), [&](const DeviceSample& d) { return d.mono_ns == s.mono_ns; });
        if (it == device.end() || it - device.begin() < 4)
            continue;
        for (size_t axis = 0; axis < 3; ++axis) {
            double sum = 0;
            for (auto d = it - 4; d <= it; ++d)
                sum += d->counts[axis];
            EXPECT_DOUBLE_EQ(s.counts[axis], sum / 5);
        }
        ++matched;
    }
    EXPECT_GE(matched, output.size() - 2);
    EXPECT_GE(matched, 75u);

    // Turned off, it stops.
    sampler->tap_device_samples(nullptr);
    const uint64_t head = device_ring.next_position();
    run_for(kNsPerSecond);
    EXPECT_EQ(device_ring.next_position(), head);
}

TEST_F(SamplerTest, DeviceTapShowsLostDeviceSamplesAsASeqJump)
{
    RingBuffer<DeviceSample> device_ring { 1 << 14 };
    uint64_t device_cursor = 0;
    start();
    sampler->tap_device_samples(&device_ring);
    run_for(kNsPerSecond);
    const auto before = take_device_samples(device_ring, device_cursor);
    ASSERT_FALSE(before.empty());
    clock.advance_ns(400 * kMs); // 80 device samples into a 32-entry FIFO
    sim.update();
    sampler->step(0);
    run_for(200 * kMs);
    const auto after = take_device_samples(device_ring, device_cursor);
    ASSERT_FALSE(after.empty());
    EXPECT_GE(sim.samples_lost(), 40u);
    EXPECT_TRUE(after.front().flags & Sample::kAfterGap);
    const uint64_t jump = after.front().seq - before.back().seq - 1;
    EXPECT_NEAR(static_cast<double>(jump), static_cast<double>(sim.samples_lost()), 2);
    EXPECT_EQ(jump, sampler->status().counters.lost_device_samples);
    for (size_t i = 1; i < after.size(); ++i) {
        EXPECT_EQ(after[i].seq, after[i - 1].seq + 1);
        EXPECT_FALSE(after[i].flags & Sample::kAfterGap);
    }
}

TEST_F(SamplerTest, RetriesAbsorbShortNackBurstsWithoutReinit)
{
    start();
    run_for(200 * kMs);
    sim.inject_nack(2);
    run_for(300 * kMs);
    const SamplerStatus status = sampler->status();
    EXPECT_EQ(status.counters.i2c_retries, 2u);
    EXPECT_EQ(status.counters.i2c_errors, 2u);
    EXPECT_EQ(status.counters.i2c_failures, 0u);
    EXPECT_EQ(status.counters.reinits, 0u);
    EXPECT_EQ(status.counters.lost_device_samples, 0u);
}

// The daemon's event loop waits on poll_fd() and steps the sampler with step(0): the descriptor is
// readable when a Watermark edge waits, not after the step took it, and not while the sampler is in a
// fault, where edges mean nothing and a level-triggered wait must not spin on them.
TEST_F(SamplerTest, PollFdIsReadableExactlyWhenAnEdgeWaitsWhileStreaming)
{
    auto readable = [&] {
        pollfd p { sampler->poll_fd(), POLLIN, 0 };
        return ::poll(&p, 1, 0) == 1 && (p.revents & POLLIN) != 0;
    };
    start();
    ASSERT_EQ(sampler->state(), SamplerState::kStreaming);
    int edges_seen = 0;
    for (int i = 0; i < 100; ++i) { // 500 ms in 5 ms steps, an edge every 25 ms
        clock.advance_ns(5 * kMs);
        sim.update();
        if (readable()) {
            ++edges_seen;
            sampler->step(0);
            EXPECT_FALSE(readable()) << "step " << i;
        }
    }
    EXPECT_GE(edges_seen, 19);
    EXPECT_GE(take_samples().size(), 19u);

    sim.inject_nack(1000);
    for (int i = 0; i < 400 && sampler->state() == SamplerState::kStreaming; ++i)
        run_for(5 * kMs);
    ASSERT_NE(sampler->state(), SamplerState::kStreaming);
    sim.inject_nack(0);
    clock.advance_ns(50 * kMs); // the device keeps measuring: edges come, unserviced
    sim.update();
    EXPECT_FALSE(readable());
    EXPECT_GT(sampler->deadline_ns(), 0);
}

// A failed service is tried again at a fixed time: an event loop busy with other events, which steps
// the sampler when deadline_ns() has come, must not see that time move away as the clock advances.
TEST_F(SamplerTest, AFailedServiceIsRetriedAtAFixedDeadline)
{
    start();
    run_for(200 * kMs);
    take_samples();
    // Let the next edge come, and make every attempt of the service's first operation fail.
    for (int i = 0; i < 30; ++i) { // an edge every 25 ms
        clock.advance_ns(kMs);
        sim.update();
        pollfd p { sampler->poll_fd(), POLLIN, 0 };
        if (::poll(&p, 1, 0) == 1) {
            sim.inject_nack(3);
            sampler->step(0);
            break;
        }
    }
    ASSERT_EQ(sampler->status().counters.i2c_failures, 1u);
    const int64_t retry_at = sampler->deadline_ns();
    EXPECT_GT(retry_at, clock.now_ns());
    EXPECT_LE(retry_at, clock.now_ns() + 10 * kMs);
    clock.advance_ns(4 * kMs);
    EXPECT_EQ(sampler->deadline_ns(), retry_at);
    clock.advance_ns(retry_at - clock.now_ns());
    sim.update();
    sampler->step(0);
    EXPECT_GT(sampler->deadline_ns(), retry_at);
    EXPECT_FALSE(take_samples().empty()) << "the retried service read the FIFO";
    run_for(300 * kMs);
    EXPECT_GE(take_samples().size(), 11u);
    EXPECT_EQ(sampler->status().counters.reinits, 0u);
    EXPECT_EQ(sampler->status().counters.lost_device_samples, 0u);
}

// Time from the last failed transfer to streaming again.
int64_t recovery_after_last_failure(const testing::RecordingBus& bus, int64_t streaming_again_ns)
{
    int64_t last_failure = 0;
    for (const auto& t : bus.transfers)
        if (!t.ok)
            last_failure = t.at_ns;
    return streaming_again_ns - last_failure;
}

// A burst of bus faults long enough to outlast the retries: the sampler re-initialises, and streams
// again within a second of the last failed transfer.
void check_recovery_from_bus_faults(SamplerTest& t, const char* errno_text)
{
    for (int i = 0; i < 400 && t.reinits(ReinitCause::kI2cErrors) == 0; ++i)
        t.run_for(5 * kMs);
    ASSERT_EQ(t.reinits(ReinitCause::kI2cErrors), 1u);
    EXPECT_NE(t.sampler->state(), SamplerState::kStreaming);
    ASSERT_GE(t.run_until_streaming(20 * kNsPerSecond), 0);
    EXPECT_LE(recovery_after_last_failure(t.bus, t.clock.now_ns()), kNsPerSecond);
    const SamplerStatus status = t.sampler->status();
    EXPECT_GE(status.counters.i2c_failures, 3u);
    EXPECT_GE(status.counters.i2c_retries, 6u);
    EXPECT_NE(status.last_error.find(errno_text), std::string::npos) << status.last_error;
    t.expect_streaming_resumes();
    t.run_for(kNsPerSecond);
    const auto samples = t.take_samples();
    ASSERT_FALSE(samples.empty());
    EXPECT_EQ(t.sampler->status().counters.reinits, status.counters.reinits); // stable again
}

TEST_F(SamplerTest, ReinitAfterANackBurst)
{
    start();
    run_for(500 * kMs);
    sim.inject_nack(40); // far beyond the 3 attempts per operation
    check_recovery_from_bus_faults(*this, "Remote I/O error");
}

TEST_F(SamplerTest, ReinitAfterTimeouts)
{
    start();
    run_for(500 * kMs);
    sim.inject_timeouts(25);
    check_recovery_from_bus_faults(*this, "Connection timed out");
}

TEST_F(SamplerTest, ReinitWithinASecondAfterADeviceReset)
{
    start();
    run_for(500 * kMs);
    take_samples();
    sim.reset_device();
    const int64_t reset_at = clock.now_ns();
    int64_t recovered_at = -1;
    for (int i = 0; i < 400 && recovered_at < 0; ++i) {
        run_for(5 * kMs);
        if (reinits(ReinitCause::kRegisterMismatch) > 0 && sampler->state() == SamplerState::kStreaming)
            recovered_at = clock.now_ns();
    }
    ASSERT_GE(recovered_at, 0);
    EXPECT_LE(recovered_at - reset_at, kNsPerSecond);
    EXPECT_EQ(sim.peek(0x2D), 0x08); // measuring again
    EXPECT_NE(sampler->status().last_error.find("expected"), std::string::npos);
    run_for(300 * kMs);
    const auto after = take_samples();
    ASSERT_FALSE(after.empty());
    EXPECT_TRUE(after.front().flags & Sample::kAfterGap);
    expect_streaming_resumes();
}

TEST_F(SamplerTest, WrongDevidIsAFaultUntilItReadsRightAgain)
{
    start();
    run_for(500 * kMs);
    sim.set_devid(0x00);
    run_for(kNsPerSecond);
    EXPECT_EQ(reinits(ReinitCause::kDevidLost), 1u);
    EXPECT_EQ(sampler->state(), SamplerState::kFault);
    SamplerStatus status = sampler->status();
    EXPECT_EQ(status.devid, std::optional<uint8_t>(0x00));
    EXPECT_NE(status.last_error.find("reads 0x00, expected 0xE5"), std::string::npos) << status.last_error;
    run_for(2 * kNsPerSecond); // still wrong: stays in fault, never crashes or spins
    EXPECT_EQ(sampler->state(), SamplerState::kFault);
    sim.set_devid(0xE5);
    const int64_t took = run_until_streaming(2 * kNsPerSecond);
    ASSERT_GE(took, 0);
    EXPECT_LE(took, kNsPerSecond);
    EXPECT_EQ(sampler->status().devid, std::optional<uint8_t>(0xE5));
    expect_streaming_resumes();
}

TEST_F(SamplerTest, StuckDataForcesAReinit)
{
    start();
    run_for(500 * kMs);
    EXPECT_FALSE(sampler->status().data_stuck);
    sim.set_stuck(true);
    run_for(1200 * kMs);
    EXPECT_GE(reinits(ReinitCause::kStuckData), 1u);
    EXPECT_NE(sampler->status().last_error.find("repeats the same sample"), std::string::npos)
        << sampler->status().last_error;
    run_for(1500 * kMs); // streaming again between re-inits, still stuck
    EXPECT_TRUE(sampler->status().data_stuck);
    EXPECT_GE(reinits(ReinitCause::kStuckData), 2u);
    sim.set_stuck(false);
    const int64_t took = run_until_streaming(2 * kNsPerSecond);
    ASSERT_GE(took, 0);
    EXPECT_LE(took, kNsPerSecond);
    const uint64_t stuck_reinits = reinits(ReinitCause::kStuckData);
    expect_streaming_resumes();
    run_for(2 * kNsPerSecond);
    EXPECT_EQ(reinits(ReinitCause::kStuckData), stuck_reinits); // healthy data: no more re-inits
    EXPECT_FALSE(sampler->status().data_stuck);
}

TEST_F(SamplerTest, BusThatOnlyTimesOutIsAFaultNotAnAbsentSensor)
{
    start();
    run_for(500 * kMs);
    sim.inject_timeouts(1'000'000);
    run_for(2 * kNsPerSecond);
    const SamplerStatus during = sampler->status();
    EXPECT_EQ(during.state, SamplerState::kFault) << during.state_name;
    EXPECT_EQ(reinits(ReinitCause::kAbsent), 0u);
    EXPECT_GE(reinits(ReinitCause::kI2cErrors), 1u);
    EXPECT_NE(during.last_error.find("Connection timed out"), std::string::npos) << during.last_error;
    EXPECT_GE(during.counters.probe_failures, 3u); // probed again twice a second
    sim.inject_timeouts(0);
    const int64_t took = run_until_streaming(2 * kNsPerSecond);
    ASSERT_GE(took, 0);
    EXPECT_LE(took, kNsPerSecond);
    expect_streaming_resumes();
}

TEST_F(SamplerTest, VanishedDeviceIsAbsentAndReturnsWithinASecond)
{
    start();
    run_for(500 * kMs);
    sim.set_present(false);
    run_for(kNsPerSecond);
    EXPECT_EQ(sampler->state(), SamplerState::kAbsent);
    EXPECT_EQ(reinits(ReinitCause::kAbsent), 1u);
    const uint64_t probes = sampler->status().counters.probe_failures;
    run_for(3 * kNsPerSecond);
    EXPECT_EQ(sampler->state(), SamplerState::kAbsent);
    EXPECT_GE(sampler->status().counters.probe_failures, probes + 5); // re-probed twice a second
    sim.set_present(true);
    const int64_t took = run_until_streaming(2 * kNsPerSecond);
    ASSERT_GE(took, 0);
    EXPECT_LE(took, kNsPerSecond);
    take_samples();
    run_for(300 * kMs);
    const auto after = take_samples();
    ASSERT_FALSE(after.empty());
    EXPECT_TRUE(after.front().flags & Sample::kAfterGap);
    EXPECT_GT(sampler->status().counters.lost_device_samples, 100u); // ~4 s at 200 Hz
    expect_streaming_resumes();
}

TEST_F(SamplerTest, AbsentAtStartIsAStateNotACrash)
{
    sim.set_present(false);
    start();
    EXPECT_EQ(sampler->state(), SamplerState::kAbsent);
    run_for(2 * kNsPerSecond);
    const SamplerStatus status = sampler->status();
    EXPECT_STREQ(status.state_name, "absent");
    EXPECT_FALSE(status.devid.has_value());
    EXPECT_EQ(status.last_error, "read 1 byte at 0x00 from 0x53 on simulated: Remote I/O error");
    EXPECT_EQ(status.counters.output_samples, 0u);
    sim.set_present(true);
    ASSERT_GE(run_until_streaming(kNsPerSecond), 0);
    run_for(300 * kMs);
    const auto samples = take_samples();
    ASSERT_FALSE(samples.empty());
    EXPECT_EQ(samples.front().seq, 0u);
    EXPECT_EQ(samples.front().flags & Sample::kAfterGap, 0); // nothing was lost: it never streamed
}

TEST_F(SamplerTest, NonIntegerRatioUsesTimeBins)
{
    SamplerConfig config = base_config();
    config.output_hz = 30; // 100 Hz native, blocks of 3 and 4
    start(config);
    run_for(3 * kNsPerSecond);
    const auto samples = take_samples();
    ASSERT_GE(samples.size(), 88u);
    ASSERT_LE(samples.size(), 90u);
    uint64_t device = 0;
    for (const Sample& s : samples) {
        EXPECT_TRUE(s.averaged == 3 || s.averaged == 4) << s.averaged;
        device += s.averaged;
    }
    EXPECT_NEAR(static_cast<double>(device) / static_cast<double>(samples.size()), 100.0 / 30, 0.05);
    // A sample is stamped with its newest device sample, so blocks of 3 and 4 space them 30 or 40 ms
    // apart, and 1/30 s on average.
    for (size_t i = 1; i < samples.size(); ++i) {
        const double dt = static_cast<double>(samples[i].mono_ns - samples[i - 1].mono_ns);
        EXPECT_NEAR(dt, 1e9 / 100 * samples[i].averaged, 0.1e6) << i;
    }
    const double span = static_cast<double>(samples.back().mono_ns - samples.front().mono_ns);
    EXPECT_NEAR(span / static_cast<double>(samples.size() - 1), 1e9 / 30, 0.5e6);
}

TEST_F(SamplerTest, RangeAndResolutionReachTheDeviceAndTheStatus)
{
    SamplerConfig config = base_config();
    config.range_g = 8;
    config.full_resolution = false;
    config.output_hz = 100;
    config.pin = InterruptPin::kInt1;
    start(config);
    run_for(500 * kMs);
    EXPECT_EQ(sim.peek(0x31), 0x02);
    EXPECT_EQ(sim.peek(0x2C), 0x0A);
    const SamplerStatus status = sampler->status();
    EXPECT_DOUBLE_EQ(status.lsb_per_g, 64);
    const auto samples = take_samples();
    ASSERT_FALSE(samples.empty());
    EXPECT_NEAR(samples.back().counts[2], 64, 2);
    EXPECT_EQ(samples.back().averaged, 1);
}

TEST_F(SamplerTest, InvalidConfigurationIsReportedAndNeverStreams)
{
    SamplerConfig config = base_config();
    config.output_hz = 5000;
    start(config);
    run_for(500 * kMs);
    const SamplerStatus status = sampler->status();
    EXPECT_EQ(status.state, SamplerState::kFault);
    EXPECT_EQ(status.last_error, "output rate 5000 Hz is outside 1..3200 Hz");
    EXPECT_TRUE(bus.transfers.empty());
    EXPECT_FALSE(Sampler::validate(config).ok());
}

// The daemon's way: run() on a thread, status() from another, a stop request ends it promptly.
TEST(SamplerThreadTest, RunsOnItsOwnThreadAndStopsOnRequest)
{
    MonotonicClock clock;
    sim::SimulatedAdxl345 sim(clock, testing::noisy_level());
    RingBuffer<Sample> ring(1024);
    SamplerConfig config;
    config.output_hz = 100;
    Sampler sampler(sim, config, clock, ring, &sim.int_line(1));
    std::jthread thread([&](std::stop_token stop) { sampler.run(stop); });
    // Waits for data without asserting on how long it takes.
    uint64_t seen_states = 0;
    for (int i = 0; i < 2000 && ring.next_position() < 10; ++i) {
        seen_states += sampler.status().state == SamplerState::kStreaming;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    thread.request_stop();
    thread.join();
    EXPECT_GE(ring.next_position(), 10u);
    EXPECT_GT(seen_states, 0u);
    Sample latest;
    ASSERT_TRUE(ring.latest(latest));
    EXPECT_NEAR(latest.counts[2], 256, 4);
}

// A board with no INT pin wired: the sampler paces FIFO_STATUS polls with its own timerfd.
TEST(SamplerThreadTest, PollsTheFifoOnATimerWithoutAnInterruptPin)
{
    MonotonicClock clock;
    sim::SimulatedAdxl345 sim(clock, testing::noisy_level());
    RingBuffer<Sample> ring(1024);
    SamplerConfig config;
    config.output_hz = 50;
    Sampler sampler(sim, config, clock, ring, nullptr);
    EXPECT_EQ(sampler.status().interrupt_name, "timer 50 Hz"); // 50 Hz native, watermark 1
    std::jthread thread([&](std::stop_token stop) { sampler.run(stop); });
    for (int i = 0; i < 2000 && ring.next_position() < 10; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    thread.request_stop();
    thread.join();
    EXPECT_GE(ring.next_position(), 10u);
    EXPECT_EQ(sim.peek(0x2E), 0x00); // no interrupts enabled on the device
    Sample first;
    ASSERT_EQ(ring.read(0, first), RingBuffer<Sample>::ReadResult::kOk);
    EXPECT_EQ(first.averaged, 1);
    EXPECT_NEAR(first.counts[2], 256, 6);
}

} // namespace
} // namespace acceld::driver
