// SPDX-License-Identifier: MIT
// acceld under load, measured from outside: the real daemon on the simulated sensor, N watchers on its
// socket. Prints CPU per second (from the scheduler's accounting), resident memory, the latency from each
// sample's timestamp ("mono", when its newest device sample was measured) to its receipt here (p50, p99), and
// samples lost (seq gaps and "dropped" fields). Beside each case it measures, over the same seconds, a
// reference: a thread that wakes on a timerfd as often as the daemon's interrupts come and sends their
// samples' worth of lines to as many readers as the daemon has watchers, one send each per wake: the least
// any daemon serving one stream socket per watcher can spend on this machine at that moment. Asserts nothing.
// Usage: daemon_bench [SECONDS per case, default 10] [RATE_HZ WATCHERS: that case alone]
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <poll.h>
#include <spawn.h>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/timerfd.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/clock.h"
#include "common/process_cpu.h"

extern char** environ;

namespace {

constexpr int64_t kNsPerSecondBench = 1'000'000'000;

struct Watcher {
    int fd = -1;
    std::string buf;
    uint64_t last_seq = 0;
    bool first = true;
    uint64_t received = 0;
    uint64_t lost = 0;
};

int connect_to(const std::string& path)
{
    sockaddr_un a {};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

// The daemon's STATUS object (discarded if it does not come), from a connection of its own.
nlohmann::json daemon_status(const std::string& sock)
{
    const int c = connect_to(sock);
    if (c < 0)
        return nullptr;
    const char req[] = "{\"cmd\":\"status\"}\n";
    (void)::send(c, req, sizeof req - 1, MSG_NOSIGNAL);
    std::string buf;
    char tmp[65536];
    while (std::count(buf.begin(), buf.end(), '\n') < 2) { // VERSION, then STATUS
        pollfd p { c, POLLIN, 0 };
        if (::poll(&p, 1, 2000) <= 0)
            break;
        const ssize_t n = ::read(c, tmp, sizeof tmp);
        if (n <= 0)
            break;
        buf.append(tmp, static_cast<size_t>(n));
    }
    ::close(c);
    const size_t nl = buf.find('\n');
    if (nl == std::string::npos)
        return nullptr;
    return nlohmann::json::parse(buf.substr(nl + 1, buf.find('\n', nl + 1) - nl - 1), nullptr, false);
}

// CPU seconds (exact, see common/process_cpu.h), and VmRSS in KiB.
void proc_figures(pid_t pid, double& cpu_s, long& rss_kib)
{
    cpu_s = acceld::process_cpu_seconds(pid);
    std::ifstream status("/proc/" + std::to_string(pid) + "/status");
    for (std::string line; std::getline(status, line);) {
        if (line.rfind("VmRSS:", 0) == 0)
            rss_kib = std::stol(line.substr(6));
    }
}

// The reference: a ticker thread (a timerfd ticking as often as the daemon's interrupts come, and on each
// tick one send of as many 160-byte lines as the daemon has samples per interrupt to each of as many
// readers as the daemon has watchers) and a reader thread that discards what it receives. Only the ticker's
// CPU is the figure.
class Reference {
public:
    Reference(double wakes_hz, size_t lines_per_wake, size_t readers)
        : pairs_(readers)
    {
        epoll_ = ::epoll_create1(EPOLL_CLOEXEC);
        for (auto& p : pairs_) {
            ::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, p.data());
            epoll_event ev {};
            ev.events = EPOLLIN;
            ev.data.fd = p[1];
            ::epoll_ctl(epoll_, EPOLL_CTL_ADD, p[1], &ev);
        }
        reader_ = std::thread([this] {
            char buf[4096];
            epoll_event evs[64];
            while (!stop_) {
                const int n = ::epoll_wait(epoll_, evs, 64, 100);
                for (int i = 0; i < n; ++i)
                    (void)::read(evs[i].data.fd, buf, sizeof buf);
            }
        });
        ticker_ = std::thread([this, wakes_hz, lines_per_wake] {
            tid_ = static_cast<pid_t>(::syscall(SYS_gettid));
            const int tfd = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
            const auto period = static_cast<long>(1e9 / wakes_hz);
            acceld::MonotonicClock clock;
            const int64_t first = clock.now_ns() + period;
            itimerspec spec { { period / 1'000'000'000L, period % 1'000'000'000L },
                { first / 1'000'000'000L, first % 1'000'000'000L } };
            ::timerfd_settime(tfd, TFD_TIMER_ABSTIME, &spec, nullptr);
            uint64_t tick = 0;
            std::string line;
            for (size_t i = 0; i < lines_per_wake; ++i)
                line += std::string(159, 'x') + '\n';
            while (!stop_) {
                uint64_t ticks = 0;
                if (::read(tfd, &ticks, sizeof ticks) != sizeof ticks)
                    break;
                tick += ticks;
                const int64_t late = clock.now_ns() - (first + static_cast<int64_t>(tick - 1) * period);
                if (measuring_ && late > max_late_ns_)
                    max_late_ns_ = late;
                for (const auto& p : pairs_)
                    (void)::send(p[0], line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
            }
            ::close(tfd);
        });
        while (tid_ == 0)
            std::this_thread::yield();
    }
    ~Reference()
    {
        stop_ = true;
        ticker_.join();
        reader_.join();
        for (auto& p : pairs_) {
            ::close(p[0]);
            ::close(p[1]);
        }
        ::close(epoll_);
    }
    // From now on the longest a tick waited past its expiry counts (the start-up is left out).
    void start_measuring() { measuring_ = true; }
    double max_late_ms() const { return static_cast<double>(max_late_ns_) / 1e6; }
    double cpu_seconds() const
    {
        std::ifstream in("/proc/self/task/" + std::to_string(tid_) + "/schedstat");
        double ns = 0;
        in >> ns;
        return ns / 1e9;
    }

private:
    std::vector<std::array<int, 2>> pairs_;
    int epoll_ = -1;
    std::atomic<bool> stop_ { false };
    std::atomic<pid_t> tid_ { 0 };
    std::atomic<bool> measuring_ { false };
    std::atomic<int64_t> max_late_ns_ { 0 };
    std::thread reader_, ticker_;
};

struct Result {
    double cpu_percent = 0;
    double cpu_median_percent = 0; // of the one-second windows
    double reference_percent = 0;
    double reference_late_ms = 0; // the longest a reference tick came after its timer expired
    double wakeups_per_sample = 0; // times a daemon thread was put on a CPU, per output sample
    double cpu_us_per_sample = 0;
    long rss_kib = 0;
    double p50_ms = 0, p99_ms = 0;
    uint64_t received = 0, lost = 0;
    nlohmann::json counters;
};

Result run_case(int rate_hz, int watchers, double seconds)
{
    char tmpl[] = "/tmp/acceld-bench-XXXXXX";
    const std::string dir = ::mkdtemp(tmpl);
    const std::string sock = dir + "/acceld.sock";
    std::ofstream(dir + "/acceld.toml")
        << "[sensor]\nrate_hz = " << rate_hz << "\n[socket]\nmax_clients = 128\n";
    std::vector<std::string> argv = { ACCELD_BINARY, "--simulate", "--config", dir + "/acceld.toml",
        "--socket", sock, "--state-dir", dir + "/state", "--log-level", "warning" };
    std::vector<char*> args;
    for (auto& a : argv)
        args.push_back(a.data());
    args.push_back(nullptr);
    pid_t pid = -1;
    posix_spawn(&pid, args[0], nullptr, nullptr, args.data(), environ);
    int probe = -1;
    for (int i = 0; i < 200 && probe < 0; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(25));
        probe = connect_to(sock);
    }
    ::close(probe);
    std::vector<Watcher> ws(static_cast<size_t>(watchers));
    for (auto& w : ws) {
        w.fd = connect_to(sock);
        const char req[] = "{\"cmd\":\"watch\"}\n";
        (void)::send(w.fd, req, sizeof req - 1, MSG_NOSIGNAL);
    }
    acceld::MonotonicClock clock;
    // The reference wakes as often as the daemon is interrupted (its rate plan, from status).
    double wakes_hz = rate_hz;
    if (const auto st = daemon_status(sock); st.is_object() && st["sensor"].value("watermark", 0) > 0)
        wakes_hz = st["sensor"].value("native_hz", 0.0) / st["sensor"]["watermark"].get<int>();
    if (!(wakes_hz > 0) || wakes_hz > rate_hz)
        wakes_hz = rate_hz;
    Reference reference(wakes_hz, static_cast<size_t>(std::max(1.0, std::round(rate_hz / wakes_hz))),
        static_cast<size_t>(watchers));
    std::vector<double> latency_ms;
    std::vector<double> window_percent;
    double t0 = 0, t1 = 0, ref0 = 0, slices0 = 0;
    long rss = 0;
    // The first second (the backlog since connecting, start-up) is read but not measured.
    const int64_t start = clock.now_ns() + kNsPerSecondBench;
    const int64_t end = start + static_cast<int64_t>(seconds * 1e9);
    // The one-second CPU windows are read on a thread of their own: reading /proc in the receiving loop
    // would delay the samples that arrive meanwhile and show in the latency tail.
    std::atomic<bool> windows_done { false };
    std::thread windows([&] {
        while (clock.now_ns() < start)
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        double last_cpu = acceld::process_cpu_seconds(pid);
        int64_t last = clock.now_ns();
        while (!windows_done) {
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
            const int64_t now = clock.now_ns();
            if (now - last < kNsPerSecondBench || now > end)
                continue;
            const double cpu = acceld::process_cpu_seconds(pid);
            window_percent.push_back(100.0 * (cpu - last_cpu) * 1e9 / static_cast<double>(now - last));
            last_cpu = cpu;
            last = now;
        }
    });
    bool counting = false;
    std::vector<pollfd> pfds;
    for (auto& w : ws)
        pfds.push_back({ w.fd, POLLIN, 0 });
    while (clock.now_ns() < end) {
        if (!counting && clock.now_ns() >= start) {
            counting = true;
            proc_figures(pid, t0, rss);
            ref0 = reference.cpu_seconds();
            reference.start_measuring();
            slices0 = acceld::process_sched_figures(pid).timeslices;
            for (auto& w : ws) {
                w.received = 0;
                w.lost = 0;
            }
        }
        if (::poll(pfds.data(), pfds.size(), 100) <= 0)
            continue;
        for (size_t i = 0; i < ws.size(); ++i) {
            if (!(pfds[i].revents & POLLIN))
                continue;
            char buf[65536];
            const ssize_t n = ::read(ws[i].fd, buf, sizeof buf);
            if (n <= 0)
                continue;
            const int64_t now = clock.now_ns();
            Watcher& w = ws[i];
            w.buf.append(buf, static_cast<size_t>(n));
            size_t pos;
            while ((pos = w.buf.find('\n')) != std::string::npos) {
                // Field extraction by hand: a JSON parser here would make the client the bottleneck.
                const std::string line = w.buf.substr(0, pos);
                w.buf.erase(0, pos + 1);
                if (line.rfind("{\"class\":\"SAMPLE\"", 0) != 0)
                    continue;
                const uint64_t seq = std::strtoull(line.c_str() + line.find("\"seq\":") + 6, nullptr, 10);
                const double mono = std::strtod(line.c_str() + line.find("\"mono\":") + 7, nullptr);
                if (const size_t d = line.find("\"dropped\":"); d != std::string::npos)
                    w.lost += std::strtoull(line.c_str() + d + 10, nullptr, 10);
                if (!w.first && seq != w.last_seq + 1)
                    w.lost += seq - w.last_seq - 1;
                w.first = false;
                w.last_seq = seq;
                ++w.received;
                if (now >= start)
                    latency_ms.push_back(static_cast<double>(now) / 1e6 - mono * 1e3);
            }
        }
    }
    proc_figures(pid, t1, rss);
    windows_done = true;
    windows.join();
    const double slices1 = acceld::process_sched_figures(pid).timeslices;
    const double ref1 = reference.cpu_seconds();
    const double elapsed = static_cast<double>(clock.now_ns() - start) / 1e9;
    Result r;
    r.cpu_percent = 100.0 * (t1 - t0) / elapsed;
    r.reference_percent = 100.0 * (ref1 - ref0) / elapsed;
    r.reference_late_ms = reference.max_late_ms();
    const double samples = elapsed * rate_hz;
    r.wakeups_per_sample = (slices1 - slices0) / samples;
    r.cpu_us_per_sample = (t1 - t0) * 1e6 / samples;
    if (!window_percent.empty()) {
        std::sort(window_percent.begin(), window_percent.end());
        r.cpu_median_percent = window_percent[window_percent.size() / 2];
    }
    r.rss_kib = rss;
    std::sort(latency_ms.begin(), latency_ms.end());
    if (!latency_ms.empty()) {
        r.p50_ms = latency_ms[latency_ms.size() / 2];
        r.p99_ms = latency_ms[std::min(latency_ms.size() - 1, latency_ms.size() * 99 / 100)];
    }
    for (auto& w : ws) {
        r.received += w.received;
        r.lost += w.lost;
    }
    // The daemon's own counters: device samples lost, samples it missed, messages it dropped.
    if (const auto st = daemon_status(sock); st.is_object()) {
        r.counters = { { "lost_device_samples", st["sensor"]["counters"]["lost_device_samples"] },
            { "overruns", st["sensor"]["counters"]["overruns"] },
            { "missed_by_daemon", st["counters"]["missed_by_daemon"] },
            { "dropped_messages", st["counters"]["dropped_messages"] } };
    }
    for (auto& w : ws)
        ::close(w.fd);
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    std::filesystem::remove_all(dir);
    return r;
}

} // namespace

