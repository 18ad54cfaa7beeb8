// SPDX-License-Identifier: MIT
// See wait_set.h.
#include "driver/wait_set.h"

#include <algorithm>
#include <cerrno>

#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <unistd.h>

namespace acceld::driver {

WaitSet::WaitSet()
    : wake_(eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC))
    , epoll_(epoll_create1(EPOLL_CLOEXEC))
{
    if (!wake_.valid()) {
        error_ = Error::from_errno(errno, "eventfd");
        return;
    }
    if (!epoll_.valid()) {
        error_ = Error::from_errno(errno, "epoll_create1");
        return;
    }
    epoll_event ev {};
    ev.events = EPOLLIN;
    ev.data.fd = wake_.get();
    if (epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, wake_.get(), &ev) != 0)
        error_ = Error::from_errno(errno, "epoll_ctl");
}

void WaitSet::wake()
{
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_.get(), &one, sizeof one);
}

Status WaitSet::watch(int source)
{
    if (source == watched_)
        return {};
    epoll_event ev {};
    ev.events = EPOLLIN;
    if (watched_ >= 0) {
        ev.data.fd = watched_;
        if (epoll_ctl(epoll_.get(), EPOLL_CTL_DEL, watched_, &ev) != 0 && errno != EBADF && errno != ENOENT)
            return Error::from_errno(errno, "epoll_ctl");
        watched_ = -1;
    }
    if (source >= 0) {
        ev.data.fd = source;
        if (epoll_ctl(epoll_.get(), EPOLL_CTL_ADD, source, &ev) != 0)
            return Error::from_errno(errno, "epoll_ctl");
        watched_ = source;
    }
    return {};
}

bool WaitSet::wait(int timeout_ms)
{
    epoll_event events[2];
    const int n = epoll_wait(epoll_.get(), events, 2, std::max(0, timeout_ms));
    bool ready = false;
    for (int i = 0; i < n; ++i) {
        if (events[i].data.fd == wake_.get()) {
            uint64_t count = 0;
            [[maybe_unused]] const ssize_t r = ::read(wake_.get(), &count, sizeof count);
        } else {
            ready = true;
        }
    }
    return ready;
}

} // namespace acceld::driver
