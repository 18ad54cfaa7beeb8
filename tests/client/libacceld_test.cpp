// SPDX-License-Identifier: MIT
// libacceld against the real daemon: acceld --simulate on a scratch socket (the hardening tests'
// harness), used only through the library's public API, as a program would.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include "acceld/acceld.h"
#include "libacceld_fixture.h"

namespace {

using namespace acceld::client_test;

TEST(LibAcceld, OpenReadsTheGreetingAndReadGivesTheLatestSample)
{
    Simulated sim("lib-read");
    ASSERT_TRUE(sim.ok) << sim.error;
    int error = 1;
    Handle c = open_client(sim.daemon.socket_path(), &error);
    ASSERT_TRUE(c) << acceld_strerror(error);
    EXPECT_EQ(error, 0);
    EXPECT_STRNE(acceld_release(c.get()), "");
    int major = 0, minor = -1;
    acceld_protocol_version(c.get(), &major, &minor);
    EXPECT_EQ(major, 1);
    EXPECT_GE(minor, 0);
    EXPECT_GE(acceld_fd(c.get()), 0);

    acceld_sample s {};
    ASSERT_EQ(read_when_ready(c.get(), &s), 0);
    EXPECT_EQ(s.averaged, 5u);
    EXPECT_NEAR(std::hypot(s.g[0], s.g[1], s.g[2]), 1.0, 0.15); // uncalibrated: the paper's errors
    EXPECT_FALSE(s.calibrated);
    EXPECT_EQ(s.health, ACCELD_HEALTH_NONE);
    EXPECT_EQ(s.fields & (ACCELD_FIELD_RAW | ACCELD_FIELD_MS2 | ACCELD_FIELD_AVERAGED),
        ACCELD_FIELD_RAW | ACCELD_FIELD_MS2 | ACCELD_FIELD_AVERAGED);
    EXPECT_EQ(s.averaged, 5u); // 40 Hz out of 200 Hz
    EXPECT_NEAR(s.ms2[2], s.g[2] * 9.80665, 1e-3);
    EXPECT_NEAR(s.mono, monotonic_s(), 1.0); // the daemon's CLOCK_MONOTONIC is this machine's
    EXPECT_NEAR(s.time, static_cast<double>(::time(nullptr)), 2.0);
    // Flat, face up: pitch and roll near 0 (the simulated level scenario).
    EXPECT_LT(std::abs(s.pitch), 10.0);
    EXPECT_LT(std::abs(s.roll), 10.0);
    for (double r : s.reserved)
        EXPECT_EQ(r, 0.0);
}

TEST(LibAcceld, OpenFailsWithTheReason)
{
    TempDir dir("lib-open");
    int error = 0;
    EXPECT_FALSE(open_client(dir.file("none.sock"), &error));
    EXPECT_EQ(error, -ENOENT);
    EXPECT_STREQ(acceld_strerror(error), "No such file or directory");
    EXPECT_FALSE(open_client(std::string(200, 'x'), &error));
    EXPECT_EQ(error, -ENAMETOOLONG);
    EXPECT_STRNE(acceld_strerror(ACCELD_E_BUSY), acceld_strerror(ACCELD_E_PERMISSION));
    EXPECT_STREQ(acceld_strerror(-99999), "unknown error");
    acceld_close(nullptr);
    EXPECT_EQ(acceld_fd(nullptr), -1);
}

TEST(LibAcceld, OpenUsesAcceldSocketWhenNoPathIsGiven)
{
    Simulated sim("lib-env");
    ASSERT_TRUE(sim.ok) << sim.error;
    ::setenv("ACCELD_SOCKET", sim.daemon.socket_path().c_str(), 1);
    int error = 1;
    Handle c(acceld_open(nullptr, &error));
    ::unsetenv("ACCELD_SOCKET");
    EXPECT_TRUE(c) << acceld_strerror(error);
}

TEST(LibAcceld, ARefusedConnectionIsTooManyClients)
{
    Simulated sim("lib-full", "[socket]\nmax_clients = 1\nadmin_reserve = 0\n");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle first = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(first);
    int error = 0;
    EXPECT_FALSE(open_client(sim.daemon.socket_path(), &error));
    EXPECT_EQ(error, ACCELD_E_TOO_MANY_CLIENTS) << acceld_strerror(error);
}

// One daemon at 400 Hz; a watch at each rate: the samples' own timestamps are 1/rate apart.
TEST(LibAcceld, WatchAtSeveralRates)
{
    Simulated sim("lib-rates", "[sensor]\nrate_hz = 400\n");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    for (double rate : { 0.0, 100.0, 20.0 }) {
        SCOPED_TRACE("rate " + std::to_string(rate));
        ASSERT_EQ(acceld_watch(c.get(), rate, 0), 0) << acceld_error_message(c.get());
        const size_t n = rate == 0 ? 200 : rate == 100 ? 60 : 15;
        std::vector<acceld_sample> s = collect(c.get(), n);
        ASSERT_EQ(s.size(), n);
        std::vector<double> dt;
        for (size_t i = 6; i < s.size(); ++i) { // past those of the previous watch still on the way
            EXPECT_GT(s[i].seq, s[i - 1].seq);
            dt.push_back(s[i].mono - s[i - 1].mono);
        }
        std::sort(dt.begin(), dt.end());
        const double period = rate == 0 ? 1.0 / 400 : 1.0 / rate;
        EXPECT_NEAR(dt[dt.size() / 2], period, period * 0.3);
        if (rate == 0) { // every sample, but those the device lost (flagged)
            for (size_t i = 6; i < s.size(); ++i) {
                EXPECT_TRUE(s[i].seq == s[i - 1].seq + 1 || (s[i].flags & ACCELD_SAMPLE_GAP))
                    << "every sample at rate 0";
            }
        }
    }
    EXPECT_EQ(acceld_unwatch(c.get()), 0);
    acceld_sample s {};
    EXPECT_EQ(acceld_next(c.get(), &s, 0), -EINVAL) << "no watch, no stream";
}

TEST(LibAcceld, NextTimesOutAndTheStreamGoesOn)
{
    Simulated sim("lib-timeout");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 1.0, 0), 0); // one a second
    acceld_sample s {};
    ASSERT_EQ(acceld_next(c.get(), &s, 3000), 0);
    const uint64_t first = s.seq;
    const double t0 = monotonic_s();
    EXPECT_EQ(acceld_next(c.get(), &s, 150), -ETIMEDOUT);
    EXPECT_GE(monotonic_s() - t0, 0.14);
    EXPECT_EQ(acceld_next(c.get(), &s, 0), -EAGAIN);
    ASSERT_EQ(acceld_next(c.get(), &s, 3000), 0);
    EXPECT_GT(s.seq, first);
}

