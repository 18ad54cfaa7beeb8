// SPDX-License-Identifier: MIT
// accelctl probe: see probe_command.cpp.
#pragma once

#include <CLI/CLI.hpp>

namespace acceld::cli {

// Registers the "probe" subcommand on `app`; when it runs, its exit status goes to `exit_code`.
CLI::App* add_probe_command(CLI::App& app, int& exit_code);

}  // namespace acceld::cli
