// SPDX-License-Identifier: MIT
// Text from outside (settings, topics, payloads) checked before use and made safe to echo: a log line
// or a terminal gets at most a short excerpt, with control characters and invalid UTF-8 escaped.
#pragma once

#include <string>
#include <string_view>

namespace acceld::mqtt {

// Whether `s` is well-formed UTF-8 (no overlong forms, no surrogates, nothing past U+10FFFF).
bool valid_utf8(std::string_view s);

// Whether `s` holds a C0 control character, DEL, or a C1 control character (U+0080..U+009F).
bool has_control(std::string_view s);

// `s` quoted for a message: control characters and invalid bytes as \t, \n, \xNN, cut after
// `max_chars` with the size said: "\"abc...\" (70000 bytes)".
std::string quote(std::string_view s, size_t max_chars = 60);

// `s` for one cell of a terminal table: control characters and invalid bytes as '?', cut to
// `max_columns` code points with "..." at the end.
std::string printable(std::string_view s, size_t max_columns);

// Code points of `s` (its width on a terminal, near enough for names); invalid bytes count one each.
size_t display_width(std::string_view s);

} // namespace acceld::mqtt
