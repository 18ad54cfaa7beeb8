// SPDX-License-Identifier: MIT
// Speed of the calibration engine: Standard PSO on 2,000 samples, the whole fit of imu_tk's Xsens
// recording (parsing included) and static detection. Single-threaded; figures only.
#include <benchmark/benchmark.h>

#include "calib/calibrator.h"
#include "calib/pso.h"
#include "sim/physics.h"

namespace {

using namespace acceld;

// 2,000 static samples from a simulated 18-pose recording (the paper's error model, datasheet noise).
const calib::FitPoints& two_thousand_samples()
{
    static const calib::FitPoints points = [] {
        const auto model = sim::ErrorModel::paper_like(3);
        sim::PoseSequence::Options o;
        o.loop = false;
        const sim::PoseSequence motion(sim::calibration_poses(18), o);
        const auto samples = sim::record(motion, model, 100.0, motion.period_s(), 3);
        std::vector<Eigen::Vector3d> still;
        for (const auto& s : samples)
            if (s.is_static)
                still.push_back(s.counts);
        calib::FitPoints p;
        const size_t step = still.size() / 2000;
        for (size_t i = 0; i < 2000; ++i)
            p.add(still[i * step], 1.0);
        return p;
    }();
    return points;
}

void BM_PsoOn2000Samples(benchmark::State& state)
{
    const calib::FitPoints& points = two_thousand_samples();
    const calib::InitialEstimate est = calib::estimate_from_data(points);
    const calib::Bounds bounds = calib::search_bounds(calib::Gauge::kSymmetric, est);
    uint64_t seed = 1;
    long iterations = 0;
    for (auto _ : state) {
        const calib::PsoResult r = calib::minimize_pso(
            [&](std::span<const double> p) {
                return calib::fitness(points, calib::from_parameters(calib::Gauge::kSymmetric, p));
            },
            bounds, {}, seed++);
        iterations += r.iterations;
        benchmark::DoNotOptimize(r.best_value);
    }
    state.counters["pso_iterations"]
        = benchmark::Counter(static_cast<double>(iterations), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_PsoOn2000Samples)->Unit(benchmark::kMillisecond);

// The same 2,000 samples reduced to their interval means, as the engine fits them.
void BM_PsoOnIntervalMeansOf2000Samples(benchmark::State& state)
{
    const calib::FitPoints& raw = two_thousand_samples();
    calib::FitPoints means;
    // Consecutive samples of one pose are contiguous: group by distance from the previous sample.
    Eigen::Vector3d sum = raw.point(0);
    double n = 1;
    for (size_t i = 1; i <= raw.size(); ++i) {
        if (i == raw.size() || (raw.point(i) - raw.point(i - 1)).norm() > 20) {
            means.add(sum / n, n);
            if (i == raw.size())
                break;
            sum.setZero();
            n = 0;
        }
        sum += raw.point(i);
        n += 1;
    }
    const calib::InitialEstimate est = calib::estimate_from_data(means);
    const calib::Bounds bounds = calib::search_bounds(calib::Gauge::kSymmetric, est);
    uint64_t seed = 1;
    for (auto _ : state) {
        const calib::PsoResult r = calib::minimize_pso(
            [&](std::span<const double> p) {
                return calib::fitness(means, calib::from_parameters(calib::Gauge::kSymmetric, p));
            },
            bounds, {}, seed++);
        benchmark::DoNotOptimize(r.best_value);
    }
    state.counters["means"] = static_cast<double>(means.size());
}
BENCHMARK(BM_PsoOnIntervalMeansOf2000Samples)->Unit(benchmark::kMillisecond);

void BM_ParseXsens(benchmark::State& state)
{
    for (auto _ : state) {
        auto rec = calib::load_recording(ACCELD_TEST_DATA_DIR "/xsens_acc.mat");
        benchmark::DoNotOptimize(rec.ok());
    }
}
BENCHMARK(BM_ParseXsens)->Unit(benchmark::kMillisecond);

void BM_StaticDetectionXsens(benchmark::State& state)
{
    auto rec = calib::load_recording(ACCELD_TEST_DATA_DIR "/xsens_acc.mat");
    for (auto _ : state) {
        auto a = calib::detect_static_intervals(rec.value(), {});
        benchmark::DoNotOptimize(a.ok());
    }
}
BENCHMARK(BM_StaticDetectionXsens)->Unit(benchmark::kMillisecond);

void BM_WholeFitXsensIncludingParsing(benchmark::State& state)
{
    const auto method = static_cast<calib::Method>(state.range(0));
    for (auto _ : state) {
        auto rec = calib::load_recording(ACCELD_TEST_DATA_DIR "/xsens_acc.mat");
        calib::CalibrationOptions o;
        o.method = method;
        auto r = calib::calibrate(rec.value(), o);
        benchmark::DoNotOptimize(r.ok());
    }
    state.SetLabel(std::string(calib::method_name(method)));
}
BENCHMARK(BM_WholeFitXsensIncludingParsing)
    ->Arg(static_cast<int>(calib::Method::kAutomatic))
    ->Arg(static_cast<int>(calib::Method::kPso))
    ->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
