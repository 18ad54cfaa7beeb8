// SPDX-License-Identifier: MIT
// Figures for the sampling path: RingBuffer push and read (alone and with readers on other threads),
// and the sampler's cost to service the simulated ADXL345 per second of 40 Hz output.
#include <atomic>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/clock.h"
#include "common/ring_buffer.h"
#include "driver/sample.h"
#include "driver/sampler.h"
#include "sim/simulated_adxl345.h"

namespace {

using acceld::RingBuffer;
using acceld::driver::Sample;

void BM_RingBufferPush(benchmark::State& state)
{
    RingBuffer<Sample> ring(static_cast<size_t>(state.range(0)));
    Sample s;
    for (auto _ : state) {
        ++s.seq;
        ring.push(s);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RingBufferPush)->Arg(1024)->Arg(1 << 16);

void BM_RingBufferRead(benchmark::State& state)
{
    RingBuffer<Sample> ring(4096);
    for (uint64_t i = 0; i < 4096; ++i) {
        Sample s;
        s.seq = i;
        ring.push(s);
    }
    uint64_t pos = 0;
    Sample out;
    for (auto _ : state) {
        benchmark::DoNotOptimize(ring.read(pos, out));
        pos = (pos + 1) % 4096;
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RingBufferRead);

// Push cost while `range(0)` reader threads poll the newest item continuously.
void BM_RingBufferPushWithReaders(benchmark::State& state)
{
    RingBuffer<Sample> ring(4096);
    std::atomic<bool> stop { false };
    std::vector<std::thread> readers;
    for (int64_t r = 0; r < state.range(0); ++r)
        readers.emplace_back([&] {
            Sample out;
            while (!stop.load(std::memory_order_relaxed))
                benchmark::DoNotOptimize(ring.latest(out));
        });
    Sample s;
    for (auto _ : state) {
        ++s.seq;
        ring.push(s);
    }
    stop = true;
    for (auto& t : readers)
        t.join();
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RingBufferPushWithReaders)->Arg(1)->Arg(3)->UseRealTime();

// One simulated second at 40 Hz output (200 Hz native, 20 watermark interrupts) through the whole
// sampler: I2C transfers to the simulator, timestamps, averaging, ring pushes.
void BM_SamplerSimulatedSecond(benchmark::State& state)
{
    acceld::ManualClock clock;
    acceld::sim::SimConfig config;
    config.error_model = acceld::sim::ErrorModel::ideal().with_noise();
    acceld::sim::SimulatedAdxl345 sim(clock, config);
    RingBuffer<Sample> ring(1 << 12);
    acceld::driver::SamplerConfig sc;
    sc.sleep = [&](int64_t ns) { clock.advance_ns(ns); };
    acceld::driver::Sampler sampler(sim, sc, clock, ring, &sim.int_line(1));
    sampler.step(0);
    for (auto _ : state) {
        for (int i = 0; i < 200; ++i) {
            clock.advance_ns(5'000'000);
            sim.update();
            sampler.step(0);
        }
    }
    state.counters["output_samples"] = static_cast<double>(sampler.status().counters.output_samples);
    state.SetItemsProcessed(state.iterations() * 40);
}
BENCHMARK(BM_SamplerSimulatedSecond)->Unit(benchmark::kMicrosecond);

} // namespace

BENCHMARK_MAIN();
