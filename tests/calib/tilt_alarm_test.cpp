// SPDX-License-Identifier: MIT
// The tilt alarms' state machine on injected sample streams: holds, hysteresis, gaps, saturated samples
// and frame changes; then on the simulator with a known truth, a slow tilt through a limit and an hour
// of noise around one.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "calib/reading.h"
#include "calib/tilt_alarm.h"
#include "sim/physics.h"

namespace acceld::calib {
namespace {

constexpr double kPeriodS = 1.0 / 40;

int64_t ns(double s)
{
    return static_cast<int64_t>(std::llround(s * 1e9));
}

TiltAlarmOptions pitch_max(double threshold, double hold_s = 1.0, double clear_hold_s = 1.0)
{
    TiltAlarmOptions o;
    o.limits = { TiltLimit { TiltAngle::kPitch, LimitBound::kMax, threshold } };
    o.hysteresis_deg = 0.5;
    o.hold_s = hold_s;
    o.clear_hold_s = clear_hold_s;
    o.sample_period_s = kPeriodS;
    return o;
}

// A 40 Hz stream of one angle (the same for pitch, roll and inclination), fed sample by sample.
class Stream {
public:
    explicit Stream(TiltAlarm& alarm)
        : alarm_(alarm)
    {
    }

    // Feeds `seconds` of samples at `deg`; returns every change (index, from, to) with its sample time.
    struct Seen {
        AlarmChange change;
        double t_s;
    };
    std::vector<Seen> feed(double seconds, double deg, bool saturated = false)
    {
        std::vector<Seen> seen;
        const auto n = static_cast<long>(std::llround(seconds / kPeriodS));
        for (long i = 0; i < n; ++i) {
            AlarmSample s;
            s.t_ns = ns(static_cast<double>(k_) * kPeriodS) + offset_ns_;
            s.seq = static_cast<uint64_t>(k_++);
            s.tilt = Tilt { deg, deg, std::abs(deg) };
            s.saturated = saturated;
            s.after_gap = gap_next_;
            gap_next_ = false;
            for (const AlarmChange& c : alarm_.add(s))
                seen.push_back({ c, static_cast<double>(s.t_ns) / 1e9 });
        }
        return seen;
    }
    double now_s() const
    {
        return static_cast<double>(ns(static_cast<double>(k_) * kPeriodS) + offset_ns_) / 1e9;
    }
    // The next sample comes `seconds` late (the sensor stopped meanwhile).
    void skip(double seconds) { offset_ns_ += ns(seconds); }
    void flag_gap() { gap_next_ = true; }

private:
    TiltAlarm& alarm_;
    long k_ = 0;
    int64_t offset_ns_ = 0;
    bool gap_next_ = false;
};

TEST(TiltAlarm, TheFirstSampleMakesTheStateKnownWithoutAnEvent)
{
    TiltAlarm alarm(pitch_max(5.0));
    EXPECT_EQ(alarm.limits()[0].state, AlarmState::kUnknown);
    Stream s(alarm);
    const auto seen = s.feed(kPeriodS, 1.0);
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0].change.from, AlarmState::kUnknown);
    EXPECT_EQ(seen[0].change.to, AlarmState::kClear);
    EXPECT_TRUE(s.feed(10, 1.0).empty());
    EXPECT_EQ(alarm.limits()[0].raises, 0u);
    EXPECT_EQ(alarm.limits()[0].clears, 0u) << "becoming known is not a clear";
    // Beyond from the very first sample: known clear at once, raised a hold later.
    TiltAlarm beyond(pitch_max(5.0));
    Stream b(beyond);
    const auto first = b.feed(2.0, 6.0);
    ASSERT_EQ(first.size(), 2u);
    EXPECT_EQ(first[0].change.to, AlarmState::kClear);
    EXPECT_EQ(first[1].change.from, AlarmState::kClear);
    EXPECT_EQ(first[1].change.to, AlarmState::kRaised);
    EXPECT_NEAR(first[1].t_s, 1.0, 1e-9);
}

