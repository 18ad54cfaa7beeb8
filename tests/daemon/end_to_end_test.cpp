// SPDX-License-Identifier: MIT
// End-to-end: the real acceld binary on the simulated sensor (or a replayed recording), talked to over
// its real socket, and the real accelctl. Waits are bounded so that a broken daemon fails, not hangs;
// nothing asserts on speed.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>

#include "calib/coefficients_file.h"
#include "test_daemon.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;

double norm3(const json& v)
{
    return std::sqrt(v[0].get<double>() * v[0].get<double>() + v[1].get<double>() * v[1].get<double>()
        + v[2].get<double>() * v[2].get<double>());
}

// A seq jump is allowed only where the driver lost device samples (an overrun under load), and then the
// sample says so with "gap": the daemon itself must pass on every sample it published.
bool follows(const json& sample, uint64_t prev)
{
    const uint64_t seq = sample["seq"].get<uint64_t>();
    return seq == prev + 1 || (seq > prev + 1 && sample.value("gap", false));
}

// A quick calibration: short captures and moves, so a whole session takes about 20 s.
const char* kFastCalibration = R"(
[calibration]
capture_s = 1.2
still_window_s = 0.4
[simulation]
move_s = 0.5
)";

TEST(EndToEnd, ReadWatchAndStatusOnTheSimulatedSensor)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    ASSERT_TRUE(c.connected());
    EXPECT_EQ(c.version()["class"], "VERSION");
    EXPECT_EQ(c.version()["proto_major"], 1);

    // The first sample comes once the sampler streams.
    std::optional<json> s;
    for (int i = 0; i < 50 && !(s && s->value("class", "") == "SAMPLE"); ++i) {
        c.send({ { "cmd", "read" } });
        s = c.next();
        ASSERT_TRUE(s);
        if (s->value("class", "") != "SAMPLE")
            usleep(100000);
    }
    ASSERT_EQ(s->value("class", ""), "SAMPLE") << *s;
    EXPECT_FALSE((*s)["calibrated"].get<bool>());
    EXPECT_NEAR(norm3((*s)["g"]), 1.0, 0.15); // uncalibrated: the paper's errors, a few percent
    EXPECT_NEAR(std::abs((*s)["pitch"].get<double>()), 0, 15);
    EXPECT_GT((*s)["time"].get<double>(), 1.6e9);

    c.send({ { "cmd", "watch" } });
    ASSERT_TRUE(c.next_of("WATCH"));
    uint64_t prev = 0;
    for (int i = 0; i < 40; ++i) {
        auto w = c.next_of("SAMPLE");
        ASSERT_TRUE(w) << "sample " << i;
        const uint64_t seq = (*w)["seq"].get<uint64_t>();
        if (i > 0) {
            EXPECT_TRUE(follows(*w, prev)) << seq << " after " << prev;
        }
        prev = seq;
        EXPECT_FALSE(w->contains("dropped"));
    }
    c.send({ { "cmd", "unwatch" } });
    c.send({ { "cmd", "status" } });
    auto st = c.next_of("STATUS", 5000);
    ASSERT_TRUE(st);
    EXPECT_EQ((*st)["sensor"]["state"], "streaming");
    EXPECT_EQ((*st)["sensor"]["devid"], "0xE5");
    EXPECT_EQ((*st)["rate_hz"], 40);
    EXPECT_GE((*st)["sensor"]["counters"]["samples"].get<uint64_t>(), 40u);
    EXPECT_EQ((*st)["sensor"]["counters"]["i2c_errors"], 0);
    EXPECT_EQ((*st)["clients"]["connected"], 1);
    EXPECT_EQ((*st)["calibration"]["calibrated"], false);
    EXPECT_TRUE((*st)["counters"].contains("dropped_messages"));

    // accelctl against the same daemon.
    std::string out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "--json", "read" }, &out), 0);
    EXPECT_EQ(json::parse(out)["class"], "SAMPLE");
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "watch", "-n", "5", "--json" }, &out), 0);
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 5);
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "watch", "-n", "4", "--rate", "10" }, &out),
        0);
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 4);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "status" }, &out), 0);
    EXPECT_NE(out.find("streaming"), std::string::npos) << out;
    // Who may administer, in words (the test's daemon: admin group acceld-admin, which may not exist).
    EXPECT_NE(out.find("administer:  root"), std::string::npos) << out;
    EXPECT_EQ(d.stop(), 0);
    EXPECT_FALSE(std::filesystem::exists(d.socket())) << "the socket is removed at exit";
}