int main(int argc, char** argv)
{
    const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
    struct Case {
        int rate;
        int watchers;
    };
    std::vector<Case> cases = { { 40, 1 }, { 40, 64 }, { 3200, 16 } };
    if (argc > 3)
        cases = { { std::atoi(argv[2]), std::atoi(argv[3]) } };
    std::printf("acceld --simulate, %.0f s per case, %ld cores\n", seconds, sysconf(_SC_NPROCESSORS_ONLN));
    std::printf(
        "cpu_%%: the daemon's CPU over the whole case; cpu_med_%%: median of its one-second windows;\n"
        "ref_%%: the reference thread (a timerfd wake-up per interrupt of the daemon, one send to each\n"
        "of as many readers as it has watchers) over the same time; ref_late_ms: the longest one of\n"
        "its ticks came after its timer expired (a FIFO of 32 entries holds 10 ms at 3200 Hz);\n"
        "wakes and us: the daemon's wake-ups (times its threads were put on a CPU), CPU per sample\n");
    std::printf("%7s %8s %9s %9s %9s %11s %6s %7s %9s %10s %10s %10s %6s  daemon counters\n", "rate_hz",
        "watchers", "cpu_%", "cpu_med_%", "ref_%", "ref_late_ms", "wakes", "us", "rss_MiB", "p50_ms",
        "p99_ms", "received", "lost");
    for (const auto& c : cases) {
        const Result r = run_case(c.rate, c.watchers, seconds);
        std::printf("%7d %8d %9.3f %9.3f %9.3f %11.2f %6.2f %7.1f %9.2f %10.2f %10.2f %10llu %6llu  %s\n",
            c.rate, c.watchers, r.cpu_percent, r.cpu_median_percent, r.reference_percent, r.reference_late_ms,
            r.wakeups_per_sample, r.cpu_us_per_sample, static_cast<double>(r.rss_kib) / 1024.0, r.p50_ms,
            r.p99_ms, static_cast<unsigned long long>(r.received), static_cast<unsigned long long>(r.lost),
            r.counters.dump().c_str());
        std::fflush(stdout);
    }
    return 0;
}
