// SPDX-License-Identifier: MIT
// The zero-reference lifecycle of the daemon: one level session at a time, owned by the administrator
// who asked for it; its captures solved under the calibration in force (calib/tilt_reference.h), saved
// by the level store and applied to every reading. With the simulated sensor the session turns the
// simulated device itself for the reversal.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "daemon/calibration_controller.h"
#include "daemon/calibration_store.h"
#include "daemon/config.h"
#include "daemon/level_session.h"
#include "daemon/level_store.h"
#include "daemon/sensor_runtime.h"
#include "protocol/protocol.h"

namespace acceld::daemon {

class LevelController {
public:
    // Every reference outlives the controller; `clients` delivers to clients by id.
    LevelController(const Config& config, SensorRuntime& sensor, const CalibrationStore& calibration,
        LevelStore& level, CalibrationClients& clients);

    bool running() const { return session_ != nullptr; }
    bool owned_by(uint64_t client) const { return running() && owner_ == client; }

    // `level_zero` from `client` (an administrator; the caller checked). `samples_ready`: samples flow.
    void start(uint64_t client, const protocol::Request& r, bool samples_ready);
    // `level_cancel`; false when nothing runs (the caller answers).
    bool cancel(uint64_t client);
    void client_gone(uint64_t client);
    void sensor_lost(const std::string& why);
    void on_sample(const driver::Sample& s);

    // For STATUS: whether a session runs, its method and the placements captured.
    protocol::LevelSessionReport report() const;

private:
    void send_progress(const LevelProgress& p);
    void move_simulated_device();
    void finish();

    const Config& config_;
    SensorRuntime& sensor_;
    const CalibrationStore& calibration_;
    LevelStore& level_;
    CalibrationClients& clients_;
    std::unique_ptr<LevelSession> session_;
    uint64_t owner_ = 0;
    int generation_moved_ = 0;
};

} // namespace acceld::daemon
