// SPDX-License-Identifier: MIT
// accelctl noise: see noise_command.cpp.
#pragma once

#include <CLI/CLI.hpp>

#include "cli/client_commands.h"

namespace acceld::cli {

// Registers the "noise" subcommand on `app`; `client` gives the socket for --duration. When it runs,
// its exit status goes to `exit_code`.
CLI::App* add_noise_command(CLI::App& app, ClientOptions& client, int& exit_code);

} // namespace acceld::cli
