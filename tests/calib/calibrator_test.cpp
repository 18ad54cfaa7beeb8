// SPDX-License-Identifier: MIT
// The engine on synthetic recordings with a known truth: each method, each refusal, the result's fields.
#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/least_squares.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

double relative_k_error(const Mat3& K, const Mat3& truth)
{
    return (K - truth).cwiseAbs().maxCoeff() / truth.cwiseAbs().maxCoeff();
}

TEST(Calibrator, AutoRecoversTheTrueCoefficientsIncludingRotation)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(18), 0.75, 9);
    CalibrationOptions o;
    o.seed = 5;
    auto r = calibrate(rec, o);
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_EQ(r->method, Method::kAutomatic);
    EXPECT_TRUE(r->rotation_aligned);
    EXPECT_EQ(r->faces_found, 6);
    EXPECT_EQ(r->poses, 18u);
    EXPECT_EQ(r->intervals.size(), 18u);
    EXPECT_LT((r->coefficients.b - truth.b).norm(), 0.1);
    EXPECT_LT(relative_k_error(r->coefficients.K, truth.K()), 5e-4);
    EXPECT_NEAR(r->mag_mean_after, 1.0, 1e-4);
    EXPECT_LT(r->mag_std_after, 0.005);
    EXPECT_GT(r->mag_std_before, 0.02);
    EXPECT_NEAR(r->rms, std::sqrt(r->fitness), 1e-15);
    EXPECT_EQ(r->units, Units::kCounts);
    EXPECT_NEAR(r->raw_per_g, 256, 15);
    EXPECT_EQ(r->seed, 5u);
    ASSERT_EQ(r->standard_errors.size(), 9u);
    EXPECT_EQ(r->jacobian_rank, 9);
    for (double se : r->standard_errors) {
        EXPECT_TRUE(std::isfinite(se));
        EXPECT_GT(se, 0);
    }
    // b's standard error is a few hundredths of a count with 5,000 samples of 0.75-count noise.
    EXPECT_LT(r->standard_errors[0], 0.1);
    for (const auto& iv : r->intervals) {
        EXPECT_LT(std::abs(iv.residual), 1e-3);
        EXPECT_NEAR(iv.direction.norm(), 1.0, 1e-12);
    }
}

TEST(Calibrator, PsoMatchesTheTruthInMagnitudeAndIsDeterministic)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(18), 0.75, 10);
    CalibrationOptions o;
    o.method = Method::kPso;
    o.seed = 17;
    auto a = calibrate(rec, o);
    auto b = calibrate(rec, o);
    ASSERT_TRUE(a.ok()) << a.error().message();
    ASSERT_TRUE(b.ok());
    EXPECT_EQ(a->coefficients.K, b->coefficients.K);
    EXPECT_EQ(a->coefficients.b, b->coefficients.b);
    EXPECT_LT((a->coefficients.b - truth.b).norm(), 0.2);
    // Symmetric gauge: K^T K is determined, K itself differs from the truth by a rotation.
    const Mat3 gram = a->coefficients.K.transpose() * a->coefficients.K;
    const Mat3 true_gram = truth.K().transpose() * truth.K();
    EXPECT_LT(relative_k_error(gram, true_gram), 1e-3);
    EXPECT_LT((a->coefficients.K - a->coefficients.K.transpose()).norm(), 1e-15);
    EXPECT_GT(a->iterations, 0);
    EXPECT_TRUE(std::none_of(a->warnings.begin(), a->warnings.end(),
        [](const std::string& w) { return w.find("iteration limit") != std::string::npos; }));
}

TEST(Calibrator, Pso12FitsMagnitudeAndReportsRank9Of12)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(14), 0.75, 11);
    CalibrationOptions o;
    o.method = Method::kPso12;
    auto r = calibrate(rec, o);
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_EQ(r->parameters, 12);
    EXPECT_EQ(r->jacobian_rank, 9);
    EXPECT_LT(r->mag_std_after, 0.005);
    EXPECT_TRUE(std::any_of(r->warnings.begin(), r->warnings.end(),
        [](const std::string& w) { return w.find("rank 9 of 12") != std::string::npos; }));
}

TEST(Calibrator, WorksInGAndInMetresPerSecondSquared)
{
    for (double unit : { 1.0, 9.80665 }) {
        testing::Truth t = testing::example_truth(unit);
        const auto rec = testing::synthetic_recording(t, testing::box_poses(18), 0.003 * unit, 12);
        auto r = calibrate(rec, {});
        ASSERT_TRUE(r.ok()) << r.error().message();
        EXPECT_EQ(r->units, unit == 1.0 ? Units::kG : Units::kMetresPerS2);
        EXPECT_LT(relative_k_error(r->coefficients.K, t.K()), 1e-3);
        EXPECT_NEAR(r->mag_mean_after, 1.0, 1e-4);
    }
}

