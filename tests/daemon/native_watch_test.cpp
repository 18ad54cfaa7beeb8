// SPDX-License-Identifier: MIT
// The native watch end to end: the real acceld on the simulated sensor streams every device sample as
// RAW, unaveraged, at the native rate; its limit, its refusals and a slow native watcher.
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/socket.h>

#include "test_daemon.h"

namespace acceld::test {
namespace {

using json = nlohmann::json;

// A jump is allowed only where the driver lost device samples (an overrun on a loaded machine), and
// then the sample says so with "gap".
bool follows(const json& sample, uint64_t prev)
{
    const uint64_t seq = sample["seq"].get<uint64_t>();
    return seq == prev + 1 || (seq > prev + 1 && sample.value("gap", false));
}

// Sum over the three axes of each axis' sample variance of "raw".
double total_variance(const std::vector<json>& samples)
{
    double total = 0;
    for (size_t axis = 0; axis < 3; ++axis) {
        double sum = 0, sum2 = 0;
        for (const json& s : samples) {
            const double v = s["raw"][axis].get<double>();
            sum += v;
            sum2 += v * v;
        }
        const auto n = static_cast<double>(samples.size());
        total += (sum2 - sum * sum / n) / (n - 1);
    }
    return total;
}

json status_of(TestClient& c)
{
    c.send({ { "cmd", "status" } });
    auto st = c.next_of("STATUS");
    return st ? *st : json();
}

TEST(NativeWatch, StreamsEveryDeviceSampleUnaveragedAtTheNativeRate)
{
    // 40 Hz out of 200 Hz, five device samples a block (the default); the level scenario holds still
    // with the datasheet's noise.
    TestDaemon d({ "--simulate" });
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient averaged(d.socket());
    averaged.send({ { "cmd", "watch" }, { "raw", true } });
    ASSERT_TRUE(averaged.next_of("WATCH"));
    TestClient native(d.socket());
    native.send({ { "cmd", "watch" }, { "native", true } });
    const auto watch = native.next_of("WATCH");
    ASSERT_TRUE(watch);
    EXPECT_EQ((*watch)["native"], true);
    EXPECT_DOUBLE_EQ((*watch)["native_hz"].get<double>(), 200);
    EXPECT_DOUBLE_EQ((*watch)["lsb_per_g"].get<double>(), 256);
    EXPECT_EQ((*watch)["range_g"], 2);

    // 4 s of device samples: one RAW per device sample, seq contiguous, 5 ms apart.
    std::vector<json> raw;
    for (int i = 0; i < 800; ++i) {
        auto s = native.next();
        ASSERT_TRUE(s) << i << d.log();
        ASSERT_EQ((*s)["class"], "RAW") << s->dump();
        if (!raw.empty()) {
            ASSERT_TRUE(follows(*s, raw.back()["seq"].get<uint64_t>())) << s->dump();
        }
        ASSERT_FALSE(s->contains("dropped"));
        for (size_t axis = 0; axis < 3; ++axis)
            ASSERT_TRUE((*s)["raw"][axis].is_number_integer()) << s->dump();
        EXPECT_DOUBLE_EQ((*s)["rate_hz"].get<double>(), 200);
        EXPECT_DOUBLE_EQ((*s)["lsb_per_g"].get<double>(), 256);
        raw.push_back(std::move(*s));
    }
    const uint64_t span = raw.back()["seq"].get<uint64_t>() - raw.front()["seq"].get<uint64_t>();
    const double period
        = (raw.back()["mono"].get<double>() - raw.front()["mono"].get<double>()) / static_cast<double>(span);
    EXPECT_NEAR(period, 0.005, 0.00015);

    std::vector<json> out;
    while (out.size() < 150) {
        auto s = averaged.next_of("SAMPLE");
        ASSERT_TRUE(s) << d.log();
        EXPECT_EQ((*s)["averaged"], 5);
        out.push_back(std::move(*s));
    }
    // Unaveraged: the device samples' variance is that of the block means times the block size (the
    // simulated noise is white). 800 and 150 samples pin the ratio to about +-15 % (one sigma).
    const double ratio = total_variance(raw) / total_variance(out);
    EXPECT_GT(ratio, 5 * 0.65) << ratio;
    EXPECT_LT(ratio, 5 * 1.5) << ratio;
    // And it is the simulator's: 0.75, 0.75, 1.1 counts at 100 Hz, times sqrt(2) at 200 Hz, plus the
    // rounding to counts (1/12 each).
    const double expected = 2 * (0.75 * 0.75 * 2 + 1.1 * 1.1) + 3.0 / 12;
    EXPECT_NEAR(total_variance(raw) / expected, 1.0, 0.25);

    const json st = status_of(native);
    EXPECT_EQ(st["clients"]["native_watching"], 1);
    EXPECT_EQ(st["clients"]["max_native"], 4);
    EXPECT_GE(st["counters"]["raw_published"].get<uint64_t>(), 800u);
    EXPECT_EQ(st["counters"]["raw_missed_by_daemon"], 0);

    native.send({ { "cmd", "unwatch" } });
    const auto off = native.next_of("WATCH");
    ASSERT_TRUE(off);
    EXPECT_EQ((*off)["enable"], false);
    EXPECT_EQ(status_of(native)["clients"]["native_watching"], 0);
    EXPECT_EQ(d.stop(), 0);
}

TEST(NativeWatch, TheLimitRefusesWithAClearErrorAndMalformedRequestsAreNamed)
{
    TestDaemon d({ "--simulate" }, "[socket]\nmax_native_watchers = 2\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient a(d.socket()), c(d.socket());
    auto b = std::make_unique<TestClient>(d.socket());
    for (TestClient* client : { &a, b.get() }) {
        client->send({ { "cmd", "watch" }, { "native", true } });
        ASSERT_TRUE(client->next_of("WATCH"));
    }
    // Asking again for the watch it has takes no second slot.
    a.send({ { "cmd", "watch" }, { "native", true } });
    ASSERT_TRUE(a.next_of("WATCH"));

    c.send({ { "cmd", "watch" }, { "native", true } });
    auto refused = c.next_of("ERROR");
    ASSERT_TRUE(refused);
    EXPECT_EQ((*refused)["code"], "busy");
    const std::string message = (*refused)["message"];
    EXPECT_NE(message.find("2 of 2"), std::string::npos) << message;
    EXPECT_NE(message.find("socket.max_native_watchers"), std::string::npos) << message;
    // Refused, it keeps its connection and may watch the output samples.
    c.send({ { "cmd", "watch" } });
    ASSERT_TRUE(c.next_of("WATCH"));
    ASSERT_TRUE(c.next_of("SAMPLE"));

    // A native watcher that switches to the output samples frees its slot.
    a.send({ { "cmd", "watch" }, { "rate_hz", 10 } });
    ASSERT_TRUE(a.next_of("WATCH"));
    c.send({ { "cmd", "watch" }, { "native", true } });
    auto granted = c.next_of("WATCH");
    ASSERT_TRUE(granted) << d.log();
    EXPECT_EQ((*granted)["native"], true);
    auto first = c.next_of("RAW");
    ASSERT_TRUE(first);
    // And a watcher that goes away frees one too (once the daemon has seen it go).
    b.reset();
    int watching = 2;
    for (int i = 0; i < 100 && watching != 1; ++i)
        watching = status_of(a)["clients"]["native_watching"].get<int>();
    ASSERT_EQ(watching, 1);
    a.send({ { "cmd", "watch" }, { "native", true } });
    ASSERT_TRUE(a.next_of("WATCH")) << d.log();
    EXPECT_EQ(status_of(a)["clients"]["native_watching"], 2);

    // Malformed native requests get a bad_request that names the mistake; the connection goes on.
    TestClient e(d.socket());
    e.send_line(R"({"cmd":"watch","native":"yes"})");
    auto not_bool = e.next_of("ERROR");
    ASSERT_TRUE(not_bool);
    EXPECT_EQ((*not_bool)["code"], "bad_request");
    EXPECT_EQ((*not_bool)["message"], "\"native\" must be true or false");
    e.send_line(R"({"cmd":"watch","native":true,"rate_hz":5})");
    auto decimated = e.next_of("ERROR");
    ASSERT_TRUE(decimated);
    EXPECT_EQ((*decimated)["code"], "bad_request");
    EXPECT_NE((*decimated)["message"].get<std::string>().find("rate_hz"), std::string::npos);
    e.send({ { "cmd", "read" } });
    ASSERT_TRUE(e.next_of("SAMPLE"));
    EXPECT_EQ(d.stop(), 0);
}

TEST(NativeWatch, ZeroNativeWatchersDisablesThemAndTheOutputStreamGoesOn)
{
    TestDaemon d({ "--simulate" }, "[socket]\nmax_native_watchers = 0\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient c(d.socket());
    c.send({ { "cmd", "watch" }, { "native", true } });
    auto refused = c.next_of("ERROR");
    ASSERT_TRUE(refused);
    EXPECT_EQ((*refused)["code"], "unavailable");
    EXPECT_NE(
        (*refused)["message"].get<std::string>().find("socket.max_native_watchers = 0"), std::string::npos)
        << (*refused)["message"];
    const json st = status_of(c);
    EXPECT_EQ(st["clients"]["max_native"], 0);
    EXPECT_EQ(st["clients"]["native_watching"], 0);
    c.send({ { "cmd", "watch" } });
    ASSERT_TRUE(c.next_of("WATCH"));
    ASSERT_TRUE(c.next_of("SAMPLE"));
    EXPECT_EQ(d.stop(), 0);
}

TEST(NativeWatch, ASlowNativeWatcherLosesWholeMessagesAndSeesThemAsASeqJump)
{
    // 800 Hz native, about 100 KB/s of RAW: the slow client's small buffers fill within a second.
    TestDaemon d({ "--simulate" }, "[sensor]\nrate_hz = 800\n[socket]\nclient_queue_bytes = 32768\n");
    ASSERT_TRUE(d.wait_ready()) << d.log();
    TestClient slow(d.socket());
    int small = 4096;
    ::setsockopt(slow.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    slow.send({ { "cmd", "watch" }, { "native", true } });
    TestClient fast(d.socket());
    fast.send({ { "cmd", "watch" }, { "native", true } });
    ASSERT_TRUE(fast.next_of("WATCH"));
    uint64_t prev = 0;
    for (int i = 0; i < 2400; ++i) { // 3 s
        auto s = fast.next_of("RAW");
        ASSERT_TRUE(s) << i;
        if (i > 0) {
            ASSERT_TRUE(follows(*s, prev))
                << "the fast client lost a sample: " << s->dump() << " after " << prev;
        }
        ASSERT_FALSE(s->contains("dropped"));
        prev = (*s)["seq"].get<uint64_t>();
    }
    // The slow one lost whole messages, is told how many, and its seq jumps by as many.
    ASSERT_TRUE(slow.next_of("WATCH"));
    std::optional<uint64_t> last;
    uint64_t dropped = 0;
    for (int i = 0; i < 20000 && dropped == 0; ++i) {
        auto s = slow.next(2000);
        ASSERT_TRUE(s);
        ASSERT_EQ((*s)["class"], "RAW") << s->dump();
        const uint64_t seq = (*s)["seq"].get<uint64_t>();
        dropped = s->value("dropped", 0u);
        if (last && dropped > 0 && !s->value("gap", false)) {
            EXPECT_EQ(seq - *last - 1, dropped);
        }
        last = seq;
    }
    EXPECT_GT(dropped, 0u);
    const json st = status_of(fast);
    EXPECT_GT(st["counters"]["dropped_messages"].get<uint64_t>(), 0u);
    EXPECT_EQ(st["counters"]["raw_missed_by_daemon"], 0);
    EXPECT_EQ(d.stop(), 0);
}

} // namespace
} // namespace acceld::test
