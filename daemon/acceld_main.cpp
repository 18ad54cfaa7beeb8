// SPDX-License-Identifier: MIT
// acceld: samples the ADXL345, applies the calibration and serves calibrated tilt on a Unix socket.
// g++ 12 reports a false "potential null pointer dereference" in the std::string code that CLI11's
// option parsing inlines here; the pragma covers the headers parsed first, where it points.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop
#include <algorithm>
#include <csignal>

#include <pthread.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "daemon/calibration_store.h"
#include "daemon/config.h"
#include "daemon/log.h"
#include "daemon/sensor_runtime.h"
#include "daemon/sensor_source.h"
#include "daemon/server.h"

namespace {
constexpr int kExitUsage = 64;
constexpr int kExitUnavailable = 69;
constexpr int kExitConfig = 78;
constexpr const char* kDefaultConfig = "/etc/acceld/acceld.toml";
} // namespace

namespace {

// Every client holds a descriptor: past RLIMIT_NOFILE accept(2) fails and the clients beyond it get no
// answer. The soft limit is raised as far as the hard one allows; what still does not fit lowers
// socket.max_clients, said once at start.
void fit_clients_to_descriptor_limit(acceld::daemon::Config& config)
{
    using namespace acceld::daemon;
    rlimit lim {};
    if (::getrlimit(RLIMIT_NOFILE, &lim) != 0)
        return;
    const rlim_t wanted = static_cast<rlim_t>(config.socket.max_clients) + kDescriptorsBesideClients;
    if (lim.rlim_cur != RLIM_INFINITY && lim.rlim_cur < wanted) {
        rlimit raised = lim;
        raised.rlim_cur = lim.rlim_max == RLIM_INFINITY ? wanted : std::min(wanted, lim.rlim_max);
        if (::setrlimit(RLIMIT_NOFILE, &raised) == 0)
            lim = raised;
    }
    if (lim.rlim_cur == RLIM_INFINITY)
        return;
    const int fits = clients_within_descriptor_limit(config.socket.max_clients, lim.rlim_cur);
    if (fits < config.socket.max_clients) {
        log::warning("socket.max_clients = " + std::to_string(config.socket.max_clients) + " needs "
            + std::to_string(wanted) + " descriptors and RLIMIT_NOFILE allows " + std::to_string(lim.rlim_cur)
            + ": serving at most " + std::to_string(fits) + " clients (raise LimitNOFILE= or ulimit -n)");
        config.socket.max_clients = fits;
    }
}

} // namespace

int main(int argc, char** argv)
{
    using namespace acceld::daemon;
    CLI::App app { "acceld: serves calibrated tilt from an ADXL345 accelerometer on a Unix socket" };
    std::string config_path = kDefaultConfig;
    std::string simulate;
    std::string replay;
    std::string socket_path;
    std::string state_dir;
    std::string log_level;
    bool show_version = false;
    app.add_option("--config", config_path, "configuration file")->capture_default_str();
    app.add_option("--simulate", simulate,
           "run on the simulated ADXL345; SCENARIO is level (default), poses, sweep, tumble or tilt")
        ->expected(0, 1)
        ->default_str("level");
    app.add_option(
        "--replay", replay, "play a recording of raw counts (t x y z) through the simulated ADXL345");
    app.add_option("--socket", socket_path, "socket path (overrides socket.path)");
    app.add_option(
        "--state-dir", state_dir, "state directory holding calibration.json (overrides daemon.state_dir)");
    app.add_option(
        "--log-level", log_level, "error, warning, notice, info or debug (overrides daemon.log_level)");
    app.add_flag("--version", show_version, "print the version and exit");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : kExitUsage;
    }
    if (show_version) {
        std::printf("acceld %s\n", ACCELD_VERSION);
        return 0;
    }
    if (app.count("--simulate") && simulate.empty())
        simulate = "level";
    if (!simulate.empty() && !replay.empty()) {
        log::error("--simulate and --replay exclude each other");
        return kExitUsage;
    }

    Config config;
    struct stat st { };
    const bool explicit_config = app.count("--config") > 0;
    if (explicit_config || ::stat(config_path.c_str(), &st) == 0) {
        auto loaded = load_config(config_path);
        if (!loaded) {
            log::error(loaded.error().message());
            return kExitConfig;
        }
        config = std::move(*loaded);
    }
    if (!socket_path.empty())
        config.socket.path = socket_path;
    if (!state_dir.empty())
        config.state_dir = state_dir;
    if (!log_level.empty()) {
        auto level = parse_log_level(log_level);
        if (!level) {
            log::error("--log-level: " + level.error().message());
            return kExitUsage;
        }
        config.log_level = *level;
    }
    log::set_level(config.log_level);
    if (!explicit_config && ::stat(config_path.c_str(), &st) != 0)
        log::notice(std::string("no ") + kDefaultConfig + ": using the built-in defaults");
    if (config.socket.admin_group.empty())
        log::notice("socket.admin_group is empty: every client that can connect may calibrate, cancel, "
                    "reset and inject faults");
    fit_clients_to_descriptor_limit(config);

    // Signals go to the event loop's signalfd: block them before any thread exists so none takes them.
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &mask, nullptr);
    std::signal(SIGPIPE, SIG_IGN);

    // The one place that chooses the sensor: simulated, or real through i2c-dev or its IIO device;
    // nothing below asks again.
    auto source = !replay.empty()                          ? replayed_sensor(config, replay)
        : !simulate.empty()                                ? simulated_sensor(config, simulate)
        : config.sensor.backend == SensorBackendKind::kIio ? iio_sensor(config)
                                                           : real_sensor(config);
    if (!source) {
        log::error(source.error().message());
        return source.error().code() == ENOENT ? kExitUnavailable : kExitConfig;
    }
    auto sensor = SensorRuntime::create(config, std::move(*source));
    if (!sensor) {
        log::error(sensor.error().message());
        return sensor.error().code() == ENOENT ? kExitUnavailable : kExitConfig;
    }
    CalibrationStore store(config.state_dir);
    Server server(config, **sensor, store);
    if (auto s = server.open_socket(); !s) {
        log::error(s.error().message());
        return kExitUnavailable;
    }
    const std::string report = store.load((*sensor)->identity());
    if (store.active())
        log::info(report);
    else
        log::notice(report);
    (*sensor)->use_realtime_priority();
    log::info("acceld " ACCELD_VERSION " started");
    return server.run();
}
