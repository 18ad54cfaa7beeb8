// SPDX-License-Identifier: MIT
// What acceld says of itself: the STATUS reply (every counter of every room, the configuration in
// force, the calibration and its health, the tilt alarms), the one-line status it gives systemd
// (sd_notify STATUS=, sent only when it changes; it names a raised tilt alarm), and the watchdog, fed
// only while the daemon is healthy.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/calibration_controller.h"
#include "daemon/calibration_store.h"
#include "daemon/client_table.h"
#include "daemon/config.h"
#include "daemon/fanout.h"
#include "daemon/health_watch.h"
#include "daemon/sensor_runtime.h"
#include "daemon/tilt_alarms.h"

namespace acceld::daemon {

// The requests the loop answered (the table counts the lines too long to be requests).
struct RequestCounters {
    uint64_t requests = 0;
    uint64_t bad_requests = 0;
};

class ServiceStatus {
public:
    // Every reference outlives this object; it only reads them.
    ServiceStatus(const Config& config, const SensorRuntime& sensor, const CalibrationStore& store,
        const HealthWatch& health, const CalibrationController& calibration, const ClientTable& clients,
        const Fanout& fanout, const TiltAlarms& alarms, const RequestCounters& requests);

    // When the daemon started (the uptime's origin).
    void start(int64_t now_ns) { start_mono_ns_ = now_ns; }
    int64_t start_ns() const { return start_mono_ns_; }

    // `level`: the zero reference's LEVEL object (the loop's level room owns it).
    nlohmann::json status_json(nlohmann::json level = nullptr) const;

    // Sends STATUS= to systemd when the line changed (or always, when forced).
    void update_line(bool force);

    // How often to notify the watchdog: half of WATCHDOG_USEC when systemd asked for one, else 0.
    int64_t watchdog_period_ns() const;
    // The watchdog's timer fired: notify if healthy, else owe the notification.
    void on_watchdog();
    // Pays a notification withheld for a passing fault, once the daemon is healthy again.
    void pay_owed_watchdog();

    // Samples arrived recently enough for the configured rate.
    bool samples_flowing() const;

private:
    bool healthy() const;

    const Config& config_;
    const SensorRuntime& sensor_;
    const CalibrationStore& store_;
    const HealthWatch& health_;
    const CalibrationController& calibration_;
    const ClientTable& clients_;
    const Fanout& fanout_;
    const TiltAlarms& alarms_;
    const RequestCounters& requests_;

    int64_t start_mono_ns_ = 0;
    std::string last_line_;
    bool watchdog_owed_ = false; // the last watchdog tick found the daemon unhealthy
};

} // namespace acceld::daemon
