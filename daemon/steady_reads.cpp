// SPDX-License-Identifier: MIT
// See steady_reads.h.
#include "daemon/steady_reads.h"

#include <algorithm>

#include "protocol/replies.h"

namespace acceld::daemon {

// A window whose samples stopped for this long past its end is answered with an ERROR.
constexpr int64_t kSteadyGraceNs = 5'000'000'000;

SteadyReads::SteadyReads(
    const Config& config, const Fanout& fanout, const LevelStore& level, CalibrationClients& clients)
    : config_(config)
    , fanout_(fanout)
    , level_(level)
    , clients_(clients)
{
}

std::string SteadyReads::start(uint64_t client, double average_s, int64_t now_ns)
{
    if (pending_.count(client))
        return protocol::error_line(protocol::ErrorCode::kBusy,
            "a steady read is already running on this connection; wait for its STEADY");
    calib::StillOptions o;
    o.window_s = config_.calibration.still_window_s;
    o.threshold = config_.calibration.still_threshold_g;
    o.drift_floor = o.threshold / 20; // 0.03 degrees at the defaults
    Pending p { average_s, now_ns, -1, -1, false, false, calib::SteadyAccumulator(o) };
    pending_.emplace(client, std::move(p));
    return "";
}

void SteadyReads::on_sample(const driver::Sample& s)
{
    if (pending_.empty())
        return;
    const protocol::Reading r = fanout_.reading(s, true, 0);
    const double period_ns = 1e9 / std::max(1, config_.sensor.rate_hz);
    for (auto it = pending_.begin(); it != pending_.end();) {
        Pending& p = it->second;
        if (s.mono_ns < p.asked_ns) {
            ++it;
            continue;
        }
        if (p.first_ns < 0)
            p.first_ns = s.mono_ns;
        p.last_ns = s.mono_ns;
        p.calibrated = r.calibrated;
        p.referenced = r.reference;
        p.window.add(r.g, s.mono_ns);
        // Full once it holds average_s of samples: first to last plus one period.
        if (static_cast<double>(s.mono_ns - p.first_ns) + period_ns < p.average_s * 1e9 - period_ns / 2) {
            ++it;
            continue;
        }
        protocol::SteadyReply reply;
        reply.average_s = p.average_s;
        reply.tilt = calib::steady_tilt(p.window);
        reply.calibrated = p.calibrated;
        reply.reference = p.referenced;
        if (p.referenced && level_.rotation())
            reply.frame = calib::tilt_of(level_.rotation()->transpose() * reply.tilt.mean_g);
        reply.mono_s = static_cast<double>(p.first_ns) / 1e9;
        reply.end_mono_s = static_cast<double>(p.last_ns) / 1e9;
        const uint64_t client = it->first;
        it = pending_.erase(it);
        clients_.send(client, protocol::to_line(protocol::steady_object(reply)));
    }
}

void SteadyReads::on_tick(int64_t now_ns)
{
    for (auto it = pending_.begin(); it != pending_.end();) {
        const Pending& p = it->second;
        const int64_t due = p.asked_ns + static_cast<int64_t>(p.average_s * 1e9) + kSteadyGraceNs;
        if (now_ns < due) {
            ++it;
            continue;
        }
        const uint64_t client = it->first;
        const size_t got = p.window.count();
        it = pending_.erase(it);
        clients_.send(client,
            protocol::error_line(protocol::ErrorCode::kUnavailable,
                "steady read abandoned: the samples stopped (" + std::to_string(got)
                    + " received); check `accelctl status` and read again"));
    }
}

} // namespace acceld::daemon
