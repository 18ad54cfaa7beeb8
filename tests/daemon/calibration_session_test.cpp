// SPDX-License-Identifier: MIT
// The calibration session state machine, fed with synthetic samples on a synthetic timeline.
#include <algorithm>
#include <cstdio>
#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/static_detector.h"
#include "daemon/calibration_session.h"

namespace acceld::daemon {
namespace {

constexpr int64_t kPeriodNs = 25'000'000; // 40 Hz

class Feeder {
public:
    explicit Feeder(CalibrationSession& s)
        : session_(s)
    {
    }
    // Holds `dir` (g) still for `seconds`, with seeded noise of `noise` counts.
    bool hold(const Eigen::Vector3d& dir, double seconds, double noise = 0.5)
    {
        const int n = static_cast<int>(seconds * 40);
        for (int i = 0; i < n; ++i) {
            driver::Sample s;
            s.seq = seq_++;
            s.mono_ns = t_ += kPeriodNs;
            const Eigen::Vector3d c = dir.normalized() * 256.0;
            for (int k = 0; k < 3; ++k)
                s.counts[static_cast<size_t>(k)] = c[k] + noise * normal_(rng_);
            if (session_.feed(s, out))
                return true;
        }
        return false;
    }
    std::vector<SessionProgress> out;
    int64_t t_ = 1'000'000'000;

private:
    CalibrationSession& session_;
    uint64_t seq_ = 0;
    std::mt19937_64 rng_ { 3 };
    std::normal_distribution<double> normal_;
};

SessionOptions options(int poses)
{
    SessionOptions o;
    o.poses = poses;
    o.capture_s = 1.0;
    o.still_window_s = 0.5;
    return o;
}

TEST(CalibrationSession, StandardTargetsAreSixFacesThenEdgesThenCorners)
{
    const auto& t = standard_pose_targets();
    ASSERT_EQ(t.size(), 26u);
    for (size_t i = 0; i < 6; ++i)
        EXPECT_NEAR(t[i].direction.cwiseAbs().maxCoeff(), 1.0, 1e-12);
    EXPECT_NE(t[0].instruction.find("face up"), std::string::npos);
    EXPECT_NE(t[6].instruction.find("45 degrees"), std::string::npos);
    EXPECT_NE(t[25].instruction.find("corner"), std::string::npos);
    for (size_t i = 0; i < t.size(); ++i)
        for (size_t j = 0; j < i; ++j)
            EXPECT_GT(angle_deg(t[i].direction, t[j].direction), 30.0);
}

TEST(CalibrationSession, CapturesEachRequestedPoseInTurn)
{
    CalibrationSession s(options(6));
    const SessionProgress first = s.start(1'000'000'000);
    EXPECT_EQ(first.state, "waiting");
    EXPECT_NE(first.instruction.find("+Z"), std::string::npos);
    Feeder f(s);
    bool done = false;
    for (int i = 0; i < 6 && !done; ++i) {
        const auto dir = s.requested_direction();
        ASSERT_TRUE(dir.has_value());
        f.hold(Eigen::Vector3d(0.3, 0.2, 0.4), 0.5, 30.0); // moving about
        done = f.hold(*dir, 2.0);
    }
    EXPECT_TRUE(done);
    EXPECT_TRUE(s.complete());
    ASSERT_EQ(s.poses().size(), 6u);
    for (size_t i = 0; i < 6; ++i) {
        EXPECT_GT(angle_deg(s.poses()[i].mean_counts, standard_pose_targets()[i].direction), -1.0);
        EXPECT_LT(angle_deg(s.poses()[i].mean_counts, standard_pose_targets()[i].direction), 1.0);
        EXPECT_GE(s.poses()[i].counts.size(), 38u); // about capture_s of samples
    }
    EXPECT_EQ(f.out.back().state, "captured");
    EXPECT_DOUBLE_EQ(f.out.back().fraction, 1.0);
}

TEST(CalibrationSession, RejectsAPoseTooCloseToAnEarlierOne)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    f.hold(Eigen::Vector3d::UnitZ(), 2.0);
    ASSERT_EQ(s.poses().size(), 1u);
    f.hold(Eigen::Vector3d(0.3, 0.2, 0.4), 0.5, 30.0);
    f.out.clear();
    f.hold(Eigen::Vector3d(0.1, 0.0, 1.0), 2.0); // 6 degrees from the first
    EXPECT_EQ(s.poses().size(), 1u);
    ASSERT_FALSE(f.out.empty());
    EXPECT_EQ(f.out.front().state, "rejected");
    EXPECT_NE(f.out.front().message.find("degrees from orientation 1"), std::string::npos);
    EXPECT_EQ(f.out.size(), 1u) << "told once, not for every sample";
}

TEST(CalibrationSession, GuidedModeTakesAnyOrientationStillNeeded)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    f.hold(Eigen::Vector3d(1, 1, 0), 2.0); // an edge while +Z is asked for: still needed, so taken
    f.out.clear();
    f.hold(Eigen::Vector3d(0.3, 0.2, 0.4), 0.5, 30.0);
    f.hold(Eigen::Vector3d(0.0, 0.2588, 0.9659), 2.0); // 15 degrees off +Z: accepted as +Z
    EXPECT_EQ(s.poses().size(), 2u);
}

TEST(CalibrationSession, MovementDuringCaptureRestartsIt)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    f.hold(Eigen::Vector3d::UnitZ(), 0.7);
    f.hold(Eigen::Vector3d(0.3, 0.2, 0.9), 0.3, 40.0);
    bool moved = false;
    for (const auto& p : f.out)
        moved = moved || p.message.find("moved") != std::string::npos;
    EXPECT_TRUE(moved);
    EXPECT_EQ(s.poses().size(), 0u);
}

