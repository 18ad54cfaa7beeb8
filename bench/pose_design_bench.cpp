// SPDX-License-Identifier: MIT
// Poses needed by the adaptive calibration session against the fixed twelve (six faces, six edges) for the
// same standard errors, over simulated sensors (the paper's error model, the datasheet's noise, seeded).
// Prints figures; asserts nothing.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "calib/pose_design.h"
#include "daemon/calibration_session.h"
#include "sim/physics.h"

namespace {

using namespace acceld;

constexpr int kRateHz = 40; // the daemon's default output rate
constexpr int kSensors = 20;
double g_capture_s = 2.5; // the daemon's default capture time

struct Run {
    size_t poses = 0;
    std::vector<double> standard_errors;
    calib::Coefficients estimate;
};

// Puts the simulated sensor where the session asks, moving it in between, until the session is done.
Run run_session(const daemon::SessionOptions& options, const sim::ErrorModel& model, uint64_t seed)
{
    daemon::CalibrationSession session(options);
    int64_t t = 1'000'000'000;
    session.start(t);
    const int64_t period = 1'000'000'000 / kRateHz;
    const Eigen::Vector3d noise = model.noise_rms(kRateHz);
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01;
    std::vector<daemon::SessionProgress> out;
    uint64_t seq = 0;
    bool done = false;
    const auto feed = [&](const Eigen::Vector3d& g, double shake) {
        Eigen::Vector3d c = model.apply(g);
        for (int k = 0; k < 3; ++k)
            c[k] += (noise[k] + shake) * n01(rng);
        const Eigen::Vector3d q = sim::quantize_full_res(c, 2);
        driver::Sample s;
        s.seq = seq++;
        s.mono_ns = t += period;
        for (int k = 0; k < 3; ++k)
            s.counts[static_cast<size_t>(k)] = q[k];
        out.clear();
        return session.feed(s, out);
    };
    for (int pose = 0; pose < 40 && !done; ++pose) {
        const auto dir = session.requested_direction();
        if (!dir)
            break;
        for (int i = 0; i < kRateHz; ++i)
            feed(Eigen::Vector3d(0.3, 0.2, 0.9).normalized(), 30.0);
        for (int i = 0; i < 2 * g_capture_s * kRateHz && !done; ++i)
            done = feed(*dir, 0.0);
    }
    return { session.poses().size(), session.standard_errors(), session.estimate() };
}

// The worst standard error of each class (bias in g, scale and cross terms relative): the targets that
// the fixed set reaches.
calib::ErrorTargets reached(const Run& r)
{
    const std::vector<double> rel = calib::relative_errors(r.estimate, r.standard_errors);
    calib::ErrorTargets t { 0, 0, 0 };
    for (size_t i = 0; i < rel.size(); ++i) {
        double& worst = i < 3 ? t.bias_g : i < 6 ? t.scale : t.cross;
        worst = std::max(worst, rel[i]);
    }
    return t;
}

// The worst standard error of all nine in mg at 1 g (bias in mg; scale and cross terms relative, x 1000):
// the error a reading can take from one parameter, the measure the default targets share (1 mg each).
double worst_mg(const calib::ErrorTargets& t)
{
    return 1e3 * std::max({ t.bias_g, t.scale, t.cross });
}

struct Tally {
    std::vector<size_t> poses;
    int met = 0;
    int fewer_than_fixed = 0;
};

void summary(const char* what, const Tally& tally)
{
    std::vector<size_t> v = tally.poses;
    std::sort(v.begin(), v.end());
    double mean = 0;
    for (size_t x : v)
        mean += static_cast<double>(x);
    std::printf("  %-34s | %3zu %6zu %7.2f %4zu | %2d of %zu | %2d of %zu\n", what, v.front(),
        v[v.size() / 2], mean / static_cast<double>(v.size()), v.back(), tally.met, v.size(),
        tally.fewer_than_fixed, v.size());
}

} // namespace