TEST(Calibrator, UnsignedCountsWithAnOffsetOf32768)
{
    testing::Truth t = testing::example_truth(4096);
    t.b += Vec3::Constant(32768);
    const auto rec = testing::synthetic_recording(t, testing::box_poses(18), 4.0, 13);
    auto r = calibrate(rec, {});
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_LT((r->coefficients.b - t.b).norm(), 1.0);
    EXPECT_NEAR(r->raw_per_g, 4096, 250);
}

TEST(Calibrator, AutoWithALevelPoseAndNoFacesAlignsThatPose)
{
    const auto truth = testing::example_truth();
    std::vector<Vec3> poses;
    poses.push_back(Vec3(0, 0, 1)); // level, +z up
    for (const Vec3& p : testing::box_poses(26))
        if (std::abs(p.x()) + std::abs(p.y()) + std::abs(p.z()) > 1.2) // edges and corners only
            poses.push_back(p);
    const auto rec = testing::synthetic_recording(truth, poses, 0.75, 14);
    CalibrationOptions o;
    o.level_interval = 0;
    o.face_tolerance_deg = 5;
    auto r = calibrate(rec, o);
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_TRUE(r->rotation_aligned);
    EXPECT_LT((r->intervals[0].direction - Vec3(0, 0, 1)).norm(), 1e-9);
}

TEST(Calibrator, RefusesTooFewDistinctPoses)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(5), 0.75, 15);
    auto r = calibrate(rec, {});
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code(), kRefused);
    EXPECT_NE(r.error().message().find("only 5 distinct still orientations (auto needs at least 6"),
        std::string::npos)
        << r.error().message();
    EXPECT_NE(r.error().message().find("at least 12 different orientations, including the six faces"),
        std::string::npos);
    // The 9-parameter swarm needs nine; it says that auto fits from six.
    CalibrationOptions pso;
    pso.method = Method::kPso;
    auto p = calibrate(testing::synthetic_recording(truth, testing::box_poses(8), 0.75, 15), pso);
    ASSERT_FALSE(p.ok());
    EXPECT_NE(p.error().message().find(
                  "only 8 distinct still orientations (pso needs at least 9; auto fits from six"),
        std::string::npos)
        << p.error().message();
}

// The one rule behind fit()'s refusal and a guided session's check before it starts.
TEST(Calibrator, MinimumPosesIsTheRuleTheFitRefusesBy)
{
    EXPECT_EQ(minimum_poses(Method::kPso), 9u);
    EXPECT_EQ(minimum_poses(Method::kPso12), 9u);
    EXPECT_EQ(minimum_poses(Method::kAutomatic), 6u);
    EXPECT_EQ(minimum_poses(Method::kSixPosition), 6u);
    const auto truth = testing::example_truth();
    for (Method m : { Method::kPso, Method::kPso12, Method::kAutomatic }) {
        CalibrationOptions o;
        o.method = m;
        const size_t n = minimum_poses(m, o);
        EXPECT_FALSE(
            calibrate(testing::synthetic_recording(truth, testing::box_poses(n - 1), 0.75, 15), o).ok())
            << method_name(m);
        // A lower minimum in the options is the rule's too.
        o.min_poses = 7;
        o.min_poses_auto = 5;
        EXPECT_EQ(minimum_poses(m, o), m == Method::kAutomatic ? 5u : 7u);
    }
}

TEST(Calibrator, AutoFromSixToEightPosesFitsWhatTheyDetermineAndSaysWhatIsHeld)
{
    const auto truth = testing::example_truth();
    for (size_t n : { 6u, 7u, 8u }) {
        const auto rec = testing::synthetic_recording(truth, testing::box_poses(n), 0.75, 15);
        auto r = calibrate(rec, {});
        ASSERT_TRUE(r.ok()) << r.error().message();
        size_t fitted = 0, held = 0;
        for (ParameterState s : r->parameter_states) {
            fitted += s == ParameterState::kFitted ? 1 : 0;
            held += s == ParameterState::kHeld ? 1 : 0;
        }
        EXPECT_EQ(fitted + held, 9u);
        EXPECT_LE(fitted, n); // never more parameters than poses
        EXPECT_GE(fitted, 6u); // bias and scale always
        EXPECT_NE(r->held_reason.find("held at six-position's values"), std::string::npos) << r->held_reason;
        EXPECT_NE(std::find(r->warnings.begin(), r->warnings.end(), r->held_reason), r->warnings.end());
        EXPECT_TRUE(r->rotation_aligned);
        for (size_t i = 0; i < 9; ++i)
            if (r->parameter_states[i] == ParameterState::kHeld)
                EXPECT_EQ(r->standard_errors[i], 0.0);
            else
                EXPECT_GT(r->standard_errors[i], 0.0);
        // Exact magnitudes on the captured poses: the fit leaves only the noise.
        EXPECT_LT(r->mag_std_after, 0.005);
        std::printf("%zu poses: %zu fitted, %zu held; std |g| %.5f g\n", n, fitted, held, r->mag_std_after);
    }
}

