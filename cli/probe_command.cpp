// SPDX-License-Identifier: MIT
// accelctl probe: the bring-up tool. Opens the ADXL345 directly (or the simulated one), prints its
// DEVID, the configuration, the self-test verdict, a few seconds of samples and a noise summary.
#include "cli/probe_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/exit_codes.h"
#include "cli/option_checks.h"
#include "common/clock.h"
#include "common/ring_buffer.h"
#include "driver/adxl345.h"
#include "driver/i2c_dev_bus.h"
#include "driver/rate_plan.h"
#include "driver/sampler.h"
#include "sim/simulated_adxl345.h"

namespace acceld::cli {
namespace {

constexpr int64_t kStreamingDeadlineNs = 3 * kNsPerSecond; // from start to the first sample

struct ProbeOptions {
    std::string bus = "/dev/i2c-1";
    std::string address = "0x53";
    bool simulate = false;
    bool self_test = false;
    double seconds = 2;
    int rate_hz = 40;
    double supply_voltage = 3.3;
    bool json = false;
};

std::string hex_byte(unsigned value)
{
    char text[8];
    std::snprintf(text, sizeof text, "0x%02X", value & 0xFFu);
    return text;
}

int fail(int code, const std::string& message)
{
    std::cerr << "accelctl probe: " << message << '\n';
    return code;
}

struct Summary {
    size_t n = 0;
    std::array<double, 3> sum {};
    std::array<double, 3> sum_sq {};
    double norm_sum = 0;
    double norm_sum_sq = 0;