TEST(TiltAlarm, RaisesAfterTheHoldOfContinuousSamplesBeyondAndNotBefore)
{
    TiltAlarm alarm(pitch_max(5.0, 1.0));
    Stream s(alarm);
    s.feed(1.0, 1.0);
    const auto seen = s.feed(3.0, 6.0); // beyond from t = 1.000
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0].change.to, AlarmState::kRaised);
    EXPECT_NEAR(seen[0].t_s, 2.0, 1e-9) << "the 41st sample beyond, 1 s after the first";
    const LimitState& l = alarm.limits()[0];
    EXPECT_EQ(l.state, AlarmState::kRaised);
    EXPECT_EQ(l.since_ns, ns(2.0));
    EXPECT_EQ(l.seq, 80u);
    EXPECT_DOUBLE_EQ(l.value_deg, 6.0);
    EXPECT_EQ(l.raises, 1u);
    EXPECT_FALSE(l.holding_since_ns);
}

TEST(TiltAlarm, ASampleBackInsideStartsTheHoldAgain)
{
    TiltAlarm alarm(pitch_max(5.0, 1.0));
    Stream s(alarm);
    s.feed(1.0, 1.0);
    EXPECT_TRUE(s.feed(0.5, 6.0).empty());
    EXPECT_TRUE(s.feed(kPeriodS, 4.9).empty()); // one sample inside at t = 1.5
    const auto seen = s.feed(2.0, 6.0); // beyond again from t = 1.525
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_NEAR(seen[0].t_s, 2.525, 1e-9);
    // Exactly at the threshold is not beyond.
    TiltAlarm at(pitch_max(5.0, 0.0));
    Stream a(at);
    a.feed(5.0, 5.0);
    EXPECT_EQ(at.limits()[0].state, AlarmState::kClear);
}

TEST(TiltAlarm, ClearsOnlyBackInsideByTheHysteresisForTheClearTime)
{
    TiltAlarm alarm(pitch_max(5.0, 1.0, 2.0));
    Stream s(alarm);
    s.feed(0.5, 0.0);
    ASSERT_EQ(s.feed(1.5, 6.0).back().change.to, AlarmState::kRaised);
    // Inside the limit but not by the hysteresis (clears below 4.5): stays raised however long.
    EXPECT_TRUE(s.feed(60, 4.6).empty());
    EXPECT_EQ(alarm.limits()[0].state, AlarmState::kRaised);
    // Below 4.5, but beyond again before the clear time is over: the clear hold starts again.
    EXPECT_TRUE(s.feed(1.5, 4.4).empty());
    EXPECT_TRUE(s.feed(kPeriodS, 5.5).empty());
    const double back = s.now_s();
    const auto seen = s.feed(5.0, 4.4);
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0].change.from, AlarmState::kRaised);
    EXPECT_EQ(seen[0].change.to, AlarmState::kClear);
    EXPECT_NEAR(seen[0].t_s, back + 2.0, 1e-9);
    EXPECT_EQ(alarm.limits()[0].clears, 1u);
    EXPECT_DOUBLE_EQ(alarm.limits()[0].value_deg, 4.4);
}

TEST(TiltAlarm, AMinimumIsBeyondBelowItAndClearsAboveItByTheHysteresis)
{
    TiltAlarmOptions o = pitch_max(0.0);
    o.limits = { TiltLimit { TiltAngle::kRoll, LimitBound::kMin, -3.0 } };
    EXPECT_EQ(limit_name(o.limits[0]), "roll_min");
    EXPECT_DOUBLE_EQ(clear_level_deg(o.limits[0], o.hysteresis_deg), -2.5);
    TiltAlarm alarm(o);
    Stream s(alarm);
    s.feed(1.0, 3.5); // far above: clear
    EXPECT_EQ(s.feed(2.0, -3.2).back().change.to, AlarmState::kRaised);
    EXPECT_TRUE(s.feed(5.0, -2.7).empty()) << "above -3 but not above -2.5";
    EXPECT_EQ(s.feed(2.0, -2.4).back().change.to, AlarmState::kClear);
}

