// SPDX-License-Identifier: MIT
// The fleet case (label "long"): 16 simulated boards, each acceld --simulate with its own acceld-mqtt at
// 1, 2, 5 or 10 Hz, for 30 s against one mosquitto; then a kill -9 of one bridge and a SIGSTOP of
// another (offline by the will: at once for the killed one, after the keep-alive for the stopped one,
// which comes back after SIGCONT), and the broker
// stopped for 10 s (every bridge back within its backoff, the retained topics there again, the tilt messages
// lost while it was away counted in status).
#include <cmath>
#include <csignal>
#include <memory>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "tests/mqtt/mqtt_fixture.h"

namespace acceld::mqtt::test {
namespace {

constexpr int kBoards = 16;
constexpr double kKeepalive = 5; // s, the least libmosquitto takes
constexpr double kReconnectMax = 2; // s
constexpr int kQueueLimit = 4;
constexpr double kRates[] = { 1, 2, 5, 10 };

json parse(const Message& m)
{
    return json::parse(m.payload, nullptr, false);
}

void sleep_s(double s)
{
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(s * 1000)));
}

TEST(Fleet, SixteenBoardsThroughKillAndBrokerRestart)
{
    TempDir dir("mqtt-fleet");
    Broker broker(dir);
    std::string error;
    ASSERT_TRUE(broker.start(error)) << error;
    Subscriber sub(broker.port(), { "acceld/#" });
    ASSERT_TRUE(sub.wait_connected(5000));

    std::vector<std::unique_ptr<Board>> boards;
    for (int i = 0; i < kBoards; ++i) {
        const double rate = kRates[i % 4];
        char id[16];
        std::snprintf(id, sizeof id, "board%02d", i);
        boards.push_back(std::make_unique<Board>(id, broker.url(),
            std::vector<std::string> { "--rate", std::to_string(rate), "--keepalive",
                std::to_string(static_cast<int>(kKeepalive)), "--reconnect-min", "0.5", "--reconnect-max",
                std::to_string(kReconnectMax), "--queue-limit", std::to_string(kQueueLimit),
                "--status-interval", "5" }));
        ASSERT_TRUE(boards.back()->start(error)) << error;
    }
    for (auto& b : boards)
        ASSERT_TRUE(sub.wait_for(b->prefix() + "/tilt", 20000)) << b->id() << ": " << b->bridge().log();

    // 30 s of every board at its rate.
    const double t0 = unix_now();
    sleep_s(30);
    const double t1 = unix_now();
    for (int i = 0; i < kBoards; ++i) {
        const Board& b = *boards[static_cast<size_t>(i)];
        const double rate = kRates[i % 4];
        // The daemon's first sample is seq 0: a bridge that connected before it may publish it.
        std::optional<uint64_t> last_seq;
        int n = 0;
        for (const auto& m : sub.on(b.prefix() + "/tilt")) {
            const json t = parse(m);
            ASSERT_TRUE(t.is_object());
            const uint64_t seq = t["seq"].get<uint64_t>();
            if (last_seq) {
                EXPECT_GT(seq, *last_seq) << b.id() << ": seq must increase";
            }
            last_seq = seq;
            if (m.received >= t0 && m.received < t1)
                ++n;
        }
        const double want = rate * (t1 - t0);
        EXPECT_NEAR(n, want, std::max(2.0, 0.05 * want)) << b.id() << " at " << rate << " Hz";
    }
    {
        Subscriber late(broker.port(), { "acceld/+/availability" });
        ASSERT_TRUE(late.wait_connected(5000));
        for (auto& b : boards) {
            auto a = late.wait_for(b->prefix() + "/availability", 3000);
            ASSERT_TRUE(a) << b->id();
            EXPECT_TRUE(a->retained);
            EXPECT_EQ(a->payload, "online") << b->id();
        }
    }

    // kill -9 of one bridge: the broker sends its will within 1.5 keep-alives.
    Board& victim = *boards[0];
    const double killed = unix_now();
    victim.bridge().signal(SIGKILL);
    // Only what came after the kill: a board may have said offline before (readings that stalled for
    // 3 s while sixteen daemons started on a loaded machine).
    auto off = sub.wait_for(victim.prefix() + "/availability", static_cast<int>(kKeepalive * 1500 + 3000),
        [&](const Message& m) { return m.payload == "offline" && m.received >= killed; });
    ASSERT_TRUE(off) << "no offline from the will";
    // Slack for the broker's own once-a-second keep-alive sweep.
    EXPECT_LE(off->received - killed, 1.5 * kKeepalive + 1.0)
        << "offline after " << off->received - killed << " s";
    victim.bridge().wait_exit(1000);
    // The kernel closed the killed bridge's socket, so that was at once. A board that loses power or its
    // network sends nothing more: a stopped bridge stands in for it, and the broker's keep-alive
    // (1.5 keep-alives without a packet) publishes the will.
    Board& frozen = *boards[1];
    const double stopped_at = unix_now();
    frozen.bridge().signal(SIGSTOP);
    auto gone = sub.wait_for(frozen.prefix() + "/availability", static_cast<int>(kKeepalive * 2500 + 3000),
        [&](const Message& m) { return m.payload == "offline" && m.received >= stopped_at; });
    ASSERT_TRUE(gone) << "no offline from the keep-alive";
    EXPECT_GE(gone->received - stopped_at, kKeepalive - 1.0) << "too early for a keep-alive";
    // The MQTT specification says 1.5 keep-alives; mosquitto 2.0 sweeps its clients' keep-alives in
    // whole seconds from its main loop and was measured here at 9.0 and 10.1 s for 5 s, and at 12.9 s
    // while the machine ran the sanitizer builds beside it: the bound is the broker's, with that room.
    EXPECT_LE(gone->received - stopped_at, 2 * kKeepalive + 3.5)
        << "offline after " << gone->received - stopped_at;
    frozen.bridge().signal(SIGCONT);
    // It finds its connection gone and comes back on its own.
    auto back = sub.wait_for(frozen.prefix() + "/availability", static_cast<int>((kReconnectMax + 8) * 1000),
        [&](const Message& m) { return m.payload == "online" && m.received > gone->received; });
    ASSERT_TRUE(back) << frozen.bridge().log();
    // The samples of its pause were not replayed as a backlog: one message carries their mean.
    ASSERT_TRUE(sub.wait_for(
        frozen.prefix() + "/tilt", 5000, [&](const Message& m) { return m.received > back->received; }));
    double most = 0;
    for (const auto& m : sub.on(frozen.prefix() + "/tilt")) {
        if (m.received > gone->received) {
            most = std::max(most, parse(m)["samples"].get<double>());
        }
    }
    EXPECT_GE(most, 40 * kKeepalive) << "the pause's samples in one block";

    // The broker away for 10 s; it comes back empty (no persistence), so the bridges must republish.
    broker.stop();
    const double stopped = unix_now();
    sleep_s(10);
    ASSERT_TRUE(broker.start(error)) << error;
    const double restarted = unix_now();
    Subscriber after(broker.port(), { "acceld/#" });
    ASSERT_TRUE(after.wait_connected(5000));
    for (size_t i = 1; i < boards.size(); ++i) {
        Board& b = *boards[i];
        // (The board stopped with SIGSTOP has its own history of disconnections: its counts are not
        // the outage's alone.)
        const bool counts = i != 1;
        const double rate = kRates[i % 4];
        // Back within its backoff (plus the connect itself): a retained availability online, a status
        // that counts the messages dropped while the broker was away, and tilt again.
        auto a = after.wait_for(b.prefix() + "/availability", static_cast<int>((kReconnectMax + 5) * 1000));
        ASSERT_TRUE(a) << b.id() << ": " << b.bridge().log();
        EXPECT_EQ(a->payload, "online");
        EXPECT_LE(a->received - restarted, kReconnectMax + 3) << b.id();
        auto s = after.wait_for(b.prefix() + "/status", 5000,
            [](const Message& m) { return parse(m)["counters"].value("broker_disconnects", 0) >= 1; });
        ASSERT_TRUE(s) << b.id();
        const json c = parse(*s)["counters"];
        // Made while away: rate x the outage; kept: the queue's 4; the rest dropped and counted.
        const double made = rate * (restarted - stopped);
        if (counts) {
            EXPECT_GE(c["dropped_queue"].get<double>(), made - kQueueLimit - rate * (kReconnectMax + 2))
                << b.id() << c;
            EXPECT_LE(c["dropped_queue"].get<double>(), made + rate * (kReconnectMax + 4)) << b.id() << c;
        }
        EXPECT_TRUE(after.wait_for(b.prefix() + "/tilt", 5000)) << b.id();
        EXPECT_TRUE(b.bridge().running()) << b.id();
    }
    // The queued messages came first after the reconnection, oldest dropped: seq still increasing.
    for (size_t i = 1; i < boards.size(); ++i) {
        uint64_t last = 0;
        for (const auto& m : after.on(boards[i]->prefix() + "/tilt")) {
            const uint64_t seq = parse(m)["seq"].get<uint64_t>();
            EXPECT_GT(seq, last) << boards[i]->id();
            last = seq;
        }
    }
}

} // namespace
} // namespace acceld::mqtt::test
