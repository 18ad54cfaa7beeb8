// SPDX-License-Identifier: MIT
// Calibration health on the simulator's physics: a stable sensor through an hour of use never drifts,
// a 20 mg offset drift along gravity is found within two minutes of still time. Sample times are the
// recording's (the monitor has no clock of its own), so an hour runs in about a second.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "calib/calibration_health.h"
#include "sim/physics.h"

namespace acceld::calib {
namespace {

struct Fed {
    std::vector<HealthChange> changes;
    std::optional<double> first_drifted_s;
};

// Calibrates each recorded sample with the model's true coefficients and feeds it at t0 + t.
Fed feed(CalibrationHealth& health, const std::vector<sim::RecordedSample>& samples,
    const sim::ErrorModel& model, double t0 = 0)
{
    Fed out;
    const Mat3 K = model.true_K();
    const Vec3 b = model.true_b();
    for (const auto& s : samples) {
        if (auto c = health.add(t0 + s.t_s, K * (s.counts - b))) {
            if (c->to == HealthVerdict::kDrifted && !out.first_drifted_s)
                out.first_drifted_s = t0 + s.t_s;
            out.changes.push_back(*c);
        }
    }
    return out;
}

// The RMS of |g| - 1 a fit of still samples at this rate leaves: the per-sample noise.
double fit_residual(const sim::ErrorModel& model, double rate_hz)
{
    const auto samples = sim::record(sim::StillMotion(), model, rate_hz, 20.0, 99);
    double ss = 0;
    for (const auto& s : samples) {
        const double r = (model.true_K() * (s.counts - model.true_b())).norm() - 1.0;
        ss += r * r;
    }
    return std::sqrt(ss / static_cast<double>(samples.size()));
}

TEST(CalibrationHealth, TheTestsQuantileIsTheNormals)
{
    EXPECT_NEAR(two_sided_z(0.05), 1.95996, 1e-4);
    EXPECT_NEAR(two_sided_z(1e-4), 3.89059, 1e-4);
}

TEST(CalibrationHealth, AStableSensorNeverDriftsThroughAnHourOfUse)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(7);
    // Every calibration pose in turn, 40 s each, moved between them by a trembling hand.
    const sim::PoseSequence motion(sim::calibration_poses(26), { 40.0, 2.0, true, 0.02, 3 });
    const auto samples = sim::record(motion, model, 100.0, 3600.0, 5);
    CalibrationHealth health;
    health.start(fit_residual(model, 100.0), 0.0);
    EXPECT_EQ(health.report().verdict, HealthVerdict::kUnknown);
    const Fed fed = feed(health, samples, model);
    EXPECT_FALSE(fed.first_drifted_s) << "drifted at t = " << *fed.first_drifted_s;
    const HealthReport r = health.report();
    EXPECT_EQ(r.verdict, HealthVerdict::kOk);
    ASSERT_EQ(fed.changes.size(), 1u); // unknown -> ok, once
    EXPECT_EQ(fed.changes[0].from, HealthVerdict::kUnknown);
    EXPECT_GT(r.still_s, 3000.0);
    EXPECT_LT(r.still_s, 3600.0);
    EXPECT_GE(r.orientations, 20);
    EXPECT_GE(r.decisions, 80u); // one a window of 30 s of still time
    ASSERT_TRUE(r.residual_g);
    EXPECT_LT(std::abs(*r.residual_g), r.expected_g);
}

TEST(CalibrationHealth, ADriftOf20mgAlongGravityIsFoundWithinTwoMinutesOfStillTime)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(11);
    sim::OffsetDrift drift;
    drift.offset_g = Vec3(0, 0, 0.02);
    drift.start_s = 600.0;
    const auto samples = sim::record(sim::StillMotion(), model, 100.0, 900.0, 8, 16, drift);
    CalibrationHealth health;
    health.start(fit_residual(model, 100.0), 0.0);
    const Fed fed = feed(health, samples, model);
    ASSERT_TRUE(fed.first_drifted_s);
    EXPECT_GT(*fed.first_drifted_s, 600.0);
    EXPECT_LE(*fed.first_drifted_s, 600.0 + 120.0);
    const HealthReport r = health.report();
    EXPECT_EQ(r.verdict, HealthVerdict::kDrifted);
    ASSERT_TRUE(r.residual_g);
    EXPECT_NEAR(*r.residual_g, 0.02, 0.002);
    EXPECT_DOUBLE_EQ(r.since_s, fed.changes.back().report.since_s);
    EXPECT_LE(r.since_s, 720.0);
    // Logged once: unknown -> ok, then ok -> drifted.
    ASSERT_EQ(fed.changes.size(), 2u);
    EXPECT_EQ(fed.changes[1].from, HealthVerdict::kOk);

    // The offset comes back (the part cooled down): ok again.
    const auto after = sim::record(sim::StillMotion(), model, 100.0, 120.0, 9);
    const Fed back = feed(health, after, model, 901.0);
    ASSERT_EQ(back.changes.size(), 1u);
    EXPECT_EQ(back.changes[0].to, HealthVerdict::kOk);
}

