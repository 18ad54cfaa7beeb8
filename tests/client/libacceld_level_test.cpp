// SPDX-License-Identifier: MIT
// libacceld's zero reference, steady readings and tilt alarms against the real daemon (acceld --simulate
// on a scratch socket), through the library's public API only, as a program would use them.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "acceld/acceld.h"
#include "libacceld_fixture.h"

namespace {

using namespace acceld::client_test;

// Short captures and windows, so that each session takes about a second.
const char* kFastLevel = "[level]\ncapture_s = 0.5\n[calibration]\nstill_window_s = 0.3\n";

TEST(LibAcceldLevel, ZeroThenLevelShowsItSamplesCarryItAndClearWithdrawsIt)
{
    Connected c("lib-level", kFastLevel);
    ASSERT_TRUE(c.ok) << c.error;
    acceld_sample before = c.first;
    EXPECT_FALSE(before.flags & ACCELD_SAMPLE_REFERENCE);

    acceld_reference ref {};
    ASSERT_EQ(acceld_level(c.get(), &ref, 2000), 0) << acceld_error_message(c.get());
    EXPECT_EQ(ref.flags, 0u) << "none recorded on a fresh state directory";
    EXPECT_STREQ(ref.method, "");
    EXPECT_NE(std::string(ref.path).find("level.json"), std::string::npos) << ref.path;
    EXPECT_STRNE(ref.report, "");
    EXPECT_EQ(json::parse(ref.json).value("class", ""), "LEVEL");
    EXPECT_EQ(ref.rotation[0][0], 1.0);
    EXPECT_EQ(ref.rotation[0][1], 0.0);

    ProgressLog log;
    const int r = acceld_level_zero(c.get(), nullptr, record_progress, &log, &ref);
    ASSERT_EQ(r, 0) << acceld_strerror(r) << ": " << acceld_error_message(c.get());
    EXPECT_EQ(ref.flags, ACCELD_REFERENCE_APPLIES | ACCELD_REFERENCE_RECORDED | ACCELD_REFERENCE_SAVED);
    EXPECT_STREQ(ref.method, "relative");
    EXPECT_STRNE(ref.created, "");
    EXPECT_STRNE(ref.made_under, "");
    ASSERT_FALSE(log.states.empty());
    EXPECT_NE(std::find(log.states.begin(), log.states.end(), "capturing"), log.states.end());
    EXPECT_EQ(log.states.back(), "done");
    // Relative: the orientation now reads zero, so the offset is what the device frame read before.
    EXPECT_NEAR(ref.offset_pitch, before.pitch, 0.5);
    EXPECT_NEAR(ref.offset_roll, before.roll, 0.5);
    EXPECT_GT(ref.offset_pitch_se, 0.0);
    EXPECT_LT(ref.offset_pitch_se, 0.1);
    for (int i = 0; i < 3; ++i) // R is a rotation: its rows are unit vectors, orthogonal to each other
        for (int j = 0; j < 3; ++j) {
            const double dot = ref.rotation[i][0] * ref.rotation[j][0]
                + ref.rotation[i][1] * ref.rotation[j][1] + ref.rotation[i][2] * ref.rotation[j][2];
            EXPECT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-6) << i << ", " << j;
        }
    const std::string created = ref.created;

    acceld_reference now {};
    ASSERT_EQ(acceld_level(c.get(), &now, 2000), 0);
    EXPECT_TRUE(now.flags & ACCELD_REFERENCE_APPLIES);
    EXPECT_TRUE(now.flags & ACCELD_REFERENCE_RECORDED);
    EXPECT_EQ(created, now.created);
    EXPECT_DOUBLE_EQ(now.offset_pitch, ref.offset_pitch);

    acceld_sample s {};
    ASSERT_EQ(acceld_read(c.get(), &s, 2000), 0);
    EXPECT_TRUE(s.flags & ACCELD_SAMPLE_REFERENCE);
    ASSERT_TRUE(s.fields & ACCELD_FIELD_FRAME_ANGLES);
    EXPECT_LT(std::abs(s.pitch), 0.5);
    EXPECT_LT(std::abs(s.roll), 0.5);
    EXPECT_NEAR(s.frame_pitch, ref.offset_pitch, 0.5);