TEST(Calibrator, RefusesPosesConfinedToACap)
{
    const auto truth = testing::example_truth();
    std::vector<Vec3> poses;
    poses.push_back(Vec3(0, 0, 1));
    for (int i = 0; i < 16; ++i) {
        const double a = 0.7854 * i, tilt = i < 8 ? 0.35 : 0.7; // within 40 deg of +z
        poses.push_back(Vec3(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), std::cos(tilt)));
    }
    const auto rec = testing::synthetic_recording(truth, poses, 0.75, 16);
    auto r = calibrate(rec, {});
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code(), kRefused);
    EXPECT_NE(r.error().message().find("only part of the sphere"), std::string::npos) << r.error().message();
}

TEST(Calibrator, RefusesDataWithoutStillIntervals)
{
    Recording rec;
    rec.source = "tumble";
    for (int i = 0; i < 5000; ++i) {
        const double a = 0.003 * i;
        rec.t.push_back(0.01 * i);
        rec.h.push_back(
            256.0 * Vec3(std::cos(a), std::sin(a) * std::cos(0.5 * a), std::sin(a) * std::sin(0.5 * a)));
    }
    auto r = calibrate(rec, {});
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code(), kRefused);
    EXPECT_NE(r.error().message().find("no still interval"), std::string::npos) << r.error().message();
}

TEST(Calibrator, RefusesMostlySaturatedDataAndWarnsOfAFewSaturatedSamples)
{
    const auto truth = testing::example_truth();
    auto rec = testing::synthetic_recording(truth, testing::box_poses(18), 0.75, 17);
    auto clipped = rec;
    for (auto& h : clipped.h)
        h = h.cwiseMin(200.0).cwiseMax(-200.0);
    auto refused = calibrate(clipped, {});
    ASSERT_FALSE(refused.ok());
    EXPECT_EQ(refused.error().code(), kRefused);
    EXPECT_NE(refused.error().message().find("larger range"), std::string::npos) << refused.error().message();

    // A short clipped burst while moving: excluded, counted, warned about, the fit still good.
    for (size_t i = 310; i < 330; ++i)
        rec.h[i].x() = 600;
    auto r = calibrate(rec, {});
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_EQ(r->saturated, 20u);
    EXPECT_TRUE(std::any_of(r->warnings.begin(), r->warnings.end(),
        [](const std::string& w) { return w.find("saturated") != std::string::npos; }));
}

TEST(Calibrator, PosesThatLeaveACrossTermUndeterminedAreRefusedOrWarned)
{
    // The six faces and the four edges in the y-z plane: nothing between x and y.
    const auto truth = testing::example_truth();
    auto poses = testing::box_poses(10);
    const auto rec = testing::synthetic_recording(truth, poses, 0.75, 19);
    auto r = calibrate(rec, {});
    if (r.ok()) {
        EXPECT_TRUE(std::any_of(r->warnings.begin(), r->warnings.end(),
            [](const std::string& w) { return w.find("poorly determined") != std::string::npos; }));
        EXPECT_GT(r->parameter_condition, 100);
    } else {
        EXPECT_EQ(r.error().code(), kRefused);
        EXPECT_NE(r.error().message().find("undetermined"), std::string::npos) << r.error().message();
    }
}

TEST(Calibrator, MethodNamesRoundTrip)
{
    for (Method m : { Method::kSixPosition, Method::kPso, Method::kPso12, Method::kAutomatic })
        EXPECT_EQ(parse_method(method_name(m)), m);
    EXPECT_FALSE(parse_method("magic").has_value());
}

TEST(Calibrator, MeansAndAllSamplesGiveTheSameOptimum)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(18), 0.75, 18);
    CalibrationOptions o;
    o.method = Method::kPso;
    auto data = prepare(rec, o);
    ASSERT_TRUE(data.ok());
    auto means = fit(data.value(), o);
    o.pso_fit_data = FitData::kStaticSamples;
    auto samples = fit(data.value(), o);
    ASSERT_TRUE(means.ok());
    ASSERT_TRUE(samples.ok());
    EXPECT_NEAR(means->fitness / samples->fitness, 1.0, 1e-3);
    EXPECT_LT(relative_k_error(means->coefficients.K, samples->coefficients.K), 1e-3);
}

} // namespace
} // namespace acceld::calib
