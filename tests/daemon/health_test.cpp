// SPDX-License-Identifier: MIT
// Calibration health end to end: the real acceld on the simulated sensor with its true calibration in
// force says ok, then drifted once the simulated offset moves by 20 mg along gravity; STATUS, SAMPLE,
// the log and accelctl status all say so.
#include <chrono>
#include <filesystem>
#include <memory>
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

// The real daemon on the level scenario with its true calibration in force, quick health windows, and a
// client of it.
class CalibrationHealthEndToEnd : public ::testing::Test {
protected:
    void SetUp() override
    {
        char tmpl[] = "/tmp/acceld-test-XXXXXX";
        dir_ = ::mkdtemp(tmpl);
        ASSERT_NO_FATAL_FAILURE(write_true_calibration(dir_ + "/state"));
        daemon_ = std::make_unique<TestDaemon>(dir_, std::vector<std::string> { "--simulate" }, kQuickHealth);
        ASSERT_TRUE(daemon_->wait_ready()) << daemon_->log();
        client_ = std::make_unique<TestClient>(daemon_->socket());
        ASSERT_TRUE(client_->connected());
    }
    void TearDown() override
    {
        client_.reset();
        if (daemon_) {
            EXPECT_EQ(daemon_->stop(), 0);
        }
        daemon_.reset();
        std::filesystem::remove_all(dir_);
    }
    std::string dir_;
    std::unique_ptr<TestDaemon> daemon_;
    std::unique_ptr<TestClient> client_;
};

TEST_F(CalibrationHealthEndToEnd, ADriftOfTheSimulatedOffsetIsReportedOnce)
{
    TestDaemon& d = *daemon_;
    TestClient& c = *client_;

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
}

// Saturated samples say nothing about the calibration. Before, a simulated drift of 1 g on z (the part
// flat, reading 2 g at +-2 g: every sample saturated) left the verdict at ok with still_s frozen, for as
// long as it lasted. Now the verdict is unknown within a chunk, STATUS says the sensor is saturated, and
// a verdict comes back from the windows after it.
TEST_F(CalibrationHealthEndToEnd, ASaturatedSensorMakesTheVerdictUnknownUntilItReadsAgain)
{
    TestDaemon& d = *daemon_;
    TestClient& c = *client_;
    ASSERT_TRUE(wait_for_verdict(c, "ok", 60)) << d.log();

    c.send({ { "cmd", "simulate_fault" }, { "fault", "drift" }, { "axis", "z" }, { "offset_g", 1.0 } });
    ASSERT_TRUE(c.next_of("FAULT"));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    c.send({ { "cmd", "read" } });
    auto s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    ASSERT_EQ((*s)["saturated"], true) << *s;
    const auto unknown = wait_for_verdict(c, "unknown", 30);
    ASSERT_TRUE(unknown) << "the verdict stayed as it was while the sensor was saturated\n" << d.log();
    EXPECT_EQ((*unknown)["saturated"], true) << *unknown;
    c.send({ { "cmd", "read" } });
    s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["health"], "unknown");
    std::string out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "status" }, &out), 0);
    EXPECT_NE(out.find("health:      unknown: the sensor is saturated"), std::string::npos) << out;

    c.send({ { "cmd", "simulate_fault" }, { "fault", "clear" } });
    ASSERT_TRUE(c.next_of("FAULT"));
    const auto back = wait_for_verdict(c, "ok", 60);
    ASSERT_TRUE(back) << d.log();
    EXPECT_EQ((*back)["saturated"], false);
    const std::string log = d.log();
    EXPECT_NE(log.find("calibration health: unknown: the sensor is saturated"), std::string::npos) << log;
}

} // namespace
} // namespace acceld::test
