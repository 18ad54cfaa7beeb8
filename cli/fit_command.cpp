// SPDX-License-Identifier: MIT
// accelctl fit: offline calibration of a recording file, no daemon needed. Human summary, --json, a
// comparison of the methods (--compare), an SVG report (--report) and a coefficient file (--output).
#include "cli/fit_command.h"

#include <cerrno>
#include <cstdio>
#include <ctime>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <malloc.h>
#include <nlohmann/json.hpp>

#include "calib/calibrator.h"
#include "calib/coefficients_file.h"
#include "calib/physical_errors.h"
#include "calib/svg_report.h"
#include "cli/exit_codes.h"
#include "cli/option_checks.h"
#include "common/regular_file.h"
#include "protocol/replies.h"

namespace acceld::cli {
namespace {

struct FitArgs {
    std::string input;
    std::string method = "auto";
    uint64_t seed = 1;
    bool json = false;
    bool compare = false;
    std::string report;
    std::string output;
    std::string units;
    double window_s = 1.0;
};

nlohmann::json result_json(const calib::CalibrationResult& r)
{
    nlohmann::json j;
    j["method"] = calib::method_name(r.method);
    nlohmann::json matrix = nlohmann::json::array();
    for (int row = 0; row < 3; ++row)
        matrix.push_back({ r.coefficients.K(row, 0), r.coefficients.K(row, 1), r.coefficients.K(row, 2) });
    j["matrix"] = matrix;
    j["bias"] = { r.coefficients.b.x(), r.coefficients.b.y(), r.coefficients.b.z() };
    j["fitness"] = r.fitness;
    j["rms"] = r.rms;
    j["mag_std_before"] = r.mag_std_before;
    j["mag_std_after"] = r.mag_std_after;
    j["mag_mean_after"] = r.mag_mean_after;
    j["intervals"] = r.intervals.size();
    j["poses"] = r.poses;
    j["faces"] = r.faces_found;
    j["rotation_aligned"] = r.rotation_aligned;
    j["samples"] = r.samples;
    j["static_samples"] = r.static_samples;
    j["saturated"] = r.saturated;
    j["units"] = calib::units_name(r.units);
    j["raw_per_g"] = r.raw_per_g;
    protocol::add_parameter_errors(j, r);
    j["undetermined_combinations"] = std::max(0, r.parameters - r.jacobian_rank);
    j["held_reason"] = r.held_reason;
    j["jacobian_rank"] = r.jacobian_rank;
    j["parameters"] = r.parameters;
    j["parameter_condition"] = r.parameter_condition;
    j["iterations"] = r.iterations;
    j["evaluations"] = r.evaluations;
    j["elapsed_s"] = r.elapsed_s;
    j["seed"] = r.seed;
    j["warnings"] = r.warnings;
    nlohmann::json residuals = nlohmann::json::array();
    for (const auto& iv : r.intervals)
        residuals.push_back({ { "begin", iv.begin }, { "end", iv.end }, { "count", iv.count },
            { "residual", iv.residual }, { "std", iv.std_magnitude },
            { "direction", { iv.direction.x(), iv.direction.y(), iv.direction.z() } } });
    j["interval_residuals"] = residuals;
    return j;
}

void print_summary(const calib::PreparedData& data, const calib::CalibrationResult& r)
{
    std::printf("%s: %zu samples (%s", data.source.c_str(), r.samples,
        std::string(calib::units_name(r.units)).c_str());
    if (data.analysis.rate_hz > 0)
        std::printf(", %.1f Hz", data.analysis.rate_hz);
    std::printf(")\n");
    std::printf(
        "still: %zu intervals, %zu distinct poses, %d of the six faces, %zu static samples, %zu saturated\n",
        r.intervals.size(), r.poses, r.faces_found, r.static_samples, r.saturated);
    std::printf("method %s, seed %llu: %d iterations, %.3f s\n",
        std::string(calib::method_name(r.method)).c_str(), static_cast<unsigned long long>(r.seed),
        r.iterations, r.elapsed_s);
    std::printf("g = K (h - b), K in g per raw unit (about %.6g raw units per g):\n", r.raw_per_g);
    for (int row = 0; row < 3; ++row)
        std::printf("  K = [ % .9e  % .9e  % .9e ]\n", r.coefficients.K(row, 0), r.coefficients.K(row, 1),
            r.coefficients.K(row, 2));
    std::printf(
        "  b = [ % .6f  % .6f  % .6f ]\n", r.coefficients.b.x(), r.coefficients.b.y(), r.coefficients.b.z());
    std::printf("std |g|: %.5f g before, %.5f g after; RMS(|g| - 1) %.5f g; fitness O(p) %.4e g^2\n",
        r.mag_std_before, r.mag_std_after, r.rms, r.fitness);
    std::printf("%s", calib::describe_standard_errors(result_json(r)).c_str());
    std::printf(
        "Jacobian rank %d of %d, condition %.3g", r.jacobian_rank, r.parameters, r.parameter_condition);
    if (r.parameters > r.jacobian_rank)
        std::printf("; %d combinations undetermined", r.parameters - r.jacobian_rank);
    std::printf("\n%s\n",
        r.rotation_aligned ? "frame: aligned with the box's faces"
                           : "frame: the sensor's own (no faces or level pose)");
    for (const auto& w : r.warnings)
        std::printf("warning: %s\n", w.c_str());
}

void print_comparison(const std::vector<std::pair<calib::Method, Result<calib::CalibrationResult>>>& rows,
    const calib::PreparedData& data)
{
    std::printf("%s: %zu intervals, %zu distinct poses\n", data.source.c_str(),
        data.analysis.intervals.size(), data.poses);
    std::printf("%-13s %12s %12s %12s %14s %8s %9s\n", "method", "std|g| (g)", "RMS (g)", "fitness",
        "max pose (mg)", "rank", "time (s)");
    bool raw_done = false;
    for (const auto& [method, result] : rows) {
        if (!raw_done && result.ok()) {
            std::printf("%-13s %12.5f %12s %12s %14s %8s %9s\n", "raw", result->mag_std_before, "-", "-", "-",
                "-", "-");
            raw_done = true;
        }
        const std::string name(calib::method_name(method));
        if (!result.ok()) {
            std::printf("%-13s refused: %s\n", name.c_str(), result.error().message().c_str());
            continue;
        }
        double worst = 0;
        for (const auto& iv : result->intervals)
            worst = std::max(worst, std::abs(iv.residual));
        std::printf("%-13s %12.5f %12.5f %12.4e %14.3f %5d/%-2d %9.3f\n", name.c_str(), result->mag_std_after,
            result->rms, result->fitness, 1000 * worst, result->jacobian_rank, result->parameters,
            result->elapsed_s);
    }
    // What the poses determined, per method: fitted parameters with their standard errors, held ones.
    for (const auto& [method, result] : rows) {
        if (!result.ok())
            continue;
        std::string line = calib::describe_standard_errors(result_json(result.value()));
        if (!line.empty())
            line.pop_back();
        std::printf("%-13s %s", std::string(calib::method_name(method)).c_str(), line.c_str());
        if (result->parameters > result->jacobian_rank)
            std::printf(
                "; undetermined: %d combinations (the rotation)", result->parameters - result->jacobian_rank);
        std::printf("\n");
    }
    std::printf("pso12's rotation is undetermined (rank 9 of 12); only auto and six-position are aligned "
                "with the box\n");
}

int run_fit(const FitArgs& args)
{
    // The recording, detection's arrays and the fit's samples are each a few MiB, allocated and freed in
    // turn: kept in the heap, freed memory serves the next phase instead of going back to the kernel and
    // being faulted in again page by page (a few milliseconds of a 50k-sample fit on a virtual machine).
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    auto rec = calib::load_recording(args.input);
    if (!rec) {
        std::fprintf(stderr, "accelctl fit: %s\n", rec.error().message().c_str());
        return exit_code_for_input(rec.error());
    }
    if (!args.units.empty()) {
        const calib::Units u = calib::parse_units(args.units);
        if (u == calib::Units::kUnknown) {
            std::fprintf(
                stderr, "accelctl fit: --units: \"%s\" is not counts, g or m/s^2\n", args.units.c_str());
            return kExitUsage;
        }
        rec->units = u;
    }
    const auto method = calib::parse_method(args.method);
    if (!method) {
        std::fprintf(stderr, "accelctl fit: --method: \"%s\" is not one of six-position, pso, pso12, auto\n",
            args.method.c_str());
        return kExitUsage;
    }
    calib::CalibrationOptions options;
    options.method = *method;
    options.seed = args.seed;
    options.detection.window_s = args.window_s;
    options.detection.min_interval_s = args.window_s;
    auto data = calib::prepare(rec.value(), options);
    if (!data) {
        std::fprintf(stderr, "accelctl fit: %s\n", data.error().message().c_str());
        return kExitDataErr;
    }

    std::vector<std::pair<calib::Method, Result<calib::CalibrationResult>>> rows;
    const std::vector<calib::Method> methods = args.compare
        ? std::vector<calib::Method> { calib::Method::kSixPosition, calib::Method::kPso,
              calib::Method::kPso12, calib::Method::kAutomatic }
        : std::vector<calib::Method> { *method };
    for (calib::Method m : methods) {
        options.method = m;
        rows.emplace_back(m, calib::fit(data.value(), options));
    }

    int rc = 0;
    if (args.compare) {
        if (args.json) {
            nlohmann::json out = nlohmann::json::array();
            for (const auto& [m, r] : rows)
                out.push_back(r.ok() ? result_json(r.value())
                                     : nlohmann::json { { "method", calib::method_name(m) },
                                         { "refused", r.error().message() } });
            std::printf("%s\n", nlohmann::json { { "compare", out } }.dump().c_str());
        } else {
            print_comparison(rows, data.value());
        }
        const bool any
            = std::any_of(rows.begin(), rows.end(), [](const auto& row) { return row.second.ok(); });
        rc = any ? 0 : kExitDataErr;
    } else {
        const auto& r = rows.front().second;
        if (!r.ok()) {
            std::fprintf(stderr, "accelctl fit: %s\n", r.error().message().c_str());
            return kExitDataErr;
        }
        if (args.json)
            std::printf("%s\n", result_json(r.value()).dump().c_str());
        else
            print_summary(data.value(), r.value());
    }

    if (!args.report.empty()) {
        std::vector<calib::ReportSeries> series { calib::raw_series(data.value()) };
        for (const auto& [m, r] : rows)
            if (r.ok())
                series.push_back(calib::report_series(data.value(), r.value()));
        const std::string svg = calib::render_svg_report("accelctl fit " + rec->source, series);
        // Like --output: a FIFO nobody reads is refused, not waited on; /dev/stdout is written in place.
        if (auto st = save_file(args.report, svg); !st) {
            std::fprintf(stderr, "accelctl fit: the report: %s\n", st.error().message().c_str());
            return kExitCantCreate;
        }
    }
    if (!args.output.empty() && !args.compare && rows.front().second.ok()) {
        const auto& r = rows.front().second.value();
        // Made offline: the sensor is unknown but for its scale, which the fit found.
        calib::SensorIdentity sensor;
        sensor.lsb_per_g = r.raw_per_g;
        const calib::CoefficientsFile f
            = calib::to_coefficients_file(r, sensor, static_cast<int64_t>(std::time(nullptr)));
        if (auto st = calib::save_coefficients(args.output, f); !st) {
            std::fprintf(stderr, "accelctl fit: %s\n", st.error().message().c_str());
            return kExitCantCreate;
        }
    }
    return rc;
}

} // namespace

CLI::App* add_fit_command(CLI::App& app, int& exit_code)
{
    auto args = std::make_shared<FitArgs>();
    CLI::App* fit = app.add_subcommand("fit", "Calibrate from a recording file (offline, no daemon needed)");
    fit->add_option("--input,-i", args->input,
           "Recording: CSV with a header naming t,x,y,z (or ax,ay,az; t optional), or imu_tk's 't x y z' "
           "columns")
        ->required();
    fit->add_option(
           "--method,-m", args->method, "six-position, pso, pso12 or auto (PSO + LM + box alignment)")
        ->capture_default_str();
    fit->add_option("--seed", args->seed, "PSO seed; the same seed gives the same result")
        ->capture_default_str()
        ->check(whole_number_in(0, std::numeric_limits<uint64_t>::max()));
    fit->add_flag("--json", args->json, "Print one JSON object instead of the summary");
    fit->add_flag("--compare", args->compare, "Run six-position, pso, pso12 and auto and print a comparison");
    fit->add_option(
        "--report", args->report, "Write an SVG report (|g| distributions, pose residuals) to FILE");
    fit->add_option("--output,-o", args->output, "Write the coefficient file (JSON, atomically) to FILE");
    fit->add_option(
        "--units", args->units, "Units of the recording: counts, g or m/s^2 (default: from the data)");
    fit->add_option(
           "--window", args->window_s, "Static-detection window and shortest still interval, seconds")
        ->capture_default_str()
        ->check(number_in(0.05, 60));
    fit->callback([args, &exit_code]() { exit_code = run_fit(*args); });
    return fit;
}

} // namespace acceld::cli
