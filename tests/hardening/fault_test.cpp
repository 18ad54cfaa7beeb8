// SPDX-License-Identifier: MIT
// Faults injected into a running simulated daemon through its simulate_fault request (admins only,
// --simulate only): NACK bursts, bus timeouts, a device reset, a wrong DEVID, stuck data, the sensor
// vanishing and coming back. For each the daemon keeps serving, `status` names and counts the fault,
// sampling recovers within a second of the fault clearing (from the SAMPLE stream's own timestamps),
// and the systemd watchdog (NOTIFY_SOCKET, WATCHDOG_USEC) is fed only while samples flow or the
// sensor is known to be absent.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/hardening/daemon_harness.h"

namespace acceld::hardening {
namespace {

constexpr int64_t kWatchdogUsec = 1'000'000; // the daemon notifies every 0.5 s while healthy

struct TimedSample {
    int64_t mono_ns; // the sample's own timestamp (the daemon's CLOCK_MONOTONIC)
    uint64_t seq;
    std::vector<double> raw;
};

class HardeningFaults : public ::testing::Test {
protected:
    void SetUp() override
    {
        notify_ = std::make_unique<NotifySocket>(dir_.file("notify.sock"));
        ASSERT_TRUE(notify_->valid());
        DaemonOptions o;
        o.env = { { "NOTIFY_SOCKET", notify_->path() }, { "WATCHDOG_USEC", std::to_string(kWatchdogUsec) } };
        daemon_ = std::make_unique<Daemon>(dir_, o);
        std::string error;
        ASSERT_TRUE(daemon_->start(error)) << error;
        ASSERT_EQ(control_.connect(daemon_->socket_path()), 0);
        ASSERT_TRUE(control_.read_json(2000));
        ASSERT_EQ(watcher_.connect(daemon_->socket_path()), 0);
        ASSERT_TRUE(watcher_.read_json(2000));
        ASSERT_TRUE(watcher_.request({ { "cmd", "watch" } }));
    }

    // Why faults cannot be injected into this daemon, or nothing when they can.
    std::optional<std::string> fault_control_missing()
    {
        auto probe = control_.request({ { "cmd", "simulate_fault" }, { "fault", "clear" } });
        if (!probe)
            return "no answer to simulate_fault";
        if ((*probe)["class"] == "ERROR" && (*probe)["code"] == "unknown_command")
            return "this acceld has no simulate_fault request: " + probe->dump();
        return std::nullopt;
    }

    json fault(const std::string& name, int count = 0)
    {
        json req = { { "cmd", "simulate_fault" }, { "fault", name } };
        if (count > 0)
            req["count"] = count;
        auto r = control_.request(req);
        EXPECT_TRUE(r);
        if (!r)
            return json();
        EXPECT_EQ((*r)["class"], "FAULT") << r->dump();
        return *r;
    }

    json status()
    {
        auto s = control_.request({ { "cmd", "status" } });
        EXPECT_TRUE(s);
        return s ? *s : json();
    }

    // Collects the watcher's samples (and the notify socket's messages) for `ms`.
    void collect(int ms)
    {
        const int64_t deadline = monotonic_ns() + static_cast<int64_t>(ms) * 1'000'000;
        while (monotonic_ns() < deadline) {
            auto m = notify_->receive(0);
            if (m)
                notes_.push_back(*m);
            auto j = watcher_.read_json(20);
            if (!j || (*j)["class"] != "SAMPLE")
                continue;
            samples_.push_back({ static_cast<int64_t>((*j)["mono"].get<double>() * 1e9),
                (*j)["seq"].get<uint64_t>(), (*j)["raw"].get<std::vector<double>>() });
        }
    }

    // Watchdog notifications received in [from, to).
    size_t watchdogs_between(int64_t from, int64_t to) const
    {
        size_t n = 0;
        for (const auto& m : notes_)
            n += (m.mono_ns >= from && m.mono_ns < to && m.text.find("WATCHDOG=1") != std::string::npos) ? 1
                                                                                                         : 0;
        return n;
    }

    // The first sample stamped at or after `t` whose raw value differs from the one before it (a stuck
    // output repeats itself).
    std::optional<int64_t> first_fresh_sample_after(int64_t t) const
    {
        for (size_t i = 1; i < samples_.size(); ++i) {
            if (samples_[i].mono_ns >= t && samples_[i].raw != samples_[i - 1].raw)
                return samples_[i].mono_ns;
        }
        return std::nullopt;
    }

