// SPDX-License-Identifier: MIT
// accelctl noise: the sensor's noise figures from the Allan deviation of a still recording, read from a
// file (--input, offline) or recorded through the daemon (--duration: every device sample at the
// native rate, unaveraged; --output-rate: the daemon's averaged output). A table beside the
// datasheet's figures, --json, Kalibr's imu.yaml (--kalibr) and a log-log plot (--report).
#include "cli/noise_command.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "calib/allan_deviation.h"
#include "calib/noise_report.h"
#include "calib/recording.h"
#include "cli/daemon_wait.h"
#include "cli/exit_codes.h"
#include "cli/option_checks.h"
#include "common/regular_file.h"
#include "protocol/client_connection.h"

namespace acceld::cli {
namespace {

using json = nlohmann::json;
using protocol::ClientConnection;
using protocol::default_socket_path;

struct NoiseArgs {
    std::string input;
    double duration_s = 0;
    bool output_rate = false; // --duration records the daemon's output samples instead
    bool json = false;
    std::string kalibr;
    std::string report;
    std::string save;
    std::string units;
    double rate_hz = 0;
    double lsb_per_g = 256;
    int range_g = 2;
    bool ten_bit = false;
};

// What the daemon said about the configuration, for the datasheet's line.
struct Configuration {
    double rate_hz = 0;
    int range_g = 2;
    bool full_resolution = true;
    double lsb_per_g = 0; // 0: unknown
};

// The most device samples a --duration recording keeps (32 bytes each in memory): an hour at 3200 Hz,
// 16.7 hours at 200 Hz.
constexpr double kMaxRecordedSamples = 12e6;

// A pause in the stream longer than this (and than ten periods) is a gap worth naming: the sensor
// sent nothing (gone, re-initialised) rather than a sample lost here and there.
constexpr double kGapS = 0.5;

// Records args.duration_s through the daemon: every device sample at the native rate (RAW, watch
// "native"), or with --output-rate every output sample (SAMPLE, uncalibrated). The record spans the
// duration asked for: a sensor silent in the middle of it is waited for (the daemon is asked whether it
// still answers) and its gap named in `notes`. A daemon that stops answering, or Ctrl-C, ends the record
// early; what was recorded is kept, and `short_of` says why it is short.
int record_from_daemon(const NoiseArgs& args, const ClientOptions& client, calib::Recording& rec,
    Configuration& config, std::vector<std::string>& notes, std::string& short_of)
{
    const std::string path = client.socket.empty() ? default_socket_path() : client.socket;
    auto conn = ClientConnection::connect(path);
    if (!conn) {
        std::fprintf(stderr, "accelctl noise: %s\n", conn.error().message().c_str());
        return conn.error().code() == EAGAIN ? kExitTempFail : exit_code_for_connect(conn.error());
    }
    auto fail_io = [](const Error& e) {
        std::fprintf(stderr, "accelctl noise: %s\n", e.message().c_str());
        return kExitUnavailable;
    };
    auto fail_reply = [](const json& error) {
        std::fprintf(stderr, "accelctl noise: %s\n", error.value("message", std::string("error")).c_str());
        return exit_code_for(error.value("code", std::string()));
    };
    if (auto st = conn->send({ { "cmd", "status" } }); !st)
        return fail_io(st.error());
    json status;
    for (;;) {
        auto j = conn->next(10000);
        if (!j)
            return fail_io(j.error());
        const std::string cls = j->value("class", "");
        if (cls == "ERROR")
            return fail_reply(*j);
        if (cls == "STATUS") {
            status = std::move(*j);
            break;
        }
    }
    const json& sensor = status["sensor"];
    config.rate_hz = sensor.value("native_hz", 0.0);
    config.range_g = sensor.value("range_g", 2);
    config.full_resolution = sensor.value("full_resolution", true);
    config.lsb_per_g = sensor.value("lsb_per_g", 0.0);
    const double averaging = sensor.value("averaging", 1.0);
    const double record_hz = args.output_rate ? sensor.value("rate_hz", 0.0) : config.rate_hz;
    if (record_hz * args.duration_s > kMaxRecordedSamples) {
        std::fprintf(stderr,
            "accelctl noise: %.0f s at %.4g Hz is %.3g samples, more than accelctl keeps (%.3g): record at "
            "most %.0f s%s\n",
            args.duration_s, record_hz, record_hz * args.duration_s, kMaxRecordedSamples,
            std::floor(kMaxRecordedSamples / record_hz), args.output_rate ? "" : ", or use --output-rate");
        return kExitUsage;
    }
    if (args.output_rate && averaging > 1.0) {
        char note[256];
        std::snprintf(note, sizeof note,
            "the daemon averages %.3g device samples into each output sample (%.4g Hz from %.4g Hz): the "
            "Allan deviation from tau = 1/%.4g s on is unchanged, the per-sample rms is not the device's",
            averaging, sensor.value("rate_hz", 0.0), config.rate_hz, sensor.value("rate_hz", 0.0));
        notes.push_back(note);
    }

    const json watch = args.output_rate ? json { { "cmd", "watch" }, { "raw", true } }
                                        : json { { "cmd", "watch" }, { "native", true } };
    if (auto st = conn->send(watch); !st)
        return fail_io(st.error());
    const char* const stream = args.output_rate ? "SAMPLE" : "RAW";
    rec.source = "acceld " + path + (args.output_rate ? " (output samples)" : " (device samples)");
    rec.units = calib::Units::kCounts;
    const auto expected = static_cast<size_t>(record_hz * args.duration_s * 1.01) + 16;
    rec.t.reserve(expected);
    rec.h.reserve(expected);
    const bool tty = ::isatty(STDERR_FILENO) != 0;
    catch_interrupts();
    uint64_t gaps = 0, dropped = 0, lost = 0;
    std::optional<uint64_t> last_seq;
    double first = NAN, last_shown = -1;
    // The sensor's silences: how many, the longest and where, and in all.
    size_t silences = 0;
    double longest_s = 0, longest_at_s = 0, silent_total_s = 0;
    bool told_silence = false;
    const double gap_s = std::max(kGapS, record_hz > 0 ? 10.0 / record_hz : kGapS);
    const auto count_silence = [&](double from, double until) {
        ++silences;
        silent_total_s += until - from;
        if (until - from > longest_s) {
            longest_s = until - from;
            longest_at_s = from;
        }
    };
    PatientWait wait(*conn, kReplyTimeoutMs);
    // During a silence the daemon answers `status`: the sensor is away. The record still ends when the
    // time asked for is up, sampled or not.
    const auto on_silence = [&](const json& answer) -> Status {
        const std::string state = answer["sensor"].value("state", std::string("?"));
        if (std::isnan(first))
            return Error(EAGAIN, "no samples from the sensor (acceld answers: the sensor is " + state + ")");
        if (!told_silence) {
            std::fprintf(stderr,
                "%saccelctl noise: the sensor sent nothing for %.0f s (acceld answers: the sensor is %s); "
                "waiting for it, the %.0f s recorded are kept\n",
                tty ? "\n" : "", wait.quiet_s(), state.c_str(), rec.t.empty() ? 0.0 : rec.t.back());
            told_silence = true;
        }
        if ((rec.t.empty() ? 0.0 : rec.t.back()) + wait.quiet_s() >= args.duration_s)
            return Error(ETIME, "the time asked for is up");
        return {};
    };
    for (;;) {
        auto j = wait.next(on_silence);
        if (!j) {
            if (j.error().code() == ETIME) {
                count_silence(rec.t.empty() ? 0.0 : rec.t.back(), args.duration_s);
                break;
            }
            if (std::isnan(first) && j.error().code() != EINTR)
                return fail_io(j.error());
            // acceld went away, or Ctrl-C: the record ends here and what it holds is kept.
            short_of = j.error().code() == EINTR ? "interrupted" : j.error().message();
            break;
        }
        const std::string cls = j->value("class", "");
        if (cls == "ERROR") {
            if (std::isnan(first))
                return fail_reply(*j);
            short_of = "acceld: " + j->value("message", std::string("error"));
            break;
        }
        if (cls != stream)
            continue;
        const auto raw = j->find("raw");
        const auto mono = j->find("mono");
        const auto seq = j->find("seq");
        if (raw == j->end() || !raw->is_array() || raw->size() != 3 || mono == j->end() || !mono->is_number()
            || seq == j->end() || !seq->is_number_unsigned())
            continue;
        const double t = mono->get<double>();
        if (std::isnan(first))
            first = t;
        // A sample lost anywhere (on the device, in the daemon, for this socket) shows as a jump in seq.
        const uint64_t n = seq->get<uint64_t>();
        if (last_seq && n > *last_seq + 1)
            lost += n - *last_seq - 1;
        if (!last_seq && !args.output_rate) {
            // The stream's rate and counts per g hold for the whole watch: read them once.
            config.rate_hz = j->value("rate_hz", config.rate_hz);
            config.lsb_per_g = j->value("lsb_per_g", config.lsb_per_g);
        }
        last_seq = n;
        gaps += j->value("gap", false) ? 1 : 0;
        dropped += j->value("dropped", 0u);
        const double elapsed = t - first;
        if (!rec.t.empty() && elapsed - rec.t.back() > gap_s) {
            // Counted up to the end of the time asked for: a sensor back after it adds nothing.
            count_silence(rec.t.back(), std::min(elapsed, args.duration_s));
            if (told_silence)
                std::fprintf(
                    stderr, "accelctl noise: the sensor is back after %.1f s\n", elapsed - rec.t.back());
            told_silence = false;
            if (elapsed > args.duration_s)
                break;
        }
        rec.t.push_back(elapsed);
        rec.h.emplace_back((*raw)[0].get<double>(), (*raw)[1].get<double>(), (*raw)[2].get<double>());
        if (tty && elapsed - last_shown >= 1.0) {
            std::fprintf(
                stderr, "\rrecording: %.0f of %.0f s, keep the device still ", elapsed, args.duration_s);
            last_shown = elapsed;
        }
        if (elapsed >= args.duration_s || interrupted()) {
            if (interrupted() && elapsed < args.duration_s)
                short_of = "interrupted";
            break;
        }
    }
    if (tty)
        std::fprintf(stderr, "\n");
    if (gaps > 0 || dropped > 0 || lost > 0)
        notes.push_back(std::to_string(lost) + (args.output_rate ? " output" : " device")
            + " samples missing from the record (sequence jumps: " + std::to_string(gaps)
            + " gaps on the device, " + std::to_string(dropped)
            + " messages dropped by the socket); the Allan deviation joins the pieces");
    if (silences > 0) {
        char note[320];
        if (silences == 1)
            std::snprintf(note, sizeof note,
                "the sensor sent nothing for %.1f s from t = %.1f s; the record holds the samples on either "
                "side, and the Allan deviation joins them",
                longest_s, longest_at_s);
        else
            std::snprintf(note, sizeof note,
                "the sensor sent nothing for %.1f s in all, %zu times (the longest %.1f s from t = %.1f s); "
                "the Allan deviation joins the pieces",
                silent_total_s, silences, longest_s, longest_at_s);
        notes.push_back(note);
    }
    if (!short_of.empty()) {
        char what[320];
        std::snprintf(what, sizeof what, "the record ends after %.1f s of the %.0f s asked for (%s)",
            rec.t.empty() ? 0.0 : rec.t.back(), args.duration_s, short_of.c_str());
        short_of = what;
        std::fprintf(stderr, "accelctl noise: %s; what was recorded is kept\n", short_of.c_str());
        notes.push_back(short_of);
    }
    return kExitOk;
}

int run_noise(const NoiseArgs& args, const ClientOptions& client)
{
    if (args.input.empty() == (args.duration_s <= 0)) {
        std::fprintf(stderr, "accelctl noise: give either --input FILE or --duration SECONDS\n");
        return kExitUsage;
    }
    if (args.output_rate && args.duration_s <= 0) {
        std::fprintf(stderr, "accelctl noise: --output-rate applies to --duration only\n");
        return kExitUsage;
    }
    // A recording takes minutes: learn before it, not after, that an output path cannot be written.
    for (const std::string* out : { &args.save, &args.kalibr, &args.report }) {
        if (out->empty())
            continue;
        if (auto st = check_save_target(*out); !st) {
            std::fprintf(stderr, "accelctl noise: %s\n", st.error().message().c_str());
            return kExitCantCreate;
        }
    }
    int rc = kExitOk;
    calib::Recording rec;
    Configuration config { 0, args.range_g, !args.ten_bit };
    std::vector<std::string> notes;
    std::string short_of; // why a recording through the daemon ended before its time, if it did
    calib::NoiseOptions options;
    options.lsb_per_g = args.lsb_per_g;
    options.rate_hz = args.rate_hz;
    if (!args.input.empty()) {
        auto loaded = calib::load_recording(args.input);
        if (!loaded) {
            std::fprintf(stderr, "accelctl noise: %s\n", loaded.error().message().c_str());
            return exit_code_for_input(loaded.error());
        }
        rec = std::move(loaded.value());
        if (!args.units.empty()) {
            const calib::Units u = calib::parse_units(args.units);
            if (u == calib::Units::kUnknown) {
                std::fprintf(stderr, "accelctl noise: --units: \"%s\" is not counts, g or m/s^2\n",
                    args.units.c_str());
                return kExitUsage;
            }
            rec.units = u;
        }
    } else {
        if (int recorded = record_from_daemon(args, client, rec, config, notes, short_of);
            recorded != kExitOk)
            return recorded;
        if (!short_of.empty())
            rc = short_of.find("interrupted") != std::string::npos ? kExitInterrupted : kExitUnavailable;
        if (config.lsb_per_g > 0)
            options.lsb_per_g = config.lsb_per_g;
        if (!args.save.empty()) {
            std::string csv = "t,x,y,z\n";
            csv.reserve(rec.size() * 32);
            char line[128];
            // Device samples are whole counts; output samples are block means.
            const int decimals = args.output_rate ? 3 : 0;
            for (size_t i = 0; i < rec.size(); ++i) {
                std::snprintf(line, sizeof line, "%.6f,%.*f,%.*f,%.*f\n", rec.t[i], decimals, rec.h[i].x(),
                    decimals, rec.h[i].y(), decimals, rec.h[i].z());
                csv += line;
            }
            // Failing here, the figures are still worth showing: the record is not made again.
            if (auto st = save_file(args.save, csv); !st) {
                std::fprintf(stderr, "accelctl noise: --save: %s\n", st.error().message().c_str());
                rc = kExitCantCreate;
            }
        }
    }

    auto analysis = calib::analyse_noise(rec, options);
    if (!analysis) {
        std::fprintf(stderr, "accelctl noise: %s\n", analysis.error().message().c_str());
        return rc != kExitOk ? rc : kExitDataErr;
    }
    for (auto& n : notes)
        analysis->warnings.push_back(n);
    const calib::DatasheetNoise datasheet = calib::datasheet_noise(
        config.rate_hz > 0 ? config.rate_hz : analysis->rate_hz, config.range_g, config.full_resolution);
    if (args.json || client.json)
        std::printf("%s\n", calib::noise_json(analysis.value(), datasheet).dump().c_str());
    else
        std::fputs(calib::noise_table(analysis.value(), datasheet).c_str(), stdout);

    if (!args.kalibr.empty()) {
        // A file of zero noise would tell Kalibr the accelerometer is perfect: none rather than that.
        auto yaml = calib::kalibr_imu_yaml(analysis.value());
        if (!yaml) {
            std::fprintf(stderr, "accelctl noise: --kalibr: %s\n", yaml.error().message().c_str());
            rc = rc != kExitOk ? rc : kExitDataErr;
        } else if (auto st = save_file(args.kalibr, *yaml); !st) {
            std::fprintf(stderr, "accelctl noise: --kalibr: %s\n", st.error().message().c_str());
            rc = kExitCantCreate;
        }
    }
    if (!args.report.empty()) {
        const std::string svg = calib::render_allan_svg("accelctl noise " + rec.source, analysis.value());
        if (auto st = save_file(args.report, svg); !st) {
            std::fprintf(stderr, "accelctl noise: --report: %s\n", st.error().message().c_str());
            rc = kExitCantCreate;
        }
    }
    return rc;
}

} // namespace

CLI::App* add_noise_command(CLI::App& app, ClientOptions& client, int& exit_code)
{
    auto args = std::make_shared<NoiseArgs>();
    CLI::App* noise = app.add_subcommand("noise",
        "Noise figures (Allan deviation) of the sensor held still: from a recording, or recorded through "
        "acceld");
    noise->add_option("--input,-i", args->input, "Recording (the formats fit reads), held still throughout");
    noise
        ->add_option("--duration,-d", args->duration_s,
            "Record SECONDS through acceld instead, every device sample at its native rate (keep it still)")
        ->check(number_in(10, 86400));
    noise->add_flag("--json", args->json, "Print one JSON object (axes.x|y|z..., the curve as allan pairs)");
    noise->add_option("--kalibr", args->kalibr, "Write Kalibr's imu.yaml (SI units) to FILE");
    noise->add_option("--report", args->report, "Write the log-log Allan plot (SVG) to FILE");
    noise->add_flag("--output-rate", args->output_rate,
        "--duration: record the daemon's output samples (averaged, at sensor.rate_hz) instead of every "
        "device sample at the native rate");
    noise->add_option("--save", args->save, "--duration: also write the recording (CSV t,x,y,z) to FILE");
    noise->add_option(
        "--units", args->units, "Units of the recording: counts, g or m/s^2 (default: from it)");
    noise->add_option("--rate", args->rate_hz, "Sample rate of a recording without timestamps, Hz")
        ->check(number_in(0.1, 3200));
    noise->add_option("--lsb-per-g", args->lsb_per_g, "Counts per g of a recording in counts")
        ->capture_default_str()
        ->check(number_in(1, 100000));
    noise
        ->add_option(
            "--range", args->range_g, "--input: the range the recording was made at (datasheet line)")
        ->capture_default_str()
        ->check(CLI::IsMember({ 2, 4, 8, 16 }));
    noise->add_flag("--ten-bit", args->ten_bit, "--input: the recording was made at 10-bit resolution");
    noise->callback([args, &client, &exit_code]() { exit_code = run_noise(*args, client); });
    return noise;
}

} // namespace acceld::cli