TEST(LibAcceld, DaemonRestartUnderAWatchIsReportedAndReconnectResumesIt)
{
    TempDir dir("lib-restart");
    DaemonOptions o;
    o.log_level = "warning";
    auto first = std::make_unique<Daemon>(dir, o);
    std::string error;
    ASSERT_TRUE(first->start(error)) << error;
    Handle c = open_client(first->socket_path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 0, 0), 0);
    ASSERT_EQ(collect(c.get(), 5).size(), 5u);
    first->stop();
    first.reset();
    const double stopped = monotonic_s();

    // What was sent before the end is still delivered; then the loss of the daemon, every time.
    acceld_sample s {};
    int r = 0;
    for (int i = 0; i < 1000 && (r = acceld_next(c.get(), &s, 3000)) == 0; ++i) { }
    EXPECT_EQ(r, -ECONNRESET) << acceld_strerror(r);
    EXPECT_EQ(acceld_next(c.get(), &s, 0), -ECONNRESET);
    r = acceld_reconnect(c.get(), 200);
    EXPECT_TRUE(r == -ENOENT || r == -ECONNREFUSED) << "no daemon yet: " << acceld_strerror(r);

    Daemon second(dir, o);
    ASSERT_TRUE(second.start(error)) << error;
    ASSERT_EQ(acceld_reconnect(c.get(), 10000), 0);
    EXPECT_GE(acceld_fd(c.get()), 0);
    std::vector<acceld_sample> after = collect(c.get(), 5);
    ASSERT_EQ(after.size(), 5u);
    EXPECT_GT(after[0].mono, stopped) << "the new daemon's samples, nothing of the old connection";
    for (size_t i = 1; i < after.size(); ++i)
        EXPECT_GT(after[i].seq, after[i - 1].seq);
}

