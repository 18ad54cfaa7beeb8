// SPDX-License-Identifier: MIT
// How accelctl waits on the daemon: a silence is asked about with `status`, so that a daemon that
// waits (for a person, for the sensor) is told from one that is gone; and SIGINT/SIGTERM interrupt a
// wait instead of ending the program, so that a command can clean up or keep what it has.
#pragma once

#include <csignal>
#include <functional>

#include <nlohmann/json.hpp>

#include "common/status.h"
#include "protocol/client_connection.h"

namespace acceld::cli {

// How long a reply may take: the daemon answers within its event loop's next pass, but a loaded board
// (a fit running, swapping) may be seconds late.
inline constexpr int kReplyTimeoutMs = 5000;

// Set by SIGINT and SIGTERM once catch_interrupts() ran.
bool interrupted();
// SIGINT/SIGTERM set interrupted() and interrupt the wait (no SA_RESTART) instead of ending accelctl.
void catch_interrupts();

class PatientWait {
public:
    // Asks `status` after `silence_ms` without an object from the daemon. The connection outlives this.
    PatientWait(protocol::ClientConnection& conn, int silence_ms);

    // What the caller makes of the daemon's answer during a silence: continue (an ok Status), or stop
    // (the error is what next() returns).
    using OnSilence = std::function<Status(const nlohmann::json& status)>;

    // The next object other than the answers to its own `status` requests, waiting as long as the
    // daemon answers them (each answer goes to `on_silence`). ETIMEDOUT when the daemon answers
    // nothing within kReplyTimeoutMs of being asked; EINTR on an interrupt; ECONNRESET when it closed.
    Result<nlohmann::json> next(const OnSilence& on_silence);

    // Seconds since the last object the daemon sent (a status answer included).
    double silent_s() const;
    // Seconds since the last object returned by next(): how long the daemon has said nothing else.
    double quiet_s() const;

private:
    protocol::ClientConnection& conn_;
    int silence_ms_;
    bool asked_ = false;
    int64_t last_object_ns_;
    int64_t last_returned_ns_;
};

} // namespace acceld::cli
