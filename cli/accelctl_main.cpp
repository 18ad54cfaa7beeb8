// SPDX-License-Identifier: MIT
// accelctl: the command-line client of acceld, the offline tools (probe, fit, noise) and the fleet view.
// g++ 12 reports a false "potential null pointer dereference" in the std::string code that CLI11's
// option parsing inlines here; the pragma covers the headers parsed first, where it points.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>
#pragma GCC diagnostic pop

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <unistd.h>

#include "cli/client_commands.h"
#include "cli/fit_command.h"
#include "cli/noise_command.h"
#include "cli/probe_command.h"

namespace {

// accelctl-fleet beside this program (a build tree), else where the package installs it.
std::string fleet_program()
{
    char self[PATH_MAX];
    const ssize_t n = ::readlink("/proc/self/exe", self, sizeof self - 1);
    if (n > 0) {
        std::string beside(self, static_cast<size_t>(n));
        beside = beside.substr(0, beside.rfind('/') + 1) + "accelctl-fleet";
        if (::access(beside.c_str(), X_OK) == 0)
            return beside;
    }
    return ACCELD_LIBEXECDIR "/accelctl-fleet";
}

// `accelctl fleet` is accelctl-fleet, run in this process's place with the same arguments: loading
// libmosquitto and OpenSSL into every accelctl command would cost each a few milliseconds at start.
void add_fleet_command(CLI::App& app, int& exit_code)
{
    auto* fleet = app.add_subcommand("fleet", "show every board publishing through acceld-mqtt on a broker");
    fleet->prefix_command();
    fleet->set_help_flag(); // `accelctl fleet --help` is accelctl-fleet's
    fleet->callback([fleet, &exit_code] {
        const std::string program = fleet_program();
        std::vector<std::string> args { "accelctl", "fleet" };
        for (const std::string& a : fleet->remaining())
            args.push_back(a);
        std::vector<char*> argv;
        for (std::string& a : args)
            argv.push_back(a.data());
        argv.push_back(nullptr);
        std::fflush(stdout);
        ::execv(program.c_str(), argv.data());
        std::fprintf(stderr, "accelctl fleet: cannot run %s: %s\n", program.c_str(), std::strerror(errno));
        exit_code = 69; // EX_UNAVAILABLE
    });
}

} // namespace

int main(int argc, char** argv)
{
    CLI::App app { "accelctl: read, watch and calibrate the ADXL345 tilt sensor served by acceld" };
    app.require_subcommand(1);
    int exit_code = 0;
    acceld::cli::ClientOptions client;
    // An offline command named first is the only one built: the options of every command cost each run
    // about a millisecond at start, and a command's options come after its name (none falls through to
    // accelctl's own). Anything else (a client command, --socket first, --help, a typo) builds them all.
    const std::string_view first = argc > 1 ? argv[1] : "";
    const bool all = first != "probe" && first != "fit" && first != "noise" && first != "fleet";
    if (all)
        acceld::cli::add_client_commands(app, client, exit_code);
    if (all || first == "probe")
        acceld::cli::add_probe_command(app, exit_code);
    if (all || first == "fit")
        acceld::cli::add_fit_command(app, exit_code);
    if (all || first == "noise")
        acceld::cli::add_noise_command(app, client, exit_code);
    if (all || first == "fleet")
        add_fleet_command(app, exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        const int rc = app.exit(e);
        return rc == 0 ? 0 : 64; // EX_USAGE
    }
    return exit_code;
}
