// SPDX-License-Identifier: MIT
// End-to-end test fixture: the real acceld process on a temporary socket and state directory, and a
// client of its real socket.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <sys/types.h>

#include "common/unique_fd.h"

namespace acceld::test {

class TestDaemon {
public:
    // Writes `config_toml` to the temporary directory and starts
    // acceld --config DIR/acceld.toml --socket DIR/acceld.sock --state-dir DIR/state <args>.
    TestDaemon(std::vector<std::string> args, const std::string& config_toml = "");
    // Reuses another daemon's directory (a restart that should find its calibration).
    TestDaemon(const std::string& dir, std::vector<std::string> args, const std::string& config_toml);
    ~TestDaemon();

    // Waits (bounded) until the socket accepts connections; false if the daemon died first.
    bool wait_ready();
    // SIGTERM and wait; returns the exit status (or -1).
    int stop();
    // Waits for the process to exit on its own; the exit status, or -1 if it did not within the bound.
    int wait_exit(int timeout_ms);

    const std::string& dir() const { return dir_; }
    const std::string& socket() const { return socket_; }
    std::string state_dir() const { return dir_ + "/state"; }
    std::string log() const; // its stderr so far
    pid_t pid() const { return pid_; }

private:
    void start(std::vector<std::string> args, const std::string& config_toml);

    std::string dir_;
    std::string socket_;
    pid_t pid_ = -1;
    bool own_dir_ = true;
};

class TestClient {
public:
    // Connects and reads the VERSION banner into version().
    explicit TestClient(const std::string& socket, bool read_banner = true);
    bool connected() const { return fd_.valid(); }
    int fd() const { return fd_.get(); }

    bool send_line(const std::string& line); // appends the newline
    bool send(const nlohmann::json& request) { return send_line(request.dump()); }
    // The next object within timeout_ms, or nullopt (timeout, EOF).
    std::optional<nlohmann::json> next(int timeout_ms = 5000);
    // The next object of class `cls`, skipping others.
    std::optional<nlohmann::json> next_of(const std::string& cls, int timeout_ms = 5000);
    const nlohmann::json& version() const { return version_; }
    bool closed_by_peer(int timeout_ms = 2000);

private:
    UniqueFd fd_;
    std::string buffer_;
    nlohmann::json version_;
};

// Writes state_dir/calibration.json with the coefficients that undo the "level" scenario's error model
// (simulation seed `seed`), for the simulated sensor: the daemon then runs with its true calibration.
void write_true_calibration(const std::string& state_dir, uint64_t seed = 1);

// Runs a program to completion; returns its exit status and captures its stdout (and its stderr, when
// `err` is given).
int run_program(const std::vector<std::string>& argv, std::string* out, int timeout_ms = 120000,
    std::string* err = nullptr);

} // namespace acceld::test
