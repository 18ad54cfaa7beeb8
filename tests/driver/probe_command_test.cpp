// SPDX-License-Identifier: MIT
// End to end: runs the real `accelctl probe` binary and checks what it reports.
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <sys/wait.h>

namespace {

struct ProbeRun {
    int exit_code = -1;
    std::string out;
};

// Runs accelctl with `arguments`, capturing stdout (and stderr when `with_stderr`).
ProbeRun run_accelctl(const std::string& arguments, bool with_stderr = false)
{
    const std::string command = std::string(ACCELCTL_PATH) + " " + arguments + (with_stderr ? " 2>&1" : "");
    ProbeRun run;
    FILE* pipe = ::popen(command.c_str(), "r");
    if (!pipe)
        return run;
    char buffer[4096];
    size_t n = 0;
    while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0)
        run.out.append(buffer, n);
    const int status = ::pclose(pipe);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return run;
}

TEST(ProbeCommandTest, SimulatedSensorAtRestReadsOneGWithAboutOneLsbOfNoise)
{
    const ProbeRun run = run_accelctl("probe --simulate --seconds 1 --json");
    ASSERT_EQ(run.exit_code, 0) << run.out;
    const auto j = nlohmann::json::parse(run.out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << run.out;
    EXPECT_EQ(j["class"], "PROBE");
    EXPECT_EQ(j["devid"], "0xE5");
    EXPECT_EQ(j["config"]["output_hz"], 40);
    EXPECT_EQ(j["config"]["native_hz"], 200.0);
    EXPECT_EQ(j["config"]["averaging"], 5.0);
    EXPECT_EQ(j["self_test"], nullptr);
    const auto& summary = j["summary"];
    EXPECT_GE(summary["n"].get<int>(), 30);
    EXPECT_NEAR(summary["mean_norm_g"].get<double>(), 1.0, 0.02);
    for (int axis = 0; axis < 3; ++axis) {
        const double noise = summary["std_lsb"][axis].get<double>();
        EXPECT_GT(noise, 0.1) << axis; // there is noise...
        EXPECT_LT(noise, 2.0) << axis; // ...of about one LSB
    }
    EXPECT_EQ(j["samples"].size(), summary["n"].get<size_t>());
    EXPECT_EQ(j["counters"]["overruns"], 0);
}

TEST(ProbeCommandTest, SelfTestVerdictWithDeltasAndLimits)
{
    const ProbeRun run = run_accelctl("probe --simulate --self-test --seconds 0 --json");
    ASSERT_EQ(run.exit_code, 0) << run.out;
    const auto j = nlohmann::json::parse(run.out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << run.out;
    EXPECT_EQ(j["self_test"]["pass"], true);
    EXPECT_NEAR(j["self_test"]["axes"]["z"]["delta_lsb"].get<double>(), 400, 10);
    EXPECT_NEAR(j["self_test"]["axes"]["x"]["min_lsb"].get<double>(), 88.5, 1e-6);
}

TEST(ProbeCommandTest, HumanOutputShowsDevidConfigurationAndSummary)
{
    const ProbeRun run = run_accelctl("probe --simulate --seconds 0.5");
    ASSERT_EQ(run.exit_code, 0) << run.out;
    EXPECT_NE(run.out.find("DEVID 0xE5"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("200 Hz native"), std::string::npos) << run.out;
    EXPECT_NE(run.out.find("summary: "), std::string::npos) << run.out;
}

TEST(ProbeCommandTest, MissingBusIsUnavailableWithOneLine)
{
    const ProbeRun run = run_accelctl("probe --bus /dev/i2c-does-not-exist", true);
    EXPECT_EQ(run.exit_code, 69);
    EXPECT_EQ(run.out, "accelctl probe: open /dev/i2c-does-not-exist: No such file or directory\n");
}

TEST(ProbeCommandTest, AbsentDeviceIsUnavailable)
{
    const ProbeRun run
        = run_accelctl("probe --simulate --address 0x1d", true); // the simulated one is at 0x53
    EXPECT_EQ(run.exit_code, 69);
    EXPECT_EQ(run.out, "accelctl probe: read 1 byte at 0x00 from 0x1d on simulated: Remote I/O error\n");
}

TEST(ProbeCommandTest, BadArgumentsAreUsageErrors)
{
    EXPECT_EQ(run_accelctl("probe --simulate --rate 0", true).exit_code, 64);
    EXPECT_EQ(run_accelctl("probe --simulate --address zz", true).exit_code, 64);
    EXPECT_EQ(run_accelctl("probe --simulate --address 0x80", true).exit_code, 64);
}

// The supply voltage scales the self-test limits: NaN made every limit NaN and every axis fail, and a
// voltage the part cannot run at (50 V) was clamped to 3.6 V in silence. Both are refused now.
TEST(ProbeCommandTest, ASupplyVoltageOrDurationThatIsNotAFiniteNumberInRangeIsAUsageError)
{
    for (const char* v : { "nan", "inf", "50", "0", "1.9" }) {
        const ProbeRun run = run_accelctl(
            std::string("probe --simulate --self-test --seconds 0 --supply-voltage ") + v, true);
        EXPECT_EQ(run.exit_code, 64) << v << ": " << run.out;
        EXPECT_NE(run.out.find("--supply-voltage: must be a number from 2 to 3.6"), std::string::npos)
            << run.out;
    }
    const ProbeRun nan_seconds = run_accelctl("probe --simulate --seconds nan", true);
    EXPECT_EQ(nan_seconds.exit_code, 64);
    EXPECT_NE(nan_seconds.out.find("--seconds: must be a number from 0 to 3600"), std::string::npos)
        << nan_seconds.out;
    EXPECT_EQ(
        run_accelctl("probe --simulate --self-test --seconds 0 --supply-voltage 2.5", true).exit_code, 0);
}

} // namespace
