// SPDX-License-Identifier: MIT
// Tilt after a six-face calibration, auto against six-position, over many hand-placed recordings (the
// acceptance matrix of calib.SixPoseAcceptance with more seeds). Two references say where the error comes
// from: six-position's frame with auto's bias (what the faces as placed allow), and the true K with auto's
// bias (what is left once the placement costs nothing). Prints figures; asserts nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "calib/calibrator.h"
#include "tests/calib/synthetic.h"

namespace {

using namespace acceld;
using namespace acceld::calib;

enum Variant { kAuto, kSix, kSixFrameAutoBias, kTrueKAutoBias, kVariants };
constexpr const char* kVariantNames[kVariants]
    = { "auto", "six-position", "six-position's K, auto's b", "true K, auto's b" };

struct Tally {
    double sum_sq = 0; // pitch^2 + roll^2 over the recordings
    int no_worse_both = 0; // pitch and roll each <= six-position's
    int no_worse_combined = 0; // pitch^2 + roll^2 <= six-position's
    double worst_angle_ratio = 0; // the larger of pitch and roll over six-position's
};

} // namespace

int main(int argc, char** argv)
{
    const int per_cell = argc > 1 ? std::max(1, std::atoi(argv[1])) : 10;
    std::printf("six hand-placed faces, 8 s holds, 2 mg noise, the paper's error model; %d recordings per "
                "placement x rate x units cell\n\n",
        per_cell);
    std::printf("| placement (deg) | recordings | method | tilt RMS (deg) | no worse than six-position on "
                "both angles | on pitch^2 + roll^2 | worst angle / six-position's "
                "|\n|---|---|---|---|---|---|---|\n");
    int recordings_total = 0;
    uint64_t seed = 100;
    for (const double placement : { 1.0, 3.0, 5.0 }) {
        Tally tally[kVariants];
        int recordings = 0;
        for (int rep = 0; rep < per_cell; ++rep) {
            for (const double rate : { 5.0, 40.0, 200.0 }) {
                for (const Units units : { Units::kCounts, Units::kG, Units::kMetresPerS2 }) {
                    ++seed;
                    const testing::HandPlacedFaces recording
                        = testing::hand_placed_face_recording(placement, rate, units, seed);
                    const sim::ErrorModel& model = recording.model;
                    const testing::SampledRecording& sampled = recording.sampled;
                    CalibrationOptions options;
                    auto data = prepare(sampled.rec, options);
                    if (!data) {
                        std::printf("seed %llu: %s\n", static_cast<unsigned long long>(seed),
                            data.error().message().c_str());
                        continue;
                    }
                    auto automatic = fit(data.value(), options);
                    options.method = Method::kSixPosition;
                    auto six = fit(data.value(), options);
                    if (!automatic || !six) {
                        std::printf("seed %llu: a fit was refused\n", static_cast<unsigned long long>(seed));
                        continue;
                    }
                    const double unit = sampled.per_g / model.scale.mean(); // output units per count
                    Coefficients v[kVariants];
                    v[kAuto] = automatic->coefficients;
                    v[kSix] = six->coefficients;
                    v[kSixFrameAutoBias] = six->coefficients;
                    v[kSixFrameAutoBias].b = automatic->coefficients.b;
                    v[kTrueKAutoBias] = automatic->coefficients;
                    v[kTrueKAutoBias].K = model.true_K() / unit;
                    const auto sweeps = testing::paper_sweeps(model, seed + 1000);
                    testing::TiltRms t[kVariants];
                    for (int i = 0; i < kVariants; ++i) {
                        Coefficients c = v[i];
                        c.K *= unit;
                        c.b /= unit;
                        t[i] = testing::sweep_tilt(sweeps, c);
                    }
                    const double six_sq = t[kSix].pitch * t[kSix].pitch + t[kSix].roll * t[kSix].roll;
                    for (int i = 0; i < kVariants; ++i) {
                        const double sq = t[i].pitch * t[i].pitch + t[i].roll * t[i].roll;
                        tally[i].sum_sq += sq;
                        tally[i].no_worse_both += t[i].pitch <= t[kSix].pitch && t[i].roll <= t[kSix].roll;
                        tally[i].no_worse_combined += sq <= six_sq;
                        tally[i].worst_angle_ratio = std::max(tally[i].worst_angle_ratio,
                            std::max(t[i].pitch / t[kSix].pitch, t[i].roll / t[kSix].roll));
                    }
                    ++recordings;
                }
            }
        }
        recordings_total += recordings;
        for (int i = 0; i < kVariants; ++i) {
            if (i == kSix) {
                std::printf("| %.0f | %d | %s | %.3f | | | |\n", placement, recordings, kVariantNames[i],
                    std::sqrt(tally[i].sum_sq / (2.0 * recordings)));
                continue;
            }
            std::printf("| %.0f | %d | %s | %.3f | %d (%.0f %%) | %d (%.0f %%) | %.3f |\n", placement,
                recordings, kVariantNames[i], std::sqrt(tally[i].sum_sq / (2.0 * recordings)),
                tally[i].no_worse_both, 100.0 * tally[i].no_worse_both / recordings,
                tally[i].no_worse_combined, 100.0 * tally[i].no_worse_combined / recordings,
                tally[i].worst_angle_ratio);
        }
    }
    std::printf("\n%d recordings\n", recordings_total);
    return 0;
}
