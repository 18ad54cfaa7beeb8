// SPDX-License-Identifier: MIT
// accelctl's exit statuses (sysexits.h's values) and how daemon errors map onto them.
#pragma once

#include <string>

#include "common/status.h"

namespace acceld::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 64; // EX_USAGE
inline constexpr int kExitDataErr = 65; // EX_DATAERR: a calibration the data could not support
inline constexpr int kExitNoInput = 66; // EX_NOINPUT
inline constexpr int kExitUnavailable = 69; // EX_UNAVAILABLE
inline constexpr int kExitCantCreate = 73; // EX_CANTCREAT
inline constexpr int kExitTempFail = 75; // EX_TEMPFAIL
inline constexpr int kExitNoPerm = 77; // EX_NOPERM
inline constexpr int kExitInterrupted = 130;

// The exit status for an ERROR object's "code".
int exit_code_for(const std::string& code);

// Exit status for a failed connect.
int exit_code_for_connect(const Error& error);

// Exit status for an input file that could not be loaded: 66 when the path leads to no file that can be
// opened (missing, unreadable, a loop of symbolic links, a file where a directory should be, too long),
// else 65 (what it holds is not a recording).
int exit_code_for_input(const Error& error);

} // namespace acceld::cli
