// SPDX-License-Identifier: MIT
// The hostile-conditions cases of acceld-mqtt that need a peer: a TLS peer that resets or closes the
// handshake, two boards with one client id at the real mosquitto, and what the retained topics say
// while acceld is stalled and after a clean stop. Few and short: each runs a few seconds.
#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstring>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "mqtt/bridge_config.h"
#include "tests/mqtt/mqtt_fixture.h"

namespace acceld::mqtt::test {
namespace {

void sleep_s(double s)
{
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(s * 1000)));
}

json parse(const Message& m)
{
    return json::parse(m.payload, nullptr, false);
}

size_t count_of(const std::string& text, const std::string& what)
{
    size_t n = 0;
    for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1))
        ++n;
    return n;
}

// CPU seconds a process has used (utime + stime of /proc/PID/stat), for the figure a test prints.
double cpu_seconds(pid_t pid)
{
    const std::string text = hardening::read_file("/proc/" + std::to_string(pid) + "/stat");
    const size_t close = text.rfind(')');
    if (close == std::string::npos)
        return -1;
    std::istringstream in(text.substr(close + 2));
    std::string field;
    unsigned long long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && in >> field; ++i) {
        if (i == 14)
            utime = std::stoull(field);
        if (i == 15)
            stime = std::stoull(field);
    }
    return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// A TCP listener on 127.0.0.1 that takes each connection's first bytes (a TLS ClientHello) and then
