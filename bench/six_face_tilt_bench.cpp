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

struct TiltRms {
    double pitch = 0, roll = 0;
};

// RMS pitch and roll error over the still samples of the paper's three sweeps.
TiltRms sweep_tilt(const std::vector<sim::RecordedSample>& sweeps, const Coefficients& counts_coefficients)
{
    double sp = 0, sr = 0;
    size_t n = 0;
    for (const auto& s : sweeps) {
        if (!s.is_static)
            continue;
        const Tilt m = tilt_of(counts_coefficients.apply(s.counts)), t = tilt_of(s.truth_g);
        double dr = m.roll_deg - t.roll_deg;
        dr -= 360.0 * std::round(dr / 360.0);
        sp += (m.pitch_deg - t.pitch_deg) * (m.pitch_deg - t.pitch_deg);
        sr += dr * dr;
        ++n;
    }
    return { std::sqrt(sp / static_cast<double>(n)), std::sqrt(sr / static_cast<double>(n)) };
}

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
                    const sim::ErrorModel model = sim::ErrorModel::paper_like(seed);
                    sim::PoseSequence::Options o;
                    o.hold_s = 8.0;
                    o.move_s = 2.0;
                    o.loop = false;
                    o.tremor_g = 0.02;
                    o.tremor_seed = seed;
                    const sim::PoseSequence faces(testing::hand_placed_faces(placement, seed), o);
                    const auto sampled = testing::sample_motion(
                        faces, model, rate, faces.period_s() + 1.0, 0.002, units, seed);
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
                    const sim::TiltSweep sweep(2.0, 1.0, false);
                    const auto sweeps = sim::record(sweep, model, 100.0, sweep.period_s() + 1.0, seed + 1000);
                    TiltRms t[kVariants];
                    for (int i = 0; i < kVariants; ++i) {
                        Coefficients c = v[i];
                        c.K *= unit;
                        c.b /= unit;
                        t[i] = sweep_tilt(sweeps, c);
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