TEST(LibAcceld, DaemonErrorsAreReturnedAsErrorsAndTheHandleGoesOn)
{
    Simulated sim("lib-errors");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    acceld_sample s {};
    ASSERT_EQ(read_when_ready(c.get(), &s), 0);

    EXPECT_EQ(acceld_watch(c.get(), 5000, 0), ACCELD_E_BAD_REQUEST);
    EXPECT_NE(std::string(acceld_error_message(c.get())).find("rate_hz"), std::string::npos)
        << acceld_error_message(c.get());
    EXPECT_EQ(acceld_next(c.get(), &s, 0), -EINVAL) << "a refused watch starts no stream";
    EXPECT_EQ(acceld_watch(c.get(), NAN, 0), -EINVAL);
    EXPECT_EQ(acceld_watch(c.get(), 10, 0x80), -EINVAL);

    const char* reply = nullptr;
    EXPECT_EQ(acceld_request(c.get(), "{\"cmd\":\"levitate\"}", &reply, 2000), ACCELD_E_UNKNOWN_COMMAND);
    EXPECT_EQ(acceld_request(c.get(), "{\"cmd\":\"calibrate_cancel\"}", &reply, 2000), ACCELD_E_UNAVAILABLE);
    EXPECT_EQ(acceld_request(c.get(), "two\nlines", &reply, 2000), -EINVAL);
    acceld_calibrate_options o {};
    o.size = sizeof o;
    o.method = "magic";
    EXPECT_EQ(acceld_calibrate(c.get(), &o, nullptr, nullptr, nullptr), ACCELD_E_BAD_REQUEST);
    EXPECT_NE(std::string(acceld_error_message(c.get())).find("magic"), std::string::npos);

    // A request with a field the daemon does not know, and the answer of one it does.
    EXPECT_EQ(acceld_request(c.get(), "{\"cmd\":\"read\",\"rate\":1}", &reply, 2000), ACCELD_E_BAD_REQUEST);
    const int n = acceld_request(c.get(), "{\"cmd\":\"calibration\"}", &reply, 2000);
    ASSERT_GT(n, 0);
    EXPECT_EQ(json::parse(reply).value("class", ""), "CALIBRATION");
    EXPECT_EQ(static_cast<size_t>(n), std::strlen(reply));
    EXPECT_EQ(acceld_read(c.get(), &s, 2000), 0) << "the connection is still in step";
}

// A watcher that does not read for a while loses whole samples, and each sample after a loss says
// how many went: the seq numbers jump by exactly that.
TEST(LibAcceld, ASlowConsumerLosesWholeSamplesAndIsToldHowMany)
{
    Simulated sim("lib-slow", "[sensor]\nrate_hz = 1000\n[socket]\nclient_queue_bytes = 16384\n");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 0, 0), 0);
    ::sleep(3); // ~3000 samples, ~800 KB: far more than the socket and the daemon's queue hold
    // What the socket held, then past the first loss, to the live stream.
    uint64_t dropped = 0, prev = 0, unexplained = 0;
    for (int i = 0, after_loss = 0; i < 5000 && after_loss < 200; ++i) {
        acceld_sample s {};
        const int r = acceld_next(c.get(), &s, 3000);
        ASSERT_EQ(r, 0) << acceld_strerror(r);
        if (i > 0) {
            // Never more told than lost; the rest is what the device or the daemon's loop lost (the
            // gap flag may be on a sample this client was not sent).
            ASSERT_GE(s.seq, prev + 1 + s.dropped) << "at sample " << i;
            unexplained += s.seq - prev - 1 - s.dropped;
        }
        dropped += s.dropped;
        after_loss += dropped > 0;
        prev = s.seq;
    }
    EXPECT_GT(dropped, 0u);
    const char* status = nullptr;
    ASSERT_GT(acceld_status(c.get(), &status, 3000), 0);
    const json st = json::parse(status);
    EXPECT_LE(unexplained,
        st["sensor"]["counters"]["lost_device_samples"].get<uint64_t>()
            + st["sensor"]["counters"]["dropped_partial_blocks"].get<uint64_t>()
            + st["counters"]["missed_by_daemon"].get<uint64_t>());
}

