// SPDX-License-Identifier: MIT
// The bridge's connection to acceld's socket, never blocking: a non-blocking Unix socket whose fd goes
// into the bridge's poll set, a line buffer, and the protocol's JSON objects (docs/PROTOCOL.md).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/status.h"
#include "common/unique_fd.h"

namespace acceld::mqtt {

class AcceldLink {
public:
    // Connects (an AF_UNIX connect either succeeds at once or fails). Errors keep errno.
    Status connect(const std::string& path);
    void close();
    bool connected() const { return fd_.valid(); }
    int fd() const { return fd_.get(); }

    // Sends one request line; a full socket buffer (a daemon that stopped reading) is an error.
    Status send(const nlohmann::json& request);
    // Reads what is available and appends every complete object; an error when the daemon closed the
    // connection or sent something that is not JSON. Lines over max_line bytes are an error too.
    Status read_available(std::vector<nlohmann::json>& out);

private:
    UniqueFd fd_;
    std::string buffer_;
    static constexpr size_t kMaxLine = 1 << 20;
};

} // namespace acceld::mqtt
