// SPDX-License-Identifier: MIT
// See service_status.h.
#include "daemon/service_status.h"

#include <algorithm>

#include <systemd/sd-daemon.h>

#include "common/clock.h"
#include "daemon/log.h"
#include "protocol/replies.h"

namespace acceld::daemon {

namespace {

int64_t monotonic_ns()
{
    return MonotonicClock().now_ns();
}

} // namespace

ServiceStatus::ServiceStatus(const Config& config, const SensorRuntime& sensor, const CalibrationStore& store,
    const HealthWatch& health, const CalibrationController& calibration, const ClientTable& clients,
    const Fanout& fanout, const TiltAlarms& alarms, const RequestCounters& requests)
    : config_(config)
    , sensor_(sensor)
    , store_(store)
    , health_(health)
    , calibration_(calibration)
    , clients_(clients)
    , fanout_(fanout)
    , alarms_(alarms)
    , requests_(requests)
{
}

nlohmann::json ServiceStatus::status_json(nlohmann::json level) const
{
    protocol::StatusReport r;
    r.level = std::move(level);
    clients_.for_each([&](const Client& c) {
        r.clients_watching += c.watching ? 1 : 0;
        r.clients_native += c.watching && c.native ? 1 : 0;
        r.clients_alarms += c.watching && c.alarms ? 1 : 0;
    });
    r.alarms = alarms_.report();
    r.max_native_watchers = config_.socket.max_native_watchers;
    r.raw_published = fanout_.raw_published();
    r.raw_missed_by_daemon = fanout_.raw_missed();
    r.uptime_s = static_cast<double>(monotonic_ns() - start_mono_ns_) / 1e9;
    r.simulated = sensor_.simulated() || sensor_.replaying();
    r.rate_hz = config_.sensor.rate_hz;
    r.sensor = sensor_.status_json();
    r.calibration = store_.to_json();
    r.calibration["health"]
        = protocol::health_object(health_.report(), static_cast<double>(unix_offset_ns()) / 1e9);
    r.session = calibration_.report();
    r.clients_connected = clients_.size();
    r.max_clients = config_.socket.max_clients;
    r.clients_accepted = clients_.accepted();
    r.clients_refused = clients_.listener().refused();
    r.clients_idle_closed = clients_.idle_closed();
    r.accept_failures = clients_.listener().failures();
    r.admin_group = config_.socket.admin_group;
    r.admin_group_exists = clients_.admin_group_exists();
    r.admin_reserve = clients_.admin_reserve();
    r.idle_timeout_s = config_.socket.idle_timeout_s;
    r.published = fanout_.published();
    r.missed_by_daemon = fanout_.missed();
    r.dropped_messages = fanout_.dropped();
    r.requests = requests_.requests;
    r.bad_requests = requests_.bad_requests + clients_.lines_too_long();
    r.bus = config_.sensor.bus;
    r.range_g = config_.sensor.range_g;
    r.full_resolution = config_.sensor.full_resolution;
    r.mount_matrix = config_.sensor.mount_matrix;
    r.gravity = config_.sensor.gravity;
    r.socket = config_.socket.path;
    r.state_dir = config_.state_dir;
    r.client_queue_bytes = config_.socket.client_queue_bytes;
    return protocol::status_object(r);
}

bool ServiceStatus::samples_flowing() const
{
    const auto& last = fanout_.last_sample();
    if (!last)
        return false;
    const int64_t limit
        = std::max<int64_t>(2 * kNsPerSecond, 5 * kNsPerSecond / std::max(1, config_.sensor.rate_hz));
    return monotonic_ns() - last->mono_ns < limit;
}

void ServiceStatus::update_line(bool force)
{
    std::string line = "sensor " + sensor_.state();
    if (sensor_.data_stuck())
        line += ", data stuck";
    else if (samples_flowing())
        line += " at " + std::to_string(config_.sensor.rate_hz) + " Hz";
    line += store_.active() ? ", calibrated" : ", uncalibrated";
    if (store_.active() && health_.report().verdict == calib::HealthVerdict::kDrifted)
        line += " (drifted: run accelctl calibrate)";
    const size_t clients = clients_.size();
    line += ", " + std::to_string(clients) + " client" + (clients == 1 ? "" : "s");
    if (calibration_.running())
        line += ", calibration running";
    if (const std::string raised = alarms_.raised(); !raised.empty())
        line += ", tilt alarm raised: " + raised;
    if (!force && line == last_line_)
        return;
    last_line_ = line;
    sd_notify(0, ("STATUS=" + line).c_str());
}

// ----- the watchdog ---------------------------------------------------------------------------

int64_t ServiceStatus::watchdog_period_ns() const
{
    uint64_t usec = 0;
    if (sd_watchdog_enabled(0, &usec) <= 0 || usec == 0)
        return 0;
    log::info("watchdog: notifying every " + std::to_string(usec / 2000) + " ms while samples flow");
    return static_cast<int64_t>(usec) * 1000 / 2;
}

// Only a daemon whose samples flow and carry measurements (or that knows the sensor is absent) is
// healthy: a sampler in fault (wrong DEVID, a bus that times out), repeated identical samples or samples
// that stopped for no known reason are faults a restart may cure.
bool ServiceStatus::healthy() const
{
    if (sensor_.absent())
        return true;
    return sensor_.state() != "fault" && samples_flowing() && !sensor_.data_stuck();
}

void ServiceStatus::on_watchdog()
{
    watchdog_owed_ = !healthy();
    if (!watchdog_owed_)
        sd_notify(0, "WATCHDOG=1");
}

// A notification withheld for a passing fault (a re-init takes milliseconds) is paid on the next status
// tick, so that one unlucky tick does not leave the watchdog a whole period short.
void ServiceStatus::pay_owed_watchdog()
{
    if (watchdog_owed_ && healthy()) {
        sd_notify(0, "WATCHDOG=1");
        watchdog_owed_ = false;
    }
}

} // namespace acceld::daemon