TEST(TiltAlarm, GapsAndSaturatedSamplesEndTheHoldsButKeepTheStates)
{
    TiltAlarmOptions o = pitch_max(5.0);
    o.max_gap_s = 0.1;
    {
        TiltAlarm alarm(o);
        Stream s(alarm);
        s.feed(1.0, 0.0);
        EXPECT_TRUE(s.feed(0.5, 6.0).empty());
        EXPECT_TRUE(s.feed(kPeriodS, 6.0, true).empty()) << "a saturated sample is no evidence";
        const double resumed = s.now_s();
        const auto seen = s.feed(2.0, 6.0);
        ASSERT_EQ(seen.size(), 1u);
        EXPECT_NEAR(seen[0].t_s, resumed + 1.0, 1e-9);
    }
    {
        TiltAlarm alarm(o);
        Stream s(alarm);
        s.feed(1.0, 0.0);
        EXPECT_TRUE(s.feed(0.5, 6.0).empty());
        s.flag_gap(); // samples lost on the device
        const double resumed = s.now_s();
        EXPECT_NEAR(s.feed(2.0, 6.0).at(0).t_s, resumed + 1.0, 1e-9);
    }
    {
        // The sensor went away for a minute: the raised state stays raised across the outage, and
        // clears a clear time after samples inside come back, not at once.
        TiltAlarm alarm(o);
        Stream s(alarm);
        s.feed(1.0, 0.0);
        ASSERT_EQ(s.feed(2.0, 6.0).back().change.to, AlarmState::kRaised);
        EXPECT_TRUE(s.feed(0.5, 1.0).empty());
        s.skip(60);
        const double back = s.now_s();
        const auto seen = s.feed(3.0, 1.0);
        ASSERT_EQ(seen.size(), 1u);
        EXPECT_NEAR(seen[0].t_s, back + 1.0, 1e-9);
        EXPECT_EQ(seen[0].change.to, AlarmState::kClear);
    }
    {
        // An outage before the first sample keeps the state unknown; a NaN angle is no evidence.
        TiltAlarm alarm(o);
        Stream s(alarm);
        EXPECT_TRUE(s.feed(1.0, std::numeric_limits<double>::quiet_NaN()).empty());
        EXPECT_TRUE(s.feed(1.0, 6.0, true).empty());
        EXPECT_EQ(alarm.limits()[0].state, AlarmState::kUnknown);
    }
}

TEST(TiltAlarm, AFrameChangeStartsTheHoldsAgain)
{
    TiltAlarm alarm(pitch_max(5.0));
    Stream s(alarm);
    s.feed(1.0, 0.0);
    EXPECT_TRUE(s.feed(0.9, 6.0).empty());
    alarm.restart_holds(); // a new calibration: 0.9 s beyond in the old frame does not count
    const double from = s.now_s();
    EXPECT_NEAR(s.feed(2.0, 6.0).at(0).t_s, from + 1.0, 1e-9);
}

TEST(TiltAlarm, WithoutAHoldTheFirstSampleBeyondRaisesEvenAtStart)
{
    TiltAlarm alarm(pitch_max(5.0, 0.0, 0.0));
    Stream s(alarm);
    const auto seen = s.feed(kPeriodS, 6.0);
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0].change.from, AlarmState::kUnknown);
    EXPECT_EQ(seen[0].change.to, AlarmState::kRaised);
    EXPECT_EQ(alarm.limits()[0].raises, 1u);
    EXPECT_EQ(s.feed(kPeriodS, 4.0).at(0).change.to, AlarmState::kClear);
}