TEST(LibAcceld, StatusAndReadWhileWatchingKeepTheStreamWhole)
{
    Simulated sim("lib-status", "[sensor]\nrate_hz = 200\n");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 0, 0), 0);
    std::vector<acceld_sample> s = collect(c.get(), 20);
    ASSERT_EQ(s.size(), 20u);
    for (int round = 0; round < 5; ++round) {
        const char* status = nullptr;
        const int n = acceld_status(c.get(), &status, 3000);
        ASSERT_GT(n, 0) << acceld_strerror(n);
        const json st = json::parse(status);
        EXPECT_EQ(st.value("class", ""), "STATUS");
        EXPECT_EQ(st["clients"]["watching"], 1);
        acceld_sample latest {};
        ASSERT_EQ(acceld_read(c.get(), &latest, 3000), 0);
        EXPECT_GE(latest.seq, s.back().seq);
        for (const acceld_sample& next : collect(c.get(), 20)) {
            // Consecutive, unless the device lost samples (flagged): none lost or repeated here.
            EXPECT_TRUE(
                next.seq == s.back().seq + 1 || ((next.flags & ACCELD_SAMPLE_GAP) && next.seq > s.back().seq))
                << "a sample lost or repeated around a request: " << next.seq << " after " << s.back().seq;
            EXPECT_EQ(next.dropped, 0u);
            s.push_back(next);
        }
    }
}

TEST(LibAcceld, TheDescriptorDrivesTheCallersPollLoop)
{
    Simulated sim("lib-poll");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 0, 0), 0);
    size_t received = 0;
    uint64_t last = 0;
    const double end = monotonic_s() + 1.0;
    while (monotonic_s() < end) {
        pollfd p { acceld_fd(c.get()), POLLIN, 0 };
        ASSERT_GE(::poll(&p, 1, 1000), 0);
        acceld_sample s {};
        int r;
        while ((r = acceld_next(c.get(), &s, 0)) == 0) {
            if (received++ > 0) {
                EXPECT_TRUE(s.seq == last + 1 || ((s.flags & ACCELD_SAMPLE_GAP) && s.seq > last)) << s.seq;
            }
            last = s.seq;
        }
        ASSERT_EQ(r, -EAGAIN) << acceld_strerror(r);
    }
    EXPECT_GT(received, 20u); // 40 Hz for a second
    EXPECT_LT(received, 60u);
}

TEST(LibAcceld, AnIdleConnectionTheDaemonClosedIsMadeAgain)
{
    Simulated sim("lib-idle", "[socket]\nidle_timeout_s = 1\n");
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    acceld_sample s {};
    ASSERT_EQ(read_when_ready(c.get(), &s), 0);
    ::usleep(2500000); // past the idle timeout: the daemon said so and closed the connection
    const uint64_t before = s.seq;
    EXPECT_EQ(acceld_read(c.get(), &s, 2000), 0);
    EXPECT_GT(s.seq, before);
    const char* status = nullptr;
    ASSERT_GT(acceld_status(c.get(), &status, 2000), 0);
    EXPECT_GE(json::parse(status)["clients"]["idle_closed"].get<int>(), 1);
}