TEST(CalibrationSession, ASensorOutageDiscardsTheCaptureAndAsksAgain)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    f.hold(Eigen::Vector3d::UnitZ(), 0.7); // capturing
    f.t_ += 5'000'000'000; // 5 s without a sample (simulate_fault vanish)
    const int64_t back_ns = f.t_;
    f.out.clear();
    f.hold(Eigen::Vector3d::UnitZ(), 0.3);
    // Before the fix the first sample after the outage completed the capture: its time said the
    // capture had lasted long enough, with samples from before and after the outage.
    EXPECT_EQ(s.poses().size(), 0u);
    bool told = false;
    for (const auto& p : f.out)
        told = told
            || (p.message.find("sent nothing for 5.0 s") != std::string::npos
                && p.message.find("discarded") != std::string::npos);
    EXPECT_TRUE(told);
    f.hold(Eigen::Vector3d::UnitZ(), 2.0);
    ASSERT_EQ(s.poses().size(), 1u);
    for (double t : s.poses()[0].t_s)
        EXPECT_GE(t, static_cast<double>(back_ns) / 1e9);
}

TEST(CalibrationSession, ASensorReportedGoneIsToldAndItsReturnAsksAgain)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    f.hold(Eigen::Vector3d::UnitZ(), 0.7);
    f.out.clear();
    s.sensor_lost("Remote I/O error", f.out);
    s.sensor_lost("Remote I/O error", f.out); // said once
    ASSERT_EQ(f.out.size(), 1u);
    EXPECT_NE(f.out[0].message.find("The sensor is gone (Remote I/O error)"), std::string::npos);
    EXPECT_NE(f.out[0].message.find("discarded"), std::string::npos);
    f.out.clear();
    f.t_ += 100'000'000;
    f.hold(Eigen::Vector3d::UnitZ(), 0.1);
    ASSERT_FALSE(f.out.empty());
    EXPECT_NE(f.out[0].message.find("The sensor is back"), std::string::npos);
    EXPECT_NE(f.out[0].instruction.find("+Z"), std::string::npos) << f.out[0].instruction;
    EXPECT_EQ(s.poses().size(), 0u);
    f.hold(Eigen::Vector3d::UnitZ(), 2.0);
    EXPECT_EQ(s.poses().size(), 1u);
}

TEST(CalibrationSession, NoisyHandsAreNotStill)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    f.hold(Eigen::Vector3d::UnitZ(), 5.0, 10.0); // 0.04 g of noise: above the 0.01 g threshold
    EXPECT_EQ(s.poses().size(), 0u);
}

