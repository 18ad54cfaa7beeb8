// SPDX-License-Identifier: MIT
// timerfd behind InterruptSource.
#include "driver/timer_pacer.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <ctime>

#include <sys/timerfd.h>
#include <unistd.h>

namespace acceld::driver {

Result<std::unique_ptr<TimerPacer>> TimerPacer::create(double hz)
{
    if (!(hz > 0) || !std::isfinite(hz))
        return Error(EINVAL, "timer rate must be positive");
    UniqueFd fd(timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC));
    if (!fd.valid())
        return Error::from_errno(errno, "timerfd_create");
    const auto period_ns = std::max<int64_t>(1, static_cast<int64_t>(std::llround(1e9 / hz)));
    itimerspec spec {};
    spec.it_interval.tv_sec = static_cast<time_t>(period_ns / 1'000'000'000);
    spec.it_interval.tv_nsec = static_cast<long>(period_ns % 1'000'000'000);
    spec.it_value = spec.it_interval;
    if (timerfd_settime(fd.get(), 0, &spec, nullptr) < 0)
        return Error::from_errno(errno, "timerfd_settime");
    char name[48];
    std::snprintf(name, sizeof name, "timer %.4g Hz", hz);
    return std::unique_ptr<TimerPacer>(new TimerPacer(std::move(fd), hz, name));
}

TimerPacer::TimerPacer(UniqueFd fd, double hz, std::string name)
    : fd_(std::move(fd))
    , hz_(hz)
    , name_(std::move(name))
{
}

Result<std::optional<int64_t>> TimerPacer::consume()
{
    uint64_t expirations = 0;
    const ssize_t n = ::read(fd_.get(), &expirations, sizeof expirations);
    if (n < 0) {
        if (errno == EAGAIN)
            return std::optional<int64_t> {};
        return Error::from_errno(errno, "reading " + name_);
    }
    if (expirations > 1)
        missed_ += expirations - 1;
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return std::optional<int64_t>(static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec);
}

} // namespace acceld::driver
