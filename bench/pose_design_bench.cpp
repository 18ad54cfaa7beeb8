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

} // namespace

void compare(double noise_factor, double capture_s)
{
    g_capture_s = capture_s;
    std::printf(
        "\n%d simulated ADXL345s (paper-like errors, %.0fx the datasheet noise at %d Hz), %.1f s captures\n",
        kSensors, noise_factor, kRateHz, g_capture_s);
    std::printf("%-6s | %-28s | %-22s | %-22s\n", "sensor", "fixed 12: bias mg scale% cross%",
        "adaptive, same errors", "adaptive, default");
    std::vector<size_t> same, deflt;
    std::vector<double> fixed_ratio;
    for (int k = 0; k < kSensors; ++k) {
        const uint64_t seed = 1000 + static_cast<uint64_t>(k);
        sim::ErrorModel model = sim::ErrorModel::paper_like(seed);
        model.noise_rms_100hz *= noise_factor;
        daemon::SessionOptions fixed;
        fixed.capture_s = g_capture_s;
        fixed.lsb_per_g = 256;
        fixed.poses = 12;
        const Run f = run_session(fixed, model, seed);
        const calib::ErrorTargets t = reached(f);

        daemon::SessionOptions adaptive = fixed;
        adaptive.adaptive = true;
        adaptive.poses = 26;
        adaptive.min_poses = 9; // no floor beyond what determines the parameters: the design alone
        adaptive.targets = t;
        const Run a = run_session(adaptive, model, seed);

        daemon::SessionOptions by_default = fixed;
        by_default.adaptive = true;
        const Run d = run_session(by_default, model, seed);
        const std::vector<double> rel = calib::relative_errors(d.estimate, d.standard_errors);
        double worst = 0;
        for (size_t i = 0; i < rel.size(); ++i)
            worst = std::max(worst,
                rel[i]
                    / (i < 3        ? by_default.targets.bias_g
                            : i < 6 ? by_default.targets.scale
                                    : by_default.targets.cross));
        std::printf("%-6d | %8.3f %8.4f %8.4f    | %2zu poses%s | %2zu poses, worst %.2f of target\n", k,
            t.bias_g * 1e3, t.scale * 100, t.cross * 100, a.poses,
            calib::meets_targets(a.estimate, a.standard_errors, t) ? "  (met)     " : "  (not met) ", d.poses,
            worst);
        same.push_back(a.poses);
        deflt.push_back(d.poses);
    }
    const auto summary = [](std::vector<size_t> v) {
        std::sort(v.begin(), v.end());
        double mean = 0;
        for (size_t x : v)
            mean += static_cast<double>(x);
        std::printf("min %zu, median %zu, mean %.2f, max %zu", v.front(), v[v.size() / 2],
            mean / static_cast<double>(v.size()), v.back());
    };
    std::printf("adaptive poses for the fixed twelve's standard errors: ");
    summary(same);
    std::printf("\nadaptive poses for the default targets (1 mg, 0.1 %%, 1 mrad; at least 10): ");
    summary(deflt);
    std::printf("\n");
}

int main()
{
    compare(1, 2.5); // the datasheet's part, the daemon's defaults
    compare(4, 1.0); // a noisy part (or mount), short captures
    return 0;
}