// resets it (SO_LINGER 0) or closes it (FIN), as a broker at its max_connections or a load balancer
// without a backend does. It counts the connections.
class HandshakeBreaker {
public:
    explicit HandshakeBreaker(bool reset)
        : reset_(reset)
    {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        const int one = 1;
        ::setsockopt(fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
        sockaddr_in a {};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
        socklen_t len = sizeof a;
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
        port_ = ntohs(a.sin_port);
        ::listen(fd_, 16);
        thread_ = std::thread([this] { serve(); });
    }
    ~HandshakeBreaker()
    {
        stop_ = true;
        thread_.join();
        ::close(fd_);
    }
    int port() const { return port_; }
    int connections() const { return connections_; }

private:
    void serve()
    {
        while (!stop_) {
            pollfd p { fd_, POLLIN, 0 };
            if (::poll(&p, 1, 50) <= 0)
                continue;
            const int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
            if (c < 0)
                continue;
            ++connections_;
            pollfd q { c, POLLIN, 0 };
            char buf[4096];
            if (::poll(&q, 1, 2000) > 0)
                (void)!::read(c, buf, sizeof buf);
            if (reset_) {
                const linger l { 1, 0 };
                ::setsockopt(c, SOL_SOCKET, SO_LINGER, &l, sizeof l);
            }
            ::close(c);
        }
    }

    bool reset_;
    int fd_ = -1;
    int port_ = 0;
    std::atomic<bool> stop_ { false };
    std::atomic<int> connections_ { 0 };
    std::thread thread_;
};

std::vector<std::string> bridge_argv(const TempDir& dir, const std::string& url, const std::string& id)
{
    return { ACCELD_MQTT_PATH, "--config", "/dev/null", "--socket", dir.file("no-acceld.sock"), "--broker",
        url, "--client-id", id, "--reconnect-min", "0.2", "--reconnect-max", "0.4", "--keepalive", "30",
        "--log-level", "debug" };
}

// A TLS peer that reset the handshake left libmosquitto retrying a dead socket: about 7,400 polls a
// second until the 30 s keep-alive, logged as "Unknown error.". A peer that closed it made the bridge
// exit 78 for good, as if the certificate had failed. Both are now a lost attempt, retried with backoff.
TEST(HostileBroker, ATlsPeerThatResetsOrClosesTheHandshakeIsRetriedWithBackoff)
{
    for (const bool reset : { true, false }) {
        SCOPED_TRACE(reset ? "reset" : "closed");
        TempDir dir("mqtt-tls-break");
        HandshakeBreaker peer(reset);
        Process bridge;
        ASSERT_TRUE(
            bridge.start(bridge_argv(dir, "mqtts://127.0.0.1:" + std::to_string(peer.port()), "breaker"),
                dir.file("log")));
        sleep_s(3.0);
        const double cpu = cpu_seconds(bridge.pid());
        ASSERT_TRUE(bridge.running()) << "a handshake the peer broke is not a configuration fault\n"
                                      << bridge.log();
        const std::string log = bridge.log();
        bridge.stop();
        std::printf("%s handshake: %d attempts in 3 s, %.2f CPU s\n", reset ? "reset" : "closed",
            peer.connections(), cpu);
        // Delays of 0.1 to 0.4 s: several attempts in 3 s, where the keep-alive (30 s) allowed one.
        EXPECT_GE(peer.connections(), 4) << log;
        EXPECT_EQ(log.find("Unknown error"), std::string::npos) << log;
        EXPECT_EQ(log.find("not retrying"), std::string::npos) << log;
        EXPECT_NE(log.find(reset ? "Connection reset by peer" : "TLS: "), std::string::npos) << log;
    }
}

// Two boards left at one host name took the broker connection from each other for ever: each
// takeover reset the backoff, so both came straight back, and nothing said why.
TEST(HostileBroker, TwoBridgesWithOneClientIdSayItAndBackOff)
{
    TempDir dir("mqtt-same-id");
    Broker broker(dir);
    std::string error;
    ASSERT_TRUE(broker.start(error)) << error;
    Process a, b;
    auto argv = bridge_argv(dir, broker.url(), "raspberrypi");
    argv[std::find(argv.begin(), argv.end(), "0.4") - argv.begin()] = "30";
    ASSERT_TRUE(a.start(argv, dir.file("a.log")));
    ASSERT_TRUE(b.start(argv, dir.file("b.log")));
    sleep_s(6.0);
    const std::string logs = a.log() + b.log();
    a.stop();
    b.stop();
    const size_t connects = count_of(logs, "connected to " + broker.url());
    std::printf("two bridges, one client id: %zu connections in 6 s\n", connects);
    // The backoff doubles from 0.2 s on each side: about 5 each in 6 s. Reset on each takeover, the
    // pair made dozens.
    EXPECT_LE(connects, 16u) << logs;
    EXPECT_GE(connects, 3u) << logs;
    EXPECT_NE(logs.find("client id in use"), std::string::npos) << logs;
    EXPECT_NE(logs.find("\"raspberrypi\""), std::string::npos) << logs;
}

// Availability stayed "online" and the status stale while acceld, stopped, sent nothing; after a clean
// stop the retained status still said "acceld":"connected".
TEST(HostileBroker, AvailabilityFollowsTheReadingsAndACleanStopLetsGoOfAcceld)
{
    TempDir dir("mqtt-stalled");
    Broker broker(dir);
    std::string error;
    ASSERT_TRUE(broker.start(error)) << error;
    Board board("stall", broker.url(), { "--rate", "2" });
    ASSERT_TRUE(board.start(error)) << error;
    Subscriber sub(broker.port(), { "acceld/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    const std::string avail = "acceld/stall/availability", status = "acceld/stall/status";
    auto is = [](const char* p) { return [p](const Message& m) { return m.payload == p; }; };
    ASSERT_TRUE(sub.wait_for(avail, 10000, is("online"))) << board.bridge().log();
    sub.clear();
    ::kill(board.daemon().pid(), SIGSTOP);
    auto off = sub.wait_for(avail, 8000, is("offline"));
    auto stalled = sub.wait_for(
        status, 2000, [](const Message& m) { return parse(m).value("readings", "") == "stopped"; });
    ::kill(board.daemon().pid(), SIGCONT);
    ASSERT_TRUE(off) << "no readings for seconds: the board is not online\n" << board.bridge().log();
    EXPECT_TRUE(stalled) << "the status says so at once, not at the next interval";
    EXPECT_TRUE(sub.wait_for(avail, 8000, is("online"))) << board.bridge().log();
    board.bridge().stop();
    Subscriber late(broker.port(), { status });
    ASSERT_TRUE(late.wait_connected(5000));
    auto last = late.wait_for(status, 3000);
    ASSERT_TRUE(last);
    EXPECT_EQ(parse(*last).value("acceld", ""), "disconnected") << last->payload;
}

} // namespace
} // namespace acceld::mqtt::test
