// SPDX-License-Identifier: MIT
// See log.h. The prefix values are systemd/sd-daemon.h's SD_ERR ... SD_DEBUG.
#include "daemon/log.h"

#include <atomic>
#include <string>

#include <systemd/sd-daemon.h>
#include <unistd.h>

namespace acceld::daemon::log {
namespace {
std::atomic<int> g_level { static_cast<int>(LogLevel::kInfo) };

const char* prefix(LogLevel level)
{
    switch (level) {
    case LogLevel::kError:
        return SD_ERR;
    case LogLevel::kWarning:
        return SD_WARNING;
    case LogLevel::kNotice:
        return SD_NOTICE;
    case LogLevel::kInfo:
        return SD_INFO;
    case LogLevel::kDebug:
        return SD_DEBUG;
    }
    return SD_INFO;
}
} // namespace

void set_level(LogLevel l)
{
    g_level.store(static_cast<int>(l), std::memory_order_relaxed);
}
LogLevel level()
{
    return static_cast<LogLevel>(g_level.load(std::memory_order_relaxed));
}

void write(LogLevel l, std::string_view message)
{
    if (static_cast<int>(l) > g_level.load(std::memory_order_relaxed))
        return;
    std::string line(prefix(l));
    line.append(message);
    line.push_back('\n');
    // One write per line so that lines from the sampler and the main thread never interleave.
    const ssize_t n = ::write(STDERR_FILENO, line.data(), line.size());
    (void)n;
}

} // namespace acceld::daemon::log
