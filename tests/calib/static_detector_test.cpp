// SPDX-License-Identifier: MIT
// Static detection: intervals found where the device is still, moving and saturated samples kept out.
#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/six_position.h"
#include "calib/static_detector.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

TEST(StaticDetector, FindsEachHeldPoseWithItsMeanAndSpread)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::box_poses(12), 1.0, 42);
    auto a = detect_static_intervals(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_EQ(a->window, 100u); // 1 s at the timestamps' 100 Hz
    ASSERT_EQ(a->intervals.size(), 12u);
    const auto poses = testing::box_poses(12);
    for (size_t i = 0; i < 12; ++i) {
        const auto& iv = a->intervals[i];
        // Held samples are [450 i, 450 i + 300): the interval lies inside and covers most of it.
        EXPECT_GE(iv.begin, 450 * i);
        EXPECT_LE(iv.end, 450 * i + 300);
        EXPECT_GE(iv.count, 300u - a->window - 2); // the window's half at each end
        const Vec3 expected = truth.b + truth.M * poses[i].normalized();
        EXPECT_LT((iv.mean - expected).norm(), 0.5);
        EXPECT_NEAR(iv.spread.x(), 1.0, 0.2);
    }
    EXPECT_EQ(a->saturated, 0u);
}

TEST(StaticDetector, LearnsTheThresholdFromAnInitialStillPeriod)
{
    const auto truth = testing::example_truth();
    auto poses = testing::box_poses(10);
    const auto rec = testing::synthetic_recording(truth, poses, 1.0, 3, 600, 150);
    StaticDetectionOptions o;
    o.init_still_s = 5.0;
    auto a = detect_static_intervals(rec, o);
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_EQ(a->intervals.size(), 10u);
    EXPECT_NEAR(a->threshold, 4.0 * 3.0, 1.5); // 4 x (3 axes x 1 count^2)
}

TEST(StaticDetector, SlowContinuousRotationHasNoStillInterval)
{
    Recording rec;
    for (int i = 0; i < 6000; ++i) {
        const double a = 0.002 * i; // about 11 deg/s at 100 Hz
        rec.t.push_back(0.01 * i);
        rec.h.push_back(
            256.0 * Vec3(std::cos(a), std::sin(a) * 0.6, std::sin(a) * 0.8) + Vec3(0.3 * std::sin(i), 0, 0));
    }
    auto a = detect_static_intervals(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_TRUE(a->intervals.empty());
}

TEST(StaticDetector, SaturatedSamplesAreExcludedAndCounted)
{
    const auto truth = testing::example_truth();
    auto rec = testing::synthetic_recording(truth, testing::box_poses(12), 1.0, 5);
    // Clip x at 250 counts: the +x pose piles up at the range's end.
    size_t clipped = 0;
    for (auto& h : rec.h)
        if (h.x() >= 250) {
            h.x() = 250;
            ++clipped;
        }
    ASSERT_GT(clipped, 100u);
    auto a = detect_static_intervals(rec, {});
    ASSERT_TRUE(a.ok()) << a.error().message();
    EXPECT_EQ(a->saturated, clipped);
    for (const auto& iv : a->intervals)
        for (size_t i = iv.begin; i < iv.end; ++i)
            EXPECT_LT(rec.h[i].x(), 250);

    StaticDetectionOptions given;
    given.saturation_high = 250;
    auto b = detect_static_intervals(rec, given);
    ASSERT_TRUE(b.ok());
    const auto at_high = static_cast<size_t>(
        std::count_if(rec.h.begin(), rec.h.end(), [](const Vec3& h) { return h.maxCoeff() >= 250; }));
    EXPECT_EQ(b->saturated, at_high);
}

TEST(StaticDetector, RefusesARecordingShorterThanOneWindow)
{
    Recording rec;
    rec.source = "short";
    for (int i = 0; i < 50; ++i)
        rec.h.push_back(Vec3(0, 0, 1));
    auto a = detect_static_intervals(rec, {});
    ASSERT_FALSE(a.ok());
    EXPECT_NE(a.error().message().find("fewer than one detection window"), std::string::npos);
}

} // namespace
} // namespace acceld::calib