// Something on the socket that is not acceld, or not a well-behaved one: it accepts one client, sends
// `script` (each part a separate write, a short pause between them) and hangs up.
class ScriptedServer {
public:
    ScriptedServer(const TempDir& dir, std::vector<std::string> script)
        : path_(dir.file("fake.sock"))
        , script_(std::move(script))
    {
        fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
        sockaddr_un addr {};
        addr.sun_family = AF_UNIX;
        std::strncpy(addr.sun_path, path_.c_str(), sizeof addr.sun_path - 1);
        EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
        EXPECT_EQ(::listen(fd_, 1), 0);
        thread_ = std::thread([this] {
            pollfd p { fd_, POLLIN, 0 };
            if (::poll(&p, 1, 10000) != 1)
                return;
            const int client = ::accept4(fd_, nullptr, nullptr, SOCK_CLOEXEC);
            for (const std::string& part : script_) {
                if (::send(client, part.data(), part.size(), MSG_NOSIGNAL) < 0)
                    break;
                ::usleep(20000);
            }
            ::close(client);
        });
    }
    ~ScriptedServer()
    {
        thread_.join();
        ::close(fd_);
        ::unlink(path_.c_str());
    }
    ScriptedServer(const ScriptedServer&) = delete;
    ScriptedServer& operator=(const ScriptedServer&) = delete;
    const std::string& path() const { return path_; }

private:
    std::string path_;
    std::vector<std::string> script_;
    int fd_ = -1;
    std::thread thread_;
};

const std::string kVersion
    = "{\"class\":\"VERSION\",\"release\":\"x\",\"proto_major\":1,\"proto_minor\":0}\n";
const std::string kWatchAck = "{\"class\":\"WATCH\",\"enable\":true,\"rate_hz\":0,\"raw\":false}\n";

std::string sample_line(uint64_t seq)
{
    return "{\"class\":\"SAMPLE\",\"seq\":" + std::to_string(seq)
        + ",\"time\":1,\"mono\":2,\"g\":[0,0,1],\"pitch\":0,\"roll\":0,\"calibrated\":false}\n";
}

TEST(LibAcceld, AHostileStreamIsRefusedLineByLineAndNeverOverrun)
{
    TempDir dir("lib-hostile");
    const std::string third = sample_line(3);
    ScriptedServer server(dir,
        {
            kVersion + kWatchAck, sample_line(1), "not json at all\n",
            std::string(200000, '[') + "\n", // longer than any line the library keeps: dropped whole
            "{\"class\":\"SAMPLE\",\"seq\":2,\"g\":\"no\"}\n", // an object, but not a SAMPLE
            third.substr(0, 20), // one line in three writes
            third.substr(20, 30), third.substr(50),
            std::string("\xff\xfe\x01\n"), // not UTF-8, not JSON
            "{\"class\":\"ALARM\",\"state\":\"raised\"}\n", // a class this version does not know: passed over
            sample_line(3) + sample_line(4), // a repeated seq is not delivered twice
        });
    Handle c = open_client(server.path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 0, 0), 0);
    std::vector<uint64_t> seqs;
    int refused = 0, r = 0;
    acceld_sample s {};
    while ((r = acceld_next(c.get(), &s, 5000)) != -ECONNRESET) {
        if (r == -EPROTO) {
            ++refused;
            continue;
        }
        ASSERT_EQ(r, 0) << acceld_strerror(r);
        seqs.push_back(s.seq);
    }
    EXPECT_EQ(seqs, (std::vector<uint64_t> { 1, 3, 4 }));
    EXPECT_EQ(refused, 4); // the text, the long line, the malformed SAMPLE, the bytes
}

