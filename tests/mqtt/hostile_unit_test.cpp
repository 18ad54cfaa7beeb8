// SPDX-License-Identifier: MIT
// The hostile-conditions cases of the bridge's pure pieces: settings that must be refused (and how the
// refusal reads), payloads a hostile publisher sends the fleet view, Home Assistant discovery for
// client ids that differ only in characters a node id cannot hold, and the numbers of a tilt payload.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <set>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "mqtt/payloads.h"

namespace acceld::mqtt {
namespace {

using nlohmann::json;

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
    static const std::set<std::string> binary_keys = { "availability_topic", "default_entity_id", "device",
        "entity_category", "icon", "name", "origin", "payload_available", "payload_not_available",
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
        EXPECT_EQ(defaults.size(), 4u);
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
    const std::regex field_re(R"re("(g|g_norm|pitch|roll|time)":(\[[^\]]*\]|[^,}]*))re");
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
        ASSERT_EQ(fields, 5) << text;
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
