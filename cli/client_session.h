// SPDX-License-Identifier: MIT
// What accelctl's daemon commands share (defined in client_commands.cpp): a connection to the socket,
// one request and its answer, errors turned into exit statuses (Ctrl-C and the waits: daemon_wait.h).
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cli/client_commands.h"
#include "cli/daemon_wait.h"
#include "common/status.h"
#include "protocol/client_connection.h"
#include "protocol/protocol.h"

namespace acceld::cli {

// A request with no fields but its command.
nlohmann::json request_for(protocol::Request::Cmd cmd);

struct Session {
    std::optional<protocol::ClientConnection> conn;
    int failure = 0; // the exit status when conn is empty
};
Session open(const ClientOptions& o);

// Prints an ERROR object (and, with --json, its line) and returns its exit status.
int report_error(const nlohmann::json& j, const ClientOptions& o, const std::string& line);
int report_io(const Error& e);
// Sends `req` and waits for the first object of class `want` (or an ERROR).
int request(const ClientOptions& o, const nlohmann::json& req, const char* want, nlohmann::json& out);

// j[key][i] or j[key] as a number, NaN when absent.
double num(const nlohmann::json& j, const char* key, size_t i);
double num(const nlohmann::json& j, const char* key);

} // namespace acceld::cli
