// SPDX-License-Identifier: MIT
// `accelctl fleet`: subscribes to the boards' topics on a broker and shows the fleet (fleet_view.h).
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "mqtt/bridge_config.h"

namespace acceld::mqtt {

struct FleetOptions {
    BrokerSettings broker;
    std::string pattern = "acceld/+";
    bool json = false; // print one JSON array after `wait_s` and exit
    bool once = false; // print one table after `wait_s` and exit
    double wait_s = 2.0; // time to gather the retained topics and a tilt from each board, once connected
    double connect_timeout_s = 10.0; // a broker that has not accepted the connection by then is unreachable
    double refresh_s = 1.0; // live table refresh
};

// Runs the view; the exit status (0, 64 bad options, 69 broker unreachable, 77 refused credentials).
int run_fleet(FleetOptions options);

// Registers `fleet` on accelctl's app; its exit status goes to `exit_code`.
void add_fleet_command(CLI::App& app, int& exit_code);

} // namespace acceld::mqtt