// The 0.2 objects from a daemon that is not well-behaved: each malformed one is -EPROTO, and the handle
// goes on with the next line.
TEST(LibAcceld, MalformedLevelSteadyAndAlarmObjectsAreProtocolErrors)
{
    TempDir dir("lib-hostile-level");
    ScriptedServer server(dir,
        {
            kVersion + "{\"class\":\"WATCH\",\"enable\":true,\"alarms\":[\"pitch_max\"]}\n",
            "{\"class\":\"LEVEL\",\"reference\":\"yes\"}\n",
            "{\"class\":\"LEVEL\",\"reference\":true,\"method\":\"relative\",\"rotation\":[[1,0,0],[0,1,0]]}"
            "\n",
            "{\"class\":\"STEADY\",\"average_s\":1,\"pitch\":0}\n",
            "{\"class\":\"ALARM\",\"limit\":\"pitch_max\",\"angle\":\"pitch\",\"threshold\":5,\"state\":"
            "\"raised\","
            "\"change\":true,\"seq\":7}\n", // the deciding sample's members come together
            "{\"class\":\"ALARM\",\"limit\":\"pitch_max\",\"angle\":\"pitch\",\"threshold\":5,\"state\":"
            "\"unknown\","
            "\"change\":false}\n",
        });
    Handle c = open_client(server.path());
    ASSERT_TRUE(c);
    ASSERT_EQ(acceld_watch(c.get(), 0, ACCELD_WATCH_ALARMS), 0);
    acceld_reference ref {};
    EXPECT_EQ(acceld_level(c.get(), &ref, 5000), -EPROTO);
    EXPECT_EQ(acceld_level(c.get(), &ref, 5000), -EPROTO);
    acceld_steady st {};
    EXPECT_EQ(acceld_read_steady(c.get(), 1, &st, 5000), -EPROTO);
    acceld_event ev {};
    EXPECT_EQ(acceld_next_event(c.get(), &ev, 5000), -EPROTO);
    ASSERT_EQ(acceld_next_event(c.get(), &ev, 5000), 0);
    EXPECT_EQ(ev.kind, ACCELD_EVENT_ALARM);
    EXPECT_EQ(ev.alarm.state, ACCELD_ALARM_UNKNOWN);
    EXPECT_EQ(ev.alarm.flags, 0u);
    EXPECT_EQ(acceld_next_event(c.get(), &ev, 5000), -ECONNRESET);
}

TEST(LibAcceld, SomethingElseOnTheSocketIsAProtocolError)
{
    TempDir dir("lib-notacceld");
    int error = 0;
    {
        ScriptedServer server(dir, { "SSH-2.0-OpenSSH_9.2\r\n" });
        EXPECT_FALSE(open_client(server.path(), &error));
        EXPECT_EQ(error, -EPROTO);
    }
    {
        ScriptedServer server(
            dir, { "{\"class\":\"VERSION\",\"release\":\"9\",\"proto_major\":2,\"proto_minor\":0}\n" });
        EXPECT_FALSE(open_client(server.path(), &error));
        EXPECT_EQ(error, -EPROTONOSUPPORT);
    }
    {
        ScriptedServer server(dir, {}); // accepts and hangs up before greeting
        EXPECT_FALSE(open_client(server.path(), &error));
        EXPECT_EQ(error, -ECONNREFUSED);
    }
}

const char* kFastCalibration
    = "[calibration]\ncapture_s = 0.6\nstill_window_s = 0.3\n[simulation]\nmove_s = 0.3\n";

TEST(LibAcceld, CalibrateReportsProgressAndTheResult)
{
    Simulated sim("lib-calibrate", kFastCalibration);
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    acceld_calibrate_options o {};
    o.size = sizeof o;
    o.poses = 6;
    o.dry_run = true;
    ProgressLog log;
    const char* result = nullptr;
    const int r = acceld_calibrate(c.get(), &o, record_progress, &log, &result);
    ASSERT_EQ(r, 0) << acceld_strerror(r) << ": " << acceld_error_message(c.get());
    const json cal = json::parse(result);
    EXPECT_EQ(cal.value("class", ""), "CALIBRATION");
    EXPECT_EQ(cal.value("dry_run", false), true);
    EXPECT_EQ(cal["fit"]["poses"], 6);
    ASSERT_FALSE(log.states.empty());
    EXPECT_NE(std::find(log.states.begin(), log.states.end(), "captured"), log.states.end());
    EXPECT_EQ(log.states.back(), "done");
    EXPECT_TRUE(std::is_sorted(log.fractions.begin(), log.fractions.end()));
}

