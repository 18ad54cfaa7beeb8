// SPDX-License-Identifier: MIT
// The time source every component takes by injection, so that tests and the simulator control time.
#pragma once

#include <atomic>
#include <cstdint>
#include <ctime>

namespace acceld {

// CLOCK_MONOTONIC nanoseconds (or a stand-in for it).
class Clock {
public:
    virtual ~Clock() = default;
    virtual int64_t now_ns() const = 0;
};

class MonotonicClock final : public Clock {
public:
    int64_t now_ns() const override
    {
        timespec ts {};
        clock_gettime(CLOCK_MONOTONIC, &ts);
        return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    }
};

// Time that moves only when a test says so. Thread-safe so that a sampler thread may read it.
class ManualClock final : public Clock {
public:
    explicit ManualClock(int64_t start_ns = 1'000'000'000)
        : now_(start_ns)
    {
    }
    int64_t now_ns() const override { return now_.load(std::memory_order_acquire); }
    void set_ns(int64_t t) { now_.store(t, std::memory_order_release); }
    void advance_ns(int64_t dt) { now_.fetch_add(dt, std::memory_order_acq_rel); }

private:
    std::atomic<int64_t> now_;
};

inline constexpr int64_t kNsPerSecond = 1'000'000'000;

// CLOCK_REALTIME minus CLOCK_MONOTONIC, now: added to a monotonic time, it gives Unix time.
inline int64_t unix_offset_ns()
{
    timespec real {};
    timespec mono {};
    clock_gettime(CLOCK_REALTIME, &real);
    clock_gettime(CLOCK_MONOTONIC, &mono);
    return (static_cast<int64_t>(real.tv_sec) - mono.tv_sec) * kNsPerSecond + (real.tv_nsec - mono.tv_nsec);
}

} // namespace acceld