    // The longest interval between consecutive samples stamped in [from, to].
    int64_t longest_gap(int64_t from, int64_t to) const
    {
        int64_t gap = 0;
        for (size_t i = 1; i < samples_.size(); ++i) {
            if (samples_[i].mono_ns >= from && samples_[i - 1].mono_ns <= to)
                gap = std::max(gap, samples_[i].mono_ns - samples_[i - 1].mono_ns);
        }
        return gap;
    }

    uint64_t counter(const json& s, const std::string& name)
    {
        return s["sensor"]["counters"].value(name, uint64_t { 0 });
    }

    // A fault that holds until cleared: samples stop (or repeat) while it holds; the watchdog is fed
    // or not as `watchdog_while_held` says; after "clear", fresh samples within a second.
    void held_fault(const std::string& name, bool watchdog_while_held, const std::string& counter_name,
        const std::string& named_as)
    {
        collect(1500);
        const json before = status();
        const int64_t t_fault = monotonic_ns();
        fault(name);
        collect(3000);
        const int64_t t_clear = monotonic_ns();
        const json during = status();
        EXPECT_TRUE(during["class"] == "STATUS") << "the daemon keeps answering";
        const std::string text = during["sensor"].dump();
        EXPECT_NE(text.find(named_as), std::string::npos) << name << ": " << text;
        EXPECT_GT(counter(during, counter_name), counter(before, counter_name)) << name << ": " << text;
        fault("clear");
        collect(2500);
        const auto fresh = first_fresh_sample_after(t_clear);
        ASSERT_TRUE(fresh) << name << ": sampling did not recover";
        EXPECT_LT(*fresh - t_clear, 1'000'000'000)
            << name << ": recovered after " << (*fresh - t_clear) / 1e6 << " ms";
        // The watchdog: skip the first second after injecting (the daemon notices the stop within its
        // staleness window of 2 s... of the last sample), then compare.
        const size_t held = watchdogs_between(t_fault + 2'200'000'000, t_clear);
        if (watchdog_while_held)
            EXPECT_GE(held, 1u) << name << ": the sensor is known absent; the watchdog should be fed";
        else
            EXPECT_EQ(held, 0u) << name << ": the watchdog was fed while samples had stopped";
        EXPECT_GE(watchdogs_between(t_clear + 1'000'000'000, monotonic_ns()), 1u)
            << name << ": watchdog did not resume";
        const json after = status();
        EXPECT_EQ(after["sensor"]["state"], "streaming") << after.dump();
        recovery_ms_ = static_cast<double>(*fresh - t_clear) / 1e6;
        std::printf("%s: status %s; recovered %.0f ms after clearing; watchdog while held %zu\n",
            name.c_str(), during["sensor"].value("last_error", "").c_str(), recovery_ms_, held);
    }

    // A fault that clears itself (a burst of `count` failed transfers, a reset): the daemon counts it,
    // and the first sample stamped after the fault cleared (the last failing transfer, seen from
    // status polled every 20 ms; for a reset, the reset itself) comes within a second.
    void burst_fault(const std::string& name, int count, const std::string& counter_name)
    {
        collect(1500);
        const json before = status();
        const int64_t t_fault = monotonic_ns();
        fault(name, count);
        int64_t t_clear = t_fault;
        if (count > 0) {
            for (int i = 0; i < 250; ++i) {
                collect(20);
                if (counter(status(), counter_name)
                    >= counter(before, counter_name) + static_cast<uint64_t>(count))
                    break;
            }
            t_clear = monotonic_ns();
        }
        collect(3000);
        const json after = status();
        EXPECT_GT(counter(after, counter_name), counter(before, counter_name))
            << name << ": " << after["sensor"].dump();
        EXPECT_FALSE(after["sensor"].value("last_error", "").empty()) << after["sensor"].dump();
        std::optional<int64_t> first;
        for (const auto& sm : samples_) {
            if (sm.mono_ns > t_clear) {
                first = sm.mono_ns;
                break;
            }
        }
        ASSERT_TRUE(first) << name << ": no sample after the fault cleared";
        EXPECT_LT(*first - t_clear, 1'000'000'000)
            << name << ": recovered after " << (*first - t_clear) / 1e6 << " ms";
        const int64_t gap = longest_gap(t_fault, monotonic_ns());
        EXPECT_EQ(after["sensor"]["state"], "streaming");
        std::printf("%s x%d: %s: %llu -> %llu; fault active %.0f ms; first sample %.0f ms after it cleared; "
                    "longest gap %.0f ms; last_error \"%s\"\n",
            name.c_str(), count, counter_name.c_str(),
            static_cast<unsigned long long>(counter(before, counter_name)),
            static_cast<unsigned long long>(counter(after, counter_name)),
            static_cast<double>(t_clear - t_fault) / 1e6, static_cast<double>(*first - t_clear) / 1e6,
            static_cast<double>(gap) / 1e6, after["sensor"].value("last_error", "").c_str());
    }

    TempDir dir_ { "faults" };
    std::unique_ptr<NotifySocket> notify_;
    std::unique_ptr<Daemon> daemon_;
    Client control_;
    Client watcher_;
    std::vector<TimedSample> samples_;
    std::vector<NotifySocket::Message> notes_;
    double recovery_ms_ = 0;
};

TEST_F(HardeningFaults, ReadyArrivesAndTheWatchdogIsFedWhileSamplesFlow)
{
    collect(3000);
    // READY=1 came before the test connected; the notify socket kept it.
    EXPECT_GE(count_containing(notes_, "READY=1"), 1u);
    EXPECT_GE(count_containing(notes_, "STATUS="), 1u);
    EXPECT_GE(count_containing(notes_, "WATCHDOG=1"), 4u);
    EXPECT_GT(samples_.size(), 100u);
}

// Fault tests need the daemon's simulate_fault request.
#define REQUIRE_FAULT_CONTROL()                                                                              \
    if (auto why = fault_control_missing())                                                                  \
    GTEST_SKIP() << *why

TEST_F(HardeningFaults, NackBurstIsRetriedCountedAndSamplingGoesOn)
{
    REQUIRE_FAULT_CONTROL();
    burst_fault("nack", 20, "i2c_errors");
}

TEST_F(HardeningFaults, BusTimeoutsAreRetriedCountedAndSamplingGoesOn)
{
    REQUIRE_FAULT_CONTROL();
    burst_fault("timeout", 20, "i2c_errors");
}

TEST_F(HardeningFaults, DeviceResetIsDetectedAndReinitialised)
{
    REQUIRE_FAULT_CONTROL();
    burst_fault("reset", 0, "reinits");
}

TEST_F(HardeningFaults, WrongDevidStopsSamplingWithoutFeedingTheWatchdogAndRecovers)
{
    REQUIRE_FAULT_CONTROL();
    held_fault("devid", false, "reinits", "DEVID");
}

// Repeated identical samples flow, but carry no measurement: the watchdog is not fed while they last.
TEST_F(HardeningFaults, StuckDataIsDetectedWithoutFeedingTheWatchdogAndRecovers)
{
    REQUIRE_FAULT_CONTROL();
    held_fault("stuck", false, "reinits", "stuck");
}

// A device that NACKs its address is, on I2C, a device that is not there: reported absent, and the
// watchdog goes on (the daemon knows why samples stopped).
TEST_F(HardeningFaults, LongNackStormReadsAsAbsentAndRecovers)
{
    REQUIRE_FAULT_CONTROL();
    held_fault("nack", true, "i2c_errors", "absent");
}

// A bus that times out on every transfer is a fault of unknown cause, not an absent sensor (only a
// NACK at the address means that): no watchdog while it lasts.
TEST_F(HardeningFaults, LongTimeoutStormStopsTheWatchdogAndRecovers)
{
    REQUIRE_FAULT_CONTROL();
    held_fault("timeout", false, "i2c_errors", "timed out");
}

TEST_F(HardeningFaults, VanishedSensorIsReportedAbsentAndComesBack)
{
    REQUIRE_FAULT_CONTROL();
    held_fault("vanish", true, "probe_failures", "absent");
}

TEST_F(HardeningFaults, SimulateFaultRefusesUnknownFaultsAndBadCounts)
{
    REQUIRE_FAULT_CONTROL();
    auto bad = control_.request({ { "cmd", "simulate_fault" }, { "fault", "meltdown" } });
    ASSERT_TRUE(bad);
    EXPECT_EQ((*bad)["class"], "ERROR");
    EXPECT_EQ((*bad)["code"], "bad_request");
    auto negative = control_.request({ { "cmd", "simulate_fault" }, { "fault", "nack" }, { "count", -1 } });
    ASSERT_TRUE(negative);
    EXPECT_EQ((*negative)["class"], "ERROR");
}

} // namespace
} // namespace acceld::hardening
