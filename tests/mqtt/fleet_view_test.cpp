// SPDX-License-Identifier: MIT
// The fleet view against what any client of the broker may publish on a board's topics: wrong types,
// arrays, huge numbers, a negative seq, text that is not JSON, empty and 1 MB payloads, ids of any length.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "mqtt/fleet_command.h"
#include "mqtt/fleet_view.h"

namespace acceld::mqtt {
namespace {

using nlohmann::json;

const char* const kGoodTilt = R"({"pitch":1.5,"roll":-2,"g":[0,0,1],"calibrated":true,"seq":9,"time":5})";

FleetView view()
{
    auto v = FleetView::create("acceld/+");
    EXPECT_TRUE(v);
    return std::move(*v);
}

// Every line of a table, split.
std::vector<std::string> lines(const std::string& table)
{
    std::vector<std::string> out;
    size_t start = 0;
    for (size_t nl; (nl = table.find('\n', start)) != std::string::npos; start = nl + 1)
        out.push_back(table.substr(start, nl - start));
    return out;
}

TEST(FleetViewHostile, AFieldOfTheWrongTypeIsSkippedAndSaidNotThrown)
{
    FleetView v = view();
    ASSERT_TRUE(v.update("acceld/pi/tilt", kGoodTilt, 10));
    bool taken = true;
    EXPECT_NO_THROW(taken = v.update("acceld/pi/tilt", R"({"pitch":"x","roll":0})", 11));
    EXPECT_FALSE(taken);
    EXPECT_EQ(v.skipped(), 1u);
    EXPECT_EQ(v.last_skipped(), R"("acceld/pi/tilt": pitch is "x", not a number from -90 to 90)");
    // The board keeps what it showed: the message is taken whole or not at all.
    ASSERT_EQ(v.rows().size(), 1u);
    EXPECT_DOUBLE_EQ(v.rows()[0].pitch, 1.5);
    EXPECT_DOUBLE_EQ(v.rows()[0].received, 10);
    const std::string t = v.table(12);
    EXPECT_NE(t.find("+1.50"), std::string::npos) << t;
    EXPECT_NE(t.find("skipped 1 message that no bridge sends; the last: \"acceld/pi/tilt\": pitch is \"x\""),
        std::string::npos)
        << t;
}

class FleetViewPayload : public ::testing::TestWithParam<std::pair<std::string, std::string>> { };

// Each payload on a board's tilt topic: no exception, no row for a board not seen, the reason said, and
// the view printable as a table and as JSON afterwards.
TEST_P(FleetViewPayload, IsSkippedWithItsReasonAndMakesNoBoard)
{
    const auto& [payload, reason] = GetParam();
    FleetView v = view();
    bool taken = true;
    EXPECT_NO_THROW(taken = v.update("acceld/ghost/tilt", payload, 1));
    EXPECT_FALSE(taken);
    EXPECT_TRUE(v.rows().empty()) << "a ghost board";
    EXPECT_EQ(v.skipped(), 1u);
    EXPECT_NE(v.last_skipped().find(reason), std::string::npos) << v.last_skipped();
    EXPECT_LT(v.last_skipped().size(), 200u) << "said short";
    EXPECT_NO_THROW(v.table(2));
    EXPECT_NO_THROW(v.to_json(2).dump());
}

std::string deep_array(size_t depth)
{
    return std::string(depth, '[') + std::string(depth, ']');
}

INSTANTIATE_TEST_SUITE_P(Hostile, FleetViewPayload,
    ::testing::Values(std::pair<std::string, std::string> { R"({"pitch":"x","roll":0})", "pitch is \"x\"" },
        std::pair<std::string, std::string> { R"({"pitch":[1,2],"roll":0})", "pitch is [1,2]" },
        std::pair<std::string, std::string> { R"({"pitch":{"a":1},"roll":0})", "pitch is {\"a\":1}" },
        std::pair<std::string, std::string> { R"({"pitch":null,"roll":0})", "pitch is null" },
        std::pair<std::string, std::string> { R"({"roll":0})", "pitch is missing" },
        std::pair<std::string, std::string> { R"({"pitch":1e308,"roll":0})", "not a number from -90 to 90" },
        std::pair<std::string, std::string> { R"({"pitch":1e999,"roll":0})", "not a JSON object" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":-1e300})", "roll is" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"g_norm":"1"})", "g_norm is \"1\"" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"g":[0,0]})", "g is [0,0]" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"g":[0,"0",1]})", "g is [0,\"0\",1]" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"g":[0,0,1e200]})", "not 3 numbers" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"g":{"x":1}})", "g is {\"x\":1}" },
        std::pair<std::string, std::string> {
            R"({"pitch":0,"roll":0,"calibrated":"yes"})", "calibrated is \"yes\", not true or false" },
        std::pair<std::string, std::string> {
            R"({"pitch":0,"roll":0,"seq":-5})", "seq is -5, not a whole number from 0" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"seq":1.5})", "seq is 1.5" },
        std::pair<std::string, std::string> {
            R"({"pitch":0,"roll":0,"seq":123456789012345678901234567890})", "seq is" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"seq":"9"})", "seq is \"9\"" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"time":"now"})", "time is \"now\"" },
        std::pair<std::string, std::string> { R"({"pitch":0,"roll":0,"time":-1})", "time is -1" },
        std::pair<std::string, std::string> { "[1,2,3]", "not a JSON object" },
        std::pair<std::string, std::string> { "42", "not a JSON object" },
        std::pair<std::string, std::string> { "not json", "not a JSON object" },
        std::pair<std::string, std::string> { "{\"pitch\":0,", "not a JSON object" },
        std::pair<std::string, std::string> { "", "empty" },
        std::pair<std::string, std::string> { "\xff\xfe{}", "not a JSON object" },
        std::pair<std::string, std::string> { deep_array(30000), "not a JSON object" },
        std::pair<std::string, std::string> {
            R"({"pitch":0,"roll":0,"pad":")" + std::string(1 << 20, 'a') + "\"}",
            "1048605 bytes, more than 65536" }));

