// SPDX-License-Identifier: MIT
// Unit tests of the bridge's pure pieces: settings, topics and payloads, the rate gate, the bounded
// queue, the backoff, the fleet view and the Home Assistant discovery configs.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mqtt/alarm_payload.h"
#include "mqtt/backoff.h"
#include "mqtt/bridge_config.h"
#include "mqtt/fleet_view.h"
#include "mqtt/payloads.h"
#include "mqtt/publish_queue.h"

namespace acceld::mqtt {
namespace {

using nlohmann::json;

std::string temp_file(const std::string& text)
{
    char path[] = "/tmp/acceld-mqtt-unit-XXXXXX";
    const int fd = ::mkstemp(path);
    ::close(fd);
    std::ofstream(path) << text;
    return path;
}

TEST(BrokerUrl, ParsesSchemesHostsAndPorts)
{
    auto a = parse_broker_url("mqtt://broker.lan");
    ASSERT_TRUE(a);
    EXPECT_EQ(a->host, "broker.lan");
    EXPECT_EQ(a->port, 1883);
    EXPECT_FALSE(a->tls);
    auto b = parse_broker_url("mqtts://10.0.0.2:8884");
    ASSERT_TRUE(b);
    EXPECT_EQ(b->host, "10.0.0.2");
    EXPECT_EQ(b->port, 8884);
    EXPECT_TRUE(b->tls);
    auto c = parse_broker_url("mqtts://[::1]");
    ASSERT_TRUE(c);
    EXPECT_EQ(c->host, "::1");
    EXPECT_EQ(c->port, 8883);
    for (const char* bad : { "tcp://x", "mqtt://", "mqtt://h:0", "mqtt://h:70000", "mqtt://h:12a",
             "mqtt://u@h", "mqtt://[::1", "mqtt://h:" })
        EXPECT_FALSE(parse_broker_url(bad)) << bad;
}

TEST(BridgeConfig, ReadsTheFileAndFillsDefaults)
{
    const std::string pw = temp_file("s3cret\n");
    const std::string path
        = temp_file("broker = \"mqtt://127.0.0.1:1999\"\nclient_id = \"pi-7\"\nrate_hz = 10\n"
                    "qos = 1\nusername = \"board\"\npassword_file = \""
            + pw + "\"\nhomeassistant = true\nqueue_limit = 50\n");
    BridgeConfig c;
    ASSERT_TRUE(load_bridge_config(path, true, c));
    ASSERT_TRUE(finish_bridge_config(c));
    EXPECT_EQ(c.broker.address.port, 1999);
    EXPECT_EQ(c.client_id, "pi-7");
    EXPECT_EQ(c.prefix, "acceld/pi-7");
    EXPECT_DOUBLE_EQ(c.rate_hz, 10);
    EXPECT_EQ(c.qos, 1);
    EXPECT_TRUE(c.homeassistant);
    EXPECT_EQ(c.queue_limit, 50);
    auto p = read_password_file(pw);
    ASSERT_TRUE(p);
    EXPECT_EQ(*p, "s3cret");
    ::unlink(path.c_str());
    ::unlink(pw.c_str());
}

TEST(BridgeConfig, DefaultClientIdIsTheHostName)
{
    BridgeConfig c;
    ASSERT_TRUE(finish_bridge_config(c));
    char host[256] = {};
    ::gethostname(host, sizeof host - 1);
    EXPECT_EQ(c.client_id, host);
    EXPECT_EQ(c.prefix, std::string("acceld/") + host);
}

TEST(BridgeConfig, MissingOptionalFileKeepsDefaults)
{
    BridgeConfig c;
    EXPECT_TRUE(load_bridge_config("/nonexistent/mqtt.toml", false, c));
    EXPECT_FALSE(load_bridge_config("/nonexistent/mqtt.toml", true, c));
}

// acceld's rule for every file it opens holds for the bridge too: a FIFO (nobody writing) or a directory
// in place of mqtt.toml or the password file is refused at once. Before, the bridge hung in open().
TEST(BridgeConfig, AFifoOrADirectoryIsRefusedWithoutBlocking)
{
    char tmpl[] = "/tmp/acceld-mqtt-fifo-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const std::string fifo = std::string(tmpl) + "/mqtt.toml";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    BridgeConfig c;
    const Status s = load_bridge_config(fifo, false, c);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message().find("FIFO"), std::string::npos) << s.error().message();
    auto p = read_password_file(fifo);
    ASSERT_FALSE(p);
    EXPECT_NE(p.error().message().find("FIFO"), std::string::npos) << p.error().message();
    EXPECT_FALSE(load_bridge_config(tmpl, true, c));
    ::unlink(fifo.c_str());
    ::rmdir(tmpl);
}

TEST(BridgeConfig, ErrorsNameTheKeyAndLine)
{
    struct Case {
        const char* text;
        const char* expect;
    };
    for (const Case& k : { Case { "rate = 3\n", ":1: rate: unknown key" },
             Case { "\nrate_hz = \"fast\"\n", ":2: rate_hz: expected a number" },
             Case { "qos = 1.5\n", "qos: expected an integer" }, Case { "broker = [\n", ":" } }) {
        const std::string path = temp_file(k.text);
        BridgeConfig c;
        const Status s = load_bridge_config(path, true, c);
        ASSERT_FALSE(s) << k.text;
        EXPECT_NE(s.error().message().find(k.expect), std::string::npos) << s.error().message();
        ::unlink(path.c_str());
    }
    auto check = [](auto edit, const char* expect) {
        BridgeConfig c;
        c.client_id = "x";
        edit(c);
        const Status s = finish_bridge_config(c);
        ASSERT_FALSE(s) << expect;
        EXPECT_NE(s.error().message().find(expect), std::string::npos) << s.error().message();
    };
    check([](BridgeConfig& c) { c.qos = 2; }, "qos");
    check([](BridgeConfig& c) { c.rate_hz = 0; }, "rate_hz");
    check([](BridgeConfig& c) { c.prefix = "a/+/b"; }, "prefix");
    check([](BridgeConfig& c) { c.client_id = "a/b"; }, "client_id");
    check([](BridgeConfig& c) { c.broker.tls.ca_file = "/etc/hostname"; }, "not mqtts://");
    check(
        [](BridgeConfig& c) {
            c.broker.url = "mqtts://h";
            c.broker.tls.cert_file = "/etc/hostname";
        },
        "cert_file and key_file");
    check(
        [](BridgeConfig& c) {
            c.broker.username = "u";
            c.broker.password_file = "/nonexistent";
        },
        "/nonexistent");
    check([](BridgeConfig& c) { c.broker.password_file = "/etc/hostname"; }, "without a username");
    check([](BridgeConfig& c) { c.reconnect_max_s = 0.5; }, "reconnect");
}

json sample(uint64_t seq, double mono, double x, double y, double z, bool cal = true)
{
    return { { "class", "SAMPLE" }, { "seq", seq }, { "time", 1.8e9 + mono }, { "mono", mono },
        { "g", { x, y, z } }, { "calibrated", cal } };
}

TEST(TiltAccumulator, MeanOfTheBlockWithTheNewestSeqAndTime)
{
    TiltAccumulator a;
    EXPECT_TRUE(a.add(sample(10, 1.0, 0.0, 0.0, 1.0)));
    EXPECT_TRUE(a.add(sample(11, 1.025, 0.2, 0.0, 1.0)));
    EXPECT_FALSE(a.add(json { { "class", "SAMPLE" }, { "seq", 12 } }));
    EXPECT_FALSE(a.add(json { { "seq", 12 }, { "time", 1.0 }, { "mono", 1.0 }, { "g", { 1, "x", 2 } } }));
    ASSERT_EQ(a.count(), 2u);
    const json m = a.take();
    EXPECT_EQ(a.count(), 0u);
    EXPECT_NEAR(m["g"][0].get<double>(), 0.1, 1e-9);
    EXPECT_NEAR(m["g"][2].get<double>(), 1.0, 1e-9);
    EXPECT_NEAR(m["pitch"].get<double>(), std::atan2(-0.1, 1.0) * 180 / M_PI, 1e-3);
    EXPECT_NEAR(m["roll"].get<double>(), 0.0, 1e-9);
    // The angle of the mean's z from vertical, as SAMPLE's "inclination" is of each sample.
    EXPECT_NEAR(m["inclination"].get<double>(), std::atan2(0.1, 1.0) * 180 / M_PI, 1e-3);
    EXPECT_NEAR(m["g_norm"].get<double>(), std::sqrt(1.01), 1e-5);
    EXPECT_EQ(m["seq"], 11);
    EXPECT_NEAR(m["time"].get<double>(), 1.8e9 + 1.025, 1e-6);
    EXPECT_EQ(m["samples"], 2);
    EXPECT_TRUE(m["calibrated"].get<bool>());
    a.add(sample(12, 1.05, 0, 0, 1, true));
    a.add(sample(13, 1.075, 0, 0, 1, false));
    EXPECT_FALSE(a.take()["calibrated"].get<bool>())
        << "one uncalibrated sample makes the block uncalibrated";
}

// With a zero reference SAMPLE's g is in the reference frame: the message's angles are relative to it,
// and it says so only when every sample of the block had the reference.
TEST(TiltAccumulator, SaysWhetherAZeroReferenceApplies)
{
    const auto referenced = [](uint64_t seq, bool ref) {
        json s = sample(seq, 1.0 + 0.025 * static_cast<double>(seq), 0.0, 0.0, 1.0);
        s["reference"] = ref;
        return s;
    };
    TiltAccumulator a;
    EXPECT_TRUE(a.add(referenced(1, true)));
    EXPECT_TRUE(a.add(referenced(2, true)));
    EXPECT_EQ(a.take()["reference"], true);
    EXPECT_TRUE(a.add(sample(3, 1.1, 0.0, 0.0, 1.0)));
    EXPECT_TRUE(a.add(referenced(4, true)));
    EXPECT_EQ(a.take()["reference"], false) << "a block straddling the zero";
    EXPECT_TRUE(a.add(referenced(5, false)));
    EXPECT_EQ(a.take()["reference"], false);
    json bad = referenced(6, true);
    bad["reference"] = "yes";
    EXPECT_FALSE(a.add(bad));
    EXPECT_EQ(a.count(), 0u);
}

TEST(TiltAccumulator, AnglesFollowTheProtocolSigns)
{
    // Raising the +x end: g[0] positive, pitch negative; raising +y: g[1] positive, roll positive.
    EXPECT_LT(pitch_deg({ 0.5, 0, 0.86 }), 0);
    EXPECT_GT(roll_deg({ 0, 0.5, 0.86 }), 0);
    EXPECT_NEAR(pitch_deg({ -1, 0, 0 }), 90, 1e-9);
    EXPECT_NEAR(roll_deg({ 0, 0, -1 }), 180, 1e-9);
}

// Counts the messages a 40 Hz stream with jittered times gives at `rate`.
int messages_at(double rate, double seconds, double jitter)
{
    RateGate gate(rate);
    int n = 0;
    for (int i = 0; i < static_cast<int>(seconds * 40); ++i) {
        const double t = i / 40.0 + ((i * 7919) % 13 - 6) / 6.0 * jitter;
        if (gate.due(t)) {
            gate.sent(t);
            ++n;
        }
    }
    return n;
}

TEST(RateGate, FollowsTheRateOnTheSamplesClock)
{
    EXPECT_NEAR(messages_at(1, 60, 0.001), 60, 1);
    EXPECT_NEAR(messages_at(10, 60, 0.001), 600, 1);
    EXPECT_NEAR(messages_at(3, 60, 0.003), 180, 1);
    EXPECT_EQ(messages_at(40, 10, 0.0), 400) << "at the daemon's rate, every sample";
    EXPECT_EQ(messages_at(100, 10, 0.0), 400) << "above it, still every sample, never more";
}

TEST(RateGate, RestartsAfterAPause)
{
    RateGate gate(1);
    ASSERT_TRUE(gate.due(0));
    gate.sent(0);
    EXPECT_FALSE(gate.due(0.5));
    EXPECT_TRUE(gate.due(100.0));
    gate.sent(100.0);
    EXPECT_FALSE(gate.due(100.9)) << "no burst to catch up a pause";
    EXPECT_TRUE(gate.due(101.0));
}

TEST(PublishQueue, DropsTheOldestWhenFull)
{
    PublishQueue q(3);
    for (int i = 0; i < 5; ++i)
        q.push({ "t", std::to_string(i), 0, false });
    EXPECT_EQ(q.size(), 3u);
    EXPECT_EQ(q.dropped(), 2u);
    EXPECT_EQ(q.front().payload, "2");
}

TEST(Backoff, DoublesWithJitterUpToTheMaximum)
{
    Backoff b(1, 8, 42);
    std::vector<double> d;
    for (int i = 0; i < 8; ++i)
        d.push_back(b.next());
    EXPECT_GE(d[0], 0.5);
    EXPECT_LE(d[0], 1.0);
    EXPECT_GE(d[3], 4.0);
    for (double v : d)
        EXPECT_LE(v, 8.0);
    EXPECT_GE(d[7], 4.0);
    b.reset();
    EXPECT_LE(b.next(), 1.0);
    Backoff same(1, 8, 42);
    EXPECT_DOUBLE_EQ(same.next(), d[0]) << "seeded: deterministic";
}

TEST(FleetView, TracksBoardsUnderThePattern)
{
    auto v = FleetView::create("acceld/+");
    ASSERT_TRUE(v);
    EXPECT_EQ(v->subscriptions(),
        (std::vector<std::string> { "acceld/+/tilt", "acceld/+/availability", "acceld/+/status" }));
    EXPECT_TRUE(v->update("acceld/b1/availability", "online", 0));
    EXPECT_TRUE(v->update(
        "acceld/b1/tilt", R"({"pitch":1.5,"roll":-2,"g":[0,0,1],"calibrated":true,"seq":9,"time":5})", 10));
    EXPECT_TRUE(v->update("acceld/b2/availability", "offline", 0));
    EXPECT_TRUE(v->update("acceld/b2/status", R"({"acceld":"connected"})", 0));
    EXPECT_FALSE(v->update("acceld/b3/other", "x", 0));
    EXPECT_FALSE(v->update("other/b3/tilt", "{}", 0));
    EXPECT_FALSE(v->update("acceld/b1/tilt", "not json", 0));
    const auto rows = v->rows();
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0].id, "b1");
    EXPECT_EQ(rows[0].availability, "online");
    EXPECT_DOUBLE_EQ(rows[0].g_norm, 1.0) << "|g| from g when g_norm is absent";
    const json j = v->to_json(12.5);
    EXPECT_EQ(j[0]["online"], true);
    EXPECT_DOUBLE_EQ(j[0]["age_s"].get<double>(), 2.5);
    EXPECT_EQ(j[0]["seq"], 9);
    EXPECT_EQ(j[1]["online"], false);
    EXPECT_TRUE(j[1]["age_s"].is_null());
    const std::string t = v->table(12.5);
    EXPECT_NE(t.find("b1     yes"), std::string::npos) << t;
    EXPECT_NE(t.find("+1.50"), std::string::npos) << t;
    EXPECT_NE(t.find("2.5s"), std::string::npos) << t;
    EXPECT_FALSE(FleetView::create("acceld/#"));
    EXPECT_FALSE(FleetView::create("acceld/b+"));
}