TEST(EndToEnd, WatchRateDecimates)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    c.send({ { "cmd", "watch" }, { "rate_hz", 10 } });
    ASSERT_TRUE(c.next_of("WATCH"));
    double prev = 0, first = 0;
    for (int i = 0; i < 10; ++i) {
        auto s = c.next_of("SAMPLE");
        ASSERT_TRUE(s);
        const double mono = (*s)["mono"].get<double>();
        if (i == 0)
            first = mono;
        else
            EXPECT_GE(mono - prev, 0.1 - 0.25 / 40) << "never faster than asked";
        prev = mono;
    }
    EXPECT_NEAR((prev - first) / 9, 0.1, 0.03);
}

TEST(EndToEnd, EveryBadRequestGetsAnErrorAndTheDaemonGoesOn)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    struct Case {
        std::string line;
        std::string code;
    };
    const std::vector<Case> cases = {
        { "this is not json", "bad_request" },
        { "{\"cmd\":\"read\"", "bad_request" },
        { "[\"read\"]", "bad_request" },
        { "{\"cmd\":\"fly\"}", "unknown_command" },
        { "{\"cmd\":42}", "bad_request" },
        { "{\"cmd\":\"watch\",\"rate_hz\":\"fast\"}", "bad_request" },
        { "{\"cmd\":\"watch\",\"raw\":\"yes\"}", "bad_request" },
        { "{\"cmd\":\"calibrate\",\"method\":\"magic\"}", "bad_request" },
        { "{\"cmd\":\"calibrate\",\"poses\":2}", "bad_request" },
        { "{\"cmd\":\"calibrate_cancel\"}", "unavailable" },
        { std::string(5000, 'x'), "line_too_long" },
        { "{\"cmd\":\"read\",\"pad\":\"" + std::string(6000, ' ') + "\"}", "line_too_long" },
        { "\xff\xfe{\"cmd\":\"read\"}", "bad_request" },
    };
    for (const auto& k : cases) {
        ASSERT_TRUE(c.send_line(k.line));
        auto e = c.next_of("ERROR");
        ASSERT_TRUE(e) << k.line.substr(0, 60);
        EXPECT_EQ((*e)["code"], k.code) << k.line.substr(0, 60) << ": " << *e;
        EXPECT_FALSE((*e)["message"].get<std::string>().empty());
    }
    // An over-long line sent in pieces is refused once and its remainder ignored.
    const std::string piece(3000, 'y');
    ASSERT_TRUE(::send(c.fd(), piece.data(), piece.size(), MSG_NOSIGNAL) > 0);
    ASSERT_TRUE(::send(c.fd(), piece.data(), piece.size(), MSG_NOSIGNAL) > 0);
    ASSERT_TRUE(c.send_line(piece + "\n{\"cmd\":\"status\"}"));
    auto e = c.next();
    ASSERT_TRUE(e);
    EXPECT_EQ((*e)["code"], "line_too_long");
    auto st = c.next_of("STATUS");
    ASSERT_TRUE(st) << "the request after the over-long line is served";
    EXPECT_GE((*st)["counters"]["bad_requests"].get<int>(), static_cast<int>(cases.size()));
    // The same connection and a new one are still served.
    c.send({ { "cmd", "read" } });
    auto again = c.next();
    ASSERT_TRUE(again);
    EXPECT_TRUE((*again)["class"] == "SAMPLE" || (*again)["code"] == "unavailable");
    TestClient other(d.socket());
    EXPECT_TRUE(other.connected());
    EXPECT_EQ(other.version()["class"], "VERSION");
}