    acceld_reference cleared {};
    ASSERT_EQ(acceld_level_clear(c.get(), &cleared, 2000), 0) << acceld_error_message(c.get());
    EXPECT_FALSE(cleared.flags & ACCELD_REFERENCE_APPLIES);
    EXPECT_STRNE(cleared.report, "");
    ASSERT_EQ(acceld_read(c.get(), &s, 2000), 0);
    EXPECT_FALSE(s.flags & ACCELD_SAMPLE_REFERENCE);
    EXPECT_NEAR(s.pitch, before.pitch, 0.5) << "the device frame's angles again";
    EXPECT_EQ(acceld_level_clear(c.get(), nullptr, 2000), 0) << "nothing to withdraw is no error";
}

// The session's PROGRESS runs as a calibration's does: a callback's non-zero return cancels it and the
// reference in force stays. Samples of a watch that arrive meanwhile are kept for the stream.
TEST(LibAcceldLevel, ACallbackCancelsTheSessionAndAWatchGoesOnThroughIt)
{
    Connected c("lib-level-cancel", "[level]\ncapture_s = 5\n[calibration]\nstill_window_s = 0.3\n");
    ASSERT_TRUE(c.ok) << c.error;
    ASSERT_EQ(acceld_watch(c.get(), 0, 0), 0);
    ASSERT_EQ(collect(c.get(), 3).size(), 3u);
    ProgressLog log;
    log.cancel_at_capture = 1;
    acceld_reference ref {};
    EXPECT_EQ(acceld_level_zero(c.get(), "relative", record_progress, &log, &ref), -ECANCELED);
    EXPECT_EQ(log.states.back(), "capturing");
    // The stream went on through the session: consecutive samples, none lost by the library.
    std::vector<acceld_sample> after = collect(c.get(), 20);
    ASSERT_EQ(after.size(), 20u);
    for (size_t i = 1; i < after.size(); ++i)
        EXPECT_TRUE(after[i].seq == after[i - 1].seq + 1 || (after[i].flags & ACCELD_SAMPLE_GAP));
    ASSERT_EQ(acceld_level(c.get(), &ref, 2000), 0);
    EXPECT_FALSE(ref.flags & ACCELD_REFERENCE_APPLIES) << "a cancelled session changes nothing";
}

TEST(LibAcceldLevel, DaemonErrorsAndTimeoutsAreReturnedAndTheHandleGoesOn)
{
    Connected c("lib-level-errors", kFastLevel);
    ASSERT_TRUE(c.ok) << c.error;

    acceld_reference ref {};
    EXPECT_EQ(acceld_level_zero(c.get(), "bogus", nullptr, nullptr, &ref), ACCELD_E_BAD_REQUEST);
    EXPECT_NE(std::string(acceld_error_message(c.get())).find("\"method\" must be"), std::string::npos)
        << acceld_error_message(c.get());
    EXPECT_EQ(acceld_level_zero(c.get(), "relative\",\"x\":\"", nullptr, nullptr, &ref), -EINVAL)
        << "not a method name: refused here, never sent";

    acceld_steady st {};
    EXPECT_EQ(acceld_read_steady(c.get(), 0.01, &st, 2000), ACCELD_E_BAD_REQUEST);
    EXPECT_NE(std::string(acceld_error_message(c.get())).find("average_s"), std::string::npos)
        << acceld_error_message(c.get());
    EXPECT_EQ(acceld_read_steady(c.get(), NAN, &st, 2000), -EINVAL);
    EXPECT_EQ(acceld_read_steady(c.get(), INFINITY, &st, 2000), -EINVAL);

    // A steady read that cannot end in time; the next request is answered on a new connection.
    const double t0 = monotonic_s();
    EXPECT_EQ(acceld_read_steady(c.get(), 3.0, &st, 200), -ETIMEDOUT);
    EXPECT_LT(monotonic_s() - t0, 1.0);
    EXPECT_EQ(acceld_read_steady(c.get(), 0.2, &st, 3000), 0) << acceld_error_message(c.get());
    EXPECT_EQ(acceld_level(c.get(), &ref, 2000), 0);
}

