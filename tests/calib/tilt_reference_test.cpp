// SPDX-License-Identifier: MIT
// The zero reference against the simulator's truth: a board mounted off square on a tilted surface,
// the reversal separating the two tilts exactly (noise-free) and within its standard errors (noisy),
// the relative and level-surface zeros, what a turn of 180 + d costs, the refusals, and the
// recomputation of a reference from its raw captures under another calibration.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "calib/reading.h"
#include "calib/steady_reading.h"
#include "calib/tilt_reference.h"
#include "sim/physics.h"

namespace acceld::calib {
namespace {

// The acceptance placement: the board 2.0 degrees pitch and -1.5 roll off, the surface 0.8 and 0.3.
sim::Placement acceptance(double yaw = 0)
{
    return { 2.0, -1.5, 0.8, 0.3, yaw };
}

// A noise-free capture of a placement through a sensor model.
StillCapture exact_capture(const sim::Placement& p, const sim::ErrorModel& model = sim::ErrorModel::ideal())
{
    StillCapture c;
    c.mean_counts = model.apply(sim::placement_force(p));
    c.se_counts = Vec3::Constant(0.03);
    c.samples = 200;
    c.duration_s = 5;
    return c;
}

// A noisy capture: `seconds` at 40 Hz of block-averaged counts with the datasheet noise.
StillCapture noisy_capture(
    const sim::Placement& p, const sim::ErrorModel& model, double seconds, uint64_t seed)
{
    const sim::StillMotion still(sim::placement_force(p));
    const auto rec = sim::record(still, model.with_noise(), 200, seconds, seed, 2);
    SteadyAccumulator acc(StillOptions { 0.5, 0.01 * 256, 5, 0, 1024 });
    for (size_t i = 0; i + 5 <= rec.size(); i += 5) {
        Vec3 sum = Vec3::Zero();
        for (size_t j = i; j < i + 5; ++j)
            sum += rec[j].counts;
        acc.add(sum / 5, static_cast<int64_t>(i) * 5'000'000);
    }
    return { acc.mean(), acc.axis_standard_errors(), acc.count(), acc.span_s() };
}

Coefficients truth_of(const sim::ErrorModel& m)
{
    return { m.true_K(), m.true_b() };
}

TEST(TiltReference, SmallestRotationHasNoTurnAboutEitherDirection)
{
    const Vec3 a = Vec3(0.1, -0.05, 1).normalized();
    const Mat3 r = smallest_rotation(a, Vec3::UnitZ());
    EXPECT_TRUE((r * a).isApprox(Vec3::UnitZ(), 1e-12));
    EXPECT_NEAR(r.determinant(), 1, 1e-12);
    // Its axis is horizontal: the rotation leaves a x z alone.
    const Vec3 axis = a.cross(Vec3::UnitZ()).normalized();
    EXPECT_TRUE((r * axis).isApprox(axis, 1e-12));
    EXPECT_TRUE(smallest_rotation(Vec3::UnitZ(), Vec3::UnitZ()).isApprox(Mat3::Identity()));
    const Mat3 flip = smallest_rotation(-Vec3::UnitZ(), Vec3::UnitZ());
    EXPECT_TRUE((flip * -Vec3::UnitZ()).isApprox(Vec3::UnitZ(), 1e-12));
}

// Noise-free, the reversal is exact with rotations: the mounting offset and the surface's tilt come
// back to 1e-9 degrees, and the reference reads the base's own tilt wherever the device stands.
TEST(TiltReference, ReversalSeparatesMountingOffsetAndSurfaceTiltExactly)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(3);
    const Coefficients k = truth_of(model);
    auto r = solve_reference(ZeroMethod::kReversal,
        { exact_capture(acceptance(0), model), exact_capture(acceptance(180), model) }, &k, 256,
        Mat3::Identity());
    ASSERT_TRUE(r.ok()) << r.error().message();
    EXPECT_NEAR(r->offset.pitch_deg, 2.0, 1e-9);
    EXPECT_NEAR(r->offset.roll_deg, -1.5, 1e-9);
    ASSERT_TRUE(r->surface);
    EXPECT_NEAR(r->surface->pitch_deg, 0.8, 1e-9);
    EXPECT_NEAR(r->surface->roll_deg, 0.3, 1e-9);
    EXPECT_NEAR(r->placements_apart_deg, 2 * std::hypot(0.8, 0.3), 0.01);
    // Any surface, any yaw: the reading is the base's tilt.
    for (const auto& p :
        { sim::Placement { 2.0, -1.5, 3.0, -2.0, 37 }, sim::Placement { 2.0, -1.5, -0.4, 1.1, 200 } }) {
        const Vec3 h = model.apply(sim::placement_force(p));
        const CalibratedReading g
            = read_counts({ h.x(), h.y(), h.z() }, &k, 256, Mat3::Identity(), &r->rotation);
        const Eigen::Vector2d truth = sim::placement_base_tilt(p);
        EXPECT_TRUE(g.referenced);
        EXPECT_NEAR(g.tilt.pitch_deg, truth.x(), 1e-9);
        EXPECT_NEAR(g.tilt.roll_deg, truth.y(), 1e-9);
        // The frame's own angles stay: the board's, offset and all.
        const CalibratedReading frame = read_counts({ h.x(), h.y(), h.z() }, &k, 256, Mat3::Identity());
        EXPECT_NEAR(g.frame_tilt.pitch_deg, frame.tilt.pitch_deg, 1e-12);
        EXPECT_FALSE(frame.referenced);
    }
}

// With the mount matrix: the reference is applied after it, and the reversal's answer is the same
// whatever signed permutation says which way the board sits.
TEST(TiltReference, ComposedAfterTheMountMatrix)
{
    Mat3 mount;
    mount << 0, 1, 0, -1, 0, 0, 0, 0, 1; // the board turned a quarter about z
    const Vec3 a = mount.transpose() * sim::placement_force(acceptance(0)) * 256;
    const Vec3 b = mount.transpose() * sim::placement_force(acceptance(180)) * 256;
    auto r = solve_reference(ZeroMethod::kReversal,
        { { a, Vec3::Constant(0.03), 200, 5 }, { b, Vec3::Constant(0.03), 200, 5 } }, nullptr, 256, mount);
    ASSERT_TRUE(r.ok());
    EXPECT_NEAR(r->surface->pitch_deg, 0.8, 1e-9);
    EXPECT_NEAR(r->surface->roll_deg, 0.3, 1e-9);
    const CalibratedReading g = read_counts({ a.x(), a.y(), a.z() }, nullptr, 256, mount, &r->rotation);
    EXPECT_NEAR(g.tilt.pitch_deg, 0.8, 1e-9);
}

// The acceptance figures with the datasheet's noise at the default capture (10 s a placement): the
// surface tilt within 0.02 degrees on each angle, and the stated standard errors honest over repeats.
TEST(TiltReference, NoisyReversalWithinItsStandardErrors)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(1);
    const Coefficients k = truth_of(model);
    double worst = 0, z2 = 0;
    int n = 0;
    for (int rep = 0; rep < 100; ++rep) {
        auto r = solve_reference(ZeroMethod::kReversal,
            { noisy_capture(acceptance(0), model, 10, 2 * rep + 1),
                noisy_capture(acceptance(180), model, 10, 2 * rep + 2) },
            &k, 256, Mat3::Identity());
        ASSERT_TRUE(r.ok()) << r.error().message();
        const double ep = r->surface->pitch_deg - 0.8;
        const double er = r->surface->roll_deg - 0.3;
        worst = std::max({ worst, std::abs(ep), std::abs(er) });
        z2 += ep * ep / (r->surface->pitch_se_deg * r->surface->pitch_se_deg)
            + er * er / (r->surface->roll_se_deg * r->surface->roll_se_deg);
        n += 2;
        EXPECT_GT(r->surface->pitch_se_deg, 0.001);
        EXPECT_LT(r->surface->pitch_se_deg, 0.01);
    }
    std::printf("reversal, 10 s a placement, 100 repeats: worst surface error %.4f deg, rms z %.3f\n", worst,
        std::sqrt(z2 / n));
    EXPECT_LT(worst, 0.02);
    EXPECT_NEAR(std::sqrt(z2 / n), 1.0, 0.25);
}

