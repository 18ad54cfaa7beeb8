// SPDX-License-Identifier: MIT
// SensorRuntime as the event loop drives it: waits on fd() for at most timeout_ms(), then service(),
// against the simulated ADXL345 on the real clock; and the realtime priority it gives the loop when the
// FIFO's room needs it, which the threads the loop starts must not inherit.
#include <thread>

#include <gtest/gtest.h>
#include <poll.h>
#include <sched.h>

#include "daemon/config.h"
#include "daemon/sensor_runtime.h"
#include "daemon/sensor_source.h"

namespace acceld::daemon {
namespace {

std::unique_ptr<SensorRuntime> simulated_runtime(int realtime_priority, int rate_hz = 40)
{
    Config config;
    config.sensor.rate_hz = rate_hz;
    config.sensor.realtime_priority = realtime_priority;
    auto source = simulated_sensor(config, "level");
    EXPECT_TRUE(source.ok()) << source.error().message();
    if (!source.ok())
        return nullptr;
    auto runtime = SensorRuntime::create(config, std::move(*source));
    EXPECT_TRUE(runtime.ok()) << runtime.error().message();
    return runtime.ok() ? std::move(*runtime) : nullptr;
}

TEST(SensorRuntime, ServicedFromAnEventLoopItStreamsWithOneWakeUpPerSample)
{
    auto runtime = simulated_runtime(0);
    ASSERT_TRUE(runtime);
    int wakes = 0, with_samples = 0;
    // Two seconds of the daemon's loop, bounded by iterations so that a failure cannot hang.
    MonotonicClock clock;
    const int64_t end = clock.now_ns() + 2 * kNsPerSecond;
    while (clock.now_ns() < end && wakes < 10'000) {
        pollfd p { runtime->fd(), POLLIN, 0 };
        const int n = ::poll(&p, 1, runtime->timeout_ms());
        ++wakes;
        if ((n == 1 || runtime->timeout_ms() == 0) && runtime->service())
            ++with_samples;
        else if (n == 0)
            runtime->service(); // the timed duty (verify) the timeout was for
    }
    EXPECT_EQ(runtime->state(), "streaming");
    const uint64_t samples = runtime->ring().next_position();
    EXPECT_GE(samples, 60u); // 80 in two seconds at 40 Hz, less start-up
    EXPECT_LE(samples, 82u);
    // Each Watermark interrupt brings one output sample; the only other wake-ups are the register
    // checks (two a second) and start-up. A wake-up late on a loaded machine (a sanitizer build beside
    // other suites) may find two samples waiting: a tenth of them may come in pairs.
    EXPECT_GE(with_samples + 2, static_cast<int>(samples) * 9 / 10);
    EXPECT_LE(wakes, static_cast<int>(samples) + 12) << "the loop woke without work";
}

// due() is what the event loop asks between two clients of a long fan-out: true once an interrupt waits,
// false again once service() has taken it. At 10 Hz, so that the next interrupt is 100 ms away.
TEST(SensorRuntime, DueWhenAnInterruptWaitsAndNotOnceServiced)
{
    auto runtime = simulated_runtime(0, 10);
    ASSERT_TRUE(runtime);
    MonotonicClock clock;
    const int64_t end = clock.now_ns() + 3 * kNsPerSecond;
    int checked = 0;
    while (clock.now_ns() < end && checked < 5) {
        pollfd p { runtime->fd(), POLLIN, 0 };
        const int n = ::poll(&p, 1, runtime->timeout_ms());
        if (n == 1 && runtime->state() == "streaming") {
            EXPECT_TRUE(runtime->due());
            if (runtime->service()) {
                EXPECT_FALSE(runtime->due()) << "due right after the interrupt was taken";
                ++checked;
            }
        } else {
            runtime->service(); // start-up, or the timed duty the timeout was for
        }
    }
    EXPECT_EQ(checked, 5) << "fewer interrupts with samples than expected in three seconds";
}

// Every output rate above 200 Hz leaves the FIFO less room than the realtime threshold.
TEST(SensorRuntime, AboveTwoHundredHertzTheFifoRoomCallsForRealtime)
{
    for (int hz = 201; hz <= 3200; ++hz)
        EXPECT_LT(driver::plan_rate(hz).value().fifo_slack_s, kRealtimeBelowSlackS) << hz << " Hz";
}

// At 40 Hz the FIFO holds 135 ms beyond the watermark: the loop keeps normal scheduling.
TEST(SensorRuntime, AtFortyHertzTheLoopKeepsNormalScheduling)
{
    auto runtime = simulated_runtime(10, 40);
    ASSERT_TRUE(runtime);
    int policy = -1;
    std::thread loop([&] {
        runtime->use_realtime_priority();
        policy = ::sched_getscheduler(0);
    });
    loop.join();
    EXPECT_EQ(policy, SCHED_OTHER);
    EXPECT_EQ(runtime->status_json()["scheduling"], "normal");
    EXPECT_DOUBLE_EQ(runtime->status_json()["fifo_slack_ms"].get<double>(), 135);
}

// At 3200 Hz (5 ms of room) the loop asks for SCHED_FIFO; the threads it starts do not inherit it.
TEST(SensorRuntime, RealtimePriorityIsTheLoopsAndNotInheritedByItsThreads)
{
    auto runtime = simulated_runtime(10, 3200);
    ASSERT_TRUE(runtime);
    int loop_policy = -1, child_policy = -1;
    // On a thread of its own, so that the test runner keeps its scheduling.
    std::thread loop([&] {
        runtime->use_realtime_priority();
        loop_policy = ::sched_getscheduler(0);
        std::thread fit([&] { child_policy = ::sched_getscheduler(0); });
        fit.join();
    });
    loop.join();
    if ((loop_policy & ~SCHED_RESET_ON_FORK) != SCHED_FIFO) {
        EXPECT_EQ(runtime->status_json()["scheduling"], "normal");
        GTEST_SKIP() << "SCHED_FIFO refused here (needs root, CAP_SYS_NICE or RLIMIT_RTPRIO)";
    }
    EXPECT_NE(loop_policy & SCHED_RESET_ON_FORK, 0);
    EXPECT_EQ(child_policy, SCHED_OTHER);
    EXPECT_EQ(runtime->status_json()["scheduling"], "SCHED_FIFO 10");
}

} // namespace
} // namespace acceld::daemon
