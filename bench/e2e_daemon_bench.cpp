// SPDX-License-Identifier: MIT
// Daemon figures that daemon_bench does not take: 3200 Hz with 1 and 64 watchers, and 40 Hz with 64
// watchers among 256 connected clients. CPU per second and resident memory of the daemon, latency from
// a sample's timestamp (the daemon's CLOCK_MONOTONIC) to its receipt here (p50, p99, max), lost
// samples from seq continuity. Prints a table; asserts nothing.
// Usage: e2e_daemon_bench [SECONDS per case, default 10]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "tests/hardening/daemon_harness.h"

using namespace acceld::hardening;

namespace {

struct Case {
    int rate_hz;
    int watchers;
    int idle; // connected clients that only listen for nothing
};

struct Figures {
    double cpu_percent = 0;
    long rss_kib = 0;
    double p50_ms = 0, p99_ms = 0, max_ms = 0;
    unsigned long long received = 0, lost = 0, dropped = 0;
};

// Pulls "key":number out of a SAMPLE line without a full JSON parse (the bench must keep up at 3200 Hz).
bool number_after(const char* line, const char* key, double& out)
{
    const char* p = std::strstr(line, key);
    if (p == nullptr)
        return false;
    out = std::strtod(p + std::strlen(key), nullptr);
    return true;
}

Figures run(const Case& c, int seconds)
{
    Figures f;
    TempDir dir("bench");
    DaemonOptions o;
    o.log_level = "warning";
    o.config_toml = "[sensor]\nrate_hz = " + std::to_string(c.rate_hz) + "\n[socket]\nmax_clients = 300\n";
    Daemon d(dir, o);
    std::string error;
    if (!d.start(error)) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return f;
    }
    std::vector<Client> clients(static_cast<size_t>(c.watchers));
    for (auto& cl : clients) {
        if (cl.connect(d.socket_path()) != 0 || !cl.read_json(3000) || !cl.request({ { "cmd", "watch" } }))
            return f;
    }
    std::vector<Client> idle(static_cast<size_t>(c.idle));
    for (auto& cl : idle) {
        if (cl.connect(d.socket_path()) != 0 || !cl.read_json(3000))
            return f;
    }
    std::vector<pollfd> fds(clients.size());
    std::vector<double> latency_ms;
    latency_ms.reserve(static_cast<size_t>(c.rate_hz) * static_cast<size_t>(seconds) * clients.size());
    std::vector<long long> last_seq(clients.size(), -1);
    std::vector<std::string> lines;
    bool measuring = false;
    double cpu0 = 0;
    const int64_t t0 = monotonic_ns();
    const int64_t warmup_end = t0 + 2'000'000'000;
    const int64_t end = warmup_end + static_cast<int64_t>(seconds) * 1'000'000'000;
    long rss_max = 0;
    int64_t next_rss = warmup_end;
    while (monotonic_ns() < end) {
        if (!measuring && monotonic_ns() >= warmup_end) {
            measuring = true;
            cpu0 = d.cpu_seconds();
        }
        if (measuring && monotonic_ns() >= next_rss) {
            rss_max = std::max(rss_max, d.rss_kib());
            next_rss += 500'000'000;
        }
        for (size_t i = 0; i < clients.size(); ++i)
            fds[i] = { clients[i].fd(), POLLIN, 0 };
        if (::poll(fds.data(), fds.size(), 50) <= 0)
            continue;
        for (size_t i = 0; i < clients.size(); ++i) {
            if (!(fds[i].revents & POLLIN))
                continue;
            lines.clear();
            clients[i].drain_lines(lines);
            const int64_t now = monotonic_ns();
            for (const auto& line : lines) {
                double seq = 0, mono = 0, dropped = 0;
                if (line.find("\"class\":\"SAMPLE\"") == std::string::npos
                    || !number_after(line.c_str(), "\"seq\":", seq)
                    || !number_after(line.c_str(), "\"mono\":", mono))
                    continue;
                const auto s = static_cast<long long>(seq);
                if (measuring) {
                    if (last_seq[i] >= 0 && s != last_seq[i] + 1)
                        f.lost += static_cast<unsigned long long>(s - last_seq[i] - 1);
                    if (number_after(line.c_str(), "\"dropped\":", dropped))
                        f.dropped += static_cast<unsigned long long>(dropped);
                    latency_ms.push_back(static_cast<double>(now - static_cast<int64_t>(mono * 1e9)) / 1e6);
                    ++f.received;
                }
                last_seq[i] = s;
            }
        }
    }
    f.cpu_percent = (d.cpu_seconds() - cpu0) / seconds * 100.0;
    f.rss_kib = rss_max;
    if (!latency_ms.empty()) {
        std::sort(latency_ms.begin(), latency_ms.end());
        f.p50_ms = latency_ms[latency_ms.size() / 2];
        f.p99_ms = latency_ms[latency_ms.size() * 99 / 100];
        f.max_ms = latency_ms.back();
    }
    return f;
}

} // namespace

int main(int argc, char** argv)
{
    const int seconds = argc > 1 ? std::max(1, std::atoi(argv[1])) : 10;
    double load[3] = {};
    ::getloadavg(load, 3);
    std::printf("acceld end to end, simulated sensor, %d s per case after 2 s warm-up; %ld cores, load "
                "average %.1f at start\n",
        seconds, ::sysconf(_SC_NPROCESSORS_ONLN), load[0]);
    std::printf("| rate Hz | watchers | idle clients | daemon CPU %% of a core | RSS KiB | latency p50 ms | "
                "p99 ms | max ms | received | lost | dropped |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const Case c : { Case { 3200, 1, 0 }, Case { 3200, 64, 0 }, Case { 40, 64, 192 } }) {
        const Figures f = run(c, seconds);
        std::printf("| %d | %d | %d | %.2f | %ld | %.2f | %.2f | %.2f | %llu | %llu | %llu |\n", c.rate_hz,
            c.watchers, c.idle, f.cpu_percent, f.rss_kib, f.p50_ms, f.p99_ms, f.max_ms, f.received, f.lost,
            f.dropped);
        std::fflush(stdout);
    }
    return 0;
}
