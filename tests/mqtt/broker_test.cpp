// SPDX-License-Identifier: MIT
// acceld-mqtt against the real mosquitto, one or two boards at a time: what it publishes, the retained
// topics, the faults on either side, TLS and passwords, refusals that must not restart in a loop, and
// the fleet view.
#include <cmath>
#include <csignal>
#include <thread>

#include <gtest/gtest.h>
#include <unistd.h>

#include "mqtt/bridge_config.h"
#include "mqtt/fleet_command.h"
#include "tests/mqtt/mqtt_fixture.h"

namespace acceld::mqtt::test {
namespace {

json parse(const Message& m)
{
    return json::parse(m.payload, nullptr, false);
}

void sleep_s(double s)
{
    std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(s * 1000)));
}

#define START_BROKER(broker)                                                                                 \
    do {                                                                                                     \
        std::string error_;                                                                                  \
        ASSERT_TRUE((broker).start(error_)) << error_;                                                       \
    } while (0)
#define START_BOARD(board)                                                                                   \
    do {                                                                                                     \
        std::string error_;                                                                                  \
        ASSERT_TRUE((board).start(error_)) << error_;                                                        \
    } while (0)

TEST(Bridge, PublishesTiltAvailabilityStatusAndDiscovery)
{
    TempDir dir("mqtt-broker");
    Broker broker(dir);
    START_BROKER(broker);
    Subscriber sub(broker.port(), { "acceld/#", "homeassistant/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    Board board("b1", broker.url(), { "--rate", "4", "--homeassistant" });
    START_BOARD(board);
    ASSERT_TRUE(sub.wait_for("acceld/b1/tilt", 10000)) << board.bridge().log();
    const double t0 = unix_now();
    sleep_s(4);
    const double t1 = unix_now();
    std::vector<json> tilts;
    for (const auto& m : sub.on("acceld/b1/tilt")) {
        if (m.received >= t0 && m.received < t1)
            tilts.push_back(parse(m));
    }
    // 4 Hz for 4 s, from the daemon's 40 Hz: each the mean of 10 samples.
    EXPECT_NEAR(static_cast<double>(tilts.size()), 16, 2) << board.bridge().log();
    for (size_t i = 0; i < tilts.size(); ++i) {
        const json& t = tilts[i];
        ASSERT_TRUE(t.is_object());
        for (const char* k : { "pitch", "roll", "g_norm", "time" })
            EXPECT_TRUE(t[k].is_number()) << k;
        ASSERT_TRUE(t["g"].is_array());
        EXPECT_EQ(t["g"].size(), 3u);
        EXPECT_TRUE(t["calibrated"].is_boolean());
        EXPECT_NEAR(t["g_norm"].get<double>(), 1.0, 0.05) << "the simulated board lies level";
        EXPECT_NEAR(t["samples"].get<double>(), 10, 1);
        EXPECT_NEAR(t["time"].get<double>(), t0, 10);
        if (i > 0) {
            EXPECT_GT(t["seq"].get<uint64_t>(), tilts[i - 1]["seq"].get<uint64_t>());
            EXPECT_NEAR(t["time"].get<double>() - tilts[i - 1]["time"].get<double>(), 0.25, 0.05);
        }
    }
    // A subscriber that comes later gets the retained topics.
    Subscriber late(broker.port(), { "acceld/#", "homeassistant/#" });
    ASSERT_TRUE(late.wait_connected(5000));
    auto avail = late.wait_for("acceld/b1/availability", 3000);
    ASSERT_TRUE(avail);
    EXPECT_TRUE(avail->retained);
    EXPECT_EQ(avail->payload, "online");
    auto status = late.wait_for("acceld/b1/status", 3000);
    ASSERT_TRUE(status);
    EXPECT_TRUE(status->retained);
    const json s = parse(*status);
    EXPECT_EQ(s["client_id"], "b1");
    EXPECT_EQ(s["acceld"], "connected");
    EXPECT_EQ(s["sensor"]["state"], "streaming");
    EXPECT_DOUBLE_EQ(s["sensor"]["rate_hz"].get<double>(), 40);
    EXPECT_EQ(s["publish"]["tilt"], "mean");
    EXPECT_TRUE(s["counters"]["published"].is_number());
    for (const char* object :
        { "sensor/b1/pitch", "sensor/b1/roll", "sensor/b1/g_norm", "binary_sensor/b1/calibrated" }) {
        auto d = late.wait_for(std::string("homeassistant/") + object + "/config", 3000);
        ASSERT_TRUE(d) << object;
        EXPECT_TRUE(d->retained);
        const json p = parse(*d);
        EXPECT_EQ(p["state_topic"], "acceld/b1/tilt");
        EXPECT_EQ(p["availability_topic"], "acceld/b1/availability");
        EXPECT_EQ(p["device"]["identifiers"][0], "acceld_b1");
    }
    // A clean stop says offline itself (a clean disconnect sends no will), and exits 0.
    board.bridge().signal(SIGTERM);
    auto rc = board.bridge().wait_exit(5000);
    ASSERT_TRUE(rc);
    EXPECT_EQ(*rc, 0) << board.bridge().log();
    auto off = sub.wait_for(
        "acceld/b1/availability", 3000, [](const Message& m) { return m.payload == "offline"; });
    EXPECT_TRUE(off);
}

// The tilt alarms reach MQTT: <prefix>/alarm, retained, with every limit's state, published at each
// change only; with --homeassistant a binary_sensor on it. The simulated board lies about level:
// roll_max = -60 is beyond it from the first sample, inclination_max = 60 never.
TEST(Bridge, PublishesTheTiltAlarmRetainedWithItsBinarySensor)
{
    TempDir dir("mqtt-alarm");
    Broker broker(dir);
    START_BROKER(broker);
    Subscriber sub(broker.port(), { "acceld/#", "homeassistant/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    Board board("al", broker.url(), { "--rate", "2", "--homeassistant" },
        "[alarm]\nroll_max = -60.0\ninclination_max = 60.0\nhold_s = 0.5\n");
    START_BOARD(board);
    const auto is_raised = [](const Message& m) {
        const json j = json::parse(m.payload, nullptr, false);
        return j.is_object() && j.value("state", "") == "raised";
    };
    auto raised = sub.wait_for("acceld/al/alarm", 15000, is_raised);
    ASSERT_TRUE(raised) << board.bridge().log();
    const json a = parse(*raised);
    EXPECT_EQ(a["raised"], json::array({ "roll_max" }));
    EXPECT_EQ(a["limits"]["roll_max"]["state"], "raised");
    EXPECT_EQ(a["limits"]["roll_max"]["angle"], "roll");
    EXPECT_DOUBLE_EQ(a["limits"]["roll_max"]["threshold"].get<double>(), -60.0);
    EXPECT_GT(a["limits"]["roll_max"]["value"].get<double>(), -60.0);
    EXPECT_EQ(a["limits"]["inclination_max"]["state"], "clear");
    // The tilt message carries the inclination beside pitch and roll.
    auto tilt = sub.wait_for("acceld/al/tilt", 5000);
    ASSERT_TRUE(tilt);
    EXPECT_NEAR(parse(*tilt)["inclination"].get<double>(), 0, 15) << tilt->payload;
    sleep_s(1.5);
    size_t raises = 0;
    for (const auto& m : sub.on("acceld/al/alarm"))
        raises += is_raised(m) ? 1 : 0;
    EXPECT_EQ(raises, 1u) << "published at each change only";
    // Retained, with its binary_sensor, for a subscriber that comes later.
    Subscriber late(broker.port(), { "acceld/#", "homeassistant/#" });
    ASSERT_TRUE(late.wait_connected(5000));
    auto kept = late.wait_for("acceld/al/alarm", 3000);
    ASSERT_TRUE(kept);
    EXPECT_TRUE(kept->retained);
    EXPECT_EQ(parse(*kept)["state"], "raised");
    auto d = late.wait_for("homeassistant/binary_sensor/al/tilt_alarm/config", 3000);
    ASSERT_TRUE(d);
    const json config = parse(*d);
    EXPECT_EQ(config["state_topic"], "acceld/al/alarm");
    EXPECT_EQ(config["device_class"], "problem");
    auto incl = late.wait_for("homeassistant/sensor/al/inclination/config", 3000);
    ASSERT_TRUE(incl);
    EXPECT_EQ(parse(*incl)["value_template"], "{{ value_json.inclination }}");
}

// Once a zero reference applies, the tilt message carries the daemon's reference-relative pitch and
// roll (SAMPLE's g is then in the reference frame) and says so. The simulated board is mounted 2.0 degrees
// pitch and -1.5 degrees roll off on a level surface: a relative zero takes that (and the part's errors) out.
TEST(Bridge, TiltIsRelativeToTheZeroReferenceOnceOneApplies)
{
    TempDir dir("mqtt-level");
    Broker broker(dir);
    START_BROKER(broker);
    Subscriber sub(broker.port(), { "acceld/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    Board board("lv", broker.url(), { "--rate", "4" },
        "[simulation]\nmount_pitch_deg = 2.0\nmount_roll_deg = -1.5\n[level]\ncapture_s = 1.0\n");
    START_BOARD(board);
    auto before = sub.wait_for("acceld/lv/tilt", 10000);
    ASSERT_TRUE(before) << board.bridge().log();
    const json b = parse(*before);
    EXPECT_EQ(b["reference"], false) << before->payload;
    // The board's own angles: the mounting offset, and the uncalibrated part's errors.
    const double pitch0 = b["pitch"].get<double>(), roll0 = b["roll"].get<double>();
    EXPECT_GT(std::hypot(pitch0, roll0), 1.0) << before->payload;

    hardening::Client c;
    ASSERT_EQ(c.connect(board.daemon().socket_path()), 0);
    ASSERT_TRUE(c.send({ { "cmd", "level_zero" } }));
    std::optional<json> level;
    for (int i = 0; i < 50 && !level; ++i) {
        auto reply = c.read_reply(1000);
        if (reply && (*reply)["class"] == "LEVEL")
            level = reply;
        ASSERT_TRUE(!reply || (*reply)["class"] != "ERROR") << reply->dump();
    }
    ASSERT_TRUE(level) << board.daemon().log();

    const double t0 = unix_now();
    auto after = sub.wait_for("acceld/lv/tilt", 5000,
        [&](const Message& m) { return m.received > t0 + 0.5 && parse(m).value("reference", false); });
    ASSERT_TRUE(after) << board.bridge().log();
    const json a = parse(*after);
    EXPECT_NEAR(a["pitch"].get<double>(), 0.0, 0.2) << after->payload;
    EXPECT_NEAR(a["roll"].get<double>(), 0.0, 0.2) << after->payload;
    EXPECT_NEAR(a["inclination"].get<double>(), 0.0, 0.3) << after->payload;
    // g is in the reference frame, as SAMPLE's: straight up.
    EXPECT_NEAR(a["g"][0].get<double>() / a["g_norm"].get<double>(), 0.0, 0.004) << after->payload;
    EXPECT_NEAR(a["g"][1].get<double>() / a["g_norm"].get<double>(), 0.0, 0.004) << after->payload;
    // Every message from then on says so.
    sleep_s(1.0);
    for (const auto& m : sub.on("acceld/lv/tilt")) {
        if (m.received > after->received) {
            EXPECT_EQ(parse(m)["reference"], true) << m.payload;
        }
    }
}

TEST(Bridge, BrokerDownAtStartIsWaitedFor)
{
    TempDir dir("mqtt-late-broker");
    Broker broker(dir);
    Board board("late", broker.url(), { "--rate", "2", "--reconnect-min", "0.2", "--reconnect-max", "1" });
    START_BOARD(board);
    sleep_s(2.5);
    ASSERT_TRUE(board.bridge().running()) << board.bridge().log();
    EXPECT_NE(board.bridge().log().find("not reachable"), std::string::npos) << board.bridge().log();
    START_BROKER(broker);
    Subscriber sub(broker.port(), { "acceld/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    EXPECT_TRUE(sub.wait_for("acceld/late/tilt", 5000)) << board.bridge().log();
    auto a = sub.wait_for("acceld/late/availability", 3000);
    ASSERT_TRUE(a);
    EXPECT_EQ(a->payload, "online");
}

TEST(Bridge, AcceldRestartIsFollowed)
{
    TempDir dir("mqtt-acceld-restart");
    Broker broker(dir);
    START_BROKER(broker);
    Subscriber sub(broker.port(), { "acceld/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    Board board("r1", broker.url(), { "--rate", "5", "--reconnect-min", "0.2", "--reconnect-max", "1" });
    START_BOARD(board);
    ASSERT_TRUE(sub.wait_for("acceld/r1/tilt", 10000));
    board.daemon().stop();
    auto off = sub.wait_for(
        "acceld/r1/availability", 3000, [](const Message& m) { return m.payload == "offline"; });
    ASSERT_TRUE(off) << board.bridge().log();
    auto st = sub.wait_for("acceld/r1/status", 3000,
        [](const Message& m) { return parse(m).value("acceld", "") == "disconnected"; });
    ASSERT_TRUE(st);
    sub.clear();
    std::string error;
    ASSERT_TRUE(board.daemon().start(error)) << error;
    ASSERT_TRUE(sub.wait_for("acceld/r1/tilt", 5000)) << board.bridge().log();
    auto on = sub.wait_for(
        "acceld/r1/availability", 3000, [](const Message& m) { return m.payload == "online"; });
    EXPECT_TRUE(on);
    EXPECT_TRUE(board.bridge().running());
}

TEST(Bridge, WrongPasswordIsAConfigurationExit)
{
    TempDir dir("mqtt-password");
    Broker broker(dir, { .password = true });
    START_BROKER(broker);
    hardening::write_file(dir.file("wrong.password"), "not-the-secret\n");
    Board board("pw", broker.url(), { "--username", "board", "--password-file", dir.file("wrong.password") });
    START_BOARD(board);
    auto rc = board.bridge().wait_exit(10000);
    ASSERT_TRUE(rc) << "a refused password must not be retried for ever";
    EXPECT_EQ(*rc, kExitConfig);
    const std::string log = board.bridge().log();
    EXPECT_NE(log.find("<3>broker " + broker.url() + " refused the connection"), std::string::npos) << log;
    EXPECT_NE(log.find("not retrying"), std::string::npos) << log;
}

TEST(Bridge, TlsWithClientCertificateAndPassword)
{
    TempDir dir("mqtt-tls");
    TlsMaterial tls;
    std::string error;
    ASSERT_TRUE(make_tls_material(dir.path(), tls, error)) << error;
    Broker broker(dir, { .password = true, .tls = true, .require_certificate = true }, &tls);
    START_BROKER(broker);
    Board board("tls1", broker.url(),
        { "--rate", "2", "--ca-file", tls.ca, "--cert-file", tls.client_cert, "--key-file", tls.client_key,
            "--username", "board", "--password-file", broker.password_file() });
    START_BOARD(board);
    Subscriber sub(broker.port(), { "acceld/#" }, { &tls, "board", "board-secret" });
    ASSERT_TRUE(sub.wait_connected(10000)) << broker.log();
    auto tilt = sub.wait_for("acceld/tls1/tilt", 10000);
    ASSERT_TRUE(tilt) << board.bridge().log();
    EXPECT_TRUE(parse(*tilt).is_object());
    auto a = sub.wait_for("acceld/tls1/availability", 3000);
    ASSERT_TRUE(a);
    EXPECT_EQ(a->payload, "online");
    EXPECT_NE(broker.log().find("as tls1"), std::string::npos) << broker.log();
    EXPECT_NE(board.bridge().log().find("connected to " + broker.url()), std::string::npos);
}

TEST(Bridge, UntrustedBrokerCertificateIsAConfigurationExit)
{
    TempDir dir("mqtt-tls-bad");
    TlsMaterial tls;
    std::string error;
    ASSERT_TRUE(make_tls_material(dir.path(), tls, error)) << error;
    Broker broker(dir, { .tls = true }, &tls);
    START_BROKER(broker);
    Board board("tls2", broker.url(), { "--ca-file", tls.other_ca });
    START_BOARD(board);
    auto rc = board.bridge().wait_exit(10000);
    ASSERT_TRUE(rc) << board.bridge().log();
    EXPECT_EQ(*rc, kExitConfig);
    const std::string log = board.bridge().log();
    EXPECT_NE(log.find("<3>TLS with " + broker.url() + " failed"), std::string::npos) << log;
}

TEST(FleetCommand, ShowsEveryBoardFromTheBroker)
{
    TempDir dir("mqtt-fleet-view");
    Broker broker(dir);
    START_BROKER(broker);
    Subscriber sub(broker.port(), { "acceld/#" });
    ASSERT_TRUE(sub.wait_connected(5000));
    Board a("alpha", broker.url(), { "--rate", "5" });
    Board b("beta", broker.url(), { "--rate", "5" });
    START_BOARD(a);
    START_BOARD(b);
    ASSERT_TRUE(sub.wait_for("acceld/alpha/tilt", 10000));
    ASSERT_TRUE(sub.wait_for("acceld/beta/tilt", 10000));
    b.bridge().signal(SIGTERM); // beta goes offline, its last tilt stays in the view's past
    ASSERT_TRUE(b.bridge().wait_exit(5000));

    FleetOptions o;
    o.broker.url = broker.url();
    o.json = true;
    o.wait_s = 1.5;
    int rc = -1;
    const std::string out = run_fleet_captured(o, rc);
    EXPECT_EQ(rc, 0);
    const json boards = json::parse(out, nullptr, false);
    ASSERT_TRUE(boards.is_array()) << out;
    ASSERT_EQ(boards.size(), 2u) << out;
    EXPECT_EQ(boards[0]["id"], "alpha");
    EXPECT_EQ(boards[0]["online"], true);
    EXPECT_NEAR(boards[0]["g_norm"].get<double>(), 1.0, 0.05);
    EXPECT_TRUE(boards[0]["pitch"].is_number());
    EXPECT_TRUE(boards[0]["calibrated"].is_boolean());
    EXPECT_LT(boards[0]["age_s"].get<double>(), 1.0) << "alpha publishes at 5 Hz";
    EXPECT_EQ(boards[0]["status"]["acceld"], "connected");
    EXPECT_EQ(boards[1]["id"], "beta");
    EXPECT_EQ(boards[1]["online"], false) << "retained offline";
    EXPECT_TRUE(boards[1]["age_s"].is_null()) << "no tilt since the view started (tilt is not retained)";

    o.json = false;
    o.once = true;
    const std::string table = run_fleet_captured(o, rc);
    EXPECT_EQ(rc, 0);
    EXPECT_NE(table.find("BOARD"), std::string::npos) << table;
    EXPECT_NE(table.find("alpha  yes"), std::string::npos) << table;
    EXPECT_NE(table.find("beta   no"), std::string::npos) << table;

    // A broker that is not there: 69.
    o.broker.url = "mqtt://127.0.0.1:" + std::to_string(free_port());
    run_fleet_captured(o, rc);
    EXPECT_EQ(rc, 69);
}

TEST(FleetCommand, RefusedCredentialsExit77)
{
    TempDir dir("mqtt-fleet-pw");
    Broker broker(dir, { .password = true });
    START_BROKER(broker);
    hardening::write_file(dir.file("wrong"), "nope\n");
    FleetOptions o;
    o.broker.url = broker.url();
    o.broker.username = "board";
    o.broker.password_file = dir.file("wrong");
    o.json = true;
    int rc = -1;
    run_fleet_captured(o, rc);
    EXPECT_EQ(rc, 77);
}

} // namespace
} // namespace acceld::mqtt::test
