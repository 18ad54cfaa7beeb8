// SPDX-License-Identifier: MIT
// accelctl's zero reference and steady readings: `level` (show), `level zero [--level-surface |
// --reversal]`, `level clear`, and `read --average SECONDS`.
#pragma once

#include <CLI/CLI.hpp>

#include "cli/client_commands.h"

namespace acceld::cli {

void add_level_commands(CLI::App& app, ClientOptions& options, int& exit_code);

// `read --average SECONDS`: the STEADY reading; exit 75 when the device was not still.
int cmd_steady_read(const ClientOptions& o, double average_s);

} // namespace acceld::cli
