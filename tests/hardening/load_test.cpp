// SPDX-License-Identifier: MIT
// Load and hostile clients against the real daemon: the client limit and its refusal, a client that
// stops reading (bounded memory, nobody else affected), 10,000 connect/disconnect cycles (no descriptor
// or memory left behind), over-long lines, binary garbage, half-open and idle connections.
#include <csignal>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include "tests/hardening/daemon_harness.h"
#include "tests/hardening/load_watchers.h"

// Under AddressSanitizer or ThreadSanitizer the daemon's resident memory is mostly the sanitizer's
// (shadow memory, the quarantine of freed blocks), so the memory bounds are checked only in a plain build.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kMemoryFiguresMeaningful = false;
#else
constexpr bool kMemoryFiguresMeaningful = true;
#endif

namespace acceld::hardening {
namespace {

std::unique_ptr<Daemon> start_daemon(const TempDir& dir, const std::string& toml)
{
    std::string error;
    auto d = hardening::start_daemon(dir, toml, error);
    EXPECT_TRUE(error.empty()) << error;
    return d;
}

Client connect_client(const Daemon& d)
{
    Client c;
    EXPECT_EQ(c.connect(d.socket_path()), 0);
    auto v = c.read_json(3000);
    EXPECT_TRUE(v && (*v)["class"] == "VERSION");
    return c;
}

json status_of(const Daemon& d)
{
    Client c = connect_client(d);
    auto s = c.request({ { "cmd", "status" } });
    return s ? *s : json();
}

TEST(HardeningLoad, PastTheClientLimitANewcomerGetsAClearRefusal)
{
    TempDir dir("limit");
    auto d = start_daemon(dir, "[socket]\nmax_clients = 256\n");
    ASSERT_TRUE(d->running());
    std::vector<Client> clients;
    for (int i = 0; i < 256; ++i)
        clients.push_back(connect_client(*d));
    Client newcomer;
    ASSERT_EQ(newcomer.connect(d->socket_path()), 0);
    auto refusal = newcomer.read_json(3000);
    ASSERT_TRUE(refusal);
    EXPECT_EQ((*refusal)["class"], "ERROR");
    EXPECT_EQ((*refusal)["code"], "too_many_clients");
    EXPECT_NE(refusal->value("message", "").find("256"), std::string::npos) << refusal->dump();
    EXPECT_FALSE(newcomer.read_line(2000)); // and the daemon closes it
    EXPECT_TRUE(newcomer.eof());
    // Every admitted client is still served; one leaving makes room.
    auto s = clients[255].request({ { "cmd", "status" } });
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["clients"]["connected"], 256);
    EXPECT_GE((*s)["clients"]["refused"].get<int>(), 1);
    clients.pop_back();
    ::usleep(100000);
    Client again = connect_client(*d);
    auto s2 = again.request({ { "cmd", "status" } });
    ASSERT_TRUE(s2);
    EXPECT_EQ((*s2)["class"], "STATUS");
}

TEST(HardeningLoad, UnderALowDescriptorLimitEveryClientIsAnsweredAndNothingSpins)
{
    // max_clients = 256 under RLIMIT_NOFILE 64: before the fix accept(2) failed with EMFILE past about
    // 50 clients, the daemon spun at 100 % of a core logging "accept: Too many open files", and those
    // clients got no answer at all.
    TempDir dir("nofile");
    DaemonOptions o;
    o.config_toml = "[socket]\nmax_clients = 256\n";
    o.max_open_files = 64;
    Daemon d(dir, o);
    std::string error;
    ASSERT_TRUE(d.start(error)) << error;
    const int fits = 64 - 32; // daemon::kDescriptorsBesideClients
    EXPECT_NE(d.log().find("serving at most " + std::to_string(fits) + " clients"), std::string::npos)
        << d.log();
    std::vector<Client> clients(70);
    int admitted = 0, refused = 0;
    for (auto& c : clients) {
        ASSERT_EQ(c.connect(d.socket_path()), 0);
        auto first = c.read_json(5000);
        ASSERT_TRUE(first) << "a client got no answer; admitted " << admitted << ", refused " << refused;
        if ((*first)["class"] == "VERSION")
            ++admitted;
        else if ((*first)["class"] == "ERROR" && (*first)["code"] == "too_many_clients")
            ++refused;
    }
    EXPECT_EQ(admitted, fits);
    EXPECT_EQ(refused, 70 - fits);
    // Not a busy loop: an idle daemon at 40 Hz uses about 1 % of a core.
    const double cpu0 = d.cpu_seconds();
    ::usleep(2'000'000);
    EXPECT_LT(d.cpu_seconds() - cpu0, 1.0);
    auto s = clients[0].request({ { "cmd", "status" } });
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["clients"]["connected"], fits);
}

