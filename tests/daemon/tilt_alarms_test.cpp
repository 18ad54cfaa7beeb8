// SPDX-License-Identifier: MIT
// The tilt alarms end to end: the real acceld on the simulator's slow tilt ("tilt": to 10 degrees of
// pitch at 2 degrees/s and back), watched over its real socket and through the real accelctl.
#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test_daemon.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;

constexpr double kPeriodS = 1.0 / 40; // the default output rate
constexpr double kLimitDeg = 4.0;
constexpr double kHoldS = 1.0;

const char* kAlarmConfig = R"(
[alarm]
pitch_max = 4.0
hysteresis_deg = 0.5
hold_s = 1.0
)";

struct Seen {
    uint64_t seq = 0;
    double mono = 0;
    double pitch = 0;
    bool gap = false;
};

size_t count_of(const std::string& text, const std::string& what)
{
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
        ++n;
    return n;
}

TEST(TiltAlarms, ASlowTiltThroughTheLimitRaisesWithinTheHoldPlusOneSampleThroughTheDaemon)
{
    TestDaemon d({ "--simulate=tilt" }, kAlarmConfig);
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    ASSERT_TRUE(c.connected());
    c.send({ { "cmd", "watch" }, { "alarms", true } });
    auto w = c.next_of("WATCH");
    ASSERT_TRUE(w);
    EXPECT_EQ((*w)["alarms"], json::array({ "pitch_max" })) << *w;
    // The state first, without a change: never a "cleared" at start.
    auto first = c.next();
    ASSERT_TRUE(first);
    ASSERT_EQ((*first)["class"], "ALARM") << *first;
    EXPECT_EQ((*first)["change"], false);
    EXPECT_NE((*first)["state"], "raised");

    // One cycle of the tilt (20 s): up through the limit, held at 10 degrees, back down through it.
    std::vector<Seen> samples;
    std::optional<json> raise, clear;
    bool raise_before_its_sample = false;
    int changes = 0;
    while (!clear) {
        auto j = c.next(10000);
        ASSERT_TRUE(j) << "no message for 10 s; " << samples.size() << " samples" << d.log();
        if ((*j)["class"] == "ALARM") {
            if (!j->value("change", false))
                continue;
            ++changes;
            if ((*j)["state"] == "raised" && !raise) {
                raise = *j;
                raise_before_its_sample = samples.empty() || samples.back().seq < (*j)["seq"].get<uint64_t>();
            } else if ((*j)["state"] == "clear" && raise) {
                clear = *j;
            }
            continue;
        }
        if ((*j)["class"] != "SAMPLE")
            continue;
        const uint64_t seq = (*j)["seq"].get<uint64_t>();
        samples.push_back({ seq, (*j)["mono"].get<double>(), (*j)["pitch"].get<double>(),
            j->value("gap", false) || (!samples.empty() && seq != samples.back().seq + 1) });
        ASSERT_LT(samples.size(), 60u * 40) << "no raise and clear within a minute";
    }
    EXPECT_EQ(changes, 2) << "one raise and one clear in the cycle";
    ASSERT_TRUE(raise);
    EXPECT_TRUE(raise_before_its_sample) << "the ALARM goes out before the SAMPLE that decided it";
    EXPECT_EQ((*raise)["limit"], "pitch_max");
    EXPECT_GT((*raise)["value"].get<double>(), kLimitDeg);
    EXPECT_LT((*clear)["value"].get<double>(), kLimitDeg - 0.5);

    // The run of samples beyond the limit that raised it: back from the raising sample.
    const uint64_t raise_seq = (*raise)["seq"].get<uint64_t>();
    const auto at
        = std::find_if(samples.begin(), samples.end(), [&](const Seen& s) { return s.seq == raise_seq; });
    ASSERT_NE(at, samples.end());
    auto run = at;
    while (run != samples.begin() && (run - 1)->pitch > kLimitDeg && !run->gap)
        --run;
    const double raise_mono = (*raise)["mono"].get<double>();
    EXPECT_DOUBLE_EQ(raise_mono, at->mono);
    const double after_run = raise_mono - run->mono;
    EXPECT_GE(after_run, kHoldS - kPeriodS / 4);
    EXPECT_LT(after_run, kHoldS + kPeriodS);

    // The truth: the ramp is a straight line in time; fitted to the samples within 0.6 s of where the
    // run beyond began (on the ramp, whatever the uncalibrated sensor's offset at the level ends), its
    // crossing of the limit is the true one in the sensor's frame, to a few ms.
    const double t0 = raise_mono - kHoldS;
    double n = 0, st = 0, sp = 0, stt = 0, stp = 0;
    bool gap_in_ramp = false;
    for (const Seen& s : samples) {
        if (s.mono < t0 - 0.6 || s.mono > t0 + 0.6)
            continue;
        gap_in_ramp = gap_in_ramp || s.gap;
        const double t = s.mono - t0;
        n += 1;
        st += t;
        sp += s.pitch;
        stt += t * t;
        stp += t * s.pitch;
    }
    ASSERT_GT(n, 40) << "1.2 s of samples";
    const double slope = (n * stp - st * sp) / (n * stt - st * st);
    const double intercept = (sp - slope * st) / n;
    const double crossing = t0 + (kLimitDeg - intercept) / slope;
    const double latency = raise_mono - crossing;
    // The noise (about 0.1 degree a sample) moves the run's first sample about the crossing by a few
    // samples at 2 degrees/s (0.0125 degree a sample); without a gap, the raise is one hold after it.
    // A gap (samples lost on a loaded machine) breaks the timeline the fit needs: then only the run's
    // hold above holds.
    if (!gap_in_ramp) {
        EXPECT_NEAR(slope, 2.0, 0.4) << "degrees/s, as the uncalibrated sensor sees 2";
        EXPECT_GT(latency, kHoldS - 0.2);
        EXPECT_LT(latency, kHoldS + kPeriodS + 0.2);
    }
    std::printf(
        "slow tilt through the daemon (2 deg/s through %.1f deg, hold %.1f s): raised %.3f s after the "
        "fitted true crossing (ramp %.2f deg/s), %.3f s after its run beyond began (hold + one sample: %.3f "
        "s)%s\n",
        kLimitDeg, kHoldS, latency, slope, after_run, kHoldS + kPeriodS,
        gap_in_ramp ? "; a gap in the ramp" : "");

    // Logged once each; the state and the counts in STATUS and in accelctl status.
    const std::string log = d.log();
    EXPECT_EQ(count_of(log, "tilt alarm pitch_max raised"), 1u) << log;
    EXPECT_EQ(count_of(log, "tilt alarm pitch_max cleared"), 1u) << log;
    c.send({ { "cmd", "status" } });
    auto status = c.next_of("STATUS");
    ASSERT_TRUE(status);
    const json& limit = (*status)["alarms"]["limits"][0];
    EXPECT_EQ(limit["limit"], "pitch_max");
    EXPECT_EQ(limit["raises"], 1);
    EXPECT_EQ(limit["clears"], 1);
    EXPECT_EQ(limit["clear_at"], 3.5);
    EXPECT_EQ((*status)["clients"]["alarm_watching"], 1);
    std::string out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "status" }, &out), 0);
    EXPECT_NE(out.find("  pitch_max: clear since"), std::string::npos) << out;
    EXPECT_NE(out.find("raised 1, cleared 1 times"), std::string::npos) << out;

    // accelctl watch --alarms: the state, then the next cycle's raise.
    ASSERT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "watch", "--alarms", "-n", "1" }, &out, 60000),
        0);
    EXPECT_NE(out.find("pitch_max: clear since"), std::string::npos) << out;
    EXPECT_NE(out.find("  pitch_max raised: pitch +4."), std::string::npos) << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 2) << out;
    EXPECT_EQ(d.stop(), 0);
}

TEST(TiltAlarms, WatchingAlarmsAloneAndWithoutLimits)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    c.send({ { "cmd", "watch" }, { "alarms", true }, { "samples", false } });
    auto w = c.next_of("WATCH");
    ASSERT_TRUE(w);
    EXPECT_EQ((*w)["samples"], false);
    EXPECT_EQ((*w)["alarms"], json::array());
    EXPECT_FALSE(c.next(500)) << "no limit: nothing follows, no SAMPLE either";
    c.send({ { "cmd", "watch" }, { "samples", false } });
    auto e = c.next_of("ERROR");
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["code"], "bad_request");
    std::string out, err;
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "watch", "--alarms" }, &out, 10000, &err), 69);
    EXPECT_NE(err.find("no tilt alarm limit"), std::string::npos) << err;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "watch", "--alarms", "--rate", "2" },
                  &out, 10000, &err),
        64);
    EXPECT_EQ(d.stop(), 0);
}

} // namespace
} // namespace acceld::test
