// SPDX-License-Identifier: MIT
// acceld-mqtt's figures, measured from outside on this machine: Debian's mosquitto on 127.0.0.1,
// acceld --simulate boards (40 Hz) each with its own acceld-mqtt, and one subscriber.
//   1. one bridge at 1 Hz and at 40 Hz: CPU (% of one core, from the scheduler's accounting) and RSS;
//   2. 64 bridges at 10 Hz: messages delivered against messages made (the bridges' own counters),
//      and the latency from each tilt's "time" (its newest sample) to its arrival at the subscriber.
// usage: mqtt_bench [--seconds S] [--bridges N] [--rate HZ]   (defaults 30, 64, 10)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/process_cpu.h"
#include "tests/mqtt/mqtt_fixture.h"

using namespace acceld::mqtt::test;

namespace {

long rss_kib(pid_t pid)
{
    const std::string s = acceld::hardening::read_file("/proc/" + std::to_string(pid) + "/status");
    const size_t at = s.find("VmRSS:");
    return at == std::string::npos ? -1 : std::strtol(s.c_str() + at + 6, nullptr, 10);
}

void sleep_s(double s)
{
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(s * 1000)));
}

double percentile(std::vector<double> v, double p)
{
    if (v.empty())
        return NAN;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())))];
}

bool one_bridge(double rate, double seconds)
{
    TempDir dir("mqtt-bench");
    Broker broker(dir);
    std::string error;
    if (!broker.start(error)) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return false;
    }
    Subscriber sub(broker.port(), { "acceld/#" });
    sub.wait_connected(5000);
    Board board("bench", broker.url(), { "--rate", std::to_string(rate), "--log-level", "notice" });
    if (!board.start(error)) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return false;
    }
    if (!sub.wait_for("acceld/bench/tilt", 10000)) {
        std::fprintf(stderr, "no tilt: %s\n", board.bridge().log().c_str());
        return false;
    }
    sleep_s(2); // past the start-up
    const pid_t pid = board.bridge().pid();
    const double cpu0 = acceld::process_cpu_seconds(pid);
    const double t0 = mono_now();
    sleep_s(seconds);
    const double cpu = acceld::process_cpu_seconds(pid) - cpu0;
    const double wall = mono_now() - t0;
    std::printf("one bridge at %4.0f Hz (acceld at 40 Hz): CPU %.2f %% of a core, RSS %ld KiB, over %.0f s\n",
        rate, 100.0 * cpu / wall, rss_kib(pid), wall);
    return true;
}

bool many_bridges(int n, double rate, double seconds)
{
    TempDir dir("mqtt-bench-many");
    Broker broker(dir);
    std::string error;
    if (!broker.start(error)) {
        std::fprintf(stderr, "%s\n", error.c_str());
        return false;
    }
    std::vector<std::unique_ptr<Board>> boards;
    for (int i = 0; i < n; ++i) {
        boards.push_back(std::make_unique<Board>("b" + std::to_string(i), broker.url(),
            std::vector<std::string> { "--rate", std::to_string(rate), "--log-level", "notice" }));
        if (!boards.back()->start(error)) {
            std::fprintf(stderr, "%s\n", error.c_str());
            return false;
        }
    }
    Subscriber sub(broker.port(), { "acceld/+/tilt" });
    sub.wait_connected(5000);
    sleep_s(3); // every board streaming
    for (auto& b : boards) {
        if (!b->bridge().running()) {
            std::fprintf(stderr, "%s's bridge exited: %s\n", b->id().c_str(), b->bridge().log().c_str());
            return false;
        }
    }
    const double t0 = unix_now();
    const double cpu0 = acceld::process_cpu_seconds(boards[0]->bridge().pid());
    const double broker0 = acceld::process_cpu_seconds(broker.pid());
    sleep_s(seconds);
    const double t1 = unix_now();
    const double cpu1 = acceld::process_cpu_seconds(boards[0]->bridge().pid());
    const double broker1 = acceld::process_cpu_seconds(broker.pid());
    sleep_s(1.5); // the last ones in flight
    const auto all = sub.messages();
    double delivered = 0, payload_bytes = 0;
    std::vector<double> latency;
    // Delivered and latency over the window [t0, t1) by the tilts' own time.
    for (const auto& m : all) {
        if (m.topic.size() < 5 || m.topic.compare(m.topic.size() - 5, 5, "/tilt") != 0)
            continue;
        const auto j = nlohmann::json::parse(m.payload, nullptr, false);
        const double t = j.value("time", 0.0);
        if (t < t0 || t >= t1)
            continue;
        ++delivered;
        payload_bytes += static_cast<double>(m.payload.size());
        latency.push_back(m.received - t);
    }
    // Due: one message per board every 1/rate s of sample time in the window.
    const double made_total = rate * (t1 - t0) * static_cast<double>(n);
    std::printf(
        "%d bridges at %.0f Hz into one mosquitto over %.0f s: %.0f tilt messages delivered of %.0f due "
        "(%.2f %%), %.0f msg/s\n",
        n, rate, t1 - t0, delivered, made_total, 100.0 * delivered / made_total, delivered / (t1 - t0));
    std::printf("  tilt payload: %.0f bytes on average (topic acceld/bN/tilt)\n", payload_bytes / delivered);
    std::printf("  latency from the sample's time to the subscriber: p50 %.1f ms, p99 %.1f ms, max %.1f ms\n",
        1e3 * percentile(latency, 0.5), 1e3 * percentile(latency, 0.99), 1e3 * percentile(latency, 1.0));
    std::printf("  mosquitto: CPU %.2f %% of a core, RSS %ld KiB (%.0f messages/s in, as many out)\n",
        100.0 * (broker1 - broker0) / (t1 - t0), rss_kib(broker.pid()), delivered / (t1 - t0));
    std::printf("  one of the bridges: CPU %.2f %% of a core, RSS %ld KiB\n",
        100.0 * (cpu1 - cpu0) / (t1 - t0), rss_kib(boards[0]->bridge().pid()));
    return true;
}

} // namespace

int main(int argc, char** argv)
{
    double seconds = 30, rate = 10;
    int bridges = 64;
    for (int i = 1; i + 1 < argc; i += 2) {
        if (std::strcmp(argv[i], "--seconds") == 0)
            seconds = std::atof(argv[i + 1]);
        else if (std::strcmp(argv[i], "--bridges") == 0)
            bridges = std::atoi(argv[i + 1]);
        else if (std::strcmp(argv[i], "--rate") == 0)
            rate = std::atof(argv[i + 1]);
    }
    const bool ok = one_bridge(1, seconds) && one_bridge(40, seconds) && many_bridges(bridges, rate, seconds);
    return ok ? 0 : 1;
}