TEST(EndToEnd, SixtyFourWatchersLoseNoSampleAndTheNextIsRefused)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::vector<std::unique_ptr<TestClient>> clients;
    for (int i = 0; i < 64; ++i) {
        clients.push_back(std::make_unique<TestClient>(d.socket()));
        ASSERT_TRUE(clients.back()->connected()) << i;
        ASSERT_EQ(clients.back()->version()["class"], "VERSION") << i;
    }
    TestClient refused(d.socket(), false);
    auto no = refused.next();
    ASSERT_TRUE(no);
    EXPECT_EQ((*no)["code"], "too_many_clients");
    EXPECT_TRUE(refused.closed_by_peer());

    for (auto& c : clients)
        c->send({ { "cmd", "watch" } });
    for (auto& c : clients)
        ASSERT_TRUE(c->next_of("WATCH"));
    // 2 s of samples per watcher; they are read in turn, so each socket buffers the others' share.
    std::vector<uint64_t> last(clients.size(), 0);
    for (int round = 0; round < 80; ++round) {
        for (size_t i = 0; i < clients.size(); ++i) {
            auto s = clients[i]->next_of("SAMPLE");
            ASSERT_TRUE(s) << "client " << i << " round " << round;
            const uint64_t seq = (*s)["seq"].get<uint64_t>();
            if (round > 0) {
                ASSERT_TRUE(follows(*s, last[i]))
                    << "client " << i << " lost samples: " << seq << " after " << last[i];
            }
            ASSERT_FALSE(s->contains("dropped")) << "client " << i;
            last[i] = seq;
        }
    }
    clients.pop_back(); // one slot free: a new client is accepted again
    TestClient late(d.socket());
    EXPECT_EQ(late.version()["class"], "VERSION");
}

TEST(EndToEnd, AClientThatStopsReadingLosesMessagesWhileOthersKeepUp)
{
    TestDaemon d({ "--simulate" }, "[sensor]\nrate_hz = 400\n[socket]\nclient_queue_bytes = 32768\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient slow(d.socket());
    int small = 4096;
    ::setsockopt(slow.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    slow.send({ { "cmd", "watch" } });
    TestClient fast(d.socket());
    fast.send({ { "cmd", "watch" } });
    ASSERT_TRUE(fast.next_of("WATCH"));
    // 4 s at 400 Hz, 400 KB: the slow client's socket buffer and queue fill long before that.
    uint64_t prev = 0;
    for (int i = 0; i < 1600; ++i) {
        auto s = fast.next_of("SAMPLE");
        ASSERT_TRUE(s) << i;
        const uint64_t seq = (*s)["seq"].get<uint64_t>();
        if (i > 0) {
            ASSERT_TRUE(follows(*s, prev)) << "the fast client lost a sample: " << seq << " after " << prev;
        }
        ASSERT_FALSE(s->contains("dropped"));
        prev = seq;
    }
    // Now the slow one reads: whole messages were dropped, and it is told how many.
    uint64_t dropped = 0;
    for (int i = 0; i < 5000 && dropped == 0; ++i) {
        auto s = slow.next(2000);
        ASSERT_TRUE(s);
        ASSERT_TRUE(s->is_object()) << "a partial message";
        dropped += s->value("dropped", 0u);
    }
    EXPECT_GT(dropped, 0u);
    fast.send({ { "cmd", "status" } });
    auto st = fast.next_of("STATUS");
    ASSERT_TRUE(st);
    EXPECT_GT((*st)["counters"]["dropped_messages"].get<uint64_t>(), 0u);
    EXPECT_EQ((*st)["counters"]["missed_by_daemon"], 0);
}

TEST(EndToEnd, BadConfigurationStopsTheDaemonNamingKeyAndLine)
{
    TestDaemon d({ "--simulate" }, "[sensor]\nrate_hz = 40\nrange_g = 3\n");
    EXPECT_EQ(d.wait_exit(10000), 78);
    EXPECT_NE(d.log().find("acceld.toml:3: sensor.range_g: must be 2, 4, 8 or 16"), std::string::npos)
        << d.log();
    TestDaemon e({ "--simulate" }, "[sensor]\nmount_matrix = \"1,0,0; 0,1,0; 0,1,0\"\n");
    EXPECT_EQ(e.wait_exit(10000), 78);
    EXPECT_NE(e.log().find("acceld.toml:2: sensor.mount_matrix: row 3 repeats row 2"), std::string::npos)
        << e.log();
    TestDaemon f({ "--simulate=wobble" });
    EXPECT_EQ(f.wait_exit(10000), 78);
    EXPECT_NE(f.log().find("wobble"), std::string::npos) << f.log();
}

TEST(EndToEnd, AccelctlExitCodes)
{
    std::string out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", "/tmp/acceld-no-such.sock", "read" }, &out), 69);
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", "/tmp/x.sock", "bogus" }, &out), 64);
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", "/tmp/x.sock", "calibrate", "--duration", "5" }, &out),
        64);
}

// Numbers on the command line. CLI11's range check lets NaN through (every comparison with NaN is
// false): `noise --duration nan` recorded for ever, `watch --rate nan` streamed at the full rate,
// `calibrate --free --duration nan` ran the default 60 s, `fit --window nan` fitted with no window,
// `fit --seed -1` ran with seed 18446744073709551615. Each is refused now (64), naming the option and
// its range; a whole-number option given 6.5 says that it takes whole numbers instead of "not in range 6
// to 26".
TEST(EndToEnd, AccelctlRefusesNumericOptionsThatAreNotFiniteNumbersInRange)
{
    const std::string socket = "/tmp/acceld-no-such.sock";
    const std::string input = ACCELD_SOURCE_DIR "/tests/data/acc_log.csv";
    const std::vector<std::vector<std::string>> commands
        = { { "watch", "--rate" }, { "watch", "--count" }, { "calibrate", "--free", "--duration" },
              { "calibrate", "--poses" }, { "noise", "--duration" }, { "noise", "--input", input, "--rate" },
              { "noise", "--input", input, "--lsb-per-g" }, { "fit", "--input", input, "--window" },
              { "fit", "--input", input, "--seed" }, { "read", "--average" } };
    for (const auto& command : commands) {
        for (const char* value : { "nan", "NaN", "inf", "-inf", "1e999" }) {
            std::vector<std::string> argv = { ACCELCTL_BINARY, "--socket", socket };
            argv.insert(argv.end(), command.begin(), command.end());
            argv.push_back(value);
            std::string out, err;
            EXPECT_EQ(run_program(argv, &out, 20000, &err), 64)
                << argv[3] << " " << command.back() << " " << value << ": " << out << err;
            EXPECT_NE(err.find(command.back() + ": must be a"), std::string::npos) << err;
        }
    }
    std::string out, err;
    EXPECT_EQ(run_program(
                  { ACCELCTL_BINARY, "--socket", socket, "calibrate", "--poses", "6.5" }, &out, 20000, &err),
        64);
    EXPECT_NE(err.find("--poses: must be a whole number from 6 to 26 (got 6.5)"), std::string::npos) << err;
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", socket, "watch", "--count", "2.5" }, &out, 20000, &err),
        64);
    EXPECT_NE(err.find("--count: must be a whole number"), std::string::npos) << err;
    // An unsigned option took -1 as 18446744073709551615.
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "fit", "--input", input, "--seed", "-1" }, &out, 20000, &err), 64);
    EXPECT_NE(
        err.find("--seed: must be a whole number from 0 to 18446744073709551615 (got -1)"), std::string::npos)
        << err;
}