TEST(HardeningLoad, AClientThatStopsReadingCostsBoundedMemoryAndDelaysNobody)
{
    TempDir dir("slow");
    // 400 Hz fills a small queue quickly.
    auto d = start_daemon(dir, "[sensor]\nrate_hz = 400\n[socket]\nclient_queue_bytes = 65536\n");
    constexpr int kSlow = 16;
    std::vector<Client> slow;
    for (int i = 0; i < kSlow; ++i) {
        slow.push_back(connect_client(*d));
        ASSERT_TRUE(slow.back().send({ { "cmd", "watch" } })); // and never read again
    }
    std::vector<Client> good;
    good.push_back(connect_client(*d));
    ASSERT_TRUE(good[0].request({ { "cmd", "watch" } }));
    std::vector<StreamCheck> checks;
    read_streams(good, checks, 3000); // the slow clients' socket buffers and queues fill
    const long rss_full = d->rss_kib();
    read_streams(good, checks, 8000);
    const long rss_later = d->rss_kib();
    EXPECT_GT(checks[0].samples, 3000u);
    EXPECT_EQ(checks[0].gaps, 0u);
    EXPECT_EQ(checks[0].dropped, 0u);
    EXPECT_FALSE(checks[0].ended);
    const json s = status_of(*d);
    EXPECT_GT(s["counters"]["dropped_messages"].get<uint64_t>(), 1000u) << s.dump();
    EXPECT_EQ(s["counters"]["missed_by_daemon"], 0);
    // Once full, a stalled client's queue is capped: memory no longer grows with time, and the whole
    // cost stays within the queues plus a margin.
    if (kMemoryFiguresMeaningful) {
        EXPECT_LT(rss_later - rss_full, 512)
            << "RSS grew from " << rss_full << " KiB to " << rss_later << " KiB";
        EXPECT_LT(rss_later, 8 * 1024 + kSlow * 64 * 2) << rss_later;
    }
    std::printf("slow readers: %d; RSS %ld KiB after 3 s, %ld KiB after 11 s; good watcher %llu samples "
                "(%llu sensor-side gaps), dropped for the slow ones %llu\n",
        kSlow, rss_full, rss_later, static_cast<unsigned long long>(checks[0].samples),
        static_cast<unsigned long long>(checks[0].sensor_gaps),
        static_cast<unsigned long long>(s["counters"]["dropped_messages"].get<uint64_t>()));
}

TEST(HardeningLoad, TenThousandConnectDisconnectCyclesLeaveNoDescriptorOrMemoryBehind)
{
    TempDir dir("churn");
    auto d = start_daemon(dir, "");
    auto cycle = [&](int i) {
        Client c;
        if (c.connect(d->socket_path()) != 0)
            return false;
        if (!c.read_line(3000))
            return false;
        // Some leave with a request unanswered or a watch running.
        if (i % 4 == 1)
            c.send({ { "cmd", "status" } });
        if (i % 4 == 2)
            c.send({ { "cmd", "watch" } });
        return true;
    };
    for (int i = 0; i < 500; ++i)
        ASSERT_TRUE(cycle(i));
    ::usleep(300000);
    const int fds_before = d->open_fds();
    const long rss_before = d->rss_kib();
    int failed = 0;
    for (int i = 0; i < 10000; ++i)
        failed += cycle(i) ? 0 : 1;
    ::usleep(500000);
    const int fds_after = d->open_fds();
    const long rss_after = d->rss_kib();
    EXPECT_EQ(failed, 0);
    EXPECT_EQ(fds_after, fds_before);
    if (kMemoryFiguresMeaningful) {
        EXPECT_LT(rss_after - rss_before, 256) << rss_before << " -> " << rss_after << " KiB";
    }
    const json s = status_of(*d);
    EXPECT_EQ(s["clients"]["connected"], 1);
    EXPECT_EQ(s["clients"]["watching"], 0);
    std::printf(
        "10000 cycles: fds %d -> %d, RSS %ld -> %ld KiB\n", fds_before, fds_after, rss_before, rss_after);
}

