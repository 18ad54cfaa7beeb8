// SPDX-License-Identifier: MIT
// A client's side of the socket (accelctl's, a bridge's): connect, send one request a line, read the
// daemon's objects.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "common/status.h"
#include "common/unique_fd.h"

namespace acceld::protocol {

// The socket to use: --socket, else $ACCELD_SOCKET, else /run/acceld/acceld.sock.
std::string default_socket_path();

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
    explicit ClientConnection(UniqueFd fd)
        : fd_(std::move(fd))
    {
    }

    UniqueFd fd_;
    std::string buffer_;
    std::string last_line_;
    nlohmann::json version_;
};

} // namespace acceld::protocol
