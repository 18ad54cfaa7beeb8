// SPDX-License-Identifier: MIT
// The corrected six-position equations, checked against their derivation from h = b + M g.
#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/six_position.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

std::array<Vec3, 6> exact_faces(const testing::Truth& t)
{
    std::array<Vec3, 6> h;
    for (size_t i = 0; i < 6; ++i)
        h[i] = t.b + t.M * kSixFaceDirections[i];
    return h;
}

TEST(SixPosition, ExactSixFaceDataGivesTheClosedFormTo1e9)
{
    const auto truth = testing::example_truth();
    const Coefficients c = six_position_closed_form(exact_faces(truth));
    EXPECT_LT((c.b - truth.b).cwiseAbs().maxCoeff(), 1e-9);
    // K in g per count (~1/256): compare relative to its size.
    EXPECT_LT((c.K - truth.K()).cwiseAbs().maxCoeff() / truth.K().cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SixPosition, CorrectedEquationsHoldTermByTerm)
{
    const auto t = testing::example_truth();
    const auto h = exact_faces(t);
    // Pose 1 (g along -y): h_z1 = b_z - K32, not b_z - S_z as printed.
    EXPECT_NEAR(h[0].z(), t.b.z() - t.M(2, 1), 1e-9);
    EXPECT_GT(std::abs(h[0].z() - (t.b.z() - t.M(2, 2))), 100.0);
    // 4 b_z = h_z1 + h_z3 + h_z4 + h_z5 (the printed h_z6 would add S_z).
    EXPECT_NEAR((h[0].z() + h[2].z() + h[3].z() + h[4].z()) / 4, t.b.z(), 1e-9);
    EXPECT_GT(std::abs((h[0].z() + h[2].z() + h[3].z() + h[5].z()) / 4 - t.b.z()), 10.0);
    // The other equations as printed.
    EXPECT_NEAR((h[0].x() + h[1].x() + h[3].x() + h[5].x()) / 4, t.b.x(), 1e-9);
    EXPECT_NEAR((h[1].y() + h[2].y() + h[4].y() + h[5].y()) / 4, t.b.y(), 1e-9);
    EXPECT_NEAR((h[2].x() - h[4].x()) / 2, t.M(0, 0), 1e-9);
    EXPECT_NEAR((h[3].y() - h[0].y()) / 2, t.M(1, 1), 1e-9);
    EXPECT_NEAR((h[5].z() - h[1].z()) / 2, t.M(2, 2), 1e-9);
    EXPECT_NEAR((h[3].z() - h[0].z()) / 2, t.M(2, 1), 1e-9);
}

TEST(SixPosition, MethodOnANoiseFreeRecordingEqualsTheClosedForm)
{
    const auto truth = testing::example_truth();
    const auto rec = testing::synthetic_recording(truth, testing::six_faces(), 0.0, 1);
    CalibrationOptions o;
    o.method = Method::kSixPosition;
    o.detection.window_samples = 50;
    auto r = calibrate(rec, o);
    ASSERT_TRUE(r.ok()) << r.error().message();
    const Coefficients closed = six_position_closed_form(exact_faces(truth));
    EXPECT_LT((r->coefficients.b - closed.b).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((r->coefficients.K - closed.K).cwiseAbs().maxCoeff() / closed.K.cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(r->faces_found, 6);
    EXPECT_LT(r->rms, 1e-9);
}

TEST(SixPosition, FindsFacesByDominantAxisWithinTolerance)
{
    std::vector<Vec3> dirs = { Vec3(0.05, -1, 0), Vec3(0, 0.1, -1), Vec3(1, 0, 0.02), Vec3(0.7, 0.7, 0) };
    const auto faces = find_six_faces(dirs, 10.0);
    EXPECT_EQ(faces[0], 0u);
    EXPECT_EQ(faces[1], 1u);
    EXPECT_EQ(faces[2], 2u);
    EXPECT_FALSE(faces[3].has_value());
    EXPECT_FALSE(faces[4].has_value());
    EXPECT_FALSE(faces[5].has_value());
}

TEST(SixPosition, RefusesWithoutTheSixFaces)
{
    const auto truth = testing::example_truth();
    auto poses = testing::six_faces();
    poses.pop_back(); // no +z
    const auto rec = testing::synthetic_recording(truth, poses, 1.0, 2);
    CalibrationOptions o;
    o.method = Method::kSixPosition;
    auto r = calibrate(rec, o);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code(), kRefused);
    EXPECT_NE(r.error().message().find("missing +z"), std::string::npos) << r.error().message();
    EXPECT_NE(r.error().message().find("six faces"), std::string::npos);
}

} // namespace
} // namespace acceld::calib
