// SPDX-License-Identifier: MIT
// Persistence under crashes and hostile files: a process saving a calibration is killed with SIGKILL
// at random moments (seeded) and the file must always be the old version or the new one, intact; the
// real daemon started on a hostile calibration file reports it clearly, keeps it aside and runs
// uncalibrated.
#include <csignal>
#include <cstdio>
#include <random>
#include <string>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include "calib/coefficients_file.h"
#include "tests/hardening/daemon_harness.h"

#ifndef SAVE_LOOP_PATH
#error "SAVE_LOOP_PATH must name the calibration_save_loop executable"
#endif

namespace acceld::hardening {
namespace {

// Starts the save loop on `path`, waits for its first completed save, and returns its pid and the
// read end of its stdout.
pid_t start_save_loop(const std::string& path)
{
    int out[2];
    if (::pipe2(out, O_CLOEXEC) != 0)
        return -1;
    const pid_t pid = ::fork();
    if (pid == 0) {
        ::dup2(out[1], STDOUT_FILENO);
        ::execl(SAVE_LOOP_PATH, SAVE_LOOP_PATH, path.c_str(), static_cast<char*>(nullptr));
        ::_exit(127);
    }
    ::close(out[1]);
    pollfd p { out[0], POLLIN, 0 };
    char buf[16] = {};
    const bool ready = ::poll(&p, 1, 10000) == 1 && ::read(out[0], buf, sizeof buf) > 0;
    ::close(out[0]);
    if (!ready) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
        return -1;
    }
    return pid;
}

TEST(HardeningPersistence, KillNineDuringSavesAlwaysLeavesAnIntactOldOrNewFile)
{
    TempDir dir("persist");
    const std::string path = dir.file("calibration.json");
    std::mt19937 rng(20261214); // seeded: the same kill moments every run
    // Kill moments spread over a few save cycles (each write + fsync + rename + directory fsync).
    std::uniform_int_distribution<int> delay_us(0, 20000);
    constexpr int kTrials = 200;
    int saw_v0 = 0, saw_v1 = 0;
    for (int trial = 0; trial < kTrials; ++trial) {
        const pid_t pid = start_save_loop(path);
        ASSERT_GT(pid, 0) << "the save loop did not start";
        ::usleep(static_cast<useconds_t>(delay_us(rng)));
        ::kill(pid, SIGKILL);
        int status = 0;
        ASSERT_EQ(::waitpid(pid, &status, 0), pid);
        ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "trial " << trial;

        auto loaded = calib::load_coefficients(path);
        ASSERT_TRUE(loaded.ok()) << "trial " << trial << ": " << loaded.error().message();
        const auto& f = loaded.value();
        if (f.method == "six-position") {
            EXPECT_DOUBLE_EQ(f.coefficients.b.x(), 1.0);
            EXPECT_EQ(f.samples, 1000u);
            ++saw_v0;
        } else {
            ASSERT_EQ(f.method, "pso") << "trial " << trial;
            EXPECT_DOUBLE_EQ(f.coefficients.b.x(), 2.0);
            EXPECT_EQ(f.samples, 1001u);
            ++saw_v1;
        }
        EXPECT_DOUBLE_EQ(f.coefficients.K(0, 0), 1.0 / 256.0);
    }
    // Both versions were seen, so kills landed at different points of the cycle.
    EXPECT_GT(saw_v0, 0);
    EXPECT_GT(saw_v1, 0);
    // Interrupted saves may leave their temporary files; they never replace the real one.
    int leftovers = 0;
    for (const auto& name : list_dir(dir.path()))
        leftovers += name != "calibration.json" ? 1 : 0;
    std::printf("trials %d: old/new %d/%d, temporary files left by interrupted saves: %d\n", kTrials, saw_v0,
        saw_v1, leftovers);
    // What the daemon does with them when it loads the calibration at start.
    EXPECT_EQ(calib::remove_interrupted_saves(path), leftovers);
    EXPECT_EQ(list_dir(dir.path()), std::vector<std::string> { "calibration.json" });
    EXPECT_TRUE(calib::load_coefficients(path).ok());
}

// A valid file to start from, so that each hostile variant differs in one thing.
std::string valid_file_text()
{
    calib::CoefficientsFile f;
    f.sensor.bus = "simulated";
    f.created = "2026-12-14T00:00:00Z";
    f.method = "auto";
    f.residual_g = 0.004;
    f.samples = 1000;
    f.poses = 12;
    f.coefficients.K = calib::Mat3::Identity() / 256.0;
    return calib::to_json_text(f);
}

std::string replace_first(std::string text, const std::string& what, const std::string& with)
{
    const size_t at = text.find(what);
    if (at != std::string::npos)
        text.replace(at, what.size(), with);
    return text;
}

struct HostileFile {
    const char* name;
    std::string text;
    const char* expected; // part of the error the daemon reports
};

std::vector<HostileFile> hostile_files()
{
    const std::string valid = valid_file_text();
    nlohmann::json j = nlohmann::json::parse(valid);
    std::vector<HostileFile> v;
    v.push_back({ "huge", std::string(3u << 20, ' ') + valid, "large" });
    v.push_back({ "truncated", valid.substr(0, valid.size() / 2), "" });
    v.push_back({ "empty", "", "" });
    {
        auto k = j;
        k["matrix"][1][1] = "NaN";
        v.push_back({ "nan_as_string", k.dump(2), "matrix" });
    }
    v.push_back({ "nan_token", replace_first(valid, "0.00390625", "NaN"), "" });
    v.push_back({ "overflowing_number", replace_first(valid, "0.00390625", "1e999"), "" });
    {
        auto k = j;
        k["matrix"] = { { 1, 0, 0 }, { 0, 0, 0 }, { 0, 0, 1 } };
        v.push_back({ "singular_matrix", k.dump(2), "matrix" });
    }
    {
        auto k = j;
        k["matrix"] = "identity";
        v.push_back({ "matrix_wrong_type", k.dump(2), "matrix" });
    }
    {
        auto k = j;
        k["bias"] = { 1, 2 };
        v.push_back({ "bias_too_short", k.dump(2), "bias" });
    }
    v.push_back({ "array_not_object", "[1, 2, 3]\n", "" });
    v.push_back({ "binary",
        std::string("\x7f"
                    "ELF\x02\x01\x01\0\0\0\xff\xfe",
            12),
        "" });
    return v;
}

TEST(HardeningPersistence, HostileCalibrationFilesAtStartAreReportedKeptAsideAndTheDaemonRunsUncalibrated)
{
    for (const auto& hostile : hostile_files()) {
        SCOPED_TRACE(hostile.name);
        TempDir dir("hostile");
        Daemon daemon(dir);
        ::mkdir(daemon.state_dir().c_str(), 0755);
        write_file(daemon.state_dir() + "/calibration.json", hostile.text);
        write_file(
            daemon.state_dir() + "/.calibration.json.acceld-save-Q7xk2P", "{\"method\":"); // a killed save's
        std::string error;
        ASSERT_TRUE(daemon.start(error)) << error;

        Client c;
        ASSERT_EQ(c.connect(daemon.socket_path()), 0);
        ASSERT_TRUE(c.read_json(2000)); // VERSION
        auto cal = c.request({ { "cmd", "calibration" } });
        ASSERT_TRUE(cal);
        EXPECT_EQ((*cal)["class"], "CALIBRATION");
        EXPECT_EQ((*cal)["calibrated"], false);
        const std::string report = cal->value("report", "");
        EXPECT_NE(report.find("corrupt"), std::string::npos) << report;
        EXPECT_NE(report.find(hostile.expected), std::string::npos) << report;
        EXPECT_NE(report.find("uncalibrated"), std::string::npos) << report;
        // The daemon still serves readings.
        std::optional<nlohmann::json> sample;
        for (int i = 0; i < 50 && !(sample && (*sample)["class"] == "SAMPLE"); ++i) {
            sample = c.request({ { "cmd", "read" } }, 3000, false);
            if (sample && (*sample)["class"] != "SAMPLE")
                ::usleep(50000);
        }
        ASSERT_TRUE(sample);
        EXPECT_EQ((*sample)["class"], "SAMPLE") << sample->dump();
        EXPECT_EQ((*sample)["calibrated"], false);
        // The hostile file is kept aside, byte for byte, and no longer in the way.
        EXPECT_FALSE(file_exists(daemon.state_dir() + "/calibration.json"));
        int kept = 0;
        for (const auto& name : list_dir(daemon.state_dir())) {
            if (name.rfind("calibration.json.corrupt-", 0) == 0) {
                ++kept;
                EXPECT_EQ(read_file(daemon.state_dir() + "/" + name), hostile.text);
            }
        }
        EXPECT_EQ(kept, 1);
        EXPECT_EQ(list_dir(daemon.state_dir()).size(), 1u) << "the killed save's temporary file is gone";
        std::printf("%-20s -> %s\n", hostile.name, report.c_str());
        EXPECT_EQ(daemon.stop(), 0);
    }
}

} // namespace
} // namespace acceld::hardening
