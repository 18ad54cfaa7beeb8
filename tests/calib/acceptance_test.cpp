// SPDX-License-Identifier: MIT
// Issue 3's acceptance, measured on recordings made by the simulator's physics (the paper's error model,
// datasheet noise) and on the real recordings in tests/data. Each test prints the figures it checks.
#include <cmath>
#include <cstdio>
#include <map>

#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/least_squares.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

constexpr double kOdrHz = 100.0;

struct Scenario {
    sim::ErrorModel model;
    Recording calibration;
    std::vector<sim::RecordedSample> sweeps;
    Coefficients truth;
};

// 18 poses (the six faces and the twelve edges) held 3 s with 1.5 s moves and hand tremor between, then
// the paper's three sweeps recorded separately with other noise.
Scenario make_scenario(uint64_t seed, int poses = 18)
{
    Scenario s;
    s.model = sim::ErrorModel::paper_like(seed);
    sim::PoseSequence::Options o;
    o.hold_s = 3.0;
    o.move_s = 1.5;
    o.loop = false;
    o.tremor_g = 0.02;
    o.tremor_seed = seed;
    const sim::PoseSequence sequence(sim::calibration_poses(poses), o);
    s.calibration
        = testing::from_sim(sim::record(sequence, s.model, kOdrHz, sequence.period_s() + 1.0, seed));
    const sim::TiltSweep sweep(2.0, 1.0, false);
    s.sweeps = sim::record(sweep, s.model, kOdrHz, sweep.period_s() + 1.0, seed + 1000);
    s.truth.K = s.model.true_K();
    s.truth.b = s.model.true_b();
    return s;
}

struct SweepErrors {
    // Per sweep (0, 1, 2) and pooled (3): std of the pitch and roll error (deg), RMS of them, and the std
    // of the per-axis error (mg).
    std::array<double, 4> pitch_std {}, roll_std {}, pitch_rms {}, roll_rms {};
    std::array<Vec3, 4> axis_std {};
};

double wrap180(double deg)
{
    while (deg > 180)
        deg -= 360;
    while (deg < -180)
        deg += 360;
    return deg;
}

SweepErrors sweep_errors(const std::vector<sim::RecordedSample>& samples, const Coefficients& c)
{
    struct Acc {
        std::vector<double> pitch, roll;
        std::vector<Vec3> axis;
    };
    std::array<Acc, 4> acc;
    int run = -1;
    bool was_static = false;
    for (const auto& s : samples) {
        if (s.is_static && !was_static)
            ++run;
        was_static = s.is_static;
        if (!s.is_static)
            continue;
        const size_t sweep = run < 24 ? 0 : run < 35 ? 1 : 2;
        const Vec3 g = c.apply(s.counts);
        const Tilt measured = tilt_of(g), truth = tilt_of(s.truth_g);
        for (size_t k : { sweep, size_t { 3 } }) {
            acc[k].pitch.push_back(measured.pitch_deg - truth.pitch_deg);
            acc[k].roll.push_back(wrap180(measured.roll_deg - truth.roll_deg));
            acc[k].axis.push_back(1000.0 * (g - s.truth_g));
        }
    }
    auto stats = [](const std::vector<double>& v, double& sd, double& rms) {
        double m = 0, sq = 0;
        for (double x : v) {
            m += x;
            sq += x * x;
        }
        m /= static_cast<double>(v.size());
        sd = std::sqrt(std::max(0.0, sq / static_cast<double>(v.size()) - m * m));
        rms = std::sqrt(sq / static_cast<double>(v.size()));
    };
    SweepErrors e;
    for (size_t k = 0; k < 4; ++k) {
        stats(acc[k].pitch, e.pitch_std[k], e.pitch_rms[k]);
        stats(acc[k].roll, e.roll_std[k], e.roll_rms[k]);
        for (int a = 0; a < 3; ++a) {
            std::vector<double> v;
            for (const Vec3& d : acc[k].axis)
                v.push_back(d(a));
            double rms = 0;
            stats(v, e.axis_std[k](a), rms);
        }
    }
    return e;
}

