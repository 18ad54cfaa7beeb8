// SPDX-License-Identifier: MIT
// acceld-mqtt: publishes acceld's calibrated tilt to an MQTT broker (docs/MQTT.md).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include <csignal>
#include <cstdio>
#include <string>

#include <sys/signalfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include "mqtt/bridge.h"

namespace {

int level_of(const std::string& name)
{
    if (name == "error")
        return 3;
    if (name == "warning")
        return 4;
    if (name == "notice")
        return 5;
    if (name == "debug")
        return 7;
    return 6;
}

} // namespace

int main(int argc, char** argv)
{
    using namespace acceld::mqtt;
    CLI::App app { "acceld-mqtt: publish acceld's calibrated tilt to an MQTT broker" };
    std::string config_path = "/etc/acceld/mqtt.toml";
    std::string broker, socket, client_id, prefix, ca, cert, key, user, password_file, log_level, discovery;
    double rate = 0, status_interval = 0, reconnect_min = 0, reconnect_max = 0;
    int qos = 0, keepalive = 0, queue_limit = 0;
    bool homeassistant = false;
    auto* config_opt
        = app.add_option("-c,--config", config_path, "settings file (default /etc/acceld/mqtt.toml)");
    app.add_option("--socket", socket, "acceld's socket (default /run/acceld/acceld.sock)");
    app.add_option("--broker", broker, "mqtt://HOST[:PORT] or mqtts://HOST[:PORT]");
    app.add_option("--client-id", client_id, "MQTT client id (default: the host name)");
    app.add_option("--prefix", prefix, "topic prefix (default acceld/<client-id>)");
    app.add_option("--rate", rate, "tilt messages per second (default 1; up to acceld's rate)");
    app.add_option("--qos", qos, "QoS of the tilt messages, 0 or 1 (default 0)");
    app.add_option("--ca-file", ca, "CA certificate(s) that verify the broker (mqtts://)");
    app.add_option("--cert-file", cert, "client certificate (mqtts://)");
    app.add_option("--key-file", key, "client certificate's key (mqtts://)");
    app.add_option("--username", user, "user name at the broker");
    app.add_option("--password-file", password_file, "file whose first line is the password");
    auto* ha_opt = app.add_option("--homeassistant", homeassistant, "Home Assistant discovery: true or false")
                       ->expected(0, 1)
                       ->default_str("true");
    app.add_option(
        "--discovery-prefix", discovery, "Home Assistant's discovery prefix (default homeassistant)");
    app.add_option("--keepalive", keepalive, "MQTT keep-alive, s (default 30)");
    app.add_option("--queue-limit", queue_limit, "tilt messages kept while the broker is away (default 600)");
    app.add_option("--status-interval", status_interval, "seconds between status messages (default 60)");
    app.add_option("--reconnect-min", reconnect_min, "first reconnection delay, s (default 1)");
    app.add_option("--reconnect-max", reconnect_max, "longest reconnection delay, s (default 30)");
    app.add_option("--log-level", log_level, "error, warning, notice, info (default) or debug");
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : kExitUsage;
    }

    BridgeConfig config;
    if (auto s = load_bridge_config(config_path, config_opt->count() > 0, config); !s) {
        std::fprintf(stderr, "<3>%s\n", s.error().message().c_str());
        return kExitConfig;
    }
    // A flag overrides the file's value, and the file's line no longer explains an error in it.
    auto given = [&app, &config](const char* name, const char* setting) {
        const bool g = app.get_option(name)->count() > 0;
        if (g)
            config.origin.erase(setting);
        return g;
    };
    if (given("--socket", "socket"))
        config.socket = socket;
    if (given("--broker", "broker"))
        config.broker.url = broker;
    if (given("--client-id", "client_id"))
        config.client_id = client_id;
    if (given("--prefix", "prefix"))
        config.prefix = prefix;
    if (given("--rate", "rate_hz"))
        config.rate_hz = rate;
    if (given("--qos", "qos"))
        config.qos = qos;
    if (given("--ca-file", "ca_file"))
        config.broker.tls.ca_file = ca;
    if (given("--cert-file", "cert_file"))
        config.broker.tls.cert_file = cert;
    if (given("--key-file", "key_file"))
        config.broker.tls.key_file = key;
    if (given("--username", "username"))
        config.broker.username = user;
    if (given("--password-file", "password_file"))
        config.broker.password_file = password_file;
    if (ha_opt->count() > 0) {
        config.homeassistant = homeassistant;
        config.origin.erase("homeassistant");
    }
    if (given("--discovery-prefix", "discovery_prefix"))
        config.discovery_prefix = discovery;
    if (given("--keepalive", "keepalive_s"))
        config.broker.keepalive_s = keepalive;
    if (given("--queue-limit", "queue_limit"))
        config.queue_limit = queue_limit;
    if (given("--status-interval", "status_interval_s"))
        config.status_interval_s = status_interval;
    if (given("--reconnect-min", "reconnect_min_s"))
        config.reconnect_min_s = reconnect_min;
    if (given("--reconnect-max", "reconnect_max_s"))
        config.reconnect_max_s = reconnect_max;
    if (given("--log-level", "log_level"))
        config.log_level = log_level;
    if (auto s = finish_bridge_config(config); !s) {
        std::fprintf(stderr, "<3>%s\n", s.error().message().c_str());
        return kExitConfig;
    }

    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGINT);
    sigprocmask(SIG_BLOCK, &mask, nullptr);
    const int sfd = ::signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
    if (sfd < 0) {
        std::perror("signalfd");
        return 1;
    }
    std::signal(SIGPIPE, SIG_IGN);

    const int max_level = level_of(config.log_level);
    uint64_t watchdog_usec = 0;
    const bool watchdog = sd_watchdog_enabled(0, &watchdog_usec) > 0;
    Bridge::Hooks hooks;
    hooks.log = [max_level](Priority p, const std::string& m) {
        if (static_cast<int>(p) > max_level)
            return;
        const std::string line = "<" + std::to_string(static_cast<int>(p)) + ">" + m + "\n";
        (void)!::write(STDERR_FILENO, line.data(), line.size());
    };
    hooks.notify = [watchdog](const std::string& s) {
        if (s == "WATCHDOG=1" && !watchdog)
            return;
        sd_notify(0, s.c_str());
    };
    Bridge bridge(config, hooks);
    const int rc = bridge.run(sfd);
    ::close(sfd);
    return rc;
}
