// SPDX-License-Identifier: MIT
// See daemon_wait.h.
#include "cli/daemon_wait.h"

#include <cerrno>

#include "common/clock.h"

namespace acceld::cli {
namespace {

volatile std::sig_atomic_t g_interrupted = 0;

void on_interrupt(int)
{
    g_interrupted = 1;
}

int64_t now_ns()
{
    return MonotonicClock().now_ns();
}

} // namespace

bool interrupted()
{
    return g_interrupted != 0;
}

void catch_interrupts()
{
    struct sigaction sa { };
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

PatientWait::PatientWait(protocol::ClientConnection& conn, int silence_ms)
    : conn_(conn)
    , silence_ms_(silence_ms)
    , last_object_ns_(now_ns())
    , last_returned_ns_(last_object_ns_)
{
}

Result<nlohmann::json> PatientWait::next(const OnSilence& on_silence)
{
    for (;;) {
        auto j = conn_.next(asked_ ? kReplyTimeoutMs : silence_ms_);
        if (!j) {
            if (j.error().code() != ETIMEDOUT || asked_)
                return j.error();
            // Silent: alive and waiting, or gone? Ask.
            if (auto st = conn_.send({ { "cmd", "status" } }); !st)
                return st.error();
            asked_ = true;
            continue;
        }
        last_object_ns_ = now_ns();
        if (asked_ && j->value("class", "") == "STATUS") {
            asked_ = false;
            if (auto st = on_silence(*j); !st)
                return st.error();
            continue;
        }
        last_returned_ns_ = last_object_ns_;
        return j;
    }
}

double PatientWait::silent_s() const
{
    return static_cast<double>(now_ns() - last_object_ns_) / 1e9;
}

double PatientWait::quiet_s() const
{
    return static_cast<double>(now_ns() - last_returned_ns_) / 1e9;
}

} // namespace acceld::cli