TEST(Acceptance, AutoReachesTheNoiseFloorOfMagnitudeAndTilt)
{
    for (uint64_t seed : { 1u, 2u, 3u, 4u, 5u }) {
        const Scenario s = make_scenario(seed);
        CalibrationOptions options;
        options.seed = seed;
        auto data = prepare(s.calibration, options);
        ASSERT_TRUE(data.ok()) << data.error().message();
        auto result = fit(data.value(), options);
        ASSERT_TRUE(result.ok()) << result.error().message();
        EXPECT_TRUE(result->rotation_aligned);
        const MagnitudeStats floor = magnitude_stats(data->static_samples, s.truth);
        const double ratio = result->mag_std_after / floor.std;
        const SweepErrors fitted = sweep_errors(s.sweeps, result->coefficients);
        const SweepErrors truth = sweep_errors(s.sweeps, s.truth);
        const double pitch_ratio = fitted.pitch_rms[3] / truth.pitch_rms[3];
        const double roll_ratio = fitted.roll_rms[3] / truth.roll_rms[3];
        std::printf("seed %llu: %zu intervals, %zu poses; std|g| auto %.5f g, truth %.5f g, ratio %.4f; tilt "
                    "RMS error "
                    "pitch %.4f / %.4f deg (ratio %.3f), roll %.4f / %.4f deg (ratio %.3f)\n",
            static_cast<unsigned long long>(seed), result->intervals.size(), result->poses,
            result->mag_std_after, floor.std, ratio, fitted.pitch_rms[3], truth.pitch_rms[3], pitch_ratio,
            fitted.roll_rms[3], truth.roll_rms[3], roll_ratio);
        EXPECT_GE(result->intervals.size(), 18u);
        EXPECT_LE(ratio, 1.05);
        EXPECT_LE(pitch_ratio, 1.25);
        EXPECT_LE(roll_ratio, 1.25);
    }
}

TEST(Acceptance, PsoReachesTheOptimumFitnessForAtLeast99Of100Seeds)
{
    const Scenario s = make_scenario(7);
    CalibrationOptions options;
    options.method = Method::kPso;
    auto data = prepare(s.calibration, options);
    ASSERT_TRUE(data.ok()) << data.error().message();
    // The optimum of the paper's fitness over every static sample, by LM from the truth.
    const PolishResult optimum = polish_levenberg_marquardt(data->static_samples, Gauge::kSymmetric, s.truth);
    int good = 0;
    double worst = 0;
    for (uint64_t seed = 1; seed <= 100; ++seed) {
        options.seed = seed;
        auto result = fit(data.value(), options);
        ASSERT_TRUE(result.ok()) << result.error().message();
        const double r = result->fitness / optimum.fitness;
        worst = std::max(worst, r);
        if (r <= 1.01)
            ++good;
    }
    std::printf("pso: %d of 100 seeds within 1.01 x the optimum fitness %.6g g^2 (worst ratio %.6f)\n", good,
        optimum.fitness, worst);
    EXPECT_GE(good, 99);
}

