// SPDX-License-Identifier: MIT
// accelctl's side of the socket: connect, send one request a line, read the daemon's objects.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "common/status.h"
#include "driver/unique_fd.h"

namespace acceld::cli {

// sysexits-style exit statuses of accelctl.
inline constexpr int kExitOk = 0;
inline constexpr int kExitDataErr = 65; // a calibration the data could not support
inline constexpr int kExitUsage = 64;
inline constexpr int kExitUnavailable = 69;
inline constexpr int kExitCantCreate = 73;
inline constexpr int kExitTempFail = 75;
inline constexpr int kExitNoPerm = 77;
inline constexpr int kExitInterrupted = 130;

// The socket to use: --socket, else $ACCELD_SOCKET, else /run/acceld/acceld.sock.
std::string default_socket_path();

// The exit status for an ERROR object's "code".
int exit_code_for(const std::string& code);

class ClientConnection {
public:
    // Connects and reads the VERSION banner. Errors keep errno (ENOENT, ECONNREFUSED, EACCES, ...).
    static Result<ClientConnection> connect(const std::string& path);

    Status send(const nlohmann::json& request);
    // The next object, waiting up to timeout_ms (-1: for ever). ETIMEDOUT when none came, EINTR when
    // a signal interrupted the wait, ECONNRESET when the daemon closed the connection.
    Result<nlohmann::json> next(int timeout_ms);
    // The raw text of the last object next() returned (without the newline).
    const std::string& last_line() const { return last_line_; }
    const nlohmann::json& version() const { return version_; }

private:
    explicit ClientConnection(driver::UniqueFd fd)
        : fd_(std::move(fd))
    {
    }

    driver::UniqueFd fd_;
    std::string buffer_;
    std::string last_line_;
    nlohmann::json version_;
};

// Exit status for a failed connect.
int exit_code_for_connect(const Error& error);

} // namespace acceld::cli