// The fields Home Assistant's MQTT sensor and binary_sensor accept
// (https://www.home-assistant.io/integrations/sensor.mqtt/, .../binary_sensor.mqtt/,
// https://www.home-assistant.io/integrations/mqtt/#discovery-messages), with their types.
void check_discovery_common(const json& p, const std::string& prefix)
{
    static const std::set<std::string> allowed = { "name", "unique_id", "default_entity_id", "state_topic",
        "availability_topic", "payload_available", "payload_not_available", "device", "origin",
        "value_template", "unit_of_measurement", "state_class", "suggested_display_precision", "icon",
        "payload_on", "payload_off", "entity_category", "device_class", "json_attributes_topic" };
    for (const auto& [k, v] : p.items())
        EXPECT_TRUE(allowed.count(k)) << "field " << k << " is not in Home Assistant's schema";
    ASSERT_TRUE(p["state_topic"].is_string());
    // The tilt alarm's state is its own retained topic; every other entity reads the tilt message.
    const bool alarm = p["unique_id"].get<std::string>().ends_with("_tilt_alarm");
    EXPECT_EQ(p["state_topic"], prefix + (alarm ? "/alarm" : "/tilt"));
    EXPECT_EQ(p["availability_topic"], prefix + "/availability");
    EXPECT_EQ(p["payload_available"], "online");
    EXPECT_EQ(p["payload_not_available"], "offline");
    ASSERT_TRUE(p["unique_id"].is_string());
    ASSERT_TRUE(p["name"].is_string());
    ASSERT_TRUE(p["value_template"].is_string());
    EXPECT_TRUE(
        std::regex_match(p["value_template"].get<std::string>(), std::regex(R"(\{\{.*value_json\..*\}\})")));
    ASSERT_TRUE(p["device"].is_object());
    const json& d = p["device"];
    ASSERT_TRUE(d["identifiers"].is_array());
    ASSERT_FALSE(d["identifiers"].empty());
    for (const char* k : { "name", "manufacturer", "model", "sw_version" })
        EXPECT_TRUE(d[k].is_string()) << k;
    if (p.contains("entity_category")) {
        EXPECT_TRUE(p["entity_category"] == "diagnostic" || p["entity_category"] == "config");
    }
}

