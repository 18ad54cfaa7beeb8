// SPDX-License-Identifier: MIT
// Shared by the load tests: reads the SAMPLE streams of many watching clients at once and checks that
// each one's sequence numbers are continuous (nothing lost, nothing dropped).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <poll.h>

#include "tests/hardening/daemon_harness.h"

namespace acceld::hardening {

struct StreamCheck {
    uint64_t samples = 0;
    uint64_t gaps = 0; // a seq that did not follow the previous one: lost between the ring and here
    uint64_t sensor_gaps = 0; // a jump the sampler flagged ("gap"): samples lost at the device, counted
                              // in status, not by the delivery
    uint64_t dropped = 0; // sum of "dropped" fields
    uint64_t first_seq = 0;
    uint64_t last_seq = 0;
    bool ended = false; // the daemon closed the stream
    std::vector<std::string> other; // non-SAMPLE objects
};

// Reads every client in `watchers` for `ms` milliseconds.
inline void read_streams(std::vector<Client>& watchers, std::vector<StreamCheck>& checks, int ms)
{
    checks.resize(watchers.size());
    std::vector<pollfd> fds(watchers.size());
    std::vector<std::string> lines;
    const int64_t deadline = monotonic_ns() + static_cast<int64_t>(ms) * 1'000'000;
    while (monotonic_ns() < deadline) {
        for (size_t i = 0; i < watchers.size(); ++i)
            fds[i] = { watchers[i].fd(), POLLIN, 0 };
        if (::poll(fds.data(), fds.size(), 100) <= 0)
            continue;
        for (size_t i = 0; i < watchers.size(); ++i) {
            if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR)))
                continue;
            lines.clear();
            if (!watchers[i].drain_lines(lines))
                checks[i].ended = true;
            for (const auto& line : lines) {
                json j = json::parse(line, nullptr, false);
                if (j.is_discarded() || j.value("class", "") != "SAMPLE") {
                    checks[i].other.push_back(line);
                    continue;
                }
                const uint64_t seq = j.value("seq", uint64_t { 0 });
                StreamCheck& c = checks[i];
                if (c.samples == 0)
                    c.first_seq = seq;
                else if (seq != c.last_seq + 1 && j.value("gap", false))
                    ++c.sensor_gaps;
                else if (seq != c.last_seq + 1)
                    ++c.gaps;
                c.last_seq = seq;
                ++c.samples;
                c.dropped += j.value("dropped", uint64_t { 0 });
            }
        }
    }
}

} // namespace acceld::hardening
