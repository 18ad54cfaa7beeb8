// SPDX-License-Identifier: MIT
// What a sampler's owner waits on: an epoll set holding the sampler's wake-up eventfd and at most one
// event source besides (an interrupt line, a poll timer, a buffer's character device), so that one
// descriptor tells an event loop when the sampler has work. Shared by the ADXL345 and IIO samplers.
#pragma once

#include <cstdint>
#include <optional>

#include "common/status.h"
#include "common/unique_fd.h"

namespace acceld::driver {

class WaitSet {
public:
    WaitSet(); // error() says whether the descriptors could be made
    WaitSet(const WaitSet&) = delete;
    WaitSet& operator=(const WaitSet&) = delete;

    const std::optional<Error>& error() const { return error_; }
    int fd() const { return epoll_.get(); } // readable when wait(0) has something to take
    int wake_fd() const { return wake_.get(); }
    // Makes a blocked wait() return (thread-safe).
    void wake();

    // Waits on `source` (replacing any other); -1 waits on none.
    Status watch(int source);
    int watched() const { return watched_; }

    // Up to timeout_ms; true when the watched source is readable. A wake-up is consumed.
    bool wait(int timeout_ms);

private:
    UniqueFd wake_;
    UniqueFd epoll_;
    int watched_ = -1;
    std::optional<Error> error_;
};

// Milliseconds from `now_ns` to `deadline_ns`, rounded up, at most a minute; 0 when it has passed.
inline int ms_until(int64_t deadline_ns, int64_t now_ns)
{
    if (deadline_ns <= now_ns)
        return 0;
    const int64_t ms = (deadline_ns - now_ns + 999'999) / 1'000'000;
    return static_cast<int>(ms < 60'000 ? ms : 60'000);
}

} // namespace acceld::driver