TEST(TiltReference, RelativeAndLevelSurfaceZeroTheOrientationTheyCaptured)
{
    const sim::Placement on_level { 2.0, -1.5, 0, 0, 0 };
    for (ZeroMethod m : { ZeroMethod::kRelative, ZeroMethod::kLevelSurface }) {
        auto r = solve_reference(m, { exact_capture(on_level) }, nullptr, 256, Mat3::Identity());
        ASSERT_TRUE(r.ok());
        EXPECT_FALSE(r->surface);
        // On a level surface the offset is the mounting offset.
        EXPECT_NEAR(r->offset.pitch_deg, 2.0, 1e-9);
        EXPECT_NEAR(r->offset.roll_deg, -1.5, 1e-9);
        EXPECT_GT(r->offset.pitch_se_deg, 0);
        const Vec3 h = sim::placement_force(on_level) * 256;
        const CalibratedReading g
            = read_counts({ h.x(), h.y(), h.z() }, nullptr, 256, Mat3::Identity(), &r->rotation);
        EXPECT_NEAR(g.tilt.pitch_deg, 0, 1e-9);
        EXPECT_NEAR(g.tilt.roll_deg, 0, 1e-9);
        EXPECT_NEAR(g.tilt.inclination_deg, 0, 1e-9);
        // The surface then tilted 1 degree in pitch reads 1 degree.
        const Vec3 h2 = sim::placement_force({ 2.0, -1.5, 1.0, 0, 0 }) * 256;
        const CalibratedReading g2
            = read_counts({ h2.x(), h2.y(), h2.z() }, nullptr, 256, Mat3::Identity(), &r->rotation);
        EXPECT_NEAR(g2.tilt.pitch_deg, 1.0, 1e-9);
        EXPECT_NEAR(g2.tilt.inclination_deg, 1.0, 1e-9);
    }
    // On a tilted surface a relative zero takes both tilts as its zero: the offset is their sum, to first
    // order, which only a reversal can split.
    auto rel = solve_reference(
        ZeroMethod::kRelative, { exact_capture(acceptance(0)) }, nullptr, 256, Mat3::Identity());
    ASSERT_TRUE(rel.ok());
    EXPECT_NEAR(rel->offset.pitch_deg, 2.8, 0.01);
    EXPECT_NEAR(rel->offset.roll_deg, -1.2, 0.01);
}