TEST(Acceptance, ComparisonTableOnSimulatedData)
{
    const Scenario s = make_scenario(11);
    CalibrationOptions options;
    auto data = prepare(s.calibration, options);
    ASSERT_TRUE(data.ok()) << data.error().message();
    struct Row {
        std::string name;
        Coefficients c;
    };
    std::vector<Row> rows;
    Coefficients raw;
    raw.K = Mat3::Identity() / 256.0;
    rows.push_back({ "raw (256 LSB/g)", raw });
    for (Method m : { Method::kSixPosition, Method::kPso, Method::kPso12, Method::kAutomatic }) {
        options.method = m;
        auto r = fit(data.value(), options);
        ASSERT_TRUE(r.ok()) << r.error().message();
        rows.push_back({ std::string(method_name(m)), r->coefficients });
    }
    rows.push_back({ "true coefficients", s.truth });
    std::printf("| method | std abs(g) calib (g) | std abs(g) sweeps (g) | axis error std x/y/z (mg), sweep "
                "1 | sweep 2 "
                "| sweep 3 | pitch/roll error std (deg), sweep 1 | sweep 2 | sweep 3 |\n");
    for (const Row& row : rows) {
        const SweepErrors e = sweep_errors(s.sweeps, row.c);
        FitPoints sweep_points;
        for (const auto& smp : s.sweeps)
            if (smp.is_static)
                sweep_points.add(smp.counts, 1);
        std::printf("| %s | %.4f | %.4f |", row.name.c_str(),
            magnitude_stats(data->static_samples, row.c).std, magnitude_stats(sweep_points, row.c).std);
        for (size_t k = 0; k < 3; ++k)
            std::printf(" %.1f / %.1f / %.1f |", e.axis_std[k](0), e.axis_std[k](1), e.axis_std[k](2));
        for (size_t k = 0; k < 3; ++k)
            std::printf(" %.3f / %.3f |", e.pitch_std[k], e.roll_std[k]);
        std::printf("\n");
    }
    SUCCEED();
}

TEST(Acceptance, XsensRecordingReachesImuTkResidual)
{
    auto rec = load_recording(ACCELD_TEST_DATA_DIR "/xsens_acc.mat");
    ASSERT_TRUE(rec.ok()) << rec.error().message();
    ASSERT_EQ(rec->size(), 51175u);
    CalibrationOptions options;
    auto data = prepare(rec.value(), options);
    ASSERT_TRUE(data.ok()) << data.error().message();
    auto result = fit(data.value(), options);
    ASSERT_TRUE(result.ok()) << result.error().message();
    double sq = 0;
    for (const auto& iv : result->intervals)
        sq += iv.residual * iv.residual;
    const double interval_rms = std::sqrt(sq / static_cast<double>(result->intervals.size()));
    // imu_tk's published coefficients (its data README), in g: a = T K (raw - B) / 9.81744.
    Mat3 T;
    T << 1, -0.0033593, -0.00890639, 0, 1, -0.0213341, 0, 0, 1;
    Coefficients imu_tk;
    imu_tk.K = T * Vec3(0.00241278, 0.00242712, 0.00241168).asDiagonal() / 9.81744;
    imu_tk.b = Vec3(33124.2, 33275.2, 32364.4);
    const MagnitudeStats theirs = magnitude_stats(data->static_samples, imu_tk);
    std::printf(
        "xsens_acc.mat: %zu intervals, %zu static samples; RMS(|g| - 1) over the intervals' means %.6f g; "
        "over every static sample %.6f g (imu_tk's coefficients on the same samples %.6f g, the sensor noise "
        "sets this floor); std |g| before %.4f g after %.6f g\n",
        result->intervals.size(), result->static_samples, interval_rms, result->rms, theirs.rms_error,
        result->mag_std_before, result->mag_std_after);
    EXPECT_GE(result->intervals.size(), 30u);
    EXPECT_LE(interval_rms, 0.0008);
    EXPECT_LE(result->rms, theirs.rms_error);
}

TEST(Acceptance, ContinuousRotationIsRefusedWithAReason)
{
    auto rec = load_recording(ACCELD_TEST_DATA_DIR "/acc_log.csv");
    ASSERT_TRUE(rec.ok()) << rec.error().message();
    EXPECT_EQ(rec->size(), 16000u);
    auto result = calibrate(rec.value(), CalibrationOptions {});
    ASSERT_FALSE(result.ok());
    EXPECT_EQ(result.error().code(), kRefused);
    EXPECT_NE(result.error().message().find("no still interval"), std::string::npos)
        << result.error().message();
    EXPECT_NE(result.error().message().find("hold the device still"), std::string::npos);
    std::printf("acc_log.csv: %s\n", result.error().message().c_str());
}

} // namespace
} // namespace acceld::calib