// A person may take minutes over a pose while the daemon says nothing. The session waits here on a
// sensor gone for longer than the library's silence: the library asks `status`, the daemon answers,
// and the session goes on to its result once the sensor is back.
struct VanishOnce {
    std::string socket;
    bool done = false;
    std::thread clearer;
};

int vanish_at_first_progress(const acceld_progress*, void* user)
{
    auto* v = static_cast<VanishOnce*>(user);
    if (v->done)
        return 0;
    v->done = true;
    const auto fault = [path = v->socket](const char* which) {
        Handle admin = open_client(path);
        ASSERT_TRUE(admin);
        const std::string request = std::string("{\"cmd\":\"simulate_fault\",\"fault\":\"") + which + "\"}";
        const char* reply = nullptr;
        ASSERT_GT(acceld_request(admin.get(), request.c_str(), &reply, 5000), 0) << which;
        EXPECT_EQ(json::parse(reply).value("class", ""), "FAULT") << reply;
    };
    fault("vanish");
    v->clearer = std::thread([fault] {
        std::this_thread::sleep_for(std::chrono::seconds(9)); // beyond the 5 s silence before asking
        fault("clear");
    });
    return 0;
}

TEST(LibAcceld, CalibrateWaitsWhileTheDaemonAnswers)
{
    Simulated sim("lib-patient", kFastCalibration);
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    acceld_calibrate_options o {};
    o.size = sizeof o;
    o.poses = 6;
    o.dry_run = true;
    VanishOnce v;
    v.socket = sim.daemon.socket_path();
    const char* result = nullptr;
    const int r = acceld_calibrate(c.get(), &o, vanish_at_first_progress, &v, &result);
    if (v.clearer.joinable())
        v.clearer.join();
    ASSERT_EQ(r, 0) << acceld_strerror(r) << ": " << acceld_error_message(c.get());
    EXPECT_EQ(json::parse(result).value("class", ""), "CALIBRATION");
    EXPECT_EQ(sim.daemon.log().find("its client went away"), std::string::npos) << sim.daemon.log();
}

TEST(LibAcceld, ACallbackCancelsTheCalibration)
{
    Simulated sim("lib-cancel", kFastCalibration);
    ASSERT_TRUE(sim.ok) << sim.error;
    Handle c = open_client(sim.daemon.socket_path());
    ASSERT_TRUE(c);
    ProgressLog log;
    log.cancel_at_capture = 1;
    acceld_calibrate_options o {};
    o.size = sizeof o;
    o.dry_run = true;
    EXPECT_EQ(acceld_calibrate(c.get(), &o, record_progress, &log, nullptr), -ECANCELED);
    EXPECT_NE(std::find(log.states.begin(), log.states.end(), "capturing"), log.states.end());
    // The session is over on the daemon: nothing left to cancel, and the handle is in step.
    const char* reply = nullptr;
    EXPECT_EQ(acceld_request(c.get(), "{\"cmd\":\"calibrate_cancel\"}", &reply, 2000), ACCELD_E_UNAVAILABLE);
    // Options from a later header with a field this library does not know set: refused, not ignored.
    struct {
        acceld_calibrate_options known;
        uint64_t later;
    } later {};
    later.known.size = sizeof later;
    later.later = 1;
    EXPECT_EQ(acceld_calibrate(c.get(), &later.known, nullptr, nullptr, nullptr), -E2BIG);
    o.size = 0;
    EXPECT_EQ(acceld_calibrate(c.get(), &o, nullptr, nullptr, nullptr), -EINVAL);
}

} // namespace
