// SPDX-License-Identifier: MIT
// Tests of the simulator's physics: motions, the paper's error model, recording, scenarios.
#include <cmath>

#include <gtest/gtest.h>

#include "sim/physics.h"

namespace acceld::sim {
namespace {

constexpr int64_t kNs = 1'000'000'000;

int64_t ns(double s)
{
    return static_cast<int64_t>(std::llround(s * 1e9));
}

TEST(PoseAttitude, MatchesThePitchRollConvention)
{
    for (double pitch = -75; pitch <= 75; pitch += 15) {
        for (double roll = -165; roll <= 180; roll += 15) {
            const Eigen::Vector3d f = pose_attitude(pitch, roll);
            EXPECT_NEAR(f.norm(), 1.0, 1e-12);
            EXPECT_NEAR(pitch_deg_of(f), pitch, 1e-9);
            EXPECT_NEAR(roll_deg_of(f), roll, 1e-9);
        }
    }
    EXPECT_TRUE(pose_attitude(0, 0).isApprox(Eigen::Vector3d::UnitZ()));
    // Nose down by 90 degrees: the force is along -x.
    EXPECT_TRUE(pose_attitude(90, 0).isApprox(-Eigen::Vector3d::UnitX(), 1e-12));
}

TEST(CalibrationPoses, FacesInThePapersOrderThenEdgesThenCorners)
{
    const auto poses = calibration_poses(26);
    ASSERT_EQ(poses.size(), 26u);
    EXPECT_EQ(poses[0], Eigen::Vector3d(0, -1, 0));
    EXPECT_EQ(poses[1], Eigen::Vector3d(0, 0, -1));
    EXPECT_EQ(poses[2], Eigen::Vector3d(1, 0, 0));
    EXPECT_EQ(poses[3], Eigen::Vector3d(0, 1, 0));
    EXPECT_EQ(poses[4], Eigen::Vector3d(-1, 0, 0));
    EXPECT_EQ(poses[5], Eigen::Vector3d(0, 0, 1));
    for (size_t i = 0; i < poses.size(); ++i) {
        EXPECT_NEAR(poses[i].norm(), 1.0, 1e-12);
        const int nonzero = (poses[i].array().abs() > 1e-9).count();
        EXPECT_EQ(nonzero, i < 6 ? 1 : (i < 18 ? 2 : 3)) << "pose " << i;
        for (size_t j = 0; j < i; ++j)
            EXPECT_FALSE(poses[i].isApprox(poses[j])) << i << " repeats " << j;
    }
    EXPECT_EQ(calibration_poses(6).size(), 6u);
    EXPECT_EQ(calibration_poses(40).size(), 26u);
}

TEST(StillMotion, UnitForceAndStatic)
{
    const StillMotion still(Eigen::Vector3d(0, 3, 0));
    EXPECT_TRUE(still.specific_force_g(0).isApprox(Eigen::Vector3d::UnitY()));
    EXPECT_TRUE(still.is_static(123 * kNs));
}

TEST(PoseSequence, HoldsThenMovesSmoothly)
{
    const PoseSequence seq(
        { Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX() }, { 2.0, 1.0, false, 0.0, 1 });
    EXPECT_TRUE(seq.is_static(ns(1.0)));
    EXPECT_EQ(seq.pose_index_at(ns(1.0)), 0u);
    EXPECT_TRUE(seq.specific_force_g(ns(1.9)).isApprox(Eigen::Vector3d::UnitZ()));
    EXPECT_FALSE(seq.is_static(ns(2.5)));
    // Half way through the smooth step is half way through the rotation: 45 degrees.
    const Eigen::Vector3d mid = seq.specific_force_g(ns(2.5));
    EXPECT_NEAR(mid.norm(), 1.0, 1e-12);
    EXPECT_NEAR(mid.x(), std::sqrt(0.5), 1e-9);
    EXPECT_NEAR(mid.z(), std::sqrt(0.5), 1e-9);
    // Smooth start: a small fraction of the angle after 10 % of the move.
    const double early = std::acos(seq.specific_force_g(ns(2.1)).z());
    EXPECT_LT(early, 0.05 * M_PI / 2);
    // Not looping: the last pose is held for ever.
    EXPECT_TRUE(seq.is_static(ns(100.0)));
    EXPECT_TRUE(seq.specific_force_g(ns(100.0)).isApprox(Eigen::Vector3d::UnitX()));
    EXPECT_DOUBLE_EQ(seq.period_s(), 5.0);
}

TEST(PoseSequence, LoopsAndTremblesOnlyWhileMoving)
{
    const PoseSequence seq(calibration_poses(6), { 3.0, 1.5, true, 0.02, 7 });
    EXPECT_DOUBLE_EQ(seq.period_s(), 6 * 4.5);
    EXPECT_EQ(seq.pose_index_at(ns(1.0)), 0u);
    EXPECT_EQ(seq.pose_index_at(ns(27.0 + 1.0)), 0u);
    EXPECT_EQ(seq.pose_index_at(ns(4.5 * 5 + 1.0)), 5u);
    // Still poses have |f| = 1 exactly; the tremor makes |f| differ from 1 during moves.
    double max_dev = 0.0;
    for (double t = 0.0; t < 27.0; t += 0.01) {
        const double dev = std::abs(seq.specific_force_g(ns(t)).norm() - 1.0);
        if (seq.is_static(ns(t)))
            EXPECT_NEAR(dev, 0.0, 1e-12) << t;
        else
            max_dev = std::max(max_dev, dev);
    }
    EXPECT_GT(max_dev, 0.002);
    EXPECT_LT(max_dev, 0.03);
}

TEST(TiltSweep, ThePapersThreeSweeps)
{
    const TiltSweep sweep(2.0, 1.0, false);
    const auto& poses = sweep.poses();
    ASSERT_EQ(poses.size(), 24u + 11u + 11u);
    EXPECT_EQ(poses.front().roll_deg, -180.0);
    EXPECT_EQ(poses[23].roll_deg, 165.0);
    EXPECT_EQ(poses[24].pitch_deg, -75.0);
    EXPECT_EQ(poses[34].pitch_deg, 75.0);
    EXPECT_EQ(poses[35].roll_deg, -90.0);
    for (size_t i = 0; i < poses.size(); ++i) {
        const int64_t t = ns(static_cast<double>(i) * 3.0 + 1.0); // middle of the hold
        ASSERT_TRUE(sweep.is_static(t));
        const auto held = sweep.pose_at(t);
        ASSERT_TRUE(held.has_value());
        EXPECT_EQ(held->pitch_deg, poses[i].pitch_deg);
        const Eigen::Vector3d f = sweep.specific_force_g(t);
        EXPECT_NEAR(pitch_deg_of(f), poses[i].pitch_deg, 1e-9) << i;
        if (i < 24 && poses[i].roll_deg == -180.0)
            EXPECT_NEAR(std::abs(roll_deg_of(f)), 180.0, 1e-9);
        else
            EXPECT_NEAR(roll_deg_of(f), poses[i].roll_deg, 1e-9) << i;
    }
    EXPECT_FALSE(sweep.is_static(ns(2.5)));
    EXPECT_FALSE(sweep.pose_at(ns(2.5)).has_value());
}

TEST(Tumble, RotatesAtTheGivenRateWithUnitForce)
{
    const Tumble tumble(Eigen::Vector3d(90.0, 0.0, 0.0), Eigen::Vector3d::UnitZ());
    EXPECT_FALSE(tumble.is_static(0));
    for (double t = 0; t < 10; t += 0.37)
        EXPECT_NEAR(tumble.specific_force_g(ns(t)).norm(), 1.0, 1e-12);
    // A quarter turn about x after one second.
    const Eigen::Vector3d f = tumble.specific_force_g(kNs);
    EXPECT_NEAR(std::abs(f.y()), 1.0, 1e-9);
    EXPECT_NEAR(f.z(), 0.0, 1e-9);
}

TEST(SlowTilt, RampsAtItsRateHoldsAndComesBack)
{
    const SlowTilt tilt(SlowTilt::Options { 10.0, 2.0, 5.0, 5.0, false, true });
    EXPECT_DOUBLE_EQ(tilt.period_s(), 20.0);
    EXPECT_DOUBLE_EQ(tilt.angle_deg(ns(2.0)), 0.0);
    EXPECT_TRUE(tilt.is_static(ns(2.0)));
    EXPECT_NEAR(tilt.angle_deg(ns(7.0)), 4.0, 1e-9);
    EXPECT_FALSE(tilt.is_static(ns(7.0)));
    EXPECT_NEAR(tilt.angle_deg(ns(12.0)), 10.0, 1e-9);
    EXPECT_TRUE(tilt.is_static(ns(12.0)));
    EXPECT_NEAR(tilt.angle_deg(ns(17.5)), 5.0, 1e-9);
    EXPECT_NEAR(tilt.angle_deg(ns(27.0)), 4.0, 1e-9) << "loops";
    EXPECT_DOUBLE_EQ(tilt.up_crossing_s(4.0), 7.0);
    EXPECT_DOUBLE_EQ(tilt.down_crossing_s(4.0), 18.0);
    // The pitch of the specific force is the truth's; roll stays 0, and |f| = 1.
    const Eigen::Vector3d f = tilt.specific_force_g(ns(7.0));
    EXPECT_NEAR(pitch_deg_of(f), 4.0, 1e-9);
    EXPECT_NEAR(roll_deg_of(f), 0.0, 1e-9);
    EXPECT_NEAR(f.norm(), 1.0, 1e-12);
    const SlowTilt roll(SlowTilt::Options { -6.0, 1.0, 0.0, 1.0, true, false });
    EXPECT_NEAR(roll_deg_of(roll.specific_force_g(ns(3.0))), -3.0, 1e-9);
    EXPECT_NEAR(roll.angle_deg(ns(100.0)), -6.0, 1e-9) << "holds the peak without loop";
}

TEST(Replay, SampleAndHoldFromTheFirstTimestamp)
{
    const Replay replay({ { 10.0, { 1, 2, 3 } }, { 10.5, { 4, 5, 6 } }, { 11.0, { 7, 8, 9 } } });
    EXPECT_EQ(replay.size(), 3u);
    EXPECT_DOUBLE_EQ(replay.duration_s(), 1.0);
    EXPECT_EQ(*replay.raw_counts(0), Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(*replay.raw_counts(ns(0.49)), Eigen::Vector3d(1, 2, 3));
    EXPECT_EQ(*replay.raw_counts(ns(0.5)), Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(*replay.raw_counts(ns(0.99)), Eigen::Vector3d(4, 5, 6));
    EXPECT_EQ(*replay.raw_counts(ns(1.0)), Eigen::Vector3d(7, 8, 9));
    EXPECT_EQ(*replay.raw_counts(ns(50.0)), Eigen::Vector3d(7, 8, 9));
    EXPECT_EQ(*replay.raw_counts(-kNs), Eigen::Vector3d(1, 2, 3));
    EXPECT_FALSE(replay.is_static(0));
    EXPECT_TRUE(replay.specific_force_g(0).isApprox(Eigen::Vector3d(1, 2, 3) / 256.0));
}

TEST(ErrorModel, MatrixIsArrangedAsEquationOne)
{
    ErrorModel m;
    m.scale = { 250, 260, 270 };
    m.installation = { 0.01, 0.02, 0.03, 0.04, 0.05, 0.06 };
    const Eigen::Matrix3d M = m.M();
    EXPECT_DOUBLE_EQ(M(0, 0), 250);
    EXPECT_DOUBLE_EQ(M(0, 1), -0.04 * 260);
    EXPECT_DOUBLE_EQ(M(0, 2), -0.05 * 270);
    EXPECT_DOUBLE_EQ(M(1, 0), 0.01 * 250);
    EXPECT_DOUBLE_EQ(M(1, 1), 260);
    EXPECT_DOUBLE_EQ(M(1, 2), -0.06 * 270);
    EXPECT_DOUBLE_EQ(M(2, 0), -0.02 * 250);
    EXPECT_DOUBLE_EQ(M(2, 1), 0.03 * 260);
    EXPECT_DOUBLE_EQ(M(2, 2), 270);
}

TEST(ErrorModel, PaperLikeIsSeededAndWithinThePapersMagnitudes)
{
    const ErrorModel a = ErrorModel::paper_like(42);
    const ErrorModel b = ErrorModel::paper_like(42);
    const ErrorModel c = ErrorModel::paper_like(43);
    EXPECT_EQ(a.M(), b.M());
    EXPECT_EQ(a.bias, b.bias);
    EXPECT_NE(a.M(), c.M());
    for (uint64_t seed = 0; seed < 50; ++seed) {
        const ErrorModel m = ErrorModel::paper_like(seed);
        for (int i = 0; i < 3; ++i) {
            EXPECT_GE(m.scale[i], 256 * 0.95);
            EXPECT_LE(m.scale[i], 256 * 1.05);
            EXPECT_LE(std::abs(m.bias[i]), 40.0);
        }
        for (double a_i : m.installation)
            EXPECT_LE(std::abs(a_i), 0.05);
        EXPECT_EQ(m.noise_rms_100hz, ErrorModel::datasheet_noise_lsb());
    }
}

TEST(ErrorModel, TrueCalibrationRecoversTheTruth)
{
    const ErrorModel m = ErrorModel::paper_like(3);
    for (const auto& g : calibration_poses(26)) {
        const Eigen::Vector3d h = m.apply(g);
        EXPECT_TRUE((m.true_K() * (h - m.true_b())).isApprox(g, 1e-12));
    }
}

TEST(ErrorModel, NoiseScalesWithTheSquareRootOfTheRate)
{
    const ErrorModel m = ErrorModel::ideal().with_noise();
    EXPECT_TRUE(m.noise_rms(100).isApprox(Eigen::Vector3d(0.75, 0.75, 1.1)));
    EXPECT_TRUE(m.noise_rms(400).isApprox(Eigen::Vector3d(1.5, 1.5, 2.2)));
    EXPECT_EQ(ErrorModel::ideal().noise_rms(100), Eigen::Vector3d::Zero());
    EXPECT_TRUE(ErrorModel::ideal(4096).with_noise().noise_rms(100).isApprox(Eigen::Vector3d(12, 12, 17.6)));
}

TEST(Quantize, RoundsAndClipsToTheFullResolutionRange)
{
    bool saturated = true;
    EXPECT_EQ(quantize_full_res({ 1.4, -1.6, 300.5 }, 16, &saturated), Eigen::Vector3d(1, -2, 301));
    EXPECT_FALSE(saturated);
    EXPECT_EQ(quantize_full_res({ 5000, -5000, 0 }, 16, &saturated), Eigen::Vector3d(4095, -4096, 0));
    EXPECT_TRUE(saturated);
    EXPECT_EQ(quantize_full_res({ 600, -600, 0 }, 2, &saturated), Eigen::Vector3d(511, -512, 0));
    EXPECT_EQ(quantize_full_res({ 1100, -1100, 0 }, 4), Eigen::Vector3d(1023, -1024, 0));
    EXPECT_EQ(quantize_full_res({ 2100, -2100, 0 }, 8), Eigen::Vector3d(2047, -2048, 0));
}

TEST(Record, IdealSensorAtRestReadsOneG)
{
    const auto samples = record(StillMotion(pose_attitude(30, -40)), ErrorModel::ideal(), 100.0, 2.0, 1);
    ASSERT_EQ(samples.size(), 200u);
    for (size_t k = 0; k < samples.size(); ++k) {
        EXPECT_DOUBLE_EQ(samples[k].t_s, static_cast<double>(k) / 100.0);
        EXPECT_NEAR(samples[k].truth_g.norm(), 1.0, 1e-12);
        // Quantisation only: within half an LSB of 256 * f on every axis.
        EXPECT_LE((samples[k].counts - 256.0 * samples[k].truth_g).cwiseAbs().maxCoeff(), 0.5);
        EXPECT_NEAR(samples[k].counts.norm() / 256.0, 1.0, 0.005);
        EXPECT_TRUE(samples[k].is_static);
        for (int i = 0; i < 3; ++i)
            EXPECT_EQ(samples[k].counts[i], std::round(samples[k].counts[i]));
    }
}

TEST(Record, NoiseMatchesTheDatasheetPerAxis)
{
    // 20000 samples per axis: the rms estimate's relative standard error is about 0.5 %.
    const ErrorModel m = ErrorModel::ideal().with_noise();
    const auto samples = record(StillMotion(pose_attitude(20, 30)), m, 100.0, 200.0, 11);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& s : samples)
        mean += s.counts;
    mean /= static_cast<double>(samples.size());
    Eigen::Vector3d var = Eigen::Vector3d::Zero();
    for (const auto& s : samples)
        var += (s.counts - mean).cwiseAbs2();
    const Eigen::Vector3d rms = (var / static_cast<double>(samples.size() - 1)).cwiseSqrt();
    // Quantisation adds 1/12 LSB^2 of variance.
    EXPECT_NEAR(rms.x(), std::sqrt(0.75 * 0.75 + 1.0 / 12), 0.04);
    EXPECT_NEAR(rms.y(), std::sqrt(0.75 * 0.75 + 1.0 / 12), 0.04);
    EXPECT_NEAR(rms.z(), std::sqrt(1.1 * 1.1 + 1.0 / 12), 0.05);
    EXPECT_TRUE(mean.isApprox(256.0 * pose_attitude(20, 30), 0.002));
}

TEST(Record, IsDeterministicForASeed)
{
    const ErrorModel m = ErrorModel::paper_like(5);
    const Tumble motion;
    const auto a = record(motion, m, 50.0, 3.0, 9);
    const auto b = record(motion, m, 50.0, 3.0, 9);
    const auto c = record(motion, m, 50.0, 3.0, 10);
    ASSERT_EQ(a.size(), b.size());
    bool differs = false;
    for (size_t k = 0; k < a.size(); ++k) {
        EXPECT_EQ(a[k].counts, b[k].counts);
        differs = differs || a[k].counts != c[k].counts;
    }
    EXPECT_TRUE(differs);
}

TEST(Record, TrueCalibrationOfNoisyStaticDataReachesTheNoiseFloor)
{
    const ErrorModel m = ErrorModel::paper_like(21);
    const PoseSequence poses(calibration_poses(26), { 2.0, 1.0, false, 0.0, 1 });
    const auto samples = record(poses, m, 100.0, poses.period_s(), 4);
    double sum_sq = 0.0;
    int n = 0;
    for (const auto& s : samples) {
        if (!s.is_static)
            continue;
        const Eigen::Vector3d g = m.true_K() * (s.counts - m.true_b());
        sum_sq += (g - s.truth_g).squaredNorm();
        ++n;
    }
    ASSERT_GT(n, 4000);
    // The datasheet noise, about 1.6 LSB rms over three axes, is about 0.0065 g.
    EXPECT_LT(std::sqrt(sum_sq / n), 0.008);
}

TEST(Record, ClipsAtTheChosenRange)
{
    const auto samples = record(StillMotion(), ErrorModel::ideal(1024), 100.0, 0.1, 1, 2);
    ASSERT_FALSE(samples.empty());
    EXPECT_EQ(samples[0].counts.z(), 511);
    EXPECT_TRUE(samples[0].saturated);
}

TEST(Record, ReplayBypassesTheErrorModel)
{
    const Replay replay({ { 0.0, { 10, 20, 30 } }, { 0.05, { -5, 6, 250 } } });
    const auto samples = record(replay, ErrorModel::paper_like(1), 100.0, 0.1, 1);
    ASSERT_EQ(samples.size(), 10u);
    EXPECT_EQ(samples[0].counts, Eigen::Vector3d(10, 20, 30));
    EXPECT_EQ(samples[4].counts, Eigen::Vector3d(10, 20, 30));
    EXPECT_EQ(samples[5].counts, Eigen::Vector3d(-5, 6, 250));
    EXPECT_EQ(samples[9].counts, Eigen::Vector3d(-5, 6, 250));
}

TEST(Scenario, KnownNamesBuildAndUnknownListsTheValidOnes)
{
    for (const auto& name : scenario_names()) {
        const auto s = make_scenario(name, 1);
        ASSERT_TRUE(s.ok()) << name;
        ASSERT_NE(s->motion, nullptr);
        EXPECT_EQ(s->name, name);
        EXPECT_FALSE(s->description.empty());
        EXPECT_NEAR(s->motion->specific_force_g(0).norm(), 1.0, 1e-9);
    }
    EXPECT_TRUE(make_scenario("level", 1)->motion->is_static(5 * kNs));
    const auto poses = make_scenario("poses", 1);
    EXPECT_TRUE(poses->motion->specific_force_g(kNs).isApprox(Eigen::Vector3d(0, -1, 0)));
    const auto bad = make_scenario("wobble", 1);
    ASSERT_FALSE(bad.ok());
    EXPECT_EQ(bad.error().code(), EINVAL);
    EXPECT_NE(bad.error().message().find("wobble"), std::string::npos);
    for (const auto& name : scenario_names())
        EXPECT_NE(bad.error().message().find(name), std::string::npos) << name;
}

TEST(Record, AnOffsetDriftMovesTheCountsFromItsStart)
{
    const ErrorModel model = ErrorModel::ideal(256.0);
    OffsetDrift drift;
    drift.offset_g = Eigen::Vector3d(0, 0, 0.1); // 25.6 counts
    drift.start_s = 1.0;
    drift.ramp_s = 1.0;
    const auto samples = record(StillMotion(), model, 100.0, 3.0, 1, 2, drift);
    ASSERT_EQ(samples.size(), 300u);
    EXPECT_EQ(samples[50].counts.z(), 256); // before the start
    EXPECT_EQ(samples[150].counts.z(), 269); // half way: 256 + 12.8
    EXPECT_EQ(samples[250].counts.z(), 282); // all of it: 256 + 25.6
    EXPECT_EQ(samples[250].counts.x(), 0);
    EXPECT_DOUBLE_EQ(drift.progress(0.5), 0.0);
    EXPECT_DOUBLE_EQ(drift.progress(10.0), 1.0);
}

} // namespace
} // namespace acceld::sim
