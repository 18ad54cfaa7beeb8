// SPDX-License-Identifier: MIT
// The listening socket and the accept side of admission: the socket systemd passed (socket activation)
// or one bound at socket.path, a bounded number of accepts per pass of the event loop (a connect flood
// cannot keep the sensor waiting), and, out of descriptors, a spare one that lets the waiting client be
// told and closed, a rest of the socket and one log line per period.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/status.h"
#include "common/unique_fd.h"
#include "daemon/config.h"

namespace acceld::daemon {

// Connections accepted per pass of the event loop.
inline constexpr int kAcceptsPerRound = 8;
// Out of descriptors, the listening socket rests this long before the next accept.
inline constexpr int64_t kAcceptBackoffNs = 100'000'000;
// One log line per period for accept failures, with the count of those it stands for.
inline constexpr int64_t kAcceptLogPeriodNs = 10'000'000'000;

class Listener {
public:
    static Result<std::unique_ptr<Listener>> open(const SocketConfig& config);
    ~Listener(); // removes the socket file it bound
    Listener(const Listener&) = delete;
    Listener& operator=(const Listener&) = delete;

    int fd() const { return fd_.get(); }

    // Accepts up to kAcceptsPerRound waiting connections and hands each to `admit`. False when the
    // socket must rest (out of descriptors) until resume_at_ns(): take it out of the poll set till then.
    bool accept_round(const std::function<void(UniqueFd)>& admit, int64_t now_ns);
    int64_t resume_at_ns() const { return resume_ns_; }

    // Answers a connection that is not admitted with ERROR too_many_clients and the reason.
    void refuse(int fd, const std::string& why);

    uint64_t refused() const { return refused_; }
    uint64_t failures() const { return failures_; } // accepts failed for want of descriptors or memory

private:
    Listener(UniqueFd fd, std::string bound_path);
    bool refuse_with_spare(int64_t now_ns);
    void failed(int error, int64_t now_ns);

    UniqueFd fd_;
    std::string bound_path_; // removed at exit when this process created it
    UniqueFd spare_; // held open so that one descriptor is left to refuse with
    int64_t resume_ns_ = 0;
    int64_t logged_ns_ = -1;
    uint64_t unlogged_ = 0;
    uint64_t refused_ = 0;
    uint64_t failures_ = 0;
};

} // namespace acceld::daemon
