// SPDX-License-Identifier: MIT
// accelctl-fleet: `accelctl fleet`, the MQTT view of every board, in a program of its own so that only it
// loads libmosquitto and OpenSSL. accelctl runs it in its place as `accelctl fleet ARGS...`.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include "mqtt/fleet_command.h"

int main(int argc, char** argv)
{
    CLI::App app { "accelctl fleet: the boards publishing through acceld-mqtt on a broker", "accelctl" };
    app.require_subcommand(1);
    int exit_code = 0;
    acceld::mqtt::add_fleet_command(app, exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 64; // EX_USAGE
    }
    return exit_code;
}
