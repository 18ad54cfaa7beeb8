// SPDX-License-Identifier: MIT
// The hostile-conditions cases of the bridge's pure pieces: settings that must be refused (and how the
// refusal reads), payloads a hostile publisher sends the fleet view, Home Assistant discovery for
// client ids that differ only in characters a node id cannot hold, and the numbers of a tilt payload.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <regex>
#include <set>

#include <gtest/gtest.h>
#include <mosquitto.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mqtt/bridge_config.h"
#include "mqtt/mqtt_client.h"
#include "mqtt/payloads.h"

namespace acceld::mqtt {
namespace {

using nlohmann::json;

std::string temp_file(const std::string& text, mode_t mode = 0600)
{
    char path[] = "/tmp/acceld-mqtt-hostile-XXXXXX";
    const int fd = ::mkstemp(path);
    (void)!::write(fd, text.data(), text.size());
    ::fchmod(fd, mode);
    ::close(fd);
    return path;
}

// Loads `toml` as the settings file and finishes the config; the error's message, or "" when accepted.
std::string settings_error(const std::string& toml, std::string* path_out = nullptr)
{
    const std::string path = temp_file(toml);
    BridgeConfig c;
    c.client_id = "x";
    std::string message;
    if (auto s = load_bridge_config(path, true, c); !s)
        message = s.error().message();
    else if (auto f = finish_bridge_config(c); !f)
        message = f.error().message();
    if (path_out != nullptr)
        *path_out = path;
    else
        ::unlink(path.c_str());
    return message;
}

std::string finish_error(const std::function<void(BridgeConfig&)>& change)
{
    BridgeConfig c;
    c.client_id = "x";
    change(c);
    auto s = finish_bridge_config(c);
    return s ? std::string() : s.error().message();
}

// ----- settings ----------------------------------------------------------------------------------

// mqtt://user:pass@host was refused with a message about the port, and the message (in the journal)
// carried the password.
TEST(HostileSettings, CredentialsInTheUrlAreRefusedWithoutRepeatingThem)
{
    for (const char* url : { "mqtt://board:hunter2@broker.lan", "mqtts://board:hunter2@broker.lan:8883",
             "mqtt://hunter2@[::1]:1883" }) {
        auto a = parse_broker_url(url);
        ASSERT_FALSE(a) << url;
        EXPECT_EQ(a.error().message().find("hunter2"), std::string::npos) << a.error().message();
        EXPECT_NE(a.error().message().find("use username and password_file"), std::string::npos)
            << a.error().message();
        EXPECT_EQ(a.error().message().find("port"), std::string::npos) << a.error().message();
    }
    // An @ after the host is not a credential, and stays refused as a host.
    EXPECT_FALSE(parse_broker_url("mqtt://broker.lan/x@y"));
}

// $SYS/x and $share/g/x were accepted, logged as connected and counted as published; the broker
// drops a client's messages to $ topics, so nothing ever arrived.
TEST(HostileSettings, APrefixStartingWithDollarIsRefused)
{
    for (const char* p : { "$SYS/x", "$share/g/x", "$" }) {
        EXPECT_NE(finish_error([&](BridgeConfig& c) { c.prefix = p; }).find("prefix"), std::string::npos)
            << p;
        EXPECT_NE(finish_error([&](BridgeConfig& c) { c.discovery_prefix = p; }).find("discovery_prefix"),
            std::string::npos)
            << p;
    }
    EXPECT_EQ(finish_error([](BridgeConfig& c) { c.prefix = "site/$x"; }), "");
}

// A tab or a byte that is not UTF-8 in the client id reached libmosquitto, which answered "Bad file
// descriptor" at the first connection.
TEST(HostileSettings, AClientIdWithAControlCharacterOrInvalidUtf8IsRefused)
{
    for (const char* id : { "pi\t7",
             "pi\xff"
             "7",
             "pi\x7f", "pi\xc2\x85", "pi\n7" }) {
        const std::string e = finish_error([&](BridgeConfig& c) { c.client_id = id; });
        EXPECT_NE(e.find("client_id"), std::string::npos) << id;
        EXPECT_EQ(e.find_first_of("\t\n\x7f\xff"), std::string::npos) << "escaped in the message: " << e;
    }
    EXPECT_EQ(finish_error([](BridgeConfig& c) { c.client_id = "pi-küche"; }), "");
}

// A 70 KB client id and a 210 KB broker line were echoed whole into the log.
TEST(HostileSettings, OverLongValuesAreQuotedShort)
{
    const std::string big(70000, 'a');
    for (const auto& e : {
             finish_error([&](BridgeConfig& c) { c.client_id = big; }),
             finish_error([&](BridgeConfig& c) { c.broker.url = "mqtt://" + std::string(210000, 'h'); }),
             finish_error([&](BridgeConfig& c) { c.prefix = big; }),
             finish_error([&](BridgeConfig& c) { c.log_level = big; }),
             finish_error([&](BridgeConfig& c) { c.broker.password_file = "/nonexistent/" + big; }),
         }) {
        EXPECT_FALSE(e.empty());
        EXPECT_LT(e.size(), 400u) << e.substr(0, 400);
    }
}

// A discovery prefix that is not UTF-8, or too long for a topic with the rest, was accepted, and the
// discovery messages were then refused by libmosquitto at debug level: never sent, nothing said.
TEST(HostileSettings, ADiscoveryPrefixThatIsNotUtf8OrOverLongIsRefused)
{
    for (const std::string& p : { std::string("home\xff"
                                              "assistant"),
             std::string(70000, 'h'), std::string("ha\x01") })
        EXPECT_NE(finish_error([&](BridgeConfig& c) {
            c.homeassistant = true;
            c.discovery_prefix = p;
        }).find("discovery_prefix"),
            std::string::npos);
    EXPECT_EQ(
        finish_error([](BridgeConfig& c) { c.discovery_prefix = std::string(kMaxPrefixBytes, 'h'); }), "");
}

// keepalive_s = 1e10 said "expected an integer"; errors found after loading (a rate out of range, a
// $ prefix) had no FILE:LINE, which the docs promise for every settings error.
TEST(HostileSettings, SettingsErrorsSayTheRangeAndTheFileAndLine)
{
    std::string path;
    std::string e = settings_error("qos = 0\nkeepalive_s = 1e10\n", &path);
    EXPECT_EQ(e.rfind(path + ":2: keepalive_s", 0), 0u) << e;
    EXPECT_NE(e.find("outside 5..65535"), std::string::npos) << e;
    EXPECT_EQ(e.find("expected an integer"), std::string::npos) << e;
    ::unlink(path.c_str());
    for (auto [toml, line, key] : {
             std::tuple { "\nrate_hz = 5000\n", 2, "rate_hz" },
             std::tuple { "\n\nprefix = \"$SYS/x\"\n", 3, "prefix" },
             std::tuple { "keepalive_s = 2\n", 1, "keepalive_s" },
             std::tuple { "log_level = \"loud\"\n", 1, "log_level" },
             std::tuple { "client_id = \"a\\tb\"\n", 1, "client_id" },
             std::tuple { "broker = \"mqtt://u:p@h\"\n", 1, "broker" },
             std::tuple { "status_interval_s = 0.5\n", 1, "status_interval_s" },
         }) {
        e = settings_error(toml, &path);
        EXPECT_EQ(e.rfind(path + ":" + std::to_string(line) + ": " + key, 0), 0u) << toml << " -> " << e;
        ::unlink(path.c_str());
    }
}

// NaN and infinity in every numeric setting, from the file (TOML has nan and inf) and from a flag
// (which lands in the same fields): refused, naming the setting.
TEST(HostileSettings, NanAndInfinityAreRefusedInEveryNumericSetting)
{
    for (const char* key : { "rate_hz", "qos", "keepalive_s", "queue_limit", "status_interval_s",
             "reconnect_min_s", "reconnect_max_s" }) {
        for (const char* v : { "nan", "inf", "-inf", "-nan" }) {
            const std::string e = settings_error(std::string(key) + " = " + v + "\n");
            EXPECT_NE(e.find(key), std::string::npos) << key << " = " << v << ": " << e;
        }
    }
    const double nan = std::nan("");
    EXPECT_NE(finish_error([&](BridgeConfig& c) { c.rate_hz = nan; }).find("rate_hz"), std::string::npos);
    EXPECT_NE(finish_error([&](BridgeConfig& c) { c.status_interval_s = nan; }).find("status_interval_s"),
        std::string::npos);
    EXPECT_NE(finish_error([&](BridgeConfig& c) { c.reconnect_min_s = nan; }).find("reconnect_min_s"),
        std::string::npos);
    EXPECT_NE(finish_error([&](BridgeConfig& c) { c.reconnect_max_s = nan; }).find("reconnect_max_s"),
        std::string::npos);
}

// A password file every user on the board can read got no word.
TEST(HostileSettings, AWorldReadablePasswordFileIsWarnedAbout)
{
    for (const mode_t mode : { 0644, 0604, 0600, 0640 }) {
        const std::string pw = temp_file("secret\n", mode);
        BrokerSettings b;
        b.username = "board";
        b.password_file = pw;
        ASSERT_TRUE(finish_broker_settings(b));
        EXPECT_EQ(b.warnings.size(), (mode & S_IROTH) ? 1u : 0u) << std::oct << mode;
        if (!b.warnings.empty()) {
            EXPECT_NE(b.warnings[0].find("readable by every user"), std::string::npos) << b.warnings[0];
            EXPECT_EQ(b.warnings[0].find("secret\n"), std::string::npos);
        }
        ::unlink(pw.c_str());
    }
}

// ----- the broker connection ---------------------------------------------------------------------

// A keep-alive timeout was logged as "Unknown error." (libmosquitto 2.0's text for MOSQ_ERR_KEEPALIVE).
TEST(HostileConnection, AKeepAliveTimeoutIsSaidInWords)
{
    EXPECT_EQ(MqttClient::describe(MOSQ_ERR_KEEPALIVE), "no answer from the broker within the keep-alive");
}

// Only a certificate that fails verification (or that the broker refuses) is permanent: a broker that
// closes during the handshake, a plain listener, a reset are retried.
TEST(HostileConnection, OnlyACertificateFailureIsPermanent)
{
    EXPECT_TRUE(MqttClient::is_permanent_tls_failure(
        "OpenSSL Error[0]: error:0A000086:SSL routines::certificate verify failed"));
    EXPECT_TRUE(MqttClient::is_permanent_tls_failure(
        "OpenSSL Error[0]: error:0A000412:SSL routines::sslv3 alert bad certificate"));
    EXPECT_TRUE(MqttClient::is_permanent_tls_failure(
        "OpenSSL Error[0]: error:0A000418:SSL routines::tlsv1 alert unknown ca"));
    EXPECT_FALSE(MqttClient::is_permanent_tls_failure(
        "OpenSSL Error[0]: error:0A000126:SSL routines::unexpected eof while reading"));
    EXPECT_FALSE(MqttClient::is_permanent_tls_failure(
        "OpenSSL Error[0]: error:0A00010B:SSL routines::wrong version number"));
    EXPECT_FALSE(MqttClient::is_permanent_tls_failure(""));
}

// ----- Home Assistant discovery --------------------------------------------------------------------

// pi.7 and pi_7 mapped to one node id: the same discovery topics, unique_id and device, so the last
// bridge to publish owned both boards' entities.
TEST(HostileDiscovery, ClientIdsThatDifferOnlyInForbiddenCharactersStayApart)
{
    const char* ids[] = { "pi.7", "pi_7", "pi 7", "pi/7", "pi+7", "Pi_7" };
    std::set<std::string> topics, unique_ids, devices, entity_ids;
    size_t n = 0;
    for (const char* id : ids) {
        for (const auto& c : discovery_configs({ id, std::string("acceld/") + id, "homeassistant", "1" })) {
            ++n;
            topics.insert(c.topic);
            unique_ids.insert(c.payload["unique_id"].get<std::string>());
            if (c.topic.find("/pitch/") != std::string::npos)
                devices.insert(c.payload["device"]["identifiers"][0].get<std::string>());
        }
    }
    EXPECT_EQ(topics.size(), n);
    EXPECT_EQ(unique_ids.size(), n);
    EXPECT_EQ(devices.size(), std::size(ids));
    // A client id a node id can hold keeps its node id (existing installations keep their entities).
    bool kept = false;
    for (const auto& c : discovery_configs({ "pi_7", "acceld/pi_7", "homeassistant", "1" }))
        kept = kept || c.topic == "homeassistant/sensor/pi_7/pitch/config";
    EXPECT_TRUE(kept);
}

// Home Assistant 2025.10 deprecated object_id for default_entity_id (a whole entity id, domain
// included); from 2026.4 object_id stops working. The keys below are today's MQTT discovery schema
// for sensor and binary_sensor (https://www.home-assistant.io/integrations/sensor.mqtt/,
// .../binary_sensor.mqtt/, and the discovery payload's shared "origin" and "device").
TEST(HostileDiscovery, PayloadsUseTodaysKeysOnly)
{
    static const std::set<std::string> sensor_keys = { "availability_topic", "default_entity_id", "device",
        "icon", "name", "origin", "payload_available", "payload_not_available", "state_class", "state_topic",
        "suggested_display_precision", "unique_id", "unit_of_measurement", "value_template" };
    static const std::set<std::string> binary_keys
        = { "availability_topic", "default_entity_id", "device", "device_class", "entity_category", "icon",
              "json_attributes_topic", "name", "origin", "payload_available", "payload_not_available",
              "payload_off", "payload_on", "state_topic", "unique_id", "value_template" };
    static const std::set<std::string> device_keys
        = { "identifiers", "manufacturer", "model", "name", "sw_version" };
    // Home Assistant's entity id: [a-z0-9_], no leading, trailing or doubled _.
    const std::regex entity_id(R"((sensor|binary_sensor)\.[a-z0-9]+(_[a-z0-9]+)*)");
    for (const char* id : { "pi.lab-3", "Pi-7", "x" }) {
        std::set<std::string> defaults;
        for (const auto& c :
            discovery_configs({ id, std::string("acceld/") + id, "homeassistant", "0.1.0" })) {
            const bool binary = c.topic.find("/binary_sensor/") != std::string::npos;
            for (const auto& [k, val] : c.payload.items())
                EXPECT_TRUE((binary ? binary_keys : sensor_keys).count(k)) << c.topic << ": " << k;
            EXPECT_FALSE(c.payload.contains("object_id")) << c.topic;
            ASSERT_TRUE(c.payload.contains("default_entity_id")) << c.topic;
            const std::string d = c.payload["default_entity_id"];
            EXPECT_TRUE(std::regex_match(d, entity_id)) << d;
            EXPECT_EQ(d.rfind(binary ? "binary_sensor." : "sensor.", 0), 0u) << d;
            defaults.insert(d);
            for (const auto& [k, val] : c.payload["device"].items())
                EXPECT_TRUE(device_keys.count(k)) << k;
            ASSERT_TRUE(c.payload.contains("origin"));
            EXPECT_EQ(c.payload["origin"]["name"], "acceld-mqtt");
            EXPECT_TRUE(c.payload["origin"]["sw_version"].is_string());
        }
        EXPECT_EQ(defaults.size(), 6u);
    }
}

// ----- the tilt payload -------------------------------------------------------------------------------

// The payloads carried numbers such as 0.9994400000000001: round(v / 1e-5) * 1e-5 is not the double
// nearest the decimal, and nlohmann's dump() (Grisu2) does not always write the shortest form of one
// that is (0.41749 as 0.41749000000000003). What is published is json_text()'s text.
TEST(HostileTilt, NumbersCarryTheirDecimalsOnly)
{
    const std::regex g_re(R"(-?\d+(\.\d{1,5})?)");
    const std::regex angle_re(R"(-?\d+(\.\d{1,3})?)");
    const std::regex time_re(R"(\d+(\.\d{1,6})?)");
    const std::regex field_re(R"re("(g|g_norm|pitch|roll|inclination|time)":(\[[^\]]*\]|[^,}]*))re");
    uint64_t state = 12345;
    auto next = [&] {
        state = state * 6364136223846793005ULL + 1442695040888963407ULL;
        return static_cast<double>(state >> 11) / static_cast<double>(1ULL << 53);
    };
    for (int i = 0; i < 2000; ++i) {
        TiltAccumulator a;
        const double mono = 1000 + i * 0.025;
        json s = { { "class", "SAMPLE" }, { "seq", static_cast<uint64_t>(i) },
            { "time", 1.8e9 + next() * 1e6 }, { "mono", mono },
            { "g", { next() * 2 - 1, next() * 2 - 1, next() * 2 - 1 } }, { "calibrated", true } };
        ASSERT_TRUE(a.add(s));
        const json m = a.take();
        const std::string text = json_text(m);
        ASSERT_EQ(json::parse(text), m) << text << ": the same values";
        int fields = 0;
        for (std::sregex_iterator it(text.begin(), text.end(), field_re), end; it != end; ++it) {
            const std::string key = (*it)[1], value = (*it)[2];
            ++fields;
            if (key == "g") {
                std::smatch parts;
                ASSERT_TRUE(std::regex_match(value, parts, std::regex(R"(\[([^,]*),([^,]*),([^,]*)\])")))
                    << value;
                for (int k = 1; k <= 3; ++k)
                    EXPECT_TRUE(std::regex_match(parts[k].str(), g_re)) << text;
            } else if (key == "g_norm") {
                EXPECT_TRUE(std::regex_match(value, g_re)) << text;
            } else if (key == "time") {
                EXPECT_TRUE(std::regex_match(value, time_re)) << text;
            } else {
                EXPECT_TRUE(std::regex_match(value, angle_re)) << text;
            }
        }
        ASSERT_EQ(fields, 6) << text;
    }
    EXPECT_EQ(json_text(json { { "a", 0.41749 }, { "b", -0.0 }, { "c", 1.0 }, { "d", 0.00001 } }),
        R"({"a":0.41749,"b":0.0,"c":1.0,"d":0.00001})");
}

// A SAMPLE whose "calibrated" is not a boolean threw out of the bridge's event loop (nlohmann's value()
// throws on a type mismatch).
TEST(HostileTilt, AFieldOfTheWrongTypeIsABadSampleNotAThrow)
{
    TiltAccumulator a;
    // Parsed from the wire, as the bridge gets it (a literal 1 here would be a signed integer).
    json s
        = json::parse(R"({"class":"SAMPLE","seq":1,"time":1.8e9,"mono":5.0,"g":[0,0,1],"calibrated":"yes"})");
    bool added = true;
    EXPECT_NO_THROW(added = a.add(s));
    EXPECT_FALSE(added);
    s["calibrated"] = true;
    s["seq"] = -1;
    EXPECT_FALSE(a.add(s));
    s["seq"] = uint64_t { 2 };
    s["g"] = { 1e308, 1e308, 1e308 };
    EXPECT_NO_THROW((void)a.add(s));
    if (a.count() > 0) {
        const json m = a.take();
        EXPECT_NO_THROW((void)m.dump());
    }
}

} // namespace
} // namespace acceld::mqtt
