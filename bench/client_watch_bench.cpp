// SPDX-License-Identifier: MIT
// The client libraries at the daemon's highest output rate: the real acceld on the simulated sensor at
// 3200 Hz, watched at full rate by one client at a time, libacceld (acceld_next in this process) and
// the Python package (bench/python_watch_bench.py in a child process). For each: samples received,
// lost (seq jumps: the device's and the daemon's losses too) and, of those, dropped for this client
// because it did not keep up; the client's CPU time per sample, and beside it the daemon's own per sample
// over the same seconds (CPU from the scheduler's accounting, common/process_cpu.h). Figures only; nothing is
// asserted. Usage: client_watch_bench [SECONDS per case, default 10]
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>

#include <nlohmann/json.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "acceld/acceld.h"
#include "tests/hardening/daemon_harness.h"

using namespace acceld::hardening;

namespace {

constexpr int kRateHz = 3200;

struct Figures {
    std::string python; // the Python watcher's interpreter version
    unsigned long long received = 0, lost = 0,
                       dropped = 0; // lost: seq jumps; dropped: of them, this client's
    double client_cpu_s = 0, daemon_cpu_s = 0, seconds = 0;
};

double process_cpu_s()
{
    timespec ts {};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) / 1e9;
}

// libacceld in this process: 2 s of warm-up, then `seconds` measured.
Figures c_watcher(Daemon& d, int seconds)
{
    Figures f;
    int error = 0;
    acceld_client* c = acceld_open(d.socket_path().c_str(), &error);
    if (!c || acceld_watch(c, 0, 0) != 0) {
        std::fprintf(stderr, "client_watch_bench: %s\n", acceld_strerror(error));
        acceld_close(c);
        return f;
    }
    acceld_sample s {};
    const int64_t warm = monotonic_ns() + 2'000'000'000;
    while (monotonic_ns() < warm && acceld_next(c, &s, 1000) == 0) { }
    uint64_t last = s.seq;
    const double cpu0 = process_cpu_s(), daemon0 = d.cpu_seconds();
    const int64_t t0 = monotonic_ns(), end = t0 + static_cast<int64_t>(seconds) * 1'000'000'000;
    while (monotonic_ns() < end) {
        if (acceld_next(c, &s, 1000) != 0)
            break;
        f.lost += s.seq - last - 1;
        f.dropped += s.dropped;
        last = s.seq;
        ++f.received;
    }
    f.client_cpu_s = process_cpu_s() - cpu0;
    f.daemon_cpu_s = d.cpu_seconds() - daemon0;
    f.seconds = static_cast<double>(monotonic_ns() - t0) / 1e9;
    acceld_close(c);
    return f;
}

// Reads from fd up to and including the next newline; "" at the end of the stream.
std::string read_line(int fd)
{
    std::string line;
    char c;
    while (::read(fd, &c, 1) == 1) {
        line += c;
        if (c == '\n')
            break;
    }
    return line;
}

// The Python package in a child process. It prints "measuring" when its window starts and one JSON
// line of its own figures when it ends: the daemon's CPU is taken between the two.
Figures python_watcher(Daemon& d, int seconds)
{
    Figures f;
    int out[2];
    if (::pipe(out) != 0)
        return f;
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(out[1], STDOUT_FILENO);
        ::close(out[0]);
        ::setenv("PYTHONPATH", ACCELD_SOURCE_DIR "/python/src", 1);
        const std::string secs = std::to_string(seconds);
        ::execlp("python3", "python3", ACCELD_SOURCE_DIR "/bench/python_watch_bench.py", "--socket",
            d.socket_path().c_str(), "--seconds", secs.c_str(), "--warmup", "2", static_cast<char*>(nullptr));
        ::_exit(127);
    }
    ::close(out[1]);
    double daemon0 = 0;
    if (read_line(out[0]).rfind("measuring", 0) == 0)
        daemon0 = d.cpu_seconds();
    const std::string text = read_line(out[0]);
    f.daemon_cpu_s = d.cpu_seconds() - daemon0;
    ::close(out[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (daemon0 == 0 || j.is_discarded() || !j.is_object()) {
        std::fprintf(stderr, "client_watch_bench: the Python watcher said: %s\n", text.c_str());
        return Figures {};
    }
    f.received = j.value("received", 0ull);
    f.lost = j.value("lost", 0ull);
    f.dropped = j.value("dropped", 0ull);
    f.python = j.value("python", "");
    f.client_cpu_s = j.value("cpu_s", 0.0);
    f.seconds = j.value("seconds", 0.0);
    return f;
}

void print(const char* name, const Figures& f)
{
    const double n = static_cast<double>(f.received);
    std::printf("%-26s %8.1f %10llu %7llu %8llu %10.2f %8.1f %10.2f %8.1f\n", name, n / f.seconds, f.received,
        f.lost, f.dropped, n > 0 ? f.client_cpu_s / n * 1e6 : 0, f.client_cpu_s / f.seconds * 100,
        n > 0 ? f.daemon_cpu_s / n * 1e6 : 0, f.daemon_cpu_s / f.seconds * 100);
}

} // namespace

int main(int argc, char** argv)
{
    const int seconds = argc > 1 ? std::max(1, std::atoi(argv[1])) : 10;
    double load[3] = {};
    ::getloadavg(load, 3);
    std::printf("client libraries at acceld's highest output rate (%d Hz, simulated sensor), one full-rate "
                "watcher at a time, %d s per case after 2 s warm-up; %ld cores, load average %.1f at start\n",
        kRateHz, seconds, ::sysconf(_SC_NPROCESSORS_ONLN), load[0]);
    std::printf("%-26s %8s %10s %7s %8s %10s %8s %10s %8s\n", "watcher", "rate/s", "received", "lost",
        "dropped", "us/sample", "cpu %", "daemon us", "daemon %");
    for (int which = 0; which < 2; ++which) {
        TempDir dir("client-bench");
        DaemonOptions o;
        o.log_level = "warning";
        o.config_toml = "[sensor]\nrate_hz = " + std::to_string(kRateHz) + "\n";
        Daemon d(dir, o);
        std::string error;
        if (!d.start(error)) {
            std::fprintf(stderr, "%s\n", error.c_str());
            return 1;
        }
        if (which == 0) {
            print("libacceld (acceld_next)", c_watcher(d, seconds));
        } else {
            const Figures f = python_watcher(d, seconds);
            print(("python " + f.python + " Client.watch").c_str(), f);
        }
    }
    return 0;
}