// A watch slower than the reply margin: before, accelctl gave up after 5 s ("did not answer in time",
// exit 69) whatever the rate asked for. One sample every 6 s now arrives and ends the command.
TEST(EndToEnd, AccelctlWatchWaitsForASlowRate)
{
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::string out;
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "watch", "-n", "2", "--rate", "0.16" }, &out),
        0)
        << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 2) << out;
}

// Starts the simulated daemon on `dir`, asks for the calibration in force and expects none applied.
void uncalibrated_start(const std::string& dir, json& cal)
{
    TestDaemon d(dir, { "--simulate" }, "");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    c.send({ { "cmd", "calibration" } });
    auto answer = c.next_of("CALIBRATION");
    ASSERT_TRUE(answer);
    EXPECT_EQ((*answer)["calibrated"], false);
    cal = *answer;
}

TEST(EndToEnd, CorruptCalibrationIsSetAsideAndTheDaemonRunsUncalibrated)
{
    char tmpl[] = "/tmp/acceld-test-XXXXXX";
    const std::string dir = ::mkdtemp(tmpl);
    std::filesystem::create_directories(dir + "/state");
    std::ofstream(dir + "/state/calibration.json") << "{\"format\":\"acceld-calibration\",\"version\":1,";
    json cal;
    ASSERT_NO_FATAL_FAILURE(uncalibrated_start(dir, cal));
    EXPECT_NE(cal["report"].get<std::string>().find("corrupt"), std::string::npos) << cal;
    EXPECT_FALSE(std::filesystem::exists(dir + "/state/calibration.json"));
    int aside = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir + "/state"))
        aside += e.path().filename().string().rfind("calibration.json.corrupt-", 0) == 0;
    EXPECT_EQ(aside, 1);
    // A calibration made at another range belongs to another configuration: reported, not applied.
    calib::CoefficientsFile other;
    other.sensor.bus = "simulated";
    other.sensor.range_g = 8;
    other.created = "2026-01-01T00:00:00Z";
    other.method = "auto";
    other.coefficients.K = Eigen::Matrix3d::Identity() / 256.0;
    ASSERT_TRUE(calib::save_coefficients(dir + "/state/calibration.json", other).ok());
    ASSERT_NO_FATAL_FAILURE(uncalibrated_start(dir, cal));
    EXPECT_NE(cal["report"].get<std::string>().find("+-8 g"), std::string::npos) << cal;
    EXPECT_TRUE(std::filesystem::exists(dir + "/state/calibration.json")) << "kept for its own sensor";
    std::filesystem::remove_all(dir);
}