// A turn of 180 + d degrees: the surface angles are off by about tilt * sin(d / 2).
TEST(TiltReference, ATurnShortOfHalfCostsTiltTimesSineOfHalfTheError)
{
    const double tilt = std::hypot(0.8, 0.3);
    for (double d : { 1.0, 5.0, 10.0 }) {
        auto r = solve_reference(ZeroMethod::kReversal,
            { exact_capture(acceptance(0)), exact_capture(acceptance(180 + d)) }, nullptr, 256,
            Mat3::Identity());
        ASSERT_TRUE(r.ok());
        const double err = std::hypot(r->surface->pitch_deg - 0.8, r->surface->roll_deg - 0.3);
        const double offset_err = std::hypot(r->offset.pitch_deg - 2.0, r->offset.roll_deg + 1.5);
        EXPECT_NEAR(err, reversal_turn_error(tilt, d), 0.1 * reversal_turn_error(tilt, d) + 1e-4) << d;
        EXPECT_NEAR(offset_err, reversal_turn_error(tilt, d), 0.1 * reversal_turn_error(tilt, d) + 1e-4) << d;
    }
    EXPECT_NEAR(reversal_turn_error(1.0, 2.0), 0.01745, 1e-4);
}

TEST(TiltReference, RefusesPlacementsThatAreNotAHalfTurnOnTheSameSurface)
{
    // Flipped onto another face between the placements.
    const sim::Placement flipped { 92.0, -1.5, 0.8, 0.3, 180 };
    auto r = solve_reference(ZeroMethod::kReversal, { exact_capture(acceptance(0)), exact_capture(flipped) },
        nullptr, 256, Mat3::Identity());
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message().find("degrees apart"), std::string::npos) << r.error().message();
    EXPECT_NE(r.error().message().find("half a turn"), std::string::npos);
    // A steeper surface than allowed: 4 degrees, 8 apart, against a maximum of 3.
    auto steep = solve_reference(ZeroMethod::kReversal,
        { exact_capture({ 0, 0, 4, 0, 0 }), exact_capture({ 0, 0, 4, 0, 180 }) }, nullptr, 256,
        Mat3::Identity(), ReferenceOptions { 3 });
    EXPECT_FALSE(steep.ok());
    auto fine = solve_reference(ZeroMethod::kReversal,
        { exact_capture({ 0, 0, 4, 0, 0 }), exact_capture({ 0, 0, 4, 0, 180 }) }, nullptr, 256,
        Mat3::Identity(), ReferenceOptions { 5 });
    EXPECT_TRUE(fine.ok());
    // Upside down the second time.
    auto upside = solve_reference(ZeroMethod::kReversal,
        { exact_capture({ 0, 0, 0, 0, 0 }), exact_capture({ 180, 0, 0, 0, 0 }) }, nullptr, 256,
        Mat3::Identity(), ReferenceOptions { 90 });
    EXPECT_FALSE(upside.ok());
    // Wrong number of captures; no gravity.
    EXPECT_FALSE(solve_reference(
        ZeroMethod::kReversal, { exact_capture(acceptance()) }, nullptr, 256, Mat3::Identity())
                     .ok());
    StillCapture zero;
    EXPECT_FALSE(solve_reference(ZeroMethod::kRelative, { zero }, nullptr, 256, Mat3::Identity()).ok());
}