TEST(HardeningLoad, LinesOverTheLimitAreRefusedAndTheConnectionGoesOn)
{
    TempDir dir("longline");
    auto d = start_daemon(dir, "[socket]\nmax_line_bytes = 4096\n");
    Client c = connect_client(*d);
    // Far over the limit, sent in pieces, then a newline; then a valid request.
    ASSERT_TRUE(c.send_raw("{\"cmd\":\"status\",\"pad\":\"" + std::string(200000, 'a')));
    ASSERT_TRUE(c.send_raw(std::string(200000, 'b') + "\"}\n"));
    auto e = c.read_reply(3000);
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["class"], "ERROR");
    EXPECT_EQ((*e)["code"], "line_too_long");
    EXPECT_FALSE(c.read_line(300)) << "one error for one long line";
    auto s = c.request({ { "cmd", "status" } });
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["class"], "STATUS");
    // A line just inside the limit is parsed (and refused for its unknown field, not its length).
    std::string near = "{\"cmd\":\"read\",\"x\":\"" + std::string(4000, 'c') + "\"}\n";
    auto r = c.request(json::parse(near));
    ASSERT_TRUE(r);
    EXPECT_EQ((*r)["code"], "bad_request") << r->dump();
    EXPECT_GE((*s)["counters"]["bad_requests"].get<int>(), 1);
}

TEST(HardeningLoad, BinaryGarbageGetsErrorsAndNeitherItsConnectionNorOthersAreHarmed)
{
    TempDir dir("garbage");
    auto d = start_daemon(dir, "");
    Client watcher = connect_client(*d);
    ASSERT_TRUE(watcher.request({ { "cmd", "watch" } }));
    Client c = connect_client(*d);
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> byte(0, 255);
    std::string garbage;
    for (int i = 0; i < 65536; ++i)
        garbage.push_back(static_cast<char>(byte(rng)));
    garbage += "\n\0\0\xff\xfe{\"cmd\":\n[\"status\"]\n{\"cmd\":\"status\"\n{\"cmd\":42}\n";
    ASSERT_TRUE(c.send_raw(garbage));
    int errors = 0;
    std::optional<json> j;
    while ((j = c.read_json(1000))) {
        EXPECT_EQ((*j)["class"], "ERROR") << j->dump();
        ++errors;
    }
    EXPECT_GE(errors, 4);
    EXPECT_FALSE(c.eof());
    auto s = c.request({ { "cmd", "status" } });
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["class"], "STATUS");
    std::vector<Client> w;
    w.push_back(std::move(watcher));
    std::vector<StreamCheck> checks;
    read_streams(w, checks, 2000);
    EXPECT_GT(checks[0].samples, 40u);
    EXPECT_EQ(checks[0].gaps, 0u);
    EXPECT_TRUE(d->running());
}

// A client that sends a request and closes its sending side still gets its answer, as with
// `echo '{"cmd":"status"}' | socat - UNIX-CONNECT:...`. Repeated: the request and the EOF often
// arrive in one wake-up of the daemon, which must then flush before it closes.
TEST(HardeningLoad, HalfClosedClientStillGetsItsAnswer)
{
    TempDir dir("halfclose");
    auto d = start_daemon(dir, "");
    int answered = 0;
    for (int i = 0; i < 50; ++i) {
        Client c = connect_client(*d);
        ASSERT_TRUE(c.send({ { "cmd", "status" } }));
        c.shutdown_write();
        auto s = c.read_reply(3000);
        answered += s && (*s)["class"] == "STATUS" ? 1 : 0;
    }
    EXPECT_EQ(answered, 50);
}

