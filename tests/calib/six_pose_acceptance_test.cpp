// SPDX-License-Identifier: MIT
// Six faces placed by hand, the common real recording: auto against the 9-parameter optimum of the same
// still samples (|g|) and against six-position (tilt over the paper's sweeps), across placement error, rate
// and units. Each case prints its figures.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "calib/calibrator.h"
#include "calib/least_squares.h"
#include "tests/calib/synthetic.h"

namespace acceld::calib {
namespace {

TEST(SixPoseAcceptance, AutoOnHandPlacedFacesReachesTheOptimumAndTiltsNoWorseThanSixPosition)
{
    std::printf(
        "| placement (deg) | rate (Hz) | units | std abs(g) auto / 9-par. optimum | ratio (<= 1.05) | "
        "six-position ratio | pitch RMS auto / six-pos. (deg) | roll RMS auto / six-pos. (deg) | held |\n");
    double worst_ratio = 0, sum_auto = 0, sum_six = 0;
    int case_index = 0, better = 0;
    for (const double placement : { 1.0, 3.0, 5.0 }) {
        for (const double rate : { 5.0, 40.0, 200.0 }) {
            for (const Units units : { Units::kCounts, Units::kG, Units::kMetresPerS2 }) {
                const uint64_t seed = 100 + static_cast<uint64_t>(case_index++);
                const testing::HandPlacedFaces recording
                    = testing::hand_placed_face_recording(placement, rate, units, seed);
                const sim::ErrorModel& model = recording.model;
                const testing::SampledRecording& sampled = recording.sampled;
                CalibrationOptions options;
                auto data = prepare(sampled.rec, options);
                ASSERT_TRUE(data.ok()) << data.error().message();
                auto automatic = fit(data.value(), options);
                ASSERT_TRUE(automatic.ok()) << automatic.error().message();
                options.method = Method::kSixPosition;
                auto six = fit(data.value(), options);
                ASSERT_TRUE(six.ok()) << six.error().message();

                // The 9-parameter optimum of these samples, by LM from the truth (in the recording's units).
                const double unit = sampled.per_g / model.scale.mean(); // output units per count
                Coefficients truth;
                truth.K = model.true_K() / unit;
                truth.b = model.true_b() * unit;
                const PolishResult optimum
                    = polish_levenberg_marquardt(data->static_samples, Gauge::kSymmetric, truth);
                const double floor = magnitude_stats(data->static_samples, optimum.coefficients).std;
                const double ratio = automatic->mag_std_after / floor;
                const double six_ratio = six->mag_std_after / floor;
                worst_ratio = std::max(worst_ratio, ratio);

                const auto sweeps = testing::paper_sweeps(model, seed + 1000);
                auto in_counts = [&](Coefficients c) {
                    c.K *= unit;
                    c.b /= unit;
                    return c;
                };
                const testing::TiltRms a = testing::sweep_tilt(sweeps, in_counts(automatic->coefficients));
                const testing::TiltRms s = testing::sweep_tilt(sweeps, in_counts(six->coefficients));
                // The frame six faces allow: six-position's K (its differences of opposite faces carry no
                // bias) with the bias the magnitudes give.
                Coefficients faces_frame = six->coefficients;
                faces_frame.b = automatic->coefficients.b;
                const testing::TiltRms f = testing::sweep_tilt(sweeps, in_counts(faces_frame));
                int held = 0;
                for (ParameterState p : automatic->parameter_states)
                    held += p == ParameterState::kHeld ? 1 : 0;
                std::printf(
                    "| %.0f | %.0f | %s | %.5f / %.5f | %.4f | %.3f | %.3f / %.3f | %.3f / %.3f | %d |\n",
                    placement, rate, std::string(units_name(units)).c_str(), automatic->mag_std_after, floor,
                    ratio, six_ratio, a.pitch, s.pitch, a.roll, s.roll, held);
                EXPECT_EQ(automatic->intervals.size(), 6u);
                EXPECT_EQ(automatic->faces_found, 6);
                EXPECT_TRUE(automatic->rotation_aligned);
                EXPECT_EQ(held, 3); // the three cross terms
                EXPECT_FALSE(automatic->held_reason.empty());
                EXPECT_LE(ratio, 1.05);
                // Six faces cannot determine the cross terms or the rotation: both methods take them from
                // the faces assumed square, auto as well as that frame allows. On one recording
                // six-position's bias error may offset the frame's by chance (docs/CALIBRATION.md): auto is
                // better over the matrix, never much worse on one.
                EXPECT_NEAR(a.pitch, f.pitch, 0.05 * f.pitch);
                EXPECT_NEAR(a.roll, f.roll, 0.05 * f.roll);
                EXPECT_LE(a.pitch, 1.25 * s.pitch);
                EXPECT_LE(a.roll, 1.25 * s.roll);
                sum_auto += a.pitch * a.pitch + a.roll * a.roll;
                sum_six += s.pitch * s.pitch + s.roll * s.roll;
                better += a.pitch <= s.pitch && a.roll <= s.roll ? 1 : 0;
            }
        }
    }
    std::printf("worst ratio to the optimum: %.4f; tilt RMS over the matrix auto %.3f deg, six-position %.3f "
                "deg; auto no worse in both pitch and roll on %d of %d recordings\n",
        worst_ratio, std::sqrt(sum_auto / (2.0 * case_index)), std::sqrt(sum_six / (2.0 * case_index)),
        better, case_index);
    EXPECT_LE(sum_auto, sum_six);
}

} // namespace
} // namespace acceld::calib