TEST(LibAcceldLevel, ASteadyReadIsTheWindowsMeanWithItsUncertainty)
{
    Connected c("lib-steady");
    ASSERT_TRUE(c.ok) << c.error;
    acceld_sample s = c.first;
    acceld_steady st {};
    const double t0 = monotonic_s();
    ASSERT_EQ(acceld_read_steady(c.get(), 0.5, &st, 5000), 0) << acceld_error_message(c.get());
    EXPECT_GE(monotonic_s() - t0, 0.45) << "the window comes after the request";
    EXPECT_EQ(st.average_s, 0.5);
    EXPECT_GE(st.samples, 15u); // 40 Hz
    EXPECT_LE(st.samples, 25u);
    EXPECT_GT(st.duration_s, 0.3);
    EXPECT_LE(st.duration_s, 0.5);
    EXPECT_NEAR(st.end_mono - st.mono, st.duration_s, 1e-3);
    EXPECT_GT(st.mono, t0 - 0.1);
    EXPECT_GT(st.effective_samples, 0.0);
    EXPECT_EQ(st.flags, static_cast<uint32_t>(ACCELD_STEADY_STILL)) << "still, uncalibrated, no reference";
    EXPECT_STREQ(st.message, "");
    EXPECT_NEAR(st.pitch, s.pitch, 0.5);
    EXPECT_GT(st.pitch_se, 0.0);
    EXPECT_LT(st.pitch_se, 0.1);
    EXPECT_GT(st.roll_se, 0.0);
    EXPECT_NEAR(std::hypot(st.g[0], st.g[1], st.g[2]), 1.0, 0.15);
    // The pitch is the mean vector's.
    EXPECT_NEAR(st.pitch, std::atan2(-st.g[0], std::hypot(st.g[1], st.g[2])) * 180 / M_PI, 1e-3);
    for (double r : st.reserved)
        EXPECT_EQ(r, 0.0);
}

// Moves the simulated device's x offset (as temperature would): `offset_g` tilts the pitch by about
// asin(-offset_g); "clear" ends it.
void drift(const std::string& socket, double offset_g)
{
    Handle admin = open_client(socket);
    ASSERT_TRUE(admin);
    const std::string request = offset_g == 0
        ? std::string("{\"cmd\":\"simulate_fault\",\"fault\":\"clear\"}")
        : "{\"cmd\":\"simulate_fault\",\"fault\":\"drift\",\"axis\":\"x\",\"offset_g\":"
            + std::to_string(offset_g) + "}";
    const char* reply = nullptr;
    ASSERT_GT(acceld_request(admin.get(), request.c_str(), &reply, 5000), 0)
        << acceld_error_message(admin.get());
}

// pitch_max above the simulated device's pitch (about -5 degrees uncalibrated); a drift of -0.3 g in x
// takes it to about +12.
const char* kAlarmConfig = "[alarm]\npitch_max = 3.0\nhold_s = 0.2\n";

// The next ALARM of the stream, the samples before it in *samples.
int next_alarm(
    acceld_client* c, acceld_alarm* alarm, std::vector<acceld_sample>* samples, int timeout_ms = 5000)
{
    for (int i = 0; i < 2000; ++i) {
        acceld_event ev {};
        const int r = acceld_next_event(c, &ev, timeout_ms);
        if (r != 0)
            return r;
        if (ev.kind == ACCELD_EVENT_ALARM) {
            *alarm = ev.alarm;
            return 0;
        }
        EXPECT_EQ(ev.kind, ACCELD_EVENT_SAMPLE);
        if (samples)
            samples->push_back(ev.sample);
    }
    return -ETIMEDOUT;
}