TEST(CalibrationHealth, ADriftAcrossGravityLeavesTheMagnitudeAndIsNotSeen)
{
    // Flat on the table, an x offset turns g without lengthening it: |g| moves by 0.2 mg only.
    const sim::ErrorModel model = sim::ErrorModel::paper_like(11);
    sim::OffsetDrift drift;
    drift.offset_g = Vec3(0.02, 0, 0);
    const auto samples = sim::record(sim::StillMotion(), model, 100.0, 300.0, 8, 16, drift);
    CalibrationHealth health;
    health.start(fit_residual(model, 100.0), 0.0);
    const Fed fed = feed(health, samples, model);
    EXPECT_FALSE(fed.first_drifted_s);
    EXPECT_EQ(health.report().verdict, HealthVerdict::kOk);
    EXPECT_EQ(health.report().orientations, 1);
}

TEST(CalibrationHealth, AMovingDeviceGivesNoVerdict)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(2);
    const auto samples = sim::record(sim::Tumble(), model, 100.0, 600.0, 4);
    CalibrationHealth health;
    health.start(0.004, 0.0);
    const Fed fed = feed(health, samples, model);
    EXPECT_TRUE(fed.changes.empty());
    EXPECT_EQ(health.report().verdict, HealthVerdict::kUnknown);
    EXPECT_EQ(health.report().still_s, 0.0);
    EXPECT_FALSE(health.report().residual_g);
}

TEST(CalibrationHealth, WithoutACalibrationSamplesAreIgnored)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(2);
    const auto samples = sim::record(sim::StillMotion(), model, 100.0, 120.0, 4);
    CalibrationHealth health;
    EXPECT_TRUE(feed(health, samples, model).changes.empty());
    EXPECT_EQ(health.report().still_s, 0.0);
    health.start(0.004, 0.0);
    feed(health, samples, model);
    EXPECT_EQ(health.report().verdict, HealthVerdict::kOk);
    health.stop();
    EXPECT_EQ(health.report().verdict, HealthVerdict::kUnknown);
    EXPECT_FALSE(health.running());
}

// Saturated samples say nothing about the calibration: a 10 s chunk mostly of them makes the verdict
// unknown (once, as a change), empties the window, and the verdict after comes from windows after it.
TEST(CalibrationHealth, ASaturatedChunkMakesTheVerdictUnknownAndTheNextVerdictComesAfterIt)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(3);
    const auto samples = sim::record(sim::StillMotion(), model, 100.0, 60.0, 6);
    CalibrationHealth health;
    health.start(0.004, 0.0);
    feed(health, samples, model);
    ASSERT_EQ(health.report().verdict, HealthVerdict::kOk);

    // 20 s of saturated samples: their values are whatever the clip left, and are not looked at.
    std::vector<HealthChange> changes;
    for (int i = 1; i <= 2000; ++i)
        if (auto c = health.add(60.0 + i / 100.0, Vec3(0, 0, 1.99), true))
            changes.push_back(*c);
    ASSERT_EQ(changes.size(), 1u);
    EXPECT_EQ(changes[0].from, HealthVerdict::kOk);
    EXPECT_EQ(changes[0].to, HealthVerdict::kUnknown);
    EXPECT_TRUE(changes[0].report.saturated);
    EXPECT_EQ(health.report().verdict, HealthVerdict::kUnknown);
    // No still time and no decision while saturated.
    EXPECT_EQ(health.report().still_s, changes[0].report.still_s);
    EXPECT_EQ(health.report().decisions, changes[0].report.decisions);

    // Reading again: a verdict only after a whole window of still time after the saturation.
    const Fed after = feed(health, samples, model, 80.02);
    ASSERT_FALSE(after.changes.empty());
    EXPECT_EQ(after.changes.front().from, HealthVerdict::kUnknown);
    EXPECT_EQ(after.changes.front().to, HealthVerdict::kOk);
    EXPECT_FALSE(after.changes.front().report.saturated);
    EXPECT_GE(after.changes.front().report.since_s, 80.02 + health.options().window_s);
}

// A knock saturates a few samples: under 5 % of a chunk, it leaves the verdict alone.
TEST(CalibrationHealth, AFewSaturatedSamplesLeaveTheVerdictAlone)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(3);
    const auto samples = sim::record(sim::StillMotion(), model, 100.0, 120.0, 6);
    CalibrationHealth health;
    health.start(0.004, 0.0);
    const Mat3 K = model.true_K();
    const Vec3 b = model.true_b();
    std::vector<HealthChange> changes;
    for (size_t i = 0; i < samples.size(); ++i) {
        const bool knock = i % 1000 < 20; // 2 %
        if (auto c = health.add(samples[i].t_s, K * (samples[i].counts - b), knock))
            changes.push_back(*c);
    }
    ASSERT_EQ(changes.size(), 1u);
    EXPECT_EQ(changes[0].to, HealthVerdict::kOk);
    EXPECT_FALSE(health.report().saturated);
}

} // namespace
} // namespace acceld::calib