TEST(HardeningLoad, HalfOpenAndIdleConnectionsAreHandled)
{
    TempDir dir("halfopen");
    auto d = start_daemon(dir, "[socket]\nmax_clients = 300\n");
    // Half a request, then silence: others are served meanwhile; the rest completes it.
    Client half = connect_client(*d);
    ASSERT_TRUE(half.send_raw("{\"cmd\":\"sta"));
    // 200 idle connections that never send anything.
    std::vector<Client> idle;
    for (int i = 0; i < 200; ++i)
        idle.push_back(connect_client(*d));
    Client other = connect_client(*d);
    auto s = other.request({ { "cmd", "status" } });
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["clients"]["connected"].get<int>(), 202);
    ::usleep(1000000);
    ASSERT_TRUE(half.send_raw("tus\"}\n"));
    auto hs = half.read_reply(3000);
    ASSERT_TRUE(hs);
    EXPECT_EQ((*hs)["class"], "STATUS");
    // A watcher killed mid-stream (no clean close) is reaped; the daemon carries on.
    const pid_t pid = ::fork();
    if (pid == 0) {
        Client k;
        if (k.connect(d->socket_path()) == 0) {
            k.send({ { "cmd", "watch" } });
            ::pause();
        }
        ::_exit(0);
    }
    ::usleep(500000);
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    ::usleep(300000);
    idle.clear();
    ::usleep(300000);
    auto after = other.request({ { "cmd", "status" } });
    ASSERT_TRUE(after);
    EXPECT_EQ((*after)["clients"]["connected"].get<int>(), 2);
    EXPECT_EQ((*after)["clients"]["watching"].get<int>(), 0);
}

} // namespace
} // namespace acceld::hardening

namespace acceld::hardening {
namespace {

// `echo '{"cmd":"watch","rate_hz":5}' | socat -t 3 - UNIX-CONNECT:...`: the end of the requests is not
// the end of the replies. Before, the daemon closed a half-closed watcher after its WATCH reply.
TEST(HardeningLoad, HalfClosedWatcherKeepsStreamingUntilItCloses)
{
    TempDir dir("halfwatch");
    auto d = start_daemon(dir, "");
    Client w = connect_client(*d);
    ASSERT_TRUE(w.send({ { "cmd", "watch" }, { "rate_hz", 10 } }));
    w.shutdown_write();
    int samples = 0;
    for (int i = 0; i < 60 && samples < 5; ++i) {
        auto j = w.read_json(3000);
        ASSERT_TRUE(j) << "the stream ended after " << samples << " samples";
        samples += (*j)["class"] == "SAMPLE" ? 1 : 0;
    }
    EXPECT_EQ(samples, 5);
    EXPECT_EQ(status_of(*d)["clients"]["watching"], 1);
    w.close();
    ::usleep(300000);
    const json s = status_of(*d);
    EXPECT_EQ(s["clients"]["watching"], 0);
    EXPECT_EQ(s["clients"]["connected"], 1);
}

// `calibrate` then SHUT_WR (a script that sends its request and only listens) keeps its session.
TEST(HardeningLoad, HalfClosedCalibrationIsNotCancelled)
{
    TempDir dir("halfcal");
    auto d = start_daemon(dir, "");
    Client c = connect_client(*d);
    ASSERT_TRUE(c.send({ { "cmd", "calibrate" }, { "dry_run", true } }));
    c.shutdown_write();
    int progress = 0;
    for (int i = 0; i < 20 && progress < 3; ++i) {
        auto j = c.read_json(5000);
        ASSERT_TRUE(j) << "no more PROGRESS after " << progress;
        if ((*j)["class"] == "PROGRESS") {
            EXPECT_NE((*j)["state"], "cancelled") << j->dump();
            ++progress;
        }
    }
    EXPECT_EQ(progress, 3);
    EXPECT_EQ(status_of(*d)["session"]["running"], true);
}

// One user's idle connections give their slots back; watchers and the calibration's owner stay.
TEST(HardeningLoad, IdleClientsAreClosedAndWatchersAreNot)
{
    TempDir dir("idle");
    auto d = start_daemon(dir, "[socket]\nidle_timeout_s = 1\n");
    Client idle = connect_client(*d);
    Client watcher = connect_client(*d);
    ASSERT_TRUE(watcher.send({ { "cmd", "watch" }, { "rate_hz", 5 } }));
    std::optional<json> notice;
    for (int i = 0; i < 10 && !notice; ++i)
        notice = idle.read_json(1000);
    ASSERT_TRUE(notice) << "the idle client was not told";
    EXPECT_EQ((*notice)["class"], "ERROR");
    EXPECT_NE((*notice)["message"].get<std::string>().find("idle"), std::string::npos) << notice->dump();
    EXPECT_FALSE(idle.read_line(2000)) << "the idle connection stayed open";
    EXPECT_TRUE(idle.eof());
    // The watcher kept streaming through it.
    int samples = 0;
    std::vector<std::string> lines;
    for (int i = 0; i < 20 && samples < 3; ++i) {
        auto j = watcher.read_json(2000);
        ASSERT_TRUE(j);
        samples += (*j)["class"] == "SAMPLE" ? 1 : 0;
    }
    EXPECT_EQ(samples, 3);
    const json s = status_of(*d);
    EXPECT_GE(s["clients"]["idle_closed"].get<int>(), 1);
    EXPECT_EQ(s["config"]["idle_timeout_s"], 1.0);
}

// A connect/close flood from one client: before, the accept loop ran as long as connections came and
// the sensor's FIFO overflowed (581-637 device samples lost in 5 s). Accepts are bounded per pass.
TEST(HardeningLoad, AConnectFloodDoesNotStarveTheSensor)
{
    TempDir dir("flood");
    auto d = start_daemon(dir, "");
    Client w = connect_client(*d);
    ASSERT_TRUE(w.send({ { "cmd", "watch" } }));
    const json before = status_of(*d)["sensor"]["counters"];
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int64_t end = monotonic_ns() + 3'000'000'000;
        while (monotonic_ns() < end) {
            Client c;
            (void)c.connect(d->socket_path());
        }
        ::_exit(0);
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    std::vector<std::string> lines;
    w.drain_lines(lines);
    const json after = status_of(*d)["sensor"]["counters"];
    EXPECT_EQ(
        after["lost_device_samples"].get<uint64_t>() - before["lost_device_samples"].get<uint64_t>(), 0u);
    EXPECT_EQ(after["overruns"].get<uint64_t>() - before["overruns"].get<uint64_t>(), 0u);
    EXPECT_GT(status_of(*d)["clients"]["accepted"].get<uint64_t>(), 100u);
}

} // namespace
} // namespace acceld::hardening