    void add(const driver::Sample& s, double norm)
    {
        ++n;
        for (size_t a = 0; a < 3; ++a) {
            sum[a] += s.counts[a];
            sum_sq[a] += s.counts[a] * s.counts[a];
        }
        norm_sum += norm;
        norm_sum_sq += norm * norm;
    }
    double mean(size_t a) const { return n ? sum[a] / static_cast<double>(n) : 0; }
    double stddev(size_t a) const
    {
        if (n < 2)
            return 0;
        const double m = mean(a);
        return std::sqrt(
            std::max(0.0, (sum_sq[a] - static_cast<double>(n) * m * m) / static_cast<double>(n - 1)));
    }
    double norm_mean() const { return n ? norm_sum / static_cast<double>(n) : 0; }
    double norm_std() const
    {
        if (n < 2)
            return 0;
        const double m = norm_mean();
        return std::sqrt(
            std::max(0.0, (norm_sum_sq - static_cast<double>(n) * m * m) / static_cast<double>(n - 1)));
    }
};

nlohmann::json self_test_json(const driver::SelfTestResult& r)
{
    nlohmann::json axes = nlohmann::json::object();
    const char* names[3] = { "x", "y", "z" };
    for (size_t a = 0; a < 3; ++a)
        axes[names[a]] = { { "delta_lsb", r.delta[a] }, { "min_lsb", r.min[a] }, { "max_lsb", r.max[a] },
            { "pass", r.axis_pass[a] } };
    return { { "pass", r.pass }, { "supply_voltage", r.supply_voltage }, { "axes", axes } };
}

int run_probe(const ProbeOptions& options)
{
    // Arguments first: a usage error is not an unavailable device.
    unsigned long address = 0;
    try {
        size_t used = 0;
        address = std::stoul(options.address, &used, 0);
        if (used != options.address.size())
            throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
        return fail(kExitUsage, "--address " + options.address + " is not a number (e.g. 0x53)");
    }
    if (address < 0x03 || address > 0x77)
        return fail(kExitUsage, "--address " + options.address + " is not a 7-bit I2C address (0x03..0x77)");
    auto plan = driver::plan_rate(options.rate_hz);
    if (!plan)
        return fail(kExitUsage, "--rate: " + plan.error().message());
    if (!(options.seconds >= 0) || options.seconds > 3600)
        return fail(kExitUsage, "--seconds must be between 0 and 3600");

    MonotonicClock clock;
    std::unique_ptr<driver::I2cBus> bus;
    sim::SimulatedAdxl345* simulated = nullptr;
    if (options.simulate) {
        sim::SimConfig config; // still and level, a perfect sensor with the datasheet's noise
        config.error_model = sim::ErrorModel::ideal().with_noise();
        config.seed = 1;
        auto device = std::make_unique<sim::SimulatedAdxl345>(clock, config);
        simulated = device.get();
        bus = std::move(device);
    } else {
        auto opened = driver::I2cDevBus::open(options.bus);
        if (!opened)
            return fail(kExitUnavailable, opened.error().message());
        bus = std::move(*opened);
    }
    const auto addr = static_cast<uint8_t>(address);

    driver::Adxl345 device(*bus, addr, clock);
    auto devid = device.probe();
    if (!devid)
        return fail(kExitUnavailable, devid.error().message());

    std::optional<driver::SelfTestResult> self_test;
    if (options.self_test) {
        auto result = device.self_test(driver::SelfTestOptions { options.supply_voltage, 16 });
        if (!result)
            return fail(kExitUnavailable, "self-test: " + result.error().message());
        self_test = *result;
    }

    driver::SamplerConfig config;
    config.address = addr;
    config.output_hz = options.rate_hz;
    const size_t capacity = static_cast<size_t>(options.seconds * options.rate_hz) + 64;
    RingBuffer<driver::Sample> ring(capacity);
    driver::InterruptSource* irq = simulated ? &simulated->int_line(1) : nullptr;
    driver::Sampler sampler(*bus, config, clock, ring, irq);

    const driver::SamplerStatus initial = sampler.status();
    const bool human = !options.json;
    if (human) {
        std::printf("ADXL345 at %s on %s: DEVID %s\n", hex_byte(addr).c_str(), bus->name().c_str(),
            hex_byte(*devid).c_str());
        std::printf("configuration: output %d Hz = %g Hz native (BW_RATE rate code %s) averaged over %g, "
                    "+-%d g %s (%g LSB/g), FIFO stream, watermark %d, %s\n",
            initial.plan.output_hz, initial.plan.native_hz, hex_byte(initial.plan.rate_code).c_str(),
            initial.plan.averaging, initial.range_g, initial.full_resolution ? "full resolution" : "10-bit",
            initial.lsb_per_g, initial.plan.watermark, initial.interrupt_name.c_str());
        if (self_test) {
            std::printf(
                "self-test at %.2f V: %s\n", self_test->supply_voltage, self_test->pass ? "PASS" : "FAIL");
            const char* names = "xyz";
            for (size_t a = 0; a < 3; ++a)
                std::printf("  %c: change %+8.1f LSB, limits %+.1f..%+.1f  %s\n", names[a],
                    self_test->delta[a], self_test->min[a], self_test->max[a],
                    self_test->axis_pass[a] ? "ok" : "OUT OF LIMITS");
        }
        std::printf(
            "%6s %9s %9s %9s %9s %8s %8s %8s %7s\n", "seq", "t_s", "x", "y", "z", "x_g", "y_g", "z_g", "|g|");
    }

    nlohmann::json samples = nlohmann::json::array();
    Summary summary;
    uint64_t cursor = 0;
    int64_t first_ns = 0;
    const int64_t start_ns = clock.now_ns();
    const auto duration_ns = static_cast<int64_t>(options.seconds * 1e9);
    const double lsb = initial.lsb_per_g;
    for (;;) {
        const int64_t now = clock.now_ns();
        if (now - start_ns >= duration_ns && (summary.n > 0 || options.seconds == 0))
            break;
        if (summary.n == 0 && now - start_ns >= std::max(duration_ns, kStreamingDeadlineNs)) {
            const driver::SamplerStatus st = sampler.status();
            return fail(kExitUnavailable,
                "no samples from " + hex_byte(addr) + " on " + bus->name() + " (sampler " + st.state_name
                    + (st.last_error.empty() ? "" : ": " + st.last_error) + ")");
        }
        sampler.step(50);
        driver::Sample s;
        for (;;) {
            const auto result = ring.read(cursor, s);
            if (result == RingBuffer<driver::Sample>::ReadResult::kOverwritten) {
                cursor = ring.oldest_position();
                continue;
            }
            if (result != RingBuffer<driver::Sample>::ReadResult::kOk)
                break;
            ++cursor;
            if (summary.n == 0)
                first_ns = s.mono_ns;
            const double t = static_cast<double>(s.mono_ns - first_ns) * 1e-9;
            const std::array<double, 3> g = { s.counts[0] / lsb, s.counts[1] / lsb, s.counts[2] / lsb };
            const double norm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
            summary.add(s, norm);
            if (human)
                std::printf("%6llu %9.4f %9.2f %9.2f %9.2f %8.4f %8.4f %8.4f %7.4f%s\n",
                    static_cast<unsigned long long>(s.seq), t, s.counts[0], s.counts[1], s.counts[2], g[0],
                    g[1], g[2], norm, (s.flags & driver::Sample::kAfterGap) ? "  (after a gap)" : "");
            else
                samples.push_back({ { "seq", s.seq }, { "t", t }, { "mono_ns", s.mono_ns },
                    { "counts", { s.counts[0], s.counts[1], s.counts[2] } }, { "g", { g[0], g[1], g[2] } },
                    { "norm_g", norm }, { "averaged", s.averaged }, { "flags", s.flags } });
        }
    }

    const driver::SamplerStatus st = sampler.status();
    const auto& c = st.counters;
    if (human) {
        std::printf("summary: %zu samples; mean %.2f %.2f %.2f LSB; std %.3f %.3f %.3f LSB; mean |g| %.4f g "
                    "(std %.4f)\n",
            summary.n, summary.mean(0), summary.mean(1), summary.mean(2), summary.stddev(0),
            summary.stddev(1), summary.stddev(2), summary.norm_mean(), summary.norm_std());
        std::printf("counters: i2c errors %llu, retries %llu, overruns %llu, lost device samples %llu, "
                    "re-inits %llu\n",
            static_cast<unsigned long long>(c.i2c_errors), static_cast<unsigned long long>(c.i2c_retries),
            static_cast<unsigned long long>(c.overruns),
            static_cast<unsigned long long>(c.lost_device_samples),
            static_cast<unsigned long long>(c.reinits));
        return 0;
    }

    nlohmann::json out;
    out["class"] = "PROBE";
    out["bus"] = bus->name();
    out["simulated"] = options.simulate;
    out["address"] = hex_byte(addr);
    out["devid"] = hex_byte(*devid);
    out["config"] = { { "output_hz", st.plan.output_hz }, { "native_hz", st.plan.native_hz },
        { "rate_code", hex_byte(st.plan.rate_code) }, { "averaging", st.plan.averaging },
        { "range_g", st.range_g }, { "full_resolution", st.full_resolution }, { "lsb_per_g", st.lsb_per_g },
        { "fifo", "stream" }, { "watermark", st.plan.watermark }, { "interrupt", st.interrupt_name } };
    out["self_test"] = self_test ? self_test_json(*self_test) : nlohmann::json(nullptr);
    out["samples"] = std::move(samples);
    out["summary"]
        = { { "n", summary.n }, { "mean_lsb", { summary.mean(0), summary.mean(1), summary.mean(2) } },
              { "std_lsb", { summary.stddev(0), summary.stddev(1), summary.stddev(2) } },
              { "mean_norm_g", summary.norm_mean() }, { "std_norm_g", summary.norm_std() } };
    out["counters"] = { { "i2c_errors", c.i2c_errors }, { "i2c_retries", c.i2c_retries },
        { "overruns", c.overruns }, { "lost_device_samples", c.lost_device_samples },
        { "reinits", c.reinits }, { "device_samples", c.device_samples } };
    std::cout << out.dump() << '\n';
    return 0;
}

} // namespace

CLI::App* add_probe_command(CLI::App& app, int& exit_code)
{
    auto options = std::make_shared<ProbeOptions>();
    CLI::App* probe
        = app.add_subcommand("probe", "Open the ADXL345 directly: DEVID, configuration, self-test, samples");
    probe->add_option("--bus", options->bus, "I2C bus device")->capture_default_str();
    probe->add_option("--address", options->address, "7-bit I2C address (0x53, or 0x1D with ALT high)")
        ->capture_default_str();
    probe->add_flag(
        "--simulate", options->simulate, "Use the simulated ADXL345 (still, level) instead of a bus");
    probe->add_flag("--self-test", options->self_test, "Run the datasheet self-test first");
    probe->add_option("--seconds", options->seconds, "Seconds of samples to show")
        ->capture_default_str()
        ->check(number_in(0, 3600));
    probe->add_option("--rate", options->rate_hz, "Output rate in Hz (1..3200)")
        ->capture_default_str()
        ->check(whole_number_in(1, 3200));
    // The part runs from 2.0 to 3.6 V (datasheet Table 1); outside it the self-test limits mean nothing.
    probe
        ->add_option(
            "--supply-voltage", options->supply_voltage, "ADXL345 supply (V), scales self-test limits")
        ->capture_default_str()
        ->check(number_in(2.0, 3.6));
    probe->add_flag("--json", options->json, "One JSON object instead of text");
    probe->callback([options, &exit_code] {
        try {
            exit_code = run_probe(*options);
        } catch (const std::exception& e) {
            exit_code = fail(kExitUnavailable, e.what());
        }
    });
    return probe;
}

} // namespace acceld::cli
