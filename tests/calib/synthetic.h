// SPDX-License-Identifier: MIT
// Recordings with a known truth for the calibration tests: synthetic poses generated here, or the
// simulator's physics (paper-like error model, datasheet noise).
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "calib/model.h"
#include "calib/reading.h"
#include "calib/recording.h"
#include "sim/physics.h"

namespace acceld::calib::testing {

struct Truth {
    Mat3 M; // h = b + M g
    Vec3 b;
    Mat3 K() const { return M.inverse(); }
};

// A sensor with scale ~`lsb` per g, cross terms up to a few percent and a bias of tens of counts.
inline Truth example_truth(double lsb = 256.0)
{
    Truth t;
    t.M << 1.03, 0.021, -0.034, 0.045, 0.97, 0.012, -0.018, 0.052, 1.01;
    t.M *= lsb;
    t.b = Vec3(11.0, -7.5, 31.0) * lsb / 256.0;
    return t;
}

// Poses held `hold` samples with `move` moving samples between them, at 100 Hz, with white noise of
// `noise` raw units per axis (0: exact data). Moving samples follow a great-circle path with an extra
// wobble, so they are never still.
inline Recording synthetic_recording(const Truth& truth, const std::vector<Vec3>& poses, double noise,
    uint64_t seed, size_t hold = 300, size_t move = 150)
{
    Recording rec;
    rec.source = "synthetic";
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    auto emit = [&](const Vec3& g) {
        Vec3 h = truth.b + truth.M * g;
        if (noise > 0)
            h += noise * Vec3(n01(rng), n01(rng), n01(rng));
        rec.t.push_back(static_cast<double>(rec.h.size()) * 0.01);
        rec.h.push_back(h);
    };
    for (size_t p = 0; p < poses.size(); ++p) {
        const Vec3 u = poses[p].normalized();
        for (size_t i = 0; i < hold; ++i)
            emit(u);
        if (p + 1 == poses.size())
            break;
        const Vec3 v = poses[p + 1].normalized();
        for (size_t i = 1; i <= move; ++i) {
            const double s = static_cast<double>(i) / static_cast<double>(move + 1);
            const Vec3 dir
                = ((1 - s) * u + s * v + 0.3 * std::sin(3.14159 * s) * u.cross(v + Vec3(0.1, 0.2, 0.3)))
                      .normalized();
            emit(dir * (1.0 + 0.2 * std::sin(6.28318 * 3 * s)));
        }
    }
    return rec;
}

inline std::vector<Vec3> six_faces()
{
    return { Vec3(0, -1, 0), Vec3(0, 0, -1), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(-1, 0, 0), Vec3(0, 0, 1) };
}

// The six faces, the 12 edges and the 8 corners of a box (26 well-spread directions).
inline std::vector<Vec3> box_poses(size_t n = 26)
{
    std::vector<Vec3> out;
    for (const auto& d : sim::calibration_poses(static_cast<int>(std::min<size_t>(n, 26))))
        out.push_back(d);
    return out;
}

// sim::record output as a Recording in counts.
inline Recording from_sim(const std::vector<sim::RecordedSample>& samples, const char* source = "simulated")
{
    Recording rec;
    rec.source = source;
    rec.units = Units::kCounts;
    for (const auto& s : samples) {
        rec.t.push_back(s.t_s);
        rec.h.push_back(s.counts);
    }
    return rec;
}

// The six faces as a person places them: each turned by `deg` about a random axis square to it.
inline std::vector<Vec3> hand_placed_faces(double deg, uint64_t seed)
{
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    std::vector<Vec3> out;
    for (const Vec3& f : six_faces()) {
        Vec3 axis = f.cross(Vec3(n01(rng), n01(rng), n01(rng))).normalized();
        out.push_back(Eigen::AngleAxisd(deg * 3.14159265358979 / 180.0, axis) * f);
    }
    return out;
}

// `motion` sampled at `rate_hz` through `model`'s h = b + M g (counts at the model's scale), with white
// noise of `noise_g` per axis, then given in `units`: counts (rounded to whole counts), g or m/s^2 (not
// rounded). Returns the truth per sample alongside.
struct SampledRecording {
    Recording rec;
    std::vector<bool> is_static;
    std::vector<Vec3> truth_g;
    double per_g = 1; // raw units per g of the output
};
inline SampledRecording sample_motion(const sim::Motion& motion, const sim::ErrorModel& model, double rate_hz,
    double seconds, double noise_g, Units units, uint64_t seed)
{
    SampledRecording out;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01(0.0, 1.0);
    const double counts_per_g = model.scale.mean();
    const double unit = units == Units::kCounts ? 1.0
        : units == Units::kG                    ? 1.0 / counts_per_g
                                                : 9.80665 / counts_per_g;
    out.per_g = counts_per_g * unit;
    out.rec.source = "simulated";
    out.rec.units = units;
    const auto n = static_cast<size_t>(seconds * rate_hz);
    for (size_t k = 0; k < n; ++k) {
        const double t = static_cast<double>(k) / rate_hz;
        const auto t_ns = static_cast<int64_t>(std::llround(t * 1e9));
        const Vec3 g = motion.specific_force_g(t_ns);
        Vec3 h = model.apply(g) + noise_g * counts_per_g * Vec3(n01(rng), n01(rng), n01(rng));
        if (units == Units::kCounts)
            h = h.array().round().matrix();
        out.rec.t.push_back(t);
        out.rec.h.push_back(h * unit);
        out.is_static.push_back(motion.is_static(t_ns));
        out.truth_g.push_back(g);
    }
    return out;
}

// The six-pose acceptance recording: six faces placed by hand with `placement_deg` of error, held 8 s with
// 2 s moves and hand tremor, 2 mg of noise, through the paper's error model of `seed`.
struct HandPlacedFaces {
    sim::ErrorModel model;
    SampledRecording sampled;
};
inline HandPlacedFaces hand_placed_face_recording(
    double placement_deg, double rate_hz, Units units, uint64_t seed)
{
    HandPlacedFaces out { sim::ErrorModel::paper_like(seed), {} };
    sim::PoseSequence::Options o;
    o.hold_s = 8.0;
    o.move_s = 2.0;
    o.loop = false;
    o.tremor_g = 0.02;
    o.tremor_seed = seed;
    const sim::PoseSequence faces(hand_placed_faces(placement_deg, seed), o);
    out.sampled = sample_motion(faces, out.model, rate_hz, faces.period_s() + 1.0, 0.002, units, seed);
    return out;
}

// The paper's three pitch/roll sweeps through `model`, at 100 Hz.
inline std::vector<sim::RecordedSample> paper_sweeps(const sim::ErrorModel& model, uint64_t seed)
{
    const sim::TiltSweep sweep(2.0, 1.0, false);
    return sim::record(sweep, model, 100.0, sweep.period_s() + 1.0, seed);
}

struct TiltRms {
    double pitch = 0, roll = 0;
};

// RMS pitch and roll error over the still samples of `sweeps`, calibrated by coefficients in counts.
inline TiltRms sweep_tilt(
    const std::vector<sim::RecordedSample>& sweeps, const Coefficients& counts_coefficients)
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

} // namespace acceld::calib::testing