// Collects calibrated samples while the simulated device is moved through poses (a dry-run session on
// the daemon), and returns those taken while it was still.
std::vector<json> still_samples_through_poses(TestDaemon& d)
{
    TestClient watcher(d.socket());
    watcher.send({ { "cmd", "watch" } });
    EXPECT_TRUE(watcher.next_of("WATCH"));
    TestClient driver(d.socket());
    driver.send({ { "cmd", "calibrate" }, { "dry_run", true }, { "poses", 8 } });
    std::vector<json> samples;
    for (;;) {
        auto p = driver.next(60000);
        EXPECT_TRUE(p);
        if (!p)
            break;
        while (auto s = watcher.next(1))
            samples.push_back(*s);
        if (p->value("class", "") == "ERROR")
            ADD_FAILURE() << *p;
        if (p->value("class", "") == "CALIBRATION") {
            // A number of poses asked for: exactly that many, not the adaptive session.
            EXPECT_EQ((*p)["fit"]["poses"], 8) << *p;
        }
        if (p->value("class", "") == "CALIBRATION" || p->value("class", "") == "ERROR")
            break;
    }
    // Still: the raw counts moved less than 3 LSB over the 20 samples around it.
    std::vector<json> still;
    for (size_t i = 10; i + 10 < samples.size(); ++i) {
        bool ok = samples[i].value("class", "") == "SAMPLE";
        for (size_t j = i - 10; ok && j < i + 10; ++j) {
            ok = samples[j].value("class", "") == "SAMPLE";
            for (int k = 0; ok && k < 3; ++k)
                ok = std::abs(samples[j]["raw"][k].get<double>() - samples[i]["raw"][k].get<double>()) < 3.0;
        }
        if (ok)
            still.push_back(samples[i]);
    }
    return still;
}