TEST(Discovery, ConfigsMatchHomeAssistantsSchema)
{
    const auto configs = discovery_configs({ "pi.lab-3", "acceld/pi.lab-3", "homeassistant", "0.1.0" });
    ASSERT_EQ(configs.size(), 6u);
    std::set<std::string> unique_ids;
    std::set<std::string> seen;
    const std::regex topic_re(R"(homeassistant/(sensor|binary_sensor)/[a-zA-Z0-9_-]+/[a-zA-Z0-9_-]+/config)");
    for (const auto& c : configs) {
        EXPECT_TRUE(std::regex_match(c.topic, topic_re)) << c.topic;
        check_discovery_common(c.payload, "acceld/pi.lab-3");
        unique_ids.insert(c.payload["unique_id"].get<std::string>());
        seen.insert(c.topic);
        if (c.topic.find("/sensor/") != std::string::npos) {
            ASSERT_TRUE(c.payload["unit_of_measurement"].is_string());
            EXPECT_EQ(c.payload["state_class"], "measurement");
            EXPECT_TRUE(c.payload["suggested_display_precision"].is_number_integer());
        } else {
            EXPECT_FALSE(c.payload.contains("unit_of_measurement"));
            EXPECT_EQ(c.payload["payload_on"], "ON");
            EXPECT_EQ(c.payload["payload_off"], "OFF");
        }
    }
    EXPECT_EQ(unique_ids.size(), 6u);
    // "." is not a node id's: the node id is pi_lab-3 and a hash of "pi.lab-3".
    const std::string node = discovery_node_id("pi.lab-3");
    EXPECT_EQ(node.rfind("pi_lab-3_", 0), 0u) << node;
    EXPECT_TRUE(seen.count("homeassistant/sensor/" + node + "/pitch/config"));
    EXPECT_TRUE(seen.count("homeassistant/sensor/" + node + "/roll/config"));
    EXPECT_TRUE(seen.count("homeassistant/sensor/" + node + "/g_norm/config"));
    EXPECT_TRUE(seen.count("homeassistant/sensor/" + node + "/inclination/config"));
    EXPECT_TRUE(seen.count("homeassistant/binary_sensor/" + node + "/calibrated/config"));
    EXPECT_TRUE(seen.count("homeassistant/binary_sensor/" + node + "/tilt_alarm/config"));
    for (const auto& c : configs) {
        const std::string tpl = c.payload["value_template"];
        if (c.topic.find("/pitch/") != std::string::npos) {
            EXPECT_EQ(tpl, "{{ value_json.pitch }}");
            EXPECT_EQ(c.payload["unit_of_measurement"], "°");
        }
        if (c.topic.find("/g_norm/") != std::string::npos) {
            EXPECT_EQ(tpl, "{{ value_json.g_norm }}");
            EXPECT_EQ(c.payload["unit_of_measurement"], "g");
        }
        if (c.topic.find("/calibrated/") != std::string::npos) {
            EXPECT_EQ(tpl, "{{ 'ON' if value_json.calibrated else 'OFF' }}");
        }
        if (c.topic.find("/tilt_alarm/") != std::string::npos) {
            EXPECT_EQ(c.payload["state_topic"], "acceld/pi.lab-3/alarm");
            EXPECT_EQ(c.payload["json_attributes_topic"], "acceld/pi.lab-3/alarm");
            EXPECT_EQ(c.payload["device_class"], "problem");
            EXPECT_EQ(tpl, "{{ 'ON' if value_json.state == 'raised' else 'OFF' }}");
        }
    }
}

