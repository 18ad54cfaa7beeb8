// SPDX-License-Identifier: MIT
// `accelctl fleet` against a hostile broker side: messages no bridge sends, retained or live, on the real
// mosquitto; a peer that accepts TCP and never answers; a TLS peer that resets the handshake.
#include <atomic>
#include <csignal>
#include <thread>

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "tests/mqtt/mqtt_fixture.h"

namespace acceld::mqtt::test {
namespace {

// A TCP listener on 127.0.0.1 at a free port.
class Listener {
public:
    Listener()
    {
        fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_in a {};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
        ::listen(fd_, 16);
        socklen_t len = sizeof a;
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
        port_ = ntohs(a.sin_port);
    }
    ~Listener()
    {
        stop_ = true;
        if (resetter_.joinable())
            resetter_.join();
        ::close(fd_);
    }
    Listener(const Listener&) = delete;
    Listener& operator=(const Listener&) = delete;
    int port() const { return port_; }
    // Every connection accepted and reset at once (SO_LINGER 0: an RST, not a FIN).
    void reset_every_connection()
    {
        resetter_ = std::thread([this] {
            while (!stop_) {
                pollfd p { fd_, POLLIN, 0 };
                if (::poll(&p, 1, 50) <= 0)
                    continue;
                const int c = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
                if (c < 0)
                    continue;
                ++accepted_;
                const linger l { 1, 0 };
                ::setsockopt(c, SOL_SOCKET, SO_LINGER, &l, sizeof l);
                ::close(c);
            }
        });
    }
    int accepted() const { return accepted_; }

private:
    int fd_ = -1;
    int port_ = 0;
    std::atomic<bool> stop_ { false };
    std::atomic<int> accepted_ { 0 };
    std::thread resetter_;
};

// The kernel completes the TCP handshake of a listener that never accepts: a peer that never answers.
TEST(FleetCommandHostile, ABrokerThatAcceptsTcpAndNeverAnswersIsUnreachable)
{
    Listener silent;
    FleetOptions o;
    o.broker.url = "mqtt://127.0.0.1:" + std::to_string(silent.port());
    o.connect_timeout_s = 1;
    o.wait_s = 0.2;
    for (const bool json_mode : { true, false }) {
        o.json = json_mode;
        o.once = !json_mode;
        int rc = -1;
        std::string err;
        const double t0 = mono_now();
        const std::string out = run_fleet_captured(o, rc, &err);
        EXPECT_EQ(rc, 69) << "an empty fleet is not an unreachable broker: " << out;
        EXPECT_EQ(out, "") << "nothing printed as if the fleet were empty";
        EXPECT_NE(err.find("no answer from " + o.broker.url + " within 1 s: the broker cannot be reached"),
            std::string::npos)
            << err;
        EXPECT_LT(mono_now() - t0, 3.0);
    }
}

TEST(FleetCommandHostile, ATlsPeerThatResetsTheHandshakeIsUnreachable)
{
    Listener peer;
    peer.reset_every_connection();
    FleetOptions o;
    o.broker.url = "mqtts://127.0.0.1:" + std::to_string(peer.port());
    o.connect_timeout_s = 30;
    o.wait_s = 0.2;
    o.json = true;
    int rc = -1;
    std::string err;
    const double t0 = mono_now();
    const std::string out = run_fleet_captured(o, rc, &err);
    EXPECT_EQ(rc, 69) << out << err;
    EXPECT_EQ(out, "");
    EXPECT_NE(
        err.find(o.broker.url + " closed the connection before answering: the broker cannot be reached"),
        std::string::npos)
        << err;
    // At the reset, not after spinning through the connect timeout.
    EXPECT_LT(mono_now() - t0, 10.0);
    EXPECT_GE(peer.accepted(), 1);
}

// One retained message of each kind no bridge sends: the view shows the one good board, exits 0 and says
// what it skipped (before: an uncaught exception, exit 134, at the first of them).
TEST(FleetCommandHostile, RetainedMessagesNoBridgeSendsAreSkippedAndSaid)
{
    TempDir dir("mqtt-fleet-hostile");
    Broker broker(dir);
    std::string error;
    ASSERT_TRUE(broker.start(error)) << error;
    const int port = broker.port();
    ASSERT_TRUE(publish(port, "acceld/pi/availability", "online", true));
    ASSERT_TRUE(publish(port, "acceld/pi/status", R"({"acceld":"connected"})", true));
    ASSERT_TRUE(publish(port, "acceld/pi/tilt",
        R"({"pitch":1.5,"roll":-2,"g_norm":1,"calibrated":true,"seq":9,"time":5})", true));
    ASSERT_TRUE(publish(port, "acceld/wrong-type/tilt", R"({"pitch":"x"})", true));
    ASSERT_TRUE(publish(port, "acceld/array/tilt", "[1,2,3]", true));
    ASSERT_TRUE(publish(port, "acceld/negative/tilt", R"({"pitch":0,"roll":0,"seq":-5})", true));
    ASSERT_TRUE(publish(port, "acceld/text/status", "not json", true));
    ASSERT_TRUE(publish(port, "acceld/huge/tilt", std::string(1 << 20, '{'), true));

    FleetOptions o;
    o.broker.url = broker.url();
    o.wait_s = 1;
    o.json = true;
    int rc = -1;
    std::string err;
    const std::string out = run_fleet_captured(o, rc, &err);
    EXPECT_EQ(rc, 0) << err;
    const json boards = json::parse(out, nullptr, false);
    ASSERT_TRUE(boards.is_array()) << out;
    ASSERT_EQ(boards.size(), 1u) << "no ghost boards: " << out;
    EXPECT_EQ(boards[0]["id"], "pi");
    EXPECT_EQ(boards[0]["seq"], 9);
    EXPECT_NE(err.find("skipped 5 messages that no bridge sends"), std::string::npos) << err;

    o.json = false;
    o.once = true;
    const std::string table = run_fleet_captured(o, rc, &err);
    EXPECT_EQ(rc, 0) << err;
    EXPECT_NE(table.find("pi     yes"), std::string::npos) << table;
    EXPECT_NE(table.find("skipped 5 messages"), std::string::npos) << table;
    EXPECT_EQ(table.find("wrong-type  "), std::string::npos) << table;
}

// The live view (the accelctl process, its output a file) through a message published while it runs.
TEST(FleetCommandHostile, TheLiveViewOutlivesAMessageOfTheWrongType)
{
    TempDir dir("mqtt-fleet-live");
    Broker broker(dir);
    std::string error;
    ASSERT_TRUE(broker.start(error)) << error;
    ASSERT_TRUE(publish(broker.port(), "acceld/pi/availability", "online", true));
    Process view;
    ASSERT_TRUE(view.start(
        { ACCELCTL_PATH, "fleet", "--broker", broker.url(), "--wait", "0.2" }, dir.file("view.log")));
    const double deadline = mono_now() + 10;
    while (view.log().find("pi ") == std::string::npos && mono_now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    ASSERT_NE(view.log().find("pi "), std::string::npos) << view.log();
    ASSERT_TRUE(publish(broker.port(), "acceld/pi/tilt", R"({"pitch":"x"})", false));
    while (view.log().find("skipped 1 message") == std::string::npos && mono_now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    EXPECT_TRUE(view.running()) << view.log();
    EXPECT_NE(view.log().find(
                  "skipped 1 message that no bridge sends; the last: \"acceld/pi/tilt\": pitch is \"x\""),
        std::string::npos)
        << view.log();
    view.signal(SIGTERM);
    const auto rc = view.wait_exit(5000);
    ASSERT_TRUE(rc);
    EXPECT_EQ(*rc, 0);
}

} // namespace
} // namespace acceld::mqtt::test
