// SPDX-License-Identifier: MIT
// See option_checks.h.
#include "cli/option_checks.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>

namespace acceld::cli {
namespace {

std::string shortest(double v)
{
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.10g", v);
    return buf;
}

// The whole text as a double (strtod's forms: 1e3, 0x10, nan, inf), or nothing.
std::optional<double> parse_double(const std::string& text)
{
    if (text.empty())
        return std::nullopt;
    errno = 0;
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (end != text.c_str() + text.size())
        return std::nullopt;
    return v;
}

// What was given, cut for the message: an argument may be any length.
std::string given(const std::string& input)
{
    return input.size() <= 40 ? input
                              : input.substr(0, 40) + "... (" + std::to_string(input.size()) + " characters)";
}

} // namespace

CLI::Validator number_in(double lo, double hi)
{
    const std::string range = "from " + shortest(lo) + " to " + shortest(hi);
    return CLI::Validator(
        [lo, hi, range](std::string& input) -> std::string {
            const auto v = parse_double(input);
            // Written so that NaN fails: a NaN is not >= anything.
            if (v && std::isfinite(*v) && *v >= lo && *v <= hi)
                return {};
            return "must be a number " + range + " (got " + given(input) + ")";
        },
        "NUMBER " + range);
}

CLI::Validator whole_number_in(long long lo, unsigned long long hi)
{
    const std::string range = "from " + std::to_string(lo) + " to " + std::to_string(hi);
    return CLI::Validator(
        [lo, hi, range](std::string& input) -> std::string {
            // Digits only, an optional sign: no spaces, no fraction, no exponent, no hexadecimal.
            const bool negative = !input.empty() && input.front() == '-';
            const char* digits
                = input.c_str() + (negative || (!input.empty() && input.front() == '+') ? 1 : 0);
            bool whole = *digits != '\0';
            for (const char* p = digits; *p != '\0'; ++p)
                whole = whole && *p >= '0' && *p <= '9';
            if (whole) {
                errno = 0;
                const unsigned long long magnitude = std::strtoull(digits, nullptr, 10);
                const bool in_range = errno == 0
                    && (negative ? lo < 0 && magnitude <= static_cast<unsigned long long>(-(lo + 1)) + 1
                                 : magnitude <= hi
                                && (lo <= 0 || magnitude >= static_cast<unsigned long long>(lo)));
                if (in_range)
                    return {};
            }
            return "must be a whole number " + range + " (got " + given(input) + ")";
        },
        "INTEGER " + range);
}

} // namespace acceld::cli
