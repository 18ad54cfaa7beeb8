// SPDX-License-Identifier: MIT
// Recordings whose noise is far below the data's resolution (noise-free synthetic checks, counts averaged
// far below one count, high-resolution parts written as g or m/s^2): the thresholds stay at the
// resolution, every pose is found, a face held on an axis' extreme is not taken for a clip, and
// six-position returns the closed form of the poses' exact readings.
#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/six_position.h"
#include "calib/static_detector.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

struct Shape {
    double rate_hz, hold_s, move_s, tremor_g, placement_deg;
};

// Shapes that lost poses before the resolution floor: holds shorter than the moves (a still face at an
// axis' extreme read as a clip), long noise-free holds at 3200 Hz (the rounding of prefix sums over the
// whole recording above the threshold), quick moves with tremor (chains that overlap and disagree).
constexpr Shape kShapes[] = {
    { 5, 1.5, 2.0, 0.0, 0.0 },
    { 40, 1.5, 0.5, 0.02, 3.0 },
    { 100, 3.0, 1.5, 0.02, 0.0 },
    { 3200, 8.0, 2.0, 0.0, 0.0 },
    { 3200, 1.5, 0.5, 0.02, 3.0 },
};

enum class Form { kCountsRounded, kCountsAveraged, kG, kMetresPerS2 };

const char* form_name(Form f)
{
    switch (f) {
    case Form::kCountsRounded:
        return "counts";
    case Form::kCountsAveraged:
        return "averaged counts";
    case Form::kG:
        return "g";
    case Form::kMetresPerS2:
        break;
    }
    return "m/s^2";
}

struct Case {
    testing::SampledRecording s;
    sim::ErrorModel model;
    std::vector<Vec3> faces; // as placed, the paper's order
};

// The six faces (as placed) through the paper's error model, with white noise of `noise_g` per axis.
Case make_case(const Shape& shape, Form form, double noise_g, uint64_t seed)
{
    Case c { {}, sim::ErrorModel::paper_like(seed), {} };
    c.faces = shape.placement_deg > 0 ? testing::hand_placed_faces(shape.placement_deg, seed)
                                      : testing::six_faces();
    sim::PoseSequence::Options o;
    o.hold_s = shape.hold_s;
    o.move_s = shape.move_s;
    o.loop = false;
    o.tremor_g = shape.tremor_g;
    o.tremor_seed = seed;
    const sim::PoseSequence motion(c.faces, o);
    const Units units = form == Form::kCountsRounded ? Units::kCounts
        : form == Form::kMetresPerS2                 ? Units::kMetresPerS2
                                                     : Units::kG;
    c.s = testing::sample_motion(
        motion, c.model, shape.rate_hz, motion.period_s() + 1.0, noise_g, units, seed);
    if (form == Form::kCountsAveraged) { // counts that are means of many readings: fractional
        for (Vec3& h : c.s.rec.h)
            h *= c.model.scale.mean();
        c.s.per_g = c.model.scale.mean();
        c.s.rec.units = Units::kCounts;
    }
    return c;
}

// The exact reading of each face in the recording's units (rounded like the samples for counts).
std::array<Vec3, 6> exact_readings(const Case& c, Form form)
{
    std::array<Vec3, 6> h;
    for (size_t f = 0; f < 6; ++f) {
        Vec3 counts = c.model.apply(c.faces[f]);
        if (form == Form::kCountsRounded)
            counts = counts.array().round().matrix();
        h[f] = counts * (c.s.per_g / c.model.scale.mean());
    }
    return h;
}

