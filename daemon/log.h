// SPDX-License-Identifier: MIT
// Logging to stderr with sd-daemon priority prefixes ("<3>" ...), so journald keeps each line's level.
#pragma once

#include <string_view>

#include "daemon/config.h"

namespace acceld::daemon::log {

void set_level(LogLevel level);
LogLevel level();

// Writes "<N>message\n" to stderr in one write, when `level` is enabled.
void write(LogLevel level, std::string_view message);

inline void error(std::string_view m)
{
    write(LogLevel::kError, m);
}
inline void warning(std::string_view m)
{
    write(LogLevel::kWarning, m);
}
inline void notice(std::string_view m)
{
    write(LogLevel::kNotice, m);
}
inline void info(std::string_view m)
{
    write(LogLevel::kInfo, m);
}
inline void debug(std::string_view m)
{
    write(LogLevel::kDebug, m);
}

} // namespace acceld::daemon::log
