// SPDX-License-Identifier: MIT
// libacceld's cost per streamed sample: the line reader alone (parse a SAMPLE line and copy it into a
// struct acceld_sample), nlohmann-json on the same line for comparison (what a C++ client of
// protocol/'s kind pays), and the whole library path (recv, framing, parse, copy: acceld_next) fed by a
// thread that plays the daemon on a Unix socket as fast as the client reads. CPU time is this thread's.
// Figures only; nothing is asserted.
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include <benchmark/benchmark.h>
#include <locale.h>
#include <nlohmann/json.hpp>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "acceld/acceld.h"
#include "libacceld/line_parser.h"

namespace {

// A SAMPLE as acceld writes it (docs/PROTOCOL.md; a calibrated sample of the simulated sensor).
const std::string kLine = R"({"class":"SAMPLE","seq":123456,"time":1797215143.810303,"mono":2955.925672,)"
                          R"("raw":[21.40,-34.60,260.60],"g":[0.00121,-0.00214,1.00002],)"
                          R"("ms2":[0.0119,-0.0210,9.8067],"pitch":-0.069,"roll":-0.123,"calibrated":true,)"
                          R"("health":"ok","averaged":5})";

void BM_LineReaderParseAndCopy(benchmark::State& state)
{
    const locale_t loc = newlocale(LC_NUMERIC_MASK, "C", static_cast<locale_t>(nullptr));
    acceld_line line {};
    acceld_sample s {};
    for (auto _ : state) {
        acceld_line_parse(&line, kLine.data(), kLine.size(), loc);
        acceld_line_sample(&line, &s);
        benchmark::DoNotOptimize(s);
    }
    freelocale(loc);
    state.SetItemsProcessed(state.iterations());
    state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(kLine.size()));
}
BENCHMARK(BM_LineReaderParseAndCopy);

void BM_NlohmannParseAndCopy(benchmark::State& state)
{
    acceld_sample s {};
    for (auto _ : state) {
        const auto j = nlohmann::json::parse(kLine);
        s.seq = j["seq"].get<uint64_t>();
        s.time = j["time"].get<double>();
        s.mono = j["mono"].get<double>();
        for (int i = 0; i < 3; ++i) {
            s.raw[i] = j["raw"][i].get<double>();
            s.g[i] = j["g"][i].get<double>();
            s.ms2[i] = j["ms2"][i].get<double>();
        }
        s.pitch = j["pitch"].get<double>();
        s.roll = j["roll"].get<double>();
        s.calibrated = j["calibrated"].get<bool>();
        s.averaged = j["averaged"].get<uint32_t>();
        benchmark::DoNotOptimize(s);
    }
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_NlohmannParseAndCopy);

// The daemon's side: greets, answers the watch, then writes SAMPLE lines (seq rising) until stopped.
class FakeDaemon {
public:
    FakeDaemon()
    {
        char dir[] = "/tmp/acceld-bench-XXXXXX";
        dir_ = ::mkdtemp(dir) ? dir : "/tmp";
        path_ = dir_ + "/acceld.sock";
        listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_un addr {};
        addr.sun_family = AF_UNIX;
        std::strncpy(addr.sun_path, path_.c_str(), sizeof addr.sun_path - 1);
        if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0
            || ::listen(listen_fd_, 1) != 0)
            std::perror("bench: bind");
        thread_ = std::thread([this] { serve(); });
    }
    ~FakeDaemon()
    {
        stop_ = true;
        thread_.join();
        ::close(listen_fd_);
        ::unlink(path_.c_str());
        ::rmdir(dir_.c_str());
    }
    const std::string& path() const { return path_; }

private:
    void serve()
    {
        // Bounded waits, so that a client that never comes or never asks does not hold the destructor.
        pollfd p { listen_fd_, POLLIN, 0 };
        while (!stop_ && ::poll(&p, 1, 100) == 0) { }
        const int fd = stop_ ? -1 : ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
        if (fd < 0)
            return;
        p = { fd, POLLIN, 0 };
        const std::string hello
            = "{\"class\":\"VERSION\",\"release\":\"bench\",\"proto_major\":1,\"proto_minor\":0}\n";
        ::send(fd, hello.data(), hello.size(), MSG_NOSIGNAL);
        char request[256];
        while (!stop_ && ::poll(&p, 1, 100) == 0) { }
        (void)::recv(fd, request, sizeof request, MSG_DONTWAIT); // the watch
        const std::string ack = "{\"class\":\"WATCH\",\"enable\":true,\"rate_hz\":0,\"raw\":false}\n";
        ::send(fd, ack.data(), ack.size(), MSG_NOSIGNAL);
        // 64 lines a write, as a busy daemon's socket delivers them.
        std::string batch;
        uint64_t seq = 1;
        const size_t at = kLine.find("123456");
        while (!stop_) {
            batch.clear();
            for (int i = 0; i < 64; ++i) {
                std::string line = kLine;
                line.replace(at, 6, std::to_string(seq++));
                batch += line;
                batch += '\n';
            }
            if (::send(fd, batch.data(), batch.size(), MSG_NOSIGNAL) < 0)
                break;
        }
        ::close(fd);
    }

    std::string dir_, path_;
    int listen_fd_ = -1;
    std::atomic<bool> stop_ { false };
    std::thread thread_;
};

void BM_LibraryNextOverASocket(benchmark::State& state)
{
    FakeDaemon daemon;
    int error = 0;
    acceld_client* c = acceld_open(daemon.path().c_str(), &error);
    if (!c || acceld_watch(c, 0, 0) != 0) {
        state.SkipWithError(acceld_strerror(error));
        acceld_close(c);
        return;
    }
    acceld_sample s {};
    for (auto _ : state) {
        if (acceld_next(c, &s, 5000) != 0) {
            state.SkipWithError("acceld_next failed");
            break;
        }
        benchmark::DoNotOptimize(s);
    }
    acceld_close(c); // the writer's send fails, and it ends
    state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LibraryNextOverASocket);

} // namespace

BENCHMARK_MAIN();
