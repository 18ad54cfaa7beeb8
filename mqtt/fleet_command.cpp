// SPDX-License-Identifier: MIT
// See fleet_command.h.
#include "mqtt/fleet_command.h"

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <memory>

#include <mosquitto.h>
#include <poll.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include "mqtt/fleet_view.h"
#include "mqtt/mqtt_client.h"
#include "mqtt/text.h"

namespace acceld::mqtt {
namespace {

constexpr int kExitUnavailable = 69;
constexpr int kExitNoPerm = 77;

double mono_now()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// A finite number from lo to hi. CLI11's Range lets NaN through (every comparison with NaN is false),
// and `--wait nan` waited for ever: the rule of accelctl's other options (cli/option_checks.h), which
// this library cannot link.
CLI::Validator seconds_in(double lo, double hi)
{
    char range[64];
    std::snprintf(range, sizeof range, "from %g to %g", lo, hi);
    return CLI::Validator(
        [lo, hi, r = std::string(range)](std::string& input) -> std::string {
            char* end = nullptr;
            const double v = input.empty() ? 0 : std::strtod(input.c_str(), &end);
            if (!input.empty() && end == input.c_str() + input.size() && std::isfinite(v) && v >= lo
                && v <= hi)
                return {};
            return "must be a number " + r + " (got " + printable(input, 40) + ")";
        },
        std::string("SECONDS ") + range);
}

} // namespace

int run_fleet(FleetOptions o)
{
    auto view = FleetView::create(o.pattern);
    if (!view) {
        std::fprintf(stderr, "accelctl fleet: %s\n", view.error().message().c_str());
        return kExitUsage;
    }
    if (auto s = finish_broker_settings(o.broker); !s) {
        std::fprintf(stderr, "accelctl fleet: %s\n", s.error().message().c_str());
        return kExitUsage;
    }
    int connack = -1;
    double connected_at = -1;
    bool lost = false;
    MqttClient* raw = nullptr;
    MqttClient::Callbacks cb;
    cb.on_connect = [&](int code) {
        connack = code;
        if (code == 0) {
            connected_at = mono_now();
            for (const auto& s : view->subscriptions())
                raw->subscribe(s, 0);
        }
    };
    cb.on_message = [&](const std::string& topic, const std::string& payload, bool) {
        view->update(topic, payload, mono_now());
    };
    // A client id of the library's choosing: several views may watch one fleet.
    auto client = MqttClient::create("", o.broker, nullptr, std::move(cb));
    if (!client) {
        std::fprintf(stderr, "accelctl fleet: %s\n", client.error().message().c_str());
        return kExitUsage;
    }
    raw = client->get();
    if (auto s = raw->connect(); !s) {
        std::fprintf(stderr, "accelctl fleet: %s\n", s.error().message().c_str());
        return kExitUnavailable;
    }

    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigset_t old_mask;
    sigprocmask(SIG_BLOCK, &mask, &old_mask);
    const int sfd = ::signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);