TEST(NoiseFree, EveryPoseIsFoundAndSixPositionIsTheClosedForm)
{
    int index = 0;
    for (const Shape& shape : kShapes) {
        for (const Form form :
            { Form::kCountsRounded, Form::kCountsAveraged, Form::kG, Form::kMetresPerS2 }) {
            const uint64_t seed = 900 + static_cast<uint64_t>(index++);
            SCOPED_TRACE(::testing::Message() << shape.rate_hz << " Hz, holds " << shape.hold_s
                                              << " s, moves " << shape.move_s << " s, " << form_name(form));
            const Case c = make_case(shape, form, 0.0, seed);
            CalibrationOptions o;
            o.method = Method::kSixPosition;
            auto data = prepare(c.s.rec, o);
            ASSERT_TRUE(data.ok()) << data.error().message();
            EXPECT_EQ(data->analysis.intervals.size(), 6u);
            EXPECT_EQ(data->poses, 6u);
            EXPECT_EQ(data->analysis.saturated, 0u) << "a still face is not a clip";
            for (size_t f = 0; f < 6; ++f)
                ASSERT_TRUE(data->faces[f].has_value()) << "face " << f;
            auto six = fit(data.value(), o);
            ASSERT_TRUE(six.ok()) << six.error().message();
            const Coefficients closed = six_position_closed_form(exact_readings(c, form));
            // Exactly the closed form, to the rounding of a mean over thousands of samples.
            EXPECT_LE((six->coefficients.K - closed.K).norm(), 1e-12 * closed.K.norm());
            EXPECT_LE((six->coefficients.b - closed.b).norm(), 1e-9 * c.s.per_g);
            o.method = Method::kAutomatic;
            auto automatic = fit(data.value(), o);
            ASSERT_TRUE(automatic.ok()) << automatic.error().message();
            EXPECT_EQ(automatic->faces_found, 6);
        }
    }
}

// Noise far below one count (2e-5 g, 0.005 counts at 256 per g), unrounded: the same, and six-position
// within the noise of the means of the closed form.
TEST(NoiseFree, NoiseFarBelowOneCountKeepsEveryPose)
{
    int index = 0;
    for (const Shape& shape : kShapes) {
        for (const Form form : { Form::kCountsAveraged, Form::kG, Form::kMetresPerS2 }) {
            const uint64_t seed = 950 + static_cast<uint64_t>(index++);
            SCOPED_TRACE(::testing::Message() << shape.rate_hz << " Hz, holds " << shape.hold_s
                                              << " s, moves " << shape.move_s << " s, " << form_name(form));
            const double noise_g = 2e-5;
            const Case c = make_case(shape, form, noise_g, seed);
            CalibrationOptions o;
            o.method = Method::kSixPosition;
            auto data = prepare(c.s.rec, o);
            ASSERT_TRUE(data.ok()) << data.error().message();
            EXPECT_EQ(data->analysis.intervals.size(), 6u);
            EXPECT_EQ(data->poses, 6u);
            auto six = fit(data.value(), o);
            ASSERT_TRUE(six.ok()) << six.error().message();
            const Coefficients closed = six_position_closed_form(exact_readings(c, form));
            for (int k = 0; k < 3; ++k)
                EXPECT_NEAR(six->coefficients.b(k), closed.b(k), 10 * noise_g * c.s.per_g) << k;
            o.method = Method::kAutomatic;
            EXPECT_TRUE(fit(data.value(), o).ok());
        }
    }
}

// The floor itself: rounded counts never go below one step per axis, doubles never below 1e-6 of the
// range, whatever the (zero) noise says.
TEST(NoiseFree, ThresholdsStayAtTheDataResolution)
{
    const Case rounded = make_case(kShapes[2], Form::kCountsRounded, 0.0, 7);
    auto a = detect_static_intervals(rounded.s.rec, {});
    ASSERT_TRUE(a.ok());
    EXPECT_GE(a->threshold, 3.0); // one count on each axis
    const Case doubles = make_case(kShapes[2], Form::kG, 0.0, 7);
    auto b = detect_static_intervals(doubles.s.rec, {});
    ASSERT_TRUE(b.ok());
    EXPECT_GE(b->threshold, 3 * 1e-12); // (1e-6 of a range of at least 1 g)^2 on each axis
    EXPECT_LT(b->threshold, 1e-6); // and far below any motion
}

} // namespace
} // namespace acceld::calib
