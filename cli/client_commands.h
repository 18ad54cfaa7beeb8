// SPDX-License-Identifier: MIT
// accelctl's daemon commands: read, watch, status, calibrate, calibration [show|reset|export].
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace acceld::cli {

// Options every daemon command shares (set on the top-level app).
struct ClientOptions {
    std::string socket; // empty: default_socket_path()
    bool json = false;
};

// Registers the commands on `app`; when one runs, its exit status goes to `exit_code`.
void add_client_commands(CLI::App& app, ClientOptions& options, int& exit_code);

} // namespace acceld::cli