// ----- the alarm payload ------------------------------------------------------------------------------

TEST(AlarmBoard, StatesEveryLimitAndWhetherAnyIsRaised)
{
    AlarmBoard b;
    EXPECT_EQ(b.payload()["state"], "unknown") << "nothing known before acceld's WATCH";
    ASSERT_TRUE(b.set_limits(json::array({ "pitch_max", "inclination_max" })));
    json p = b.payload();
    EXPECT_EQ(p["state"], "unknown");
    EXPECT_EQ(p["limits"]["pitch_max"]["angle"], "pitch");
    EXPECT_EQ(p["limits"]["inclination_max"]["state"], "unknown");
    // The states acceld sends on subscribing, then a raise.
    ASSERT_TRUE(b.add(
        json { { "class", "ALARM" }, { "limit", "pitch_max" }, { "angle", "pitch" }, { "threshold", 5.0 },
            { "state", "clear" }, { "change", false }, { "seq", 1 }, { "time", 1.8e9 }, { "value", 0.25 } }));
    ASSERT_TRUE(b.add(json { { "class", "ALARM" }, { "limit", "inclination_max" }, { "angle", "inclination" },
        { "threshold", 10.0 }, { "state", "clear" }, { "change", false } }));
    EXPECT_EQ(b.payload()["state"], "clear");
    EXPECT_EQ(b.payload()["raised"], json::array());
    ASSERT_TRUE(b.add(json { { "class", "ALARM" }, { "limit", "pitch_max" }, { "angle", "pitch" },
        { "threshold", 5.0 }, { "state", "raised" }, { "change", true }, { "seq", 99 },
        { "time", 1.8e9 + 2.5 }, { "value", 5.1234 } }));
    p = b.payload();
    EXPECT_EQ(p["state"], "raised");
    EXPECT_EQ(p["raised"], json::array({ "pitch_max" }));
    EXPECT_DOUBLE_EQ(p["limits"]["pitch_max"]["value"].get<double>(), 5.123);
    EXPECT_DOUBLE_EQ(p["limits"]["pitch_max"]["threshold"].get<double>(), 5.0);
    EXPECT_FALSE(p["limits"]["inclination_max"].contains("value")) << "its state came without a sample";
    // acceld gone: unknown again until the next WATCH; a WATCH without limits is clear.
    b.clear();
    EXPECT_EQ(b.payload()["state"], "unknown");
    ASSERT_TRUE(b.set_limits(json::array()));
    EXPECT_EQ(b.payload(),
        (json { { "state", "clear" }, { "raised", json::array() }, { "limits", json::object() } }));
}