TEST(FleetViewHostile, ANegativeSeqIsNeverShownAsAHugeOne)
{
    FleetView v = view();
    ASSERT_TRUE(v.update("acceld/pi/tilt", kGoodTilt, 1));
    EXPECT_FALSE(v.update("acceld/pi/tilt", R"({"pitch":0,"roll":0,"seq":-5})", 2));
    EXPECT_EQ(v.to_json(3)[0]["seq"], 9);
    EXPECT_EQ(v.to_json(3).dump().find("18446744073709551611"), std::string::npos);
}

TEST(FleetViewHostile, TextThatIsNotABridgesMakesNoGhostBoard)
{
    FleetView v = view();
    EXPECT_FALSE(v.update("acceld/ghost1/status", "not json", 1));
    EXPECT_FALSE(v.update("acceld/ghost2/status", "[1]", 1));
    EXPECT_FALSE(v.update("acceld/ghost3/availability", "maybe", 1));
    EXPECT_FALSE(v.update("acceld/ghost4/availability", std::string(1000, 'x'), 1));
    EXPECT_FALSE(v.update("acceld/ghost5/availability", "", 1)) << "a cleared retained topic of no board";
    EXPECT_FALSE(v.update("acceld/ghost6/status", "", 1));
    EXPECT_TRUE(v.rows().empty());
    EXPECT_EQ(v.skipped(), 4u) << "the cleared topics are not skipped messages";
    EXPECT_NE(v.last_skipped().find("availability is \"xxxxx"), std::string::npos) << v.last_skipped();
    EXPECT_LT(v.last_skipped().size(), 200u);

    // A board that is there keeps its availability and status through the same messages.
    ASSERT_TRUE(v.update("acceld/pi/availability", "online", 1));
    ASSERT_TRUE(v.update("acceld/pi/status", R"({"acceld":"connected"})", 1));
    EXPECT_FALSE(v.update("acceld/pi/availability", "\x1b[2J", 2));
    EXPECT_FALSE(v.update("acceld/pi/status", "{oops", 2));
    ASSERT_EQ(v.rows().size(), 1u);
    EXPECT_EQ(v.rows()[0].availability, "online");
    EXPECT_EQ(v.rows()[0].status["acceld"], "connected");
    EXPECT_NE(v.last_skipped().find("not a JSON object"), std::string::npos);
    // Cleared, they say so.
    EXPECT_TRUE(v.update("acceld/pi/availability", "", 3));
    EXPECT_TRUE(v.update("acceld/pi/status", "", 3));
    EXPECT_EQ(v.rows()[0].availability, "unknown");
    EXPECT_TRUE(v.rows()[0].status.empty());
}

TEST(FleetViewHostile, ALongOrControlCharacterIdKeepsTheTableInColumns)
{
    FleetView v = view();
    const std::string long_id(500, 'b');
    ASSERT_TRUE(v.update("acceld/" + long_id + "/tilt", kGoodTilt, 1));
    ASSERT_TRUE(v.update("acceld/pi/tilt", kGoodTilt, 1));
    ASSERT_TRUE(v.update("acceld/x\x1b[2Jy/tilt", kGoodTilt, 1));
    const auto rows = lines(v.table(2));
    ASSERT_EQ(rows.size(), 4u) << v.table(2);
    // Every line as long as the header, the id cut to its column with "..." and nothing of the escape.
    for (const auto& l : rows)
        EXPECT_EQ(l.size(), rows[0].size()) << l;
    EXPECT_EQ(rows[0].find("ONLINE"), FleetView::kIdColumns + 2) << rows[0];
    EXPECT_EQ(rows[1].substr(0, FleetView::kIdColumns), std::string(FleetView::kIdColumns - 3, 'b') + "...");
    EXPECT_EQ(rows[3].substr(0, 7), "x?[2Jy ");
    EXPECT_EQ(v.table(2).find('\x1b'), std::string::npos);
    // The JSON has the id whole.
    EXPECT_EQ(v.to_json(2)[0]["id"], long_id);
}

// `--wait nan` passed CLI11's Range (no comparison with NaN is true) and the view never printed.
TEST(FleetOptions, ANumberThatIsNotFiniteInItsRangeIsRefusedBeforeAnythingRuns)
{
    struct Case {
        const char* option;
        const char* value;
        const char* says;
    };
    for (const Case& c : { Case { "--wait", "nan", "--wait: must be a number from 0 to 3600 (got nan)" },
             Case { "--wait", "inf", "(got inf)" }, Case { "--wait", "1e999", "(got 1e999)" },
             Case { "--wait", "-1", "(got -1)" }, Case { "--wait", "3601", "(got 3601)" },
             Case { "--wait", "2s", "(got 2s)" },
             Case { "--connect-timeout", "nan",
                 "--connect-timeout: must be a number from 0.1 to 3600 (got nan)" },
             Case { "--connect-timeout", "0", "(got 0)" } }) {
        CLI::App app;
        int rc = -1;
        add_fleet_command(app, rc);
        std::string what;
        try {
            app.parse(std::string("fleet --broker mqtt://127.0.0.1:1 ") + c.option + " " + c.value);
        } catch (const CLI::ValidationError& e) {
            what = e.what();
        }
        EXPECT_NE(what.find(c.says), std::string::npos) << c.option << " " << c.value << ": " << what;
        EXPECT_EQ(rc, -1) << "the view ran with " << c.option << " " << c.value;
    }
}

} // namespace
} // namespace acceld::mqtt