TEST(CalibrationSession, FreeModeEndsAfterItsDuration)
{
    SessionOptions o = options(12);
    o.free = true;
    o.duration_s = 10;
    CalibrationSession s(o);
    s.start(1'000'000'000);
    Feeder f(s);
    EXPECT_FALSE(f.hold(Eigen::Vector3d::UnitZ(), 2.0));
    f.hold(Eigen::Vector3d(0.3, 0.2, 0.4), 0.5, 30.0);
    EXPECT_FALSE(f.hold(Eigen::Vector3d(1, 0, 1), 2.0));
    EXPECT_EQ(s.poses().size(), 2u);
    EXPECT_TRUE(f.hold(Eigen::Vector3d(0, 1, 0), 6.0));
    EXPECT_TRUE(s.complete());
    EXPECT_GE(s.poses().size(), 2u);
    EXPECT_EQ(f.out.back().state, "captured");
}

TEST(CalibrationSession, HoldOffIgnoresStillnessWhileTheDeviceTurns)
{
    CalibrationSession s(options(6));
    s.start(1'000'000'000);
    Feeder f(s);
    s.hold_off_until(f.t_ + 3'000'000'000);
    f.hold(Eigen::Vector3d::UnitZ(), 2.5);
    EXPECT_EQ(s.poses().size(), 0u);
    f.hold(Eigen::Vector3d::UnitZ(), 2.0);
    EXPECT_EQ(s.poses().size(), 1u);
}

// The session's fit knows the device's clip levels. Averaged counts of a quantised device mix
// fractional values with repeated whole ones; here the +x pose's x reads 257 (whole) every fourth
// sample, above fractions that thin out towards 256.8. The engine's guess from the data takes that for
// a clip at 257 and the excluded samples cut the pose's still run into pieces too short to count.
TEST(CalibrationSession, TheSessionFitKeepsAPoseOfAveragedQuantisedCounts)
{
    const std::vector<Eigen::Vector3d> poses_counts = { { 256, 0, 0 }, { -256, 0, 0 }, { 0, 256, 0 },
        { 0, -256, 0 }, { 0, 0, 256 }, { 0, 0, -256 }, { 181, 181, 0 }, { -181, 0, 181 }, { 0, 181, -181 },
        { 181, -181, 0 }, { 181, 0, -181 }, { 0, -181, -181 } };
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal;
    std::vector<CapturedPose> poses;
    for (const Eigen::Vector3d& c : poses_counts) {
        CapturedPose p;
        for (int i = 0; i < 100; ++i) { // 2.5 s at 40 Hz
            Eigen::Vector3d h;
            for (int k = 0; k < 3; ++k)
                h[k] = c[k] + 0.4 * normal(rng);
            if (c.x() == 256) {
                // Fifths below 257, fewer towards the top; 257 itself every fourth sample.
                h.x()
                    = i % 4 == 0 ? 257.0 : std::min(256.8, std::round((255.9 + 0.25 * normal(rng)) * 5) / 5);
            }
            p.counts.push_back(h);
        }
        poses.push_back(std::move(p));
    }
    const calib::Recording rec = session_recording(poses, 40);
    ASSERT_EQ(rec.size(), 1200u);
    const calib::CalibrationOptions opts
        = session_fit_options(calib::Method::kAutomatic, 1, 2.5, 256, 512, poses.size());

    // The data does provoke the guess: with the same windows but no clip levels, the pose is lost.
    calib::StaticDetectionOptions guessing = opts.detection;
    guessing.saturation_low.reset();
    guessing.saturation_high.reset();
    auto guessed = calib::detect_static_intervals(rec, guessing);
    ASSERT_TRUE(guessed.ok()) << guessed.error().message();
    EXPECT_EQ(guessed->saturated, 25u);
    EXPECT_EQ(guessed->intervals.size(), 11u);

    auto result = calib::calibrate(rec, opts);
    ASSERT_TRUE(result.ok()) << result.error().message();
    EXPECT_EQ(result->saturated, 0u);
    EXPECT_EQ(result->poses, 12u);
}

// A sensor with cross-axis errors, in counts: h = b + M g.
std::pair<Eigen::Matrix3d, Eigen::Vector3d> cross_axis_sensor()
{
    Eigen::Matrix3d M;
    M << 1.03, 0.021, -0.034, 0.045, 0.97, 0.012, -0.018, 0.052, 1.01;
    return { 256 * M, Eigen::Vector3d(11, -7.5, 31) };
}

// The captures of the first `n` standard targets of a sensor with cross-axis errors, 2.5 s at 40 Hz each.
std::vector<CapturedPose> captures_of_first_targets(int n, uint64_t seed)
{
    const auto sensor = cross_axis_sensor();
    const Eigen::Matrix3d& M = sensor.first;
    const Eigen::Vector3d& b = sensor.second;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal;
    std::vector<CapturedPose> captured;
    for (int t = 0; t < n; ++t) {
        CapturedPose p;
        p.target = t;
        for (int i = 0; i < 100; ++i)
            p.counts.push_back(b + M * standard_pose_targets()[static_cast<size_t>(t)].direction
                + 0.75 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
        captured.push_back(std::move(p));
    }
    return captured;
}

// The default session (the first twelve targets) is a good design: the fit of a sensor with cross-axis
// errors warns of nothing, reports a standard error for each of the nine parameters, and takes the six faces
// the session asked for from the captures (not from a second guess at the data).
TEST(CalibrationSession, TheDefaultTwelvePosesDetermineEveryParameterAndNameTheFacesAskedFor)
{
    const int poses = SessionOptions {}.poses;
    ASSERT_EQ(poses, 12);
    const std::vector<CapturedPose> captured = captures_of_first_targets(poses, 11);
    const calib::Recording rec = session_recording(captured, 40);
    ASSERT_EQ(rec.known_poses.size(), 12u);
    auto result = calib::calibrate(
        rec, session_fit_options(calib::Method::kAutomatic, 1, 2.5, 256, 4096, captured.size()));
    ASSERT_TRUE(result.ok()) << result.error().message();
    EXPECT_EQ(result->faces_found, 6);
    EXPECT_EQ(result->poses, 12u);
    EXPECT_TRUE(result->rotation_aligned);
    EXPECT_LE(result->parameter_condition, 100.0);
    for (const auto& w : result->warnings)
        EXPECT_EQ(w.find("poorly determined"), std::string::npos) << w;
    ASSERT_EQ(result->standard_errors.size(), 9u);
    for (size_t i = 0; i < 9; ++i) {
        EXPECT_EQ(result->parameter_states[i], calib::ParameterState::kFitted);
        EXPECT_GT(result->standard_errors[i], 0.0);
    }
    std::printf("default 12 poses: condition %.1f; standard errors", result->parameter_condition);
    for (size_t i = 0; i < 9; ++i)
        std::printf(" %s %.3g", result->parameter_names[i], result->standard_errors[i]);
    std::printf("\n");
}

// A session's fit is accepted on the terms of `accelctl fit`'s, by the same rule. Before, the session's
// fit options lowered the nine poses pso and pso12 fit from to the poses captured: a session of six to
// eight applied what `accelctl fit` refuses (condition 7.8e3, roll 9 degrees off), and auto fitted all
// nine parameters from six poses where `fit` holds the cross terms the poses cannot determine.
TEST(CalibrationSession, TheSessionFitAcceptsOnlyWhatFitAccepts)
{
    for (int n = 6; n <= 9; ++n) {
        const std::vector<CapturedPose> captured
            = captures_of_first_targets(n, 30 + static_cast<uint64_t>(n));
        const calib::Recording rec = session_recording(captured, 40);
        for (calib::Method m : { calib::Method::kPso, calib::Method::kPso12 }) {
            const calib::CalibrationOptions session
                = session_fit_options(m, 1, 2.5, 256, 4096, captured.size());
            EXPECT_EQ(session.min_poses, calib::CalibrationOptions {}.min_poses);
            auto r = calib::calibrate(rec, session);
            if (n < 9) {
                ASSERT_FALSE(r.ok()) << calib::method_name(m) << " from " << n << " poses was accepted";
                EXPECT_EQ(r.error().code(), calib::kRefused);
                EXPECT_NE(r.error().message().find("needs at least 9"), std::string::npos)
                    << r.error().message();
            } else {
                EXPECT_TRUE(r.ok()) << r.error().message();
            }
        }
        // A free session's captures name no pose: the same rule holds for them.
        std::vector<CapturedPose> free = captured;
        for (CapturedPose& p : free)
            p.target = -1;
        const calib::Recording free_rec = session_recording(free, 40);
        ASSERT_TRUE(free_rec.known_poses.empty());
        EXPECT_EQ(calib::calibrate(
                      free_rec, session_fit_options(calib::Method::kPso, 1, 2.5, 256, 4096, free.size()))
                      .ok(),
            n >= 9)
            << n << " free poses";
        // auto from six: bias and scale fitted, the cross terms the poses leave open held, as fit does.
        auto a = calib::calibrate(
            rec, session_fit_options(calib::Method::kAutomatic, 1, 2.5, 256, 4096, captured.size()));
        ASSERT_TRUE(a.ok()) << a.error().message();
        if (n < 9) {
            EXPECT_FALSE(a->held_reason.empty()) << n;
            EXPECT_NE(std::count(a->parameter_states.begin(), a->parameter_states.end(),
                          calib::ParameterState::kHeld),
                0)
                << n;
        }
    }
}

// Runs an adaptive session on a sensor with cross-axis errors whose samples carry `noise` counts per axis
// (40 Hz): the device is put where the session asks, moved in between.
struct AdaptiveRun {
    std::vector<int> asked;
    std::vector<SessionProgress> out;
    bool complete = false;
};
AdaptiveRun run_adaptive(CalibrationSession& s, double noise, uint64_t seed)
{
    const auto sensor = cross_axis_sensor();
    const Eigen::Matrix3d& M = sensor.first;
    const Eigen::Vector3d& b = sensor.second;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal;
    AdaptiveRun run;
    run.out.push_back(s.start(1'000'000'000));
    int64_t t = 1'000'000'000;
    uint64_t seq = 0;
    const auto feed = [&](const Eigen::Vector3d& counts) {
        driver::Sample smp;
        smp.seq = seq++;
        smp.mono_ns = t += kPeriodNs;
        for (int k = 0; k < 3; ++k)
            smp.counts[static_cast<size_t>(k)] = counts[k] + noise * normal(rng);
        return s.feed(smp, run.out);
    };
    for (int pose = 0; pose < 30 && !run.complete; ++pose) {
        const auto dir = s.requested_direction();
        if (!dir)
            break;
        const auto& targets = standard_pose_targets();
        for (size_t i = 0; i < targets.size(); ++i)
            if (angle_deg(targets[i].direction, *dir) < 1e-6)
                run.asked.push_back(static_cast<int>(i));
        for (int i = 0; i < 20; ++i) // moving to it
            feed(b + M * Eigen::Vector3d(0.3, 0.2, 0.4).normalized()
                + 40.0 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
        for (int i = 0; i < 160 && !run.complete; ++i) // 4 s still
            run.complete = feed(b + M * *dir);
    }
    return run;
}

// The adaptive session asks for the six faces (they fix the frame), then for the D-optimal pose among the
// edges and corners; PROGRESS carries every standard error once nine poses determine them; it stops as
// soon as all meet their targets (not before ten poses), and the fit of its captures agrees.
TEST(CalibrationSession, AdaptiveSessionAsksForFacesThenDOptimalPosesAndStopsAtItsTargets)
{
    // Quiet with long captures (the targets are met at the tenth pose), and noisy with short ones (more
    // poses are needed).
    for (const auto& [noise, capture_s] : { std::pair { 1.0, 2.5 }, std::pair { 2.0, 1.0 } }) {
        SessionOptions o = options(20);
        o.adaptive = true;
        o.capture_s = capture_s;
        CalibrationSession s(o);
        const AdaptiveRun run = run_adaptive(s, noise, 21);
        ASSERT_TRUE(run.complete) << noise;
        const size_t n = s.poses().size();
        ASSERT_EQ(run.asked.size(), n);
        for (int f = 0; f < 6; ++f)
            EXPECT_EQ(run.asked[static_cast<size_t>(f)], f);
        for (size_t i = 6; i < n; ++i)
            EXPECT_GE(run.asked[i], 6);
        EXPECT_GE(n, 10u);
        ASSERT_EQ(s.standard_errors().size(), 9u);
        const bool met = calib::meets_targets(s.estimate(), s.standard_errors(), o.targets);
        EXPECT_TRUE(met || n == 20u);
        // Stopped at the first pose that met the targets: the one before did not (or was under ten).
        for (const auto& p : run.out) {
            if (p.state != "captured")
                continue;
            EXPECT_EQ(p.standard_errors.empty(), p.pose < 9) << p.pose;
            if (!p.standard_errors.empty() && p.pose >= 10 && static_cast<size_t>(p.pose) < n) {
                calib::Coefficients c = s.estimate();
                EXPECT_FALSE(calib::meets_targets(c, p.standard_errors, o.targets)) << p.pose;
            }
        }
        auto result = calib::calibrate(session_recording(s.poses(), 40),
            session_fit_options(calib::Method::kAutomatic, 1, capture_s, 256, 4096, n));
        ASSERT_TRUE(result.ok()) << result.error().message();
        EXPECT_EQ(result->faces_found, 6);
        EXPECT_EQ(result->poses, n);
        for (size_t i = 0; i < 9; ++i) {
            EXPECT_EQ(result->parameter_states[i], calib::ParameterState::kFitted);
            EXPECT_NEAR(result->standard_errors[i] / s.standard_errors()[i], 1.0, 0.2) << i;
        }
        std::printf(
            "adaptive, noise %.1f counts: %zu poses, max standard error / target %.2f\n", noise, n, [&] {
                const auto t = calib::error_targets_in_units(s.estimate(), o.targets);
                double worst = 0;
                for (size_t i = 0; i < 9; ++i)
                    worst = std::max(worst, s.standard_errors()[i] / t[i]);
                return worst;
            }());
    }
}

} // namespace
} // namespace acceld::daemon