// The captures are raw counts: under another calibration the reference is recomputed from them, and
// the orientation it was made in still reads zero under that calibration.
TEST(TiltReference, RecomputedFromItsRawCapturesUnderAnotherCalibration)
{
    const sim::ErrorModel model = sim::ErrorModel::paper_like(5);
    const Coefficients truth = truth_of(model);
    const StillCapture a = exact_capture(acceptance(0), model);
    const StillCapture b = exact_capture(acceptance(180), model);
    auto uncalibrated = solve_reference(ZeroMethod::kReversal, { a, b }, nullptr, 256, Mat3::Identity());
    auto calibrated = solve_reference(ZeroMethod::kReversal, { a, b }, &truth, 256, Mat3::Identity());
    ASSERT_TRUE(uncalibrated.ok() && calibrated.ok());
    // Uncalibrated, the paper's errors (up to 0.05 rad of cross-axis terms, 40 counts of bias) move
    // both answers; the calibration brings them to the truth.
    EXPECT_GT(
        std::abs(uncalibrated->offset.pitch_deg - 2.0) + std::abs(uncalibrated->offset.roll_deg + 1.5), 0.1);
    EXPECT_NEAR(calibrated->offset.pitch_deg, 2.0, 1e-9);
    EXPECT_NEAR(calibrated->surface->pitch_deg, 0.8, 1e-9);
    // Each reads its own placement A as the surface it found.
    for (const auto& [ref, coeff] : { std::pair { &*uncalibrated, static_cast<const Coefficients*>(nullptr) },
             std::pair { &*calibrated, &truth } }) {
        const CalibratedReading g = read_counts({ a.mean_counts.x(), a.mean_counts.y(), a.mean_counts.z() },
            coeff, 256, Mat3::Identity(), &ref->rotation);
        EXPECT_NEAR(g.tilt.pitch_deg, ref->surface->pitch_deg, 1e-9);
        EXPECT_NEAR(g.tilt.roll_deg, ref->surface->roll_deg, 1e-9);
    }
    EXPECT_EQ(parse_zero_method("level_surface"), ZeroMethod::kLevelSurface);
    EXPECT_EQ(zero_method_name(ZeroMethod::kReversal), "reversal");
    EXPECT_FALSE(parse_zero_method("magic"));
}

} // namespace
} // namespace acceld::calib