TEST(EndToEnd, UnattendedCalibrationThroughAccelctlPersistsAndIsLoadedAfterARestart)
{
    TestDaemon d({ "--simulate" }, kFastCalibration);
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::string out;
    const int rc
        = run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "--json", "calibrate" }, &out, 120000);
    ASSERT_EQ(rc, 0) << out << d.log();
    // The last object is the result; before it, PROGRESS objects with words and fractions.
    std::vector<json> objects;
    std::istringstream lines(out);
    for (std::string line; std::getline(lines, line);)
        objects.push_back(json::parse(line));
    ASSERT_GE(objects.size(), 11u);
    const json& result = objects.back();
    EXPECT_EQ(result["class"], "CALIBRATION");
    EXPECT_EQ(result["applied"], true);
    // Adaptive (no --poses): the six faces, then D-optimal poses until every standard error meets its
    // target, at least ten and at most the configured twelve.
    const json& fit = result["fit"];
    const int poses = fit["poses"].get<int>();
    EXPECT_GE(poses, 10);
    EXPECT_LE(poses, 12);
    EXPECT_EQ(fit["faces"], 6) << "the six faces the session asked for";
    EXPECT_LT(fit["mag_std_after_g"].get<double>(), 0.005);
    EXPECT_GT(fit["mag_std_before_g"].get<double>(), fit["mag_std_after_g"].get<double>());
    EXPECT_LE(fit["condition"].get<double>(), 100.0);
    ASSERT_EQ(fit["standard_errors"].size(), 9u) << fit;
    for (const char* name : { "b_x", "b_y", "b_z", "K_00", "K_11", "K_22", "K_01", "K_02", "K_12" }) {
        EXPECT_GT(fit["standard_errors"][name].get<double>(), 0.0) << name;
        EXPECT_EQ(fit["parameter_states"][name], "fitted") << name;
    }
    int captured = 0;
    const json* last_captured = nullptr;
    for (const auto& o : objects) {
        if (o["class"] == "PROGRESS" && o["state"] == "captured") {
            ++captured;
            // Standard errors from the ninth pose on, when the captures determine every parameter.
            EXPECT_EQ(o.contains("standard_errors"), o["pose"].get<int>() >= 9) << o;
            last_captured = &o;
        }
        if (o["class"] == "PROGRESS") {
            EXPECT_GE(o["fraction"].get<double>(), 0.0);
            EXPECT_LE(o["fraction"].get<double>(), 1.0);
        }
    }
    EXPECT_EQ(captured, poses);
    ASSERT_TRUE(last_captured && last_captured->contains("standard_errors"));
    if (poses < 12) { // stopped early: every standard error met its target
        for (const auto& [name, se] : (*last_captured)["standard_errors"].items())
            EXPECT_LE(se.get<double>(), (*last_captured)["error_targets"][name].get<double>()) << name;
    }
    // The fit's own standard errors agree with those the session designed with.
    for (const auto& [name, se] : (*last_captured)["standard_errors"].items())
        EXPECT_NEAR(fit["standard_errors"][name].get<double>() / se.get<double>(), 1.0, 0.3) << name;
    EXPECT_NE(objects.front()["instruction"].get<std::string>().find("face up"), std::string::npos);

    // Its file, on disk, loads strictly and names this sensor.
    auto file = calib::load_coefficients(d.state_dir() + "/calibration.json");
    ASSERT_TRUE(file.ok()) << file.error().message();
    EXPECT_EQ(file->sensor.devid, 0xE5);
    EXPECT_EQ(file->sensor.range_g, 2);
    EXPECT_EQ(file->poses, static_cast<size_t>(poses));

    // A second session while none runs is fine; two at once are not.
    TestClient a(d.socket());
    a.send({ { "cmd", "calibrate" }, { "dry_run", true } });
    ASSERT_TRUE(a.next_of("PROGRESS"));
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", d.socket(), "calibrate" }, &out), 75);
    a.send({ { "cmd", "calibrate_cancel" } });
    auto cancelled = a.next_of("PROGRESS");
    while (cancelled && (*cancelled)["state"] != "cancelled")
        cancelled = a.next_of("PROGRESS");
    ASSERT_TRUE(cancelled);
    EXPECT_EQ(d.stop(), 0);

    // Restart: the calibration is loaded and applied; |g| is within 0.01 g of 1 in every still pose.
    TestDaemon again(d.dir(), { "--simulate" }, kFastCalibration);
    ASSERT_TRUE(again.wait_ready()) << again.log();
    TestClient c(again.socket());
    c.send({ { "cmd", "calibration" } });
    auto cal = c.next_of("CALIBRATION");
    ASSERT_TRUE(cal);
    EXPECT_EQ((*cal)["calibrated"], true) << *cal;
    EXPECT_EQ((*cal)["sensor"]["devid"], "0xE5");
    const auto still = still_samples_through_poses(again);
    ASSERT_GT(still.size(), 100u);
    double worst = 0;
    for (const auto& s : still) {
        EXPECT_TRUE(s["calibrated"].get<bool>());
        worst = std::max(worst, std::abs(norm3(s["g"]) - 1.0));
    }
    EXPECT_LT(worst, 0.01);

    // accelctl calibration show / export / reset.
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", again.socket(), "calibration" }, &out), 0);
    EXPECT_NE(out.find("method auto"), std::string::npos) << out;
    const std::string exported = again.dir() + "/exported.json";
    EXPECT_EQ(
        run_program({ ACCELCTL_BINARY, "--socket", again.socket(), "calibration", "export", exported }, &out),
        0);
    auto back = calib::load_coefficients(exported);
    ASSERT_TRUE(back.ok()) << back.error().message();
    EXPECT_TRUE(back->coefficients.K.isApprox(file->coefficients.K, 1e-12));
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "--socket", again.socket(), "calibration", "reset" }, &out), 0);
    EXPECT_FALSE(std::filesystem::exists(again.state_dir() + "/calibration.json"));
    c.send({ { "cmd", "read" } });
    auto s = c.next_of("SAMPLE");
    ASSERT_TRUE(s);
    EXPECT_EQ((*s)["calibrated"], false);
}