TEST(TiltAlarm, EachLimitChangesOnItsOwn)
{
    TiltAlarmOptions o = pitch_max(5.0, 0.5);
    o.limits.push_back({ TiltAngle::kInclination, LimitBound::kMax, 3.0 });
    o.limits.push_back({ TiltAngle::kPitch, LimitBound::kMin, -5.0 });
    TiltAlarm alarm(o);
    Stream s(alarm);
    EXPECT_EQ(s.feed(kPeriodS, 0.0).size(), 3u) << "each becomes known";
    const auto seen = s.feed(1.0, 4.0); // beyond the inclination's 3 only
    ASSERT_EQ(seen.size(), 1u);
    EXPECT_EQ(seen[0].change.index, 1u);
    EXPECT_EQ(limit_name(alarm.limits()[1].limit), "inclination_max");
    EXPECT_EQ(alarm.limits()[0].state, AlarmState::kClear);
    EXPECT_EQ(alarm.limits()[2].state, AlarmState::kClear);
}

// ----- on the simulator, with a known truth -------------------------------------------------------

// A motion seen from `shift_ns` on.
class ShiftedMotion final : public sim::Motion {
public:
    ShiftedMotion(const sim::Motion& motion, int64_t shift_ns)
        : motion_(motion)
        , shift_ns_(shift_ns)
    {
    }
    Eigen::Vector3d specific_force_g(int64_t t_ns) const override
    {
        return motion_.specific_force_g(t_ns + shift_ns_);
    }
    bool is_static(int64_t t_ns) const override { return motion_.is_static(t_ns + shift_ns_); }

private:
    const sim::Motion& motion_;
    int64_t shift_ns_;
};

// What the daemon makes of a motion at its defaults: the device at 200 Hz (a perfect sensor with the
// datasheet's noise), blocks of 5 averaged into 40 Hz samples stamped with their newest device sample,
// the tilt from calib's reading.
std::vector<AlarmSample> daemon_samples(const sim::Motion& motion, double seconds, uint64_t seed)
{
    const sim::ErrorModel model = sim::ErrorModel::ideal(256).with_noise();
    std::vector<AlarmSample> out;
    // Chunks of a minute, each with its own seed, keep the memory small over an hour.
    const double chunk_s = 60;
    for (double start = 0; start < seconds; start += chunk_s) {
        const ShiftedMotion shifted(motion, ns(start));
        const auto rec = sim::record(
            shifted, model, 200, std::min(chunk_s, seconds - start), seed + static_cast<uint64_t>(start), 2);
        for (size_t i = 0; i + 5 <= rec.size(); i += 5) {
            std::array<double, 3> mean {};
            for (size_t k = i; k < i + 5; ++k)
                for (size_t a = 0; a < 3; ++a)
                    mean[a] += rec[k].counts[static_cast<int>(a)] / 5;
            AlarmSample s;
            s.t_ns = ns(start + rec[i + 4].t_s);
            s.seq = out.size();
            s.tilt = read_counts(mean, nullptr, 256, Eigen::Matrix3d::Identity()).tilt;
            out.push_back(s);
        }
    }
    return out;
}

// The truth itself, sampled at 40 Hz: the angles of the specific force at each sample's time.
std::vector<AlarmSample> truth_samples(const sim::Motion& motion, double seconds, double t0_s)
{
    std::vector<AlarmSample> out;
    for (size_t k = 0; t0_s + static_cast<double>(k) * kPeriodS < seconds; ++k) {
        AlarmSample s;
        s.t_ns = ns(t0_s + static_cast<double>(k) * kPeriodS);
        s.seq = out.size();
        s.tilt = tilt_of(motion.specific_force_g(s.t_ns));
        out.push_back(s);
    }
    return out;
}

struct Raise {
    double t_s = -1; // the raising sample's time; -1: none
    double run_start_s = -1; // the first sample of the run beyond that raised it
};