void compare(double noise_factor, double capture_s)
{
    g_capture_s = capture_s;
    std::printf(
        "\n%d simulated ADXL345s (paper-like errors, %.0fx the datasheet noise at %d Hz), %.1f s captures\n",
        kSensors, noise_factor, kRateHz, g_capture_s);
    constexpr calib::PoseCriterion kCriteria[] = { calib::PoseCriterion::kDOptimal,
        calib::PoseCriterion::kAOptimal, calib::PoseCriterion::kEOptimal, calib::PoseCriterion::kWorstError };
    // Per criterion: poses to reach the fixed twelve's worst error (all nine alike), and its worst per class.
    Tally worst_tally[4], class_tally[4], default_tally[4];
    std::vector<double> fixed_worst;
    std::printf("%-6s | %-31s | %-6s | poses to the fixed twelve's worst error: D / A / E / worst-error\n",
        "sensor", "fixed 12: bias mg scale% cross%", "worst");
    for (int k = 0; k < kSensors; ++k) {
        const uint64_t seed = 1000 + static_cast<uint64_t>(k);
        sim::ErrorModel model = sim::ErrorModel::paper_like(seed);
        model.noise_rms_100hz *= noise_factor;
        daemon::SessionOptions fixed;
        fixed.capture_s = g_capture_s;
        fixed.lsb_per_g = 256;
        fixed.poses = 12;
        const Run f = run_session(fixed, model, seed);
        const calib::ErrorTargets per_class = reached(f);
        const double w = worst_mg(per_class);
        fixed_worst.push_back(w);
        const calib::ErrorTargets uniform { w * 1e-3, w * 1e-3, w * 1e-3 };
        std::printf("%-6d | %8.3f %8.4f %8.4f      | %6.3f |", k, per_class.bias_g * 1e3,
            per_class.scale * 100, per_class.cross * 100, w);
        for (int c = 0; c < 4; ++c) {
            daemon::SessionOptions adaptive = fixed;
            adaptive.adaptive = true;
            adaptive.criterion = kCriteria[c];
            adaptive.poses = 26;
            adaptive.min_poses = 9; // no floor beyond what determines the parameters: the design alone
            adaptive.targets = uniform;
            const Run a = run_session(adaptive, model, seed);
            const bool met = calib::meets_targets(a.estimate, a.standard_errors, uniform);
            worst_tally[c].poses.push_back(a.poses);
            worst_tally[c].met += met ? 1 : 0;
            worst_tally[c].fewer_than_fixed += met && a.poses < 12 ? 1 : 0;
            std::printf(" %2zu%s", a.poses, met ? " " : "*");

            adaptive.targets = per_class;
            const Run b = run_session(adaptive, model, seed);
            const bool met_b = calib::meets_targets(b.estimate, b.standard_errors, per_class);
            class_tally[c].poses.push_back(b.poses);
            class_tally[c].met += met_b ? 1 : 0;
            class_tally[c].fewer_than_fixed += met_b && b.poses < 12 ? 1 : 0;

            daemon::SessionOptions by_default = fixed;
            by_default.adaptive = true;
            by_default.criterion = kCriteria[c];
            const Run d = run_session(by_default, model, seed);
            default_tally[c].poses.push_back(d.poses);
            default_tally[c].met
                += calib::meets_targets(d.estimate, d.standard_errors, by_default.targets) ? 1 : 0;
            default_tally[c].fewer_than_fixed += d.poses < 12 ? 1 : 0;
        }
        std::printf("\n");
    }
    std::sort(fixed_worst.begin(), fixed_worst.end());
    std::printf(
        "fixed twelve's worst standard error: %.3f to %.3f mg at 1 g (* : target not met by 26 poses)\n",
        fixed_worst.front(), fixed_worst.back());
    std::printf("  %-34s | min median  mean  max | met      | fewer than 12\n", "criterion, targets");
    for (int c = 0; c < 4; ++c) {
        const std::string name(calib::pose_criterion_name(kCriteria[c]));
        summary((name + ", fixed 12's worst error").c_str(), worst_tally[c]);
        summary((name + ", fixed 12's worst per class").c_str(), class_tally[c]);
        summary((name + ", default targets (10 to 12)").c_str(), default_tally[c]);
    }
}

int main()
{
    compare(1, 2.5); // the datasheet's part, the daemon's defaults
    compare(4, 1.0); // a noisy part (or mount), short captures
    return 0;
}