    const bool live = !o.json && !o.once;
    const bool tty = ::isatty(STDOUT_FILENO) == 1;
    const double start = mono_now();
    // Nothing is drawn before the broker has accepted the connection (a fleet that is not there is not
    // an empty one); the gathering time starts then, when the retained topics come.
    constexpr double kNever = std::numeric_limits<double>::infinity();
    double next_draw = kNever;
    int rc = 0;
    for (;;) {
        const double now = mono_now();
        if (connected_at >= 0 && next_draw == kNever)
            next_draw = connected_at + (live ? std::min(o.wait_s, 0.5) : o.wait_s);
        if (connack > 0) {
            std::fprintf(stderr, "accelctl fleet: the broker refused the connection: %s\n",
                MqttClient::describe_connack(connack).c_str());
            rc = MqttClient::is_permanent_connack(connack) ? kExitNoPerm : kExitUnavailable;
            break;
        }
        if (lost) {
            std::fprintf(stderr, "accelctl fleet: lost the broker %s\n", o.broker.url.c_str());
            rc = kExitUnavailable;
            break;
        }
        if (connack < 0 && now - start > o.connect_timeout_s) {
            std::fprintf(stderr,
                "accelctl fleet: no answer from %s within %g s: the broker cannot be reached\n",
                o.broker.url.c_str(), o.connect_timeout_s);
            rc = kExitUnavailable;
            break;
        }
        if (now >= next_draw) {
            if (o.json) {
                std::printf("%s\n",
                    view->to_json(now).dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
                if (view->skipped() > 0)
                    std::fprintf(stderr, "accelctl fleet: %s\n", view->skipped_summary().c_str());
                break;
            }
            const std::string t = view->table(now);
            std::printf("%s%s", tty && live ? "\033[H\033[J" : "", t.c_str());
            if (live && !tty)
                std::printf("\n");
            std::fflush(stdout);
            if (o.once)
                break;
            next_draw = now + o.refresh_s;
        }
        const int fd = raw->fd();
        pollfd p[2] = { { sfd, POLLIN, 0 },
            { fd, static_cast<short>(POLLIN | (raw->want_write() ? POLLOUT : 0)), 0 } };
        const double until = connack < 0 ? start + o.connect_timeout_s : next_draw;
        const int timeout = static_cast<int>(std::max(0.0, std::min(until - now, 1.0)) * 1000) + 1;
        if (::poll(p, 2, timeout) < 0 && errno != EINTR)
            break;
        if (p[0].revents & POLLIN) {
            // Taken from the signalfd: left pending, it would kill the process when the mask is restored
            // (Ctrl-C or SIGTERM ended the live view with 130 or 143, not 0).
            signalfd_siginfo si {};
            const ssize_t n = ::read(sfd, &si, sizeof si);
            (void)n;
            rc = 0;
            break;
        }
        if (fd < 0) {
            lost = true;
            continue;
        }
        int r = MOSQ_ERR_SUCCESS;
        if (p[1].revents & (POLLIN | POLLHUP | POLLERR))
            r = raw->loop_read();
        if (r == MOSQ_ERR_SUCCESS && (p[1].revents & POLLOUT))
            r = raw->loop_write();
        if (r == MOSQ_ERR_SUCCESS)
            r = raw->loop_misc();
        if (r != MOSQ_ERR_SUCCESS && connack < 0) {
            // Lost before the broker answered (a TLS peer that resets the handshake, a listener that
            // closes at once): not a fleet, a broker that cannot be reached.
            std::fprintf(stderr,
                "accelctl fleet: %s closed the connection before answering: the broker cannot be reached "
                "(%s)\n",
                o.broker.url.c_str(), MqttClient::describe(r).c_str());
            rc = kExitUnavailable;
            break;
        }
        if (r != MOSQ_ERR_SUCCESS && connack == 0) {
            std::fprintf(
                stderr, "accelctl fleet: %s: %s\n", o.broker.url.c_str(), MqttClient::describe(r).c_str());
            rc = kExitUnavailable;
            break;
        }
        if (r != MOSQ_ERR_SUCCESS)
            lost = true;
        // A TLS peer that resets the handshake: libmosquitto reports success while every write fails,
        // and poll() returns at once for as long as one waits (about 9,700 times a second).
        if (connack < 0 && (p[1].revents & POLLHUP)) {
            std::fprintf(stderr,
                "accelctl fleet: %s closed the connection before answering: the broker cannot be reached\n",
                o.broker.url.c_str());
            rc = kExitUnavailable;
            break;
        }
    }
    raw->disconnect();
    if (sfd >= 0)
        ::close(sfd);
    sigprocmask(SIG_SETMASK, &old_mask, nullptr);
    return rc;
}

void add_fleet_command(CLI::App& app, int& exit_code)
{
    auto o = std::make_shared<FleetOptions>();
    auto* fleet = app.add_subcommand("fleet", "show every board publishing through acceld-mqtt on a broker");
    fleet->add_option("--broker", o->broker.url, "mqtt://HOST[:PORT] or mqtts://HOST[:PORT]")->required();
    fleet->add_option("--prefix", o->pattern, "the boards' prefixes, + for any level (default acceld/+)");
    fleet->add_flag("--json", o->json, "print the boards as JSON once and exit");
    fleet->add_flag("--once", o->once, "print the table once and exit");
    fleet->add_option("--wait", o->wait_s, "seconds to gather once connected, before printing (default 2)")
        ->check(seconds_in(0.0, 3600.0));
    fleet
        ->add_option("--connect-timeout", o->connect_timeout_s,
            "seconds to wait for the broker to accept the connection (default 10)")
        ->check(seconds_in(0.1, 3600.0));
    fleet->add_option("--ca-file", o->broker.tls.ca_file, "CA certificate(s) that verify the broker");
    fleet->add_option("--cert-file", o->broker.tls.cert_file, "client certificate");
    fleet->add_option("--key-file", o->broker.tls.key_file, "client certificate's key");
    fleet->add_option("--username", o->broker.username, "user name at the broker");
    fleet->add_option("--password-file", o->broker.password_file, "file whose first line is the password");
    fleet->callback([o, &exit_code] { exit_code = run_fleet(*o); });
}

} // namespace acceld::mqtt
