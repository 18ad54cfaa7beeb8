// SPDX-License-Identifier: MIT
// See exit_codes.h.
#include "cli/exit_codes.h"

#include <cerrno>

namespace acceld::cli {

int exit_code_for(const std::string& code)
{
    if (code == "busy" || code == "too_many_clients")
        return kExitTempFail;
    if (code == "permission")
        return kExitNoPerm;
    if (code == "unavailable")
        return kExitUnavailable;
    if (code == "failed")
        return kExitDataErr;
    return kExitUsage;
}

int exit_code_for_connect(const Error& error)
{
    return error.code() == EACCES || error.code() == EPERM ? kExitNoPerm : kExitUnavailable;
}

int exit_code_for_input(const Error& error)
{
    switch (error.code()) {
    case ENOENT:
    case ENOTDIR:
    case ELOOP:
    case ENAMETOOLONG:
    case EACCES:
    case EPERM:
        return kExitNoInput;
    default:
        return kExitDataErr;
    }
}

} // namespace acceld::cli
