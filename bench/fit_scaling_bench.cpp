// SPDX-License-Identifier: MIT
// How the fit's time grows with the number of still samples: simulated 18-pose recordings (the paper's
// error model, datasheet noise, 100 Hz) holding 10k, 100k and 1M still samples, through static detection
// and each method. CPU time of this thread, best of a few runs; figures only, nothing is asserted.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

#include "calib/calibrator.h"
#include "sim/physics.h"

namespace {

using namespace acceld;

double thread_cpu_s()
{
    timespec ts {};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

calib::Recording recording_with(size_t still_samples)
{
    constexpr double kRate = 100;
    constexpr int kPoses = 18;
    sim::PoseSequence::Options o;
    o.hold_s = static_cast<double>(still_samples) / (kPoses * kRate);
    o.move_s = 1.5;
    o.loop = false;
    o.tremor_g = 0.02;
    o.tremor_seed = 7;
    const sim::PoseSequence motion(sim::calibration_poses(kPoses), o);
    const auto samples = sim::record(motion, sim::ErrorModel::paper_like(7), kRate, motion.period_s(), 7);
    calib::Recording rec;
    rec.source = "simulated";
    rec.units = calib::Units::kCounts;
    rec.t.reserve(samples.size());
    rec.h.reserve(samples.size());
    for (const auto& s : samples) {
        rec.t.push_back(s.t_s);
        rec.h.push_back(s.counts);
    }
    return rec;
}

// Best CPU time of `runs` calls of f, in seconds.
template <typename F> double best_of(int runs, F&& f)
{
    double best = 1e300;
    for (int i = 0; i < runs; ++i) {
        const double t0 = thread_cpu_s();
        f();
        best = std::min(best, thread_cpu_s() - t0);
    }
    return best;
}

} // namespace

int main(int argc, char** argv)
{
    // A list of still-sample counts may be given; the default is the three of the table.
    std::vector<size_t> sizes;
    for (int i = 1; i < argc; ++i)
        sizes.push_back(static_cast<size_t>(std::strtoull(argv[i], nullptr, 10)));
    if (sizes.empty())
        sizes = { 10'000, 100'000, 1'000'000 };
    std::printf("%-10s %-10s %-9s | %-12s | %-12s %-12s %-12s | %-14s %-10s\n", "still", "static", "poses",
        "detect (ms)", "auto (ms)", "pso (ms)", "six-pos (ms)", "auto ns/sample", "auto iters");
    for (const size_t n : sizes) {
        const calib::Recording rec = recording_with(n);
        calib::CalibrationOptions o;
        const int runs = n >= 1'000'000 ? 2 : 5;
        Result<calib::PreparedData> data = calib::prepare(rec, o);
        if (!data) {
            std::printf("%zu: %s\n", n, data.error().message().c_str());
            return 1;
        }
        const double detect = best_of(runs, [&] { data = calib::prepare(rec, o); });
        double times[3] = {};
        int iterations = 0;
        const calib::Method methods[3]
            = { calib::Method::kAutomatic, calib::Method::kPso, calib::Method::kSixPosition };
        for (int m = 0; m < 3; ++m) {
            o.method = methods[m];
            times[m] = best_of(runs, [&] {
                const auto r = calib::fit(data.value(), o);
                if (!r) {
                    std::printf("%s: %s\n", std::string(calib::method_name(methods[m])).c_str(),
                        r.error().message().c_str());
                    std::exit(1);
                }
                if (m == 0)
                    iterations = r->iterations;
            });
        }
        const size_t used = data->static_samples.size();
        std::printf("%-10zu %-10zu %-9zu | %12.2f | %12.2f %12.2f %12.2f | %14.1f %10d\n", n, used,
            data->poses, 1e3 * detect, 1e3 * times[0], 1e3 * times[1], 1e3 * times[2],
            1e9 * times[0] / static_cast<double>(used), iterations);
    }
    return 0;
}
