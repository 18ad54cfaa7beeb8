// SPDX-License-Identifier: MIT
// See text.h.
#include "mqtt/text.h"

#include <cstdint>
#include <cstdio>

namespace acceld::mqtt {
namespace {

// The length of the well-formed UTF-8 sequence at s[i] and its code point, or 0 when it is not one.
size_t sequence_at(std::string_view s, size_t i, uint32_t& cp)
{
    const auto b0 = static_cast<uint8_t>(s[i]);
    if (b0 < 0x80) {
        cp = b0;
        return 1;
    }
    size_t n;
    uint32_t min;
    if ((b0 & 0xE0) == 0xC0) {
        n = 2;
        cp = b0 & 0x1F;
        min = 0x80;
    } else if ((b0 & 0xF0) == 0xE0) {
        n = 3;
        cp = b0 & 0x0F;
        min = 0x800;
    } else if ((b0 & 0xF8) == 0xF0) {
        n = 4;
        cp = b0 & 0x07;
        min = 0x10000;
    } else {
        return 0;
    }
    if (i + n > s.size())
        return 0;
    for (size_t k = 1; k < n; ++k) {
        const auto b = static_cast<uint8_t>(s[i + k]);
        if ((b & 0xC0) != 0x80)
            return 0;
        cp = (cp << 6) | (b & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
        return 0;
    return n;
}

bool is_control(uint32_t cp)
{
    return cp < 0x20 || cp == 0x7F || (cp >= 0x80 && cp <= 0x9F);
}

} // namespace

bool valid_utf8(std::string_view s)
{
    uint32_t cp = 0;
    for (size_t i = 0; i < s.size();) {
        const size_t n = sequence_at(s, i, cp);
        if (n == 0)
            return false;
        i += n;
    }
    return true;
}

bool has_control(std::string_view s)
{
    uint32_t cp = 0;
    for (size_t i = 0; i < s.size();) {
        const size_t n = sequence_at(s, i, cp);
        if (n != 0 && is_control(cp))
            return true;
        i += n == 0 ? 1 : n;
    }
    return false;
}

std::string quote(std::string_view s, size_t max_chars)
{
    std::string out = "\"";
    uint32_t cp = 0;
    size_t i = 0;
    size_t shown = 0;
    for (; i < s.size() && shown < max_chars; ++shown) {
        const size_t n = sequence_at(s, i, cp);
        if (n == 0 || is_control(cp)) {
            const auto b = static_cast<uint8_t>(s[i]);
            if (b == '\t')
                out += "\\t";
            else if (b == '\n')
                out += "\\n";
            else if (b == '\r')
                out += "\\r";
            else {
                char hex[8];
                std::snprintf(hex, sizeof hex, "\\x%02X", b);
                out += hex;
            }
            i += n == 0 ? 1 : n; // a C1 control is two bytes: both said by the first
            continue;
        }
        if (cp == '"' || cp == '\\')
            out += '\\';
        out.append(s.substr(i, n));
        i += n;
    }
    if (i < s.size())
        return out + "...\" (" + std::to_string(s.size()) + " bytes)";
    return out + "\"";
}

std::string printable(std::string_view s, size_t max_columns)
{
    const bool cut = display_width(s) > max_columns;
    const size_t keep = cut ? (max_columns > 3 ? max_columns - 3 : 0) : max_columns;
    std::string out;
    uint32_t cp = 0;
    size_t cols = 0;
    for (size_t i = 0; i < s.size() && cols < keep; ++cols) {
        const size_t n = sequence_at(s, i, cp);
        if (n == 0 || is_control(cp)) {
            out += '?';
            i += n == 0 ? 1 : n;
            continue;
        }
        out.append(s.substr(i, n));
        i += n;
    }
    return cut ? out + "..." : out;
}

size_t display_width(std::string_view s)
{
    uint32_t cp = 0;
    size_t cols = 0;
    for (size_t i = 0; i < s.size(); ++cols) {
        const size_t n = sequence_at(s, i, cp);
        i += n == 0 ? 1 : n;
    }
    return cols;
}

} // namespace acceld::mqtt