TEST(AlarmBoard, AMalformedAlarmOrLimitListIsRefusedAndChangesNothing)
{
    AlarmBoard b;
    EXPECT_FALSE(b.set_limits(json { { "pitch_max", true } }));
    EXPECT_FALSE(b.set_limits(json::array({ "pitch_max", 3 })));
    EXPECT_FALSE(b.set_limits(json::array({ "yaw_max" })));
    EXPECT_FALSE(b.known());
    ASSERT_TRUE(b.set_limits(json::array({ "roll_min" })));
    const json before = b.payload();
    const json good = { { "limit", "roll_min" }, { "threshold", -5.0 }, { "state", "raised" },
        { "value", -6.0 }, { "time", 1.8e9 } };
    for (const json& bad :
        {
            json("ALARM"),
            json { { "threshold", -5.0 }, { "state", "raised" } },
            json {
                { "limit", "pitch_max" }, { "threshold", 5.0 }, { "state", "raised" } }, // not in the WATCH
            json { { "limit", "roll_min" }, { "threshold", "x" }, { "state", "raised" } },
            json { { "limit", "roll_min" }, { "threshold", -5.0 }, { "state", "on" } },
            json { { "limit", "roll_min" }, { "threshold", -5.0 }, { "state", "raised" }, { "value", "-6" } },
            json { { "limit", "roll_min" }, { "threshold", 1e300 }, { "state", "raised" } },
            json {
                { "limit", "roll_min" }, { "threshold", -5.0 }, { "state", "raised" }, { "time", -1e300 } },
        }) {
        EXPECT_FALSE(b.add(bad)) << bad.dump();
        EXPECT_EQ(b.payload(), before) << bad.dump();
    }
    EXPECT_TRUE(b.add(good));
    EXPECT_EQ(b.payload()["state"], "raised");
}

} // namespace
} // namespace acceld::mqtt