TEST(LibAcceldLevel, AlarmsComeInTheStreamInTheDaemonsOrder)
{
    Connected c("lib-alarms", kAlarmConfig);
    ASSERT_TRUE(c.ok) << c.error;
    acceld_sample s = c.first;
    ASSERT_LT(s.pitch, 2.0) << "the configuration assumes the device below the limit";
    ASSERT_EQ(acceld_watch(c.get(), 0, ACCELD_WATCH_ALARMS), 0) << acceld_error_message(c.get());

    // The state first, without a change.
    acceld_alarm a {};
    ASSERT_EQ(next_alarm(c.get(), &a, nullptr), 0);
    EXPECT_STREQ(a.limit, "pitch_max");
    EXPECT_STREQ(a.angle, "pitch");
    EXPECT_EQ(a.threshold, 3.0);
    EXPECT_FALSE(a.flags & ACCELD_ALARM_CHANGE);
    EXPECT_NE(a.state, ACCELD_ALARM_RAISED);

    // Tilted beyond the limit: raised after the hold, before the sample that decided it. A request
    // waits meanwhile (a steady read longer than the hold), so the raise comes while the library
    // queues the stream: it still comes out in order.
    drift(c.socket(), -0.3);
    acceld_steady st {};
    ASSERT_EQ(acceld_read_steady(c.get(), 1.0, &st, 5000), 0) << acceld_error_message(c.get());
    std::vector<acceld_sample> before;
    do
        ASSERT_EQ(next_alarm(c.get(), &a, &before), 0);
    while (!(a.flags & ACCELD_ALARM_CHANGE));
    EXPECT_EQ(a.state, ACCELD_ALARM_RAISED);
    ASSERT_TRUE(a.flags & ACCELD_ALARM_DECIDED);
    EXPECT_GT(a.value, 3.0);
    EXPECT_GT(a.mono, 0.0);
    EXPECT_EQ(a.dropped, 0u);
    for (const acceld_sample& b : before)
        EXPECT_LT(b.seq, a.seq) << "no sample after the deciding one came before the ALARM";
    acceld_event ev {};
    ASSERT_EQ(acceld_next_event(c.get(), &ev, 2000), 0);
    ASSERT_EQ(ev.kind, ACCELD_EVENT_SAMPLE);
    EXPECT_EQ(ev.sample.seq, a.seq) << "the deciding sample follows its ALARM";
    EXPECT_NEAR(ev.sample.pitch, a.value, 1e-3);
    EXPECT_EQ(ev.alarm.limit[0], '\0') << "an event's other member is zero";

    // Back: cleared. acceld_next() on the same handle passes alarms over, and gives samples alone.
    drift(c.socket(), 0);
    std::vector<acceld_sample> more = collect(c.get(), 20);
    EXPECT_EQ(more.size(), 20u);
    do
        ASSERT_EQ(next_alarm(c.get(), &a, nullptr), 0);
    while (!(a.flags & ACCELD_ALARM_CHANGE));
    EXPECT_EQ(a.state, ACCELD_ALARM_CLEAR);
    EXPECT_LT(a.value, 2.5);
}

TEST(LibAcceldLevel, AlarmsAloneAndWatchesThatNeverAskedForThem)
{
    Simulated sim("lib-alarms-alone", kAlarmConfig);
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle alone = open_client(sim.daemon.socket_path());
    Handle plain = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(alone && plain);
    acceld_sample s {};
    ASSERT_EQ(read_when_ready(plain.get(), &s), 0);
    EXPECT_EQ(acceld_watch(alone.get(), 0, ACCELD_WATCH_NO_SAMPLES), -EINVAL) << "no samples needs alarms";
    EXPECT_EQ(acceld_watch(alone.get(), 5, ACCELD_WATCH_ALARMS | ACCELD_WATCH_NO_SAMPLES), -EINVAL);
    EXPECT_EQ(acceld_watch(alone.get(), 0, ACCELD_WATCH_ALARMS | ACCELD_WATCH_NO_SAMPLES | ACCELD_WATCH_RAW),
        -EINVAL);
    EXPECT_EQ(acceld_watch(alone.get(), 0, 1u << 7), -EINVAL);
    ASSERT_EQ(acceld_watch(alone.get(), 0, ACCELD_WATCH_ALARMS | ACCELD_WATCH_NO_SAMPLES), 0)
        << acceld_error_message(alone.get());
    EXPECT_EQ(acceld_next(alone.get(), &s, 0), -EINVAL) << "not watching samples";
    ASSERT_EQ(acceld_watch(plain.get(), 0, 0), 0);

    drift(sim.daemon.socket_path(), -0.3);
    acceld_alarm a {};
    do
        ASSERT_EQ(next_alarm(alone.get(), &a, nullptr), 0);
    while (!(a.flags & ACCELD_ALARM_CHANGE));
    EXPECT_EQ(a.state, ACCELD_ALARM_RAISED);
    acceld_event ev {};
    EXPECT_EQ(acceld_next_event(alone.get(), &ev, 300), -ETIMEDOUT) << "no samples on an alarms-only watch";

    // The plain watch, read through acceld_next_event() across the raise: samples only.
    for (int i = 0; i < 40; ++i) {
        ASSERT_EQ(acceld_next_event(plain.get(), &ev, 2000), 0);
        EXPECT_EQ(ev.kind, ACCELD_EVENT_SAMPLE);
    }
    EXPECT_GT(ev.sample.pitch, 3.0) << "the drift reached the plain watch too";
}

} // namespace
