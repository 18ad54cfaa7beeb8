// SPDX-License-Identifier: MIT
// accelctl: the command-line client of acceld, the offline tools (probe, fit, noise) and the fleet view.
// g++ 12 reports a false "potential null pointer dereference" in the std::string code that CLI11's
// option parsing inlines here; the pragma covers the headers parsed first, where it points.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include "cli/client_commands.h"
#include "cli/fit_command.h"
#include "cli/noise_command.h"
#include "cli/probe_command.h"
#include "mqtt/fleet_command.h"

int main(int argc, char** argv)
{
    CLI::App app { "accelctl: read, watch and calibrate the ADXL345 tilt sensor served by acceld" };
    app.require_subcommand(1);
    int exit_code = 0;
    acceld::cli::ClientOptions client;
    acceld::cli::add_client_commands(app, client, exit_code);
    acceld::cli::add_probe_command(app, exit_code);
    acceld::cli::add_fit_command(app, exit_code);
    acceld::cli::add_noise_command(app, client, exit_code);
    acceld::mqtt::add_fleet_command(app, exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 64; // EX_USAGE
    }
    return exit_code;
}
