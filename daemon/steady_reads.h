// SPDX-License-Identifier: MIT
// Steady readings (read with average_s): each asking client's window of the samples that come after
// its request, the readings as SAMPLE gives them (calibration and zero reference applied, through
// Fanout::reading), answered with a STEADY object once the window is full: the mean angles with their
// standard errors and whether the device stayed still (calib/steady_reading.h).
#pragma once

#include <cstdint>
#include <map>
#include <string>

#include "calib/steady_reading.h"
#include "daemon/calibration_controller.h"
#include "daemon/config.h"
#include "daemon/fanout.h"
#include "daemon/level_store.h"
#include "driver/sample.h"

namespace acceld::daemon {

class SteadyReads {
public:
    // Every reference outlives the room.
    SteadyReads(
        const Config& config, const Fanout& fanout, const LevelStore& level, CalibrationClients& clients);

    // `read` with average_s from `client`: an ERROR line to answer with, or "" (the STEADY comes later).
    std::string start(uint64_t client, double average_s, int64_t now_ns);
    void on_sample(const driver::Sample& s);
    // Once a second: a window whose samples stopped is answered with an ERROR.
    void on_tick(int64_t now_ns);
    void client_gone(uint64_t client) { pending_.erase(client); }
    bool pending(uint64_t client) const { return pending_.count(client) > 0; }
    size_t count() const { return pending_.size(); }

private:
    struct Pending {
        double average_s = 0;
        int64_t asked_ns = 0;
        int64_t first_ns = -1;
        int64_t last_ns = -1;
        bool calibrated = false;
        bool referenced = false;
        calib::SteadyAccumulator window;
    };

    const Config& config_;
    const Fanout& fanout_;
    const LevelStore& level_;
    CalibrationClients& clients_;
    std::map<uint64_t, Pending> pending_;
};

} // namespace acceld::daemon