namespace acceld::hardening {
namespace {

// The sensor vanishing in the middle of a guided session: before, nothing was said during the outage.
// Now the owner is told within seconds, and the session goes on when the sensor is back.
TEST(HardeningSession, TheOwnerIsToldWhenTheSensorVanishesAndTheSessionGoesOn)
{
    TempDir dir("vanish");
    auto d = start_daemon(dir, "");
    Client owner = connect_client(*d);
    ASSERT_TRUE(owner.send({ { "cmd", "calibrate" }, { "dry_run", true } }));
    auto first = owner.read_json(5000);
    ASSERT_TRUE(first);
    ASSERT_EQ((*first)["class"], "PROGRESS") << first->dump();
    Client admin = connect_client(*d);
    auto fault = admin.request({ { "cmd", "simulate_fault" }, { "fault", "vanish" } });
    ASSERT_TRUE(fault);
    ASSERT_EQ((*fault)["class"], "FAULT") << fault->dump();
    bool told = false;
    for (int i = 0; i < 20 && !told; ++i) {
        auto j = owner.read_json(1000);
        if (j && (*j)["class"] == "PROGRESS")
            told = (*j)["message"].get<std::string>().find("gone") != std::string::npos;
    }
    EXPECT_TRUE(told) << "no PROGRESS said the sensor is gone";
    auto clear = admin.request({ { "cmd", "simulate_fault" }, { "fault", "clear" } });
    ASSERT_TRUE(clear);
    bool asked_again = false;
    for (int i = 0; i < 30 && !asked_again; ++i) {
        auto j = owner.read_json(1000);
        if (j && (*j)["class"] == "PROGRESS")
            asked_again = (*j)["state"] != "waiting"
                || (*j)["message"].get<std::string>().find("gone") == std::string::npos;
    }
    EXPECT_TRUE(asked_again);
    EXPECT_EQ(status_of(*d)["session"]["running"], true);
}

} // namespace
} // namespace acceld::hardening