// The golden replay: a recording through --replay, the SAMPLE stream against a checked-in file.
TEST(EndToEnd, ReplayMatchesTheGoldenStream)
{
    const std::string input = std::string(DAEMON_TEST_DATA) + "/ck_explorer_counts.csv";
    const std::string golden_path = std::string(DAEMON_TEST_DATA) + "/replay_golden.ndjson";
    TestDaemon d(
        { "--replay", input }, "[sensor]\nrate_hz = 50\nmount_matrix = \"0, 1, 0; -1, 0, 0; 0, 0, 1\"\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    std::vector<std::array<double, 3>> recorded;
    {
        std::ifstream in(input);
        std::string line;
        std::getline(in, line);
        while (std::getline(in, line)) {
            double t, x, y, z;
            ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &t, &x, &y, &z), 4);
            recorded.push_back({ x, y, z });
        }
    }
    TestClient c(d.socket());
    c.send({ { "cmd", "watch" } }); // the first watch starts the playback
    ASSERT_TRUE(c.next_of("WATCH"));
    // Before and at the start the device holds the first recorded value; the comparison starts at the
    // first sample that differs from it, i.e. at recorded[1] (the device's tick phase aside).
    std::vector<json> stream;
    bool started = false;
    while (stream.size() < recorded.size() - 1) {
        auto s = c.next_of("SAMPLE", 5000);
        ASSERT_TRUE(s) << stream.size();
        const auto& raw = (*s)["raw"];
        if (!started && raw[0] == recorded[0][0] && raw[1] == recorded[0][1] && raw[2] == recorded[0][2])
            continue;
        started = true;
        s->erase("time");
        s->erase("mono");
        stream.push_back(*s);
    }
    // The raw counts are the recording's, in order, none lost or repeated.
    for (size_t i = 0; i < stream.size(); ++i) {
        for (int k = 0; k < 3; ++k)
            ASSERT_EQ(stream[i]["raw"][k].get<double>(), recorded[i + 1][static_cast<size_t>(k)])
                << "sample " << i;
        if (i > 0) {
            ASSERT_EQ(stream[i]["seq"].get<uint64_t>(), stream[i - 1]["seq"].get<uint64_t>() + 1);
        }
    }
    const uint64_t seq0 = stream.front()["seq"].get<uint64_t>();
    std::string text;
    for (auto& s : stream) {
        s["seq"] = s["seq"].get<uint64_t>() - seq0;
        text += s.dump() + "\n";
    }
    if (std::getenv("ACCELD_REGENERATE_GOLDEN")) {
        std::ofstream(golden_path) << text;
        GTEST_SKIP() << "golden file regenerated";
    }
    std::ifstream in(golden_path);
    std::stringstream golden;
    golden << in.rdbuf();
    ASSERT_FALSE(golden.str().empty()) << golden_path;
    std::istringstream want(golden.str()), got(text);
    std::string a, b;
    size_t n = 0;
    while (std::getline(want, a)) {
        ASSERT_TRUE(std::getline(got, b)) << "stream shorter than the golden file at line " << n;
        ASSERT_EQ(json::parse(b), json::parse(a)) << "line " << n;
        ++n;
    }
    EXPECT_EQ(n, recorded.size() - 1);
}

} // namespace
} // namespace acceld::test

namespace acceld::test {
namespace {

// accelctl fit names files on the command line: a FIFO for any of them is refused, not waited on.
TEST(EndToEnd, FitRefusesFifosInsteadOfHanging)
{
    char tmpl[] = "/tmp/acceld-fit-fifo-XXXXXX";
    const std::string dir = ::mkdtemp(tmpl);
    const std::string fifo = dir + "/fifo";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    const std::string input = ACCELD_SOURCE_DIR "/tests/data/xsens_acc.mat";
    std::string out;
    // Before the fix each of these blocked in open(2) until the 20 s bound killed it.
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "fit", "--input", fifo }, &out, 20000), 65) << out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "fit", "--input", input, "--method", "pso", "--report", fifo },
                  &out, 60000),
        73)
        << out;
    EXPECT_EQ(run_program({ ACCELCTL_BINARY, "fit", "--input", input, "--method", "pso", "--output", fifo },
                  &out, 60000),
        73)
        << out;
    struct stat st { };
    ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
    EXPECT_TRUE(S_ISFIFO(st.st_mode));
    std::filesystem::remove_all(dir);
}

} // namespace
} // namespace acceld::test