namespace acceld::calib {
namespace {

// The corners of what people record, on the simulator's physics: 1 Hz to 3200 Hz, 0.5 mg (averaged) to
// 6 mg (a noisy part, unfiltered) of noise, counts (rounded), g and m/s^2, holds of 3 s. Every hold is
// found once, nothing else is, and each of the six faces is named.
TEST(StaticDetector, FindsEveryHoldAndNamesEveryFaceAcrossRatesNoiseAndUnits)
{
    std::vector<Vec3> poses = testing::six_faces();
    for (const Vec3& edge : { Vec3(1, 1, 0), Vec3(0, -1, 1), Vec3(-1, 0, -1), Vec3(1, 0, 1) })
        poses.push_back(edge.normalized());
    int case_index = 0;
    for (const double rate : { 1.0, 5.0, 40.0, 200.0, 3200.0 }) {
        for (const double noise : { 0.0005, 0.002, 0.006 }) {
            for (const Units units : { Units::kCounts, Units::kG, Units::kMetresPerS2 }) {
                const uint64_t seed = 300 + static_cast<uint64_t>(case_index++);
                sim::PoseSequence::Options o;
                o.hold_s = 3.0;
                o.move_s = 1.5;
                o.loop = false;
                o.tremor_g = 0.02;
                o.tremor_seed = seed;
                const sim::PoseSequence motion(poses, o);
                const auto s = testing::sample_motion(motion, sim::ErrorModel::paper_like(seed), rate,
                    motion.period_s() + 1.0, noise, units, seed);
                SCOPED_TRACE(
                    ::testing::Message() << rate << " Hz, " << noise * 1000 << " mg, " << units_name(units));
                auto data = prepare(s.rec, {});
                ASSERT_TRUE(data.ok()) << data.error().message();
                const auto& intervals = data->analysis.intervals;
                EXPECT_EQ(intervals.size(), poses.size());
                // Each interval lies in one hold: its mean is that hold's reading to within its noise and
                // 1 mg, and of rounding (a sample or two at the very start of a move may count as still, and
                // should).
                const sim::ErrorModel model = sim::ErrorModel::paper_like(seed);
                std::vector<int> found(poses.size(), 0);
                for (const auto& iv : intervals) {
                    const Vec3 truth = s.truth_g[(iv.begin + iv.end) / 2];
                    const Vec3 expected = model.apply(truth) * (s.per_g / model.scale.mean());
                    const double error_g = (iv.mean - expected).norm() / s.per_g;
                    // Rounding to whole counts under sub-step noise biases a mean by up to half a step.
                    const double rounding = units == Units::kCounts ? 0.5 * std::sqrt(3.0) / s.per_g : 0.0;
                    EXPECT_LE(
                        error_g, 0.001 + rounding + 4 * noise / std::sqrt(static_cast<double>(iv.count)));
                    for (size_t p = 0; p < poses.size(); ++p)
                        if (truth.dot(poses[p]) > 0.9999)
                            ++found[p];
                }
                for (size_t p = 0; p < poses.size(); ++p)
                    EXPECT_EQ(found[p], 1) << "pose " << p;
                EXPECT_EQ(data->poses, poses.size());
                for (size_t f = 0; f < 6; ++f) {
                    ASSERT_TRUE(data->faces[f].has_value()) << "face " << f;
                    const auto& iv = intervals[*data->faces[f]];
                    EXPECT_GT(s.truth_g[(iv.begin + iv.end) / 2].dot(kSixFaceDirections[f]), 0.9999)
                        << "face " << f;
                }
            }
        }
    }
}

} // namespace
} // namespace acceld::calib