Raise first_raise(TiltAlarm& alarm, const std::vector<AlarmSample>& samples)
{
    Raise r;
    for (const AlarmSample& s : samples) {
        const double v = angle_of(s.tilt, alarm.limits()[0].limit.angle);
        const bool beyond = v > alarm.limits()[0].limit.threshold_deg;
        if (!beyond)
            r.run_start_s = -1;
        else if (r.run_start_s < 0)
            r.run_start_s = static_cast<double>(s.t_ns) / 1e9;
        for (const AlarmChange& c : alarm.add(s)) {
            if (c.to == AlarmState::kRaised) {
                r.t_s = static_cast<double>(s.t_ns) / 1e9;
                return r;
            }
        }
    }
    return r;
}

TEST(TiltAlarmAcceptance, ASlowTiltThroughTheLimitRaisesWithinTheHoldTimePlusOneSample)
{
    // The truth: 2 degrees/s through a 4 degree pitch limit, the sample grid at every phase of its
    // period against the crossing, holds of one and two seconds.
    const sim::SlowTilt tilt(sim::SlowTilt::Options { 10.0, 2.0, 5.0, 5.0, false, false });
    const double crossing = tilt.up_crossing_s(4.0);
    double worst = 0;
    for (double hold : { 1.0, 2.0 }) {
        for (int phase = 0; phase < 25; ++phase) {
            TiltAlarm alarm(pitch_max(4.0, hold));
            const Raise r = first_raise(alarm, truth_samples(tilt, 15, phase * 1e-3));
            ASSERT_GT(r.t_s, 0) << "hold " << hold << " phase " << phase;
            const double latency = r.t_s - crossing;
            EXPECT_GE(latency, hold - 1e-9) << "hold " << hold << " phase " << phase;
            EXPECT_LE(latency, hold + kPeriodS + 1e-9) << "hold " << hold << " phase " << phase;
            worst = std::max(worst, latency - hold);
        }
    }
    std::printf("noise-free slow tilt (2 deg/s through 4 deg, holds 1 s and 2 s, 25 grid phases): raise at "
                "most %.1f ms after hold + crossing (one sample: %.1f ms)\n",
        1e3 * worst, 1e3 * kPeriodS);
    // Through the simulated sensor, with the datasheet's noise: the raise comes one hold after the run
    // of samples beyond began, within one sample; the noise moves that run's start about the crossing.
    for (double rate : { 2.0, 0.05 }) {
        const sim::SlowTilt slow(sim::SlowTilt::Options { 10.0, rate, 5.0, 5.0, false, false });
        const double t_cross = slow.up_crossing_s(4.0);
        TiltAlarm alarm(pitch_max(4.0, 2.0));
        const Raise r = first_raise(alarm, daemon_samples(slow, t_cross + 30, 7));
        ASSERT_GT(r.t_s, 0) << rate;
        EXPECT_GE(r.t_s - r.run_start_s, 2.0 - kPeriodS / 4) << rate;
        EXPECT_LT(r.t_s - r.run_start_s, 2.0 + kPeriodS) << rate;
        std::printf("simulated sensor with the datasheet's noise, %.2f deg/s through 4 deg, hold 2 s: raised "
                    "%.3f s after the true crossing, %.3f s after its run beyond began\n",
            rate, r.t_s - t_cross, r.t_s - r.run_start_s);
    }
}

// Counts the raises and clears (not the state becoming known) over a stream.
struct Chatter {
    size_t changes = 0;
    size_t raises = 0;
    double min_dwell_s = std::numeric_limits<double>::infinity(); // shortest time between a limit's changes
};

Chatter count_changes(const TiltAlarmOptions& o, const std::vector<AlarmSample>& samples)
{
    TiltAlarm alarm(o);
    Chatter c;
    std::vector<double> last(o.limits.size(), -1); // each limit's latest change
    for (const AlarmSample& s : samples) {
        for (const AlarmChange& ch : alarm.add(s)) {
            if (ch.from == AlarmState::kUnknown && ch.to == AlarmState::kClear)
                continue;
            ++c.changes;
            c.raises += ch.to == AlarmState::kRaised;
            const double t = static_cast<double>(s.t_ns) / 1e9;
            if (last[ch.index] >= 0)
                c.min_dwell_s = std::min(c.min_dwell_s, t - last[ch.index]);
            last[ch.index] = t;
        }
    }
    return c;
}

