// SPDX-License-Identifier: MIT
// accelctl fit: see fit_command.cpp.
#pragma once

#include <CLI/CLI.hpp>

namespace acceld::cli {

// Registers the "fit" subcommand on `app`; when it runs, its exit status goes to `exit_code`.
CLI::App* add_fit_command(CLI::App& app, int& exit_code);

}  // namespace acceld::cli
