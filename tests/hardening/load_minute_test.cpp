// SPDX-License-Identifier: MIT
// The long load case: 256 clients connected, 64 of them watching at 40 Hz for a minute; every watcher
// that keeps up must receive every sample (continuous seq, nothing dropped). Label "long".
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/hardening/daemon_harness.h"
#include "tests/hardening/load_watchers.h"

namespace acceld::hardening {
namespace {

TEST(HardeningLoadMinute, TwoHundredFiftySixClientsSixtyFourWatchingAtFortyHertzLoseNothing)
{
    TempDir dir("minute");
    DaemonOptions o;
    o.config_toml = "[sensor]\nrate_hz = 40\n[socket]\nmax_clients = 256\n";
    Daemon d(dir, o);
    std::string error;
    ASSERT_TRUE(d.start(error)) << error;
    std::vector<Client> watchers, idle;
    for (int i = 0; i < 256; ++i) {
        Client c;
        ASSERT_EQ(c.connect(d.socket_path()), 0) << i;
        ASSERT_TRUE(c.read_json(3000)) << i;
        if (i < 64) {
            auto w = c.request({ { "cmd", "watch" } });
            ASSERT_TRUE(w && (*w)["class"] == "WATCH") << i;
            watchers.push_back(std::move(c));
        } else {
            idle.push_back(std::move(c));
        }
    }
    const double cpu0 = d.cpu_seconds();
    std::vector<StreamCheck> checks;
    read_streams(watchers, checks, 60000);
    const double cpu = d.cpu_seconds() - cpu0;
    uint64_t min_samples = UINT64_MAX, gaps = 0, dropped = 0;
    for (size_t i = 0; i < checks.size(); ++i) {
        EXPECT_EQ(checks[i].gaps, 0u) << "watcher " << i;
        EXPECT_EQ(checks[i].dropped, 0u) << "watcher " << i;
        EXPECT_FALSE(checks[i].ended) << "watcher " << i;
        min_samples = std::min(min_samples, checks[i].samples);
        gaps += checks[i].gaps;
        dropped += checks[i].dropped;
    }
    // A minute at 40 Hz, allowing for the first and last partial second.
    EXPECT_GE(min_samples, 2300u);
    // The idle ones are still served.
    for (size_t i = 0; i < idle.size(); i += 37) {
        auto s = idle[i].request({ { "cmd", "status" } });
        ASSERT_TRUE(s);
        EXPECT_EQ((*s)["clients"]["connected"], 256);
        EXPECT_EQ((*s)["clients"]["watching"], 64);
        EXPECT_EQ((*s)["counters"]["dropped_messages"], 0);
    }
    std::printf(
        "64 watchers x 60 s at 40 Hz: at least %llu samples each, %llu gaps, %llu dropped; daemon CPU "
        "%.2f s (%.2f %% of a core), RSS %ld KiB\n",
        static_cast<unsigned long long>(min_samples), static_cast<unsigned long long>(gaps),
        static_cast<unsigned long long>(dropped), cpu, cpu / 60 * 100, d.rss_kib());
}

} // namespace
} // namespace acceld::hardening