TEST(TiltAlarmAcceptance, NoiseAroundTheLimitForAnHourNeverChatters)
{
    // The device held still exactly at the limits (5 degrees of pitch: pitch 5, inclination 5, roll 0)
    // for an hour of simulated time, with the datasheet's noise (about 0.1 degree rms per sample).
    const auto samples = daemon_samples(sim::StillMotion(sim::pose_attitude(5.0, 0.0)), 3600, 11);
    ASSERT_EQ(samples.size(), 144000u);
    double sum = 0, sum2 = 0;
    for (const AlarmSample& s : samples) {
        sum += s.tilt.pitch_deg;
        sum2 += s.tilt.pitch_deg * s.tilt.pitch_deg;
    }
    const double n = static_cast<double>(samples.size());
    const double sigma = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    EXPECT_NEAR(sum / n, 5.0, 0.01);
    EXPECT_GT(sigma, 0.05) << "the noise is there";
    TiltAlarmOptions limits = pitch_max(5.0);
    limits.limits = { { TiltAngle::kPitch, LimitBound::kMax, 5.0 },
        { TiltAngle::kInclination, LimitBound::kMax, 5.0 }, { TiltAngle::kRoll, LimitBound::kMin, 0.0 } };
    auto with
        = [&](const std::vector<AlarmSample>& stream, double hysteresis, double hold, double clear_hold) {
              TiltAlarmOptions o = limits;
              o.hysteresis_deg = hysteresis;
              o.hold_s = hold;
              o.clear_hold_s = clear_hold;
              return count_changes(o, stream);
          };
    // The defaults (hysteresis 0.5 degree, holds of 2 s): noise alone raises nothing.
    const Chatter defaults = with(samples, 0.5, 2.0, 2.0);
    EXPECT_LE(defaults.changes, 1u);
    // No hold before a raise: each limit is raised by its first sample beyond, and the hysteresis (five
    // times the noise) with the clear time keeps it raised for the hour.
    const Chatter no_hold = with(samples, 0.5, 0.0, 2.0);
    EXPECT_EQ(no_hold.raises, 3u);
    EXPECT_EQ(no_hold.changes, 3u);
    // The holds alone, without hysteresis: never 80 samples in a row beyond.
    const Chatter holds_only = with(samples, 0.0, 2.0, 2.0);
    EXPECT_LE(holds_only.changes, 1u);
    // Neither: the same stream chatters (what the two are for).
    const Chatter neither = with(samples, 0.0, 0.0, 0.0);
    EXPECT_GT(neither.changes, 1000u);
    const Chatter hysteresis_only = with(samples, 0.5, 0.0, 0.0);
    // Held 0.3 degree (three times the noise) beyond the limits: raised once each, never cleared.
    const auto beyond = daemon_samples(sim::StillMotion(sim::pose_attitude(5.3, 0.0)), 3600, 12);
    const Chatter raised = with(beyond, 0.5, 2.0, 2.0);
    EXPECT_EQ(raised.raises, 2u) << "pitch_max and inclination_max; roll stays at 0";
    EXPECT_EQ(raised.changes, 2u);
    std::printf(
        "an hour at the limit, noise %.3f deg rms: %zu changes with the defaults (hysteresis 0.5 deg, "
        "holds 2 s), %zu with no hold before a raise, %zu with the holds and no hysteresis, %zu with "
        "the hysteresis and no holds, %zu with neither (shortest dwell %.3f s); 0.3 deg beyond: %zu\n",
        sigma, defaults.changes, no_hold.changes, holds_only.changes, hysteresis_only.changes,
        neither.changes, neither.min_dwell_s, raised.changes);
}

} // namespace
} // namespace acceld::calib
