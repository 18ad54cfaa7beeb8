// SPDX-License-Identifier: MIT
// Property checks for the fuzz harnesses: a violated property aborts, which libFuzzer reports as a crash
// and saves the input that caused it.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace acceld::fuzz {

[[noreturn]] inline void property_failed(
    const char* what, const char* file, int line, std::string_view detail)
{
    std::fprintf(stderr, "%s:%d: property violated: %s\n  %.*s\n", file, line, what,
        static_cast<int>(detail.size()), detail.data());
    std::abort();
}

} // namespace acceld::fuzz

// Checks `cond`; `detail` (a std::string_view-convertible value) is printed when it does not hold.
#define FUZZ_CHECK(cond, detail)                                                                             \
    do {                                                                                                     \
        if (!(cond))                                                                                         \
            ::acceld::fuzz::property_failed(#cond, __FILE__, __LINE__, (detail));                            \
    } while (0)
