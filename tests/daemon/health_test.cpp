// SPDX-License-Identifier: MIT
// Calibration health end to end: the real acceld on the simulated sensor with its true calibration in
// force says ok, then drifted once the simulated offset moves by 20 mg along gravity; STATUS, SAMPLE,
// the log and accelctl status all say so.
#include <chrono>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "calib/coefficients_file.h"
#include "sim/physics.h"
#include "test_daemon.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;

// Short windows so that a verdict comes within seconds (the default is 30 s of still time).
const char* kQuickHealth = R"(
[calibration]
health_window_s = 5
)";

// Polls STATUS until calibration.health.verdict is `verdict`, for at most `seconds`.
std::optional<json> wait_for_verdict(TestClient& c, const std::string& verdict, int seconds)
{
    for (int i = 0; i < seconds * 4; ++i) {
        c.send({ { "cmd", "status" } });
        auto st = c.next_of("STATUS", 5000);
        if (!st)
            return std::nullopt;
        const json& h = (*st)["calibration"]["health"];
        if (h.value("verdict", "") == verdict)
            return h;
        std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    return std::nullopt;
}

TEST(CalibrationHealthEndToEnd, ADriftOfTheSimulatedOffsetIsReportedOnce)
{
    char tmpl[] = "/tmp/acceld-test-XXXXXX";
    const std::string dir = ::mkdtemp(tmpl);
    ASSERT_NO_FATAL_FAILURE(write_true_calibration(dir + "/state"));
    TestDaemon d(dir, { "--simulate" }, kQuickHealth);
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    ASSERT_TRUE(c.connected());

    c.send({ { "cmd", "status" } });
    auto st = c.next_of("STATUS");
    ASSERT_TRUE(st);
    ASSERT_EQ((*st)["calibration"]["calibrated"], true) << *st;
    EXPECT_EQ((*st)["calibration"]["health"]["verdict"], "unknown");

    const auto ok = wait_for_verdict(c, "ok", 60);
    ASSERT_TRUE(ok) << d.log();
    ASSERT_TRUE((*ok)["residual_g"].is_number());
    EXPECT_LT(std::abs((*ok)["residual_g"].get<double>()), (*ok)["threshold_g"].get<double>());
    EXPECT_GT((*ok)["still_s"].get<double>(), 4.0);
    EXPECT_EQ((*ok)["orientations"], 1);
    EXPECT_GT((*ok)["since"].get<double>(), 1.6e9);
    c.send({ { "cmd", "read" } });
    auto s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["calibrated"], true);
    EXPECT_EQ((*s)["health"], "ok");

    // A drift needs its axis and offset, and only a drift takes them.
    c.send({ { "cmd", "simulate_fault" }, { "fault", "drift" }, { "offset_g", 0.02 } });
    auto e = c.next_of("ERROR");
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["code"], "bad_request");
    c.send({ { "cmd", "simulate_fault" }, { "fault", "stuck" }, { "axis", "z" } });
    e = c.next_of("ERROR");
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["code"], "bad_request");

    // 20 mg along gravity (the device lies flat, +z up).
    c.send({ { "cmd", "simulate_fault" }, { "fault", "drift" }, { "axis", "z" }, { "offset_g", 0.02 } });
    auto f = c.next_of("FAULT");
    ASSERT_TRUE(f);
    EXPECT_EQ((*f)["fault"], "drift");
    EXPECT_EQ((*f)["axis"], "z");
    const auto drifted = wait_for_verdict(c, "drifted", 60);
    ASSERT_TRUE(drifted) << d.log();
    EXPECT_NEAR((*drifted)["residual_g"].get<double>(), 0.02, 0.005);
    c.send({ { "cmd", "read" } });
    s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["calibrated"], true);
    EXPECT_EQ((*s)["health"], "drifted");

    std::string out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "status" }, &out), 0);
    EXPECT_NE(out.find("health:      drifted"), std::string::npos) << out;
    EXPECT_NE(out.find("run accelctl calibrate"), std::string::npos) << out;

    // Cleared: ok again, and each change was logged once.
    c.send({ { "cmd", "simulate_fault" }, { "fault", "clear" } });
    ASSERT_TRUE(c.next_of("FAULT"));
    ASSERT_TRUE(wait_for_verdict(c, "ok", 60)) << d.log();
    const std::string log = d.log();
    auto count = [&](const std::string& what) {
        size_t n = 0;
        for (size_t p = log.find(what); p != std::string::npos; p = log.find(what, p + 1))
            ++n;
        return n;
    };
    EXPECT_EQ(count("calibration health: drifted"), 1u) << log;
    EXPECT_EQ(count("calibration health: ok"), 2u) << log;
    EXPECT_EQ(d.stop(), 0);
    std::filesystem::remove_all(dir);
}

} // namespace
} // namespace acceld::test
