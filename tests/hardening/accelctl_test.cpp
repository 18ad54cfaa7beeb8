// SPDX-License-Identifier: MIT
// accelctl against the real daemon when things go wrong around it: the sensor goes away in the middle of
// a guided calibration or of a noise recording, the daemon stops during a recording, and a session is
// asked for fewer poses than its method fits from. Each waits or refuses, and loses nothing.
#include <chrono>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "tests/hardening/daemon_harness.h"

#ifndef ACCELCTL_PATH
#error "ACCELCTL_PATH must name the accelctl executable"
#endif

namespace acceld::hardening {
namespace {

// Short captures and quick simulated moves: a six-pose session takes about ten seconds.
const char* kQuickSessions = R"(
[calibration]
capture_s = 1.0
still_window_s = 0.4
[simulation]
move_s = 0.3
)";

std::unique_ptr<Daemon> start_daemon(const TempDir& dir, const std::string& toml = "")
{
    std::string error;
    auto d = hardening::start_daemon(dir, toml, error);
    EXPECT_TRUE(error.empty()) << error;
    return d;
}

std::vector<std::string> accelctl(const Daemon& d, std::vector<std::string> args)
{
    std::vector<std::string> argv = { ACCELCTL_PATH, "--socket", d.socket_path() };
    argv.insert(argv.end(), args.begin(), args.end());
    return argv;
}

// Runs accelctl to its end (at most timeout_ms): its exit status, and its output and errors.
int run(const TempDir& dir, const Daemon& d, std::vector<std::string> args, std::string* out = nullptr,
    std::string* err = nullptr, int timeout_ms = 90000)
{
    Program p(dir, accelctl(d, std::move(args)));
    const auto rc = p.wait(timeout_ms);
    if (out)
        *out = p.out();
    if (err)
        *err = p.err();
    return rc.value_or(-1);
}

json fault(const Daemon& d, const std::string& name)
{
    Client admin;
    EXPECT_EQ(admin.connect(d.socket_path()), 0);
    EXPECT_TRUE(admin.read_json(3000));
    auto r = admin.request({ { "cmd", "simulate_fault" }, { "fault", name } });
    EXPECT_TRUE(r && (*r)["class"] == "FAULT") << (r ? r->dump() : "no answer");
    return r ? *r : json();
}

void sleep_ms(int ms)
{
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
}

// pso and pso12 fit nine parameters and need nine poses (CALIBRATION.md; `accelctl fit` refuses fewer).
// Before, a guided session's fit options lowered that minimum to the poses asked for: `--method pso
// --poses 6` after a good calibration exited 0, "applied and saved", with roll 9 degrees off. Now the
// request is refused before anything is captured and the calibration in force stays as it was.
TEST(HardeningAccelctl, APsoSessionOfFewerThanNinePosesIsRefusedAndTheCalibrationKept)
{
    TempDir dir("accelctl-pso");
    auto d = start_daemon(dir, kQuickSessions);
    std::string out, err;
    ASSERT_EQ(run(dir, *d, { "calibrate", "--poses", "6" }, &out, &err), 0) << out << err << d->log();
    const std::string path = d->state_dir() + "/calibration.json";
    const std::string good = read_file(path);
    ASSERT_NE(good.find("\"method\": \"auto\""), std::string::npos) << good;

    for (const auto& [method, poses] : std::vector<std::pair<std::string, std::string>> {
             { "pso", "6" }, { "pso", "8" }, { "pso12", "7" } }) {
        EXPECT_EQ(run(dir, *d, { "calibrate", "--method", method, "--poses", poses }, &out, &err), 64)
            << method << " " << poses << ": " << out << err;
        EXPECT_NE(err.find(method + " fits from 9 poses"), std::string::npos) << err;
        EXPECT_EQ(read_file(path), good) << method << " " << poses;
    }
    // Nine is enough, and auto from six stays allowed (above).
    Client c;
    ASSERT_EQ(c.connect(d->socket_path()), 0);
    ASSERT_TRUE(c.read_json(3000));
    auto refused = c.request({ { "cmd", "calibrate" }, { "method", "pso" }, { "poses", 6 } });
    ASSERT_TRUE(refused);
    EXPECT_EQ((*refused)["class"], "ERROR");
    EXPECT_EQ((*refused)["code"], "bad_request");
    auto started
        = c.request({ { "cmd", "calibrate" }, { "method", "pso" }, { "poses", 9 }, { "dry_run", true } });
    ASSERT_TRUE(started);
    EXPECT_EQ((*started)["class"], "PROGRESS") << started->dump();
    EXPECT_TRUE(c.request({ { "cmd", "calibrate_cancel" } }));
}

// A person (or the sensor) may take longer than any reply margin. Before, accelctl calibrate gave up
// after two minutes without word from the daemon ("acceld did not answer in time", exit 69) and the
// session was cancelled with its poses. Now a silence is asked about with `status`; while the daemon
// answers that its session waits, accelctl waits with it, and says so.
TEST(HardeningAccelctl, CalibrateWaitsWhileTheDaemonSaysItsSessionWaits)
{
    TempDir dir("accelctl-wait");
    auto d = start_daemon(dir, kQuickSessions);
    Program p(dir, accelctl(*d, { "calibrate", "--poses", "6", "--dry-run" }));
    ASSERT_TRUE(p.started());
    sleep_ms(1500);
    fault(*d, "vanish");
    sleep_ms(9000); // longer than accelctl's silence before it asks
    ASSERT_TRUE(p.running()) << p.out() << p.err();
    fault(*d, "clear");
    const auto rc = p.wait(60000);
    ASSERT_TRUE(rc) << p.out() << p.err();
    EXPECT_EQ(*rc, 0) << p.out() << p.err() << d->log();
    EXPECT_NE(p.err().find("acceld answers: its calibration waits"), std::string::npos) << p.err();
    EXPECT_NE(p.out().find("computed (dry run, not applied)"), std::string::npos) << p.out();
    EXPECT_EQ(d->log().find("its client went away"), std::string::npos) << d->log();
}

// An hour-long noise recording is the one most likely to meet an outage. Before, a sensor silent for
// more than 5 s ended `accelctl noise --duration` with "acceld did not answer in time" (exit 69) and
// nothing saved. Now the record keeps what it has, waits for the sensor, and marks the gap.
TEST(HardeningAccelctl, ANoiseRecordingKeepsItsSamplesThroughASensorOutageAndMarksTheGap)
{
    TempDir dir("accelctl-noise-outage");
    auto d = start_daemon(dir);
    const std::string saved = dir.file("noise.csv");
    Program p(dir, accelctl(*d, { "noise", "--duration", "16", "--json", "--save", saved }));
    ASSERT_TRUE(p.started());
    sleep_ms(3000);
    fault(*d, "vanish");
    sleep_ms(7000);
    fault(*d, "clear");
    const auto rc = p.wait(60000);
    ASSERT_TRUE(rc) << p.err();
    ASSERT_EQ(*rc, 0) << p.out() << p.err() << d->log();
    EXPECT_EQ(p.err().find("acceld did not answer"), std::string::npos) << p.err();
    EXPECT_NE(p.err().find("the sensor sent nothing"), std::string::npos) << p.err();
    const json j = json::parse(p.out());
    EXPECT_GE(j["duration_s"].get<double>(), 15.0);
    bool gap_marked = false;
    for (const auto& w : j["warnings"])
        gap_marked
            = gap_marked || w.get<std::string>().find("the sensor sent nothing for") != std::string::npos;
    EXPECT_TRUE(gap_marked) << j["warnings"];
    // The samples on both sides of the outage are kept: about 9 s of 200 Hz.
    std::istringstream csv(read_file(saved));
    size_t lines = 0;
    for (std::string line; std::getline(csv, line);)
        ++lines;
    EXPECT_GT(lines, 6u * 200u) << "saved " << lines << " lines";
    EXPECT_LT(lines, 12u * 200u) << "saved " << lines << " lines";
}

// The same recording when acceld itself stops in the middle: before, everything was thrown away. Now
// what was recorded is analysed and saved, and the exit status (69) says the record is short.
TEST(HardeningAccelctl, ANoiseRecordingWhoseDaemonStopsKeepsWhatItRecorded)
{
    TempDir dir("accelctl-noise-stop");
    auto d = start_daemon(dir);
    const std::string saved = dir.file("noise.csv");
    Program p(dir, accelctl(*d, { "noise", "--duration", "60", "--json", "--save", saved }));
    ASSERT_TRUE(p.started());
    sleep_ms(13000);
    EXPECT_EQ(d->stop(), 0);
    const auto rc = p.wait(30000);
    ASSERT_TRUE(rc) << p.err();
    EXPECT_EQ(*rc, 69) << p.out() << p.err();
    EXPECT_NE(p.err().find("of the 60 s asked for"), std::string::npos) << p.err();
    const json j = json::parse(p.out());
    EXPECT_GT(j["duration_s"].get<double>(), 10.0);
    EXPECT_LT(j["duration_s"].get<double>(), 20.0);
    EXPECT_TRUE(file_exists(saved));
}

} // namespace
} // namespace acceld::hardening
