// SPDX-License-Identifier: MIT
// Fuzzes libacceld's reader of the daemon's lines (libacceld/line_parser.c) with the bytes of one line,
// and checks it against nlohmann::json, a reader written independently. Properties: no read outside
// the line (AddressSanitizer), the two agree on whether the line is a JSON object (but for nesting
// deeper than the library's bound, and numbers beyond a double's range), an accepted SAMPLE is finite and has
// the values nlohmann reads, and decoded strings are nlohmann's, cut on a character boundary when the buffer
// is short.
#include <clocale>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include <locale.h>
#include <nlohmann/json.hpp>

#include "fuzz/fuzz_check.h"
#include "libacceld/line_parser.h"

using json = nlohmann::json;

namespace {

locale_t c_locale()
{
    static const locale_t loc = newlocale(LC_NUMERIC_MASK, "C", static_cast<locale_t>(nullptr));
    return loc;
}

// The nesting of a parsed value, counted without recursion.
int depth_of(const json& top)
{
    int deepest = 0;
    std::vector<std::pair<const json*, int>> todo { { &top, 0 } };
    while (!todo.empty()) {
        auto [v, d] = todo.back();
        todo.pop_back();
        if (v->is_structured()) {
            deepest = std::max(deepest, d + 1);
            for (const auto& child : *v)
                todo.push_back({ &child, d + 1 });
        }
    }
    return deepest;
}

// Whether valid JSON text has a number beyond the range of a double, which nlohmann refuses ("number
// overflow") and the library reads past unless it is a member it reads (RFC 8259 leaves the range to
// the reader).
bool has_overflowing_number(std::string_view text)
{
    std::string number;
    for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (c == '"') { // a string: up to its closing quote
            for (++i; i < text.size() && text[i] != '"'; ++i)
                if (text[i] == '\\')
                    ++i;
        } else if (c == '-' || (c >= '0' && c <= '9')) {
            size_t end = i;
            while (end < text.size() && std::strchr("0123456789+-.eE", text[end]) != nullptr)
                ++end;
            number.assign(text.substr(i, end - i));
            if (std::isinf(std::strtod(number.c_str(), nullptr)))
                return true;
            i = end - 1;
        }
    }
    return false;
}

// A decoded string member against nlohmann's value of it.
void check_string(const acceld_span& span, const json& obj, const char* key, std::string_view line)
{
    if (!obj.contains(key) || !obj[key].is_string())
        return;
    const std::string& want = obj[key].get_ref<const std::string&>();
    char buf[64];
    const size_t n = acceld_line_string(span, buf, sizeof buf);
    FUZZ_CHECK(n < sizeof buf && buf[n] == '\0', line);
    const std::string_view got(buf, n);
    const std::string_view upto_nul(want.c_str()); // a \u0000 ends the decoded string
    FUZZ_CHECK(upto_nul.substr(0, n) == got, line);
    if (upto_nul.size() < sizeof buf)
        FUZZ_CHECK(got == upto_nul, line);
    else // cut: what is left out starts a character
        FUZZ_CHECK(n + 4 > sizeof buf - 1 && (static_cast<unsigned char>(upto_nul[n]) & 0xC0) != 0x80, line);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    acceld_line line;
    const int r = acceld_line_parse(&line, text.data(), text.size(), c_locale());
    // A NUL byte is JSON nowhere (not whitespace, not in a string), and nlohmann reads one as the end
    // of its input, so it is no judge of these.
    if (text.find('\0') != std::string_view::npos) {
        FUZZ_CHECK(r == -EPROTO, text);
        return 0;
    }
    const json j = json::parse(text, nullptr, false);
    const bool object = !j.is_discarded() && j.is_object();

    if (r != 0) {
        FUZZ_CHECK(r == -EPROTO, text);
        FUZZ_CHECK(!object || depth_of(j) > 65, text);
        return 0;
    }
    FUZZ_CHECK(object || (j.is_discarded() && has_overflowing_number(text)), text);
    if (!object)
        return 0;

    // Members by name (how LEVEL, STEADY and ALARM are read): each key nlohmann reads is found, whatever
    // its escapes, and the typed readers take any value without reading past it.
    const acceld_span whole = { text.data(), text.size() };
    for (const auto& [key, value] : j.items()) { // nlohmann keeps one of a repeated key: found either way
        if (key.find('\0') != std::string::npos || key.size() >= 63)
            continue; // longer than any name the library looks up
        acceld_span v {};
        FUZZ_CHECK(acceld_line_find(whole, key.c_str(), &v) == 1, text);
        FUZZ_CHECK(v.p >= text.data() && v.p + v.n <= text.data() + text.size(), text);
        double d = 0, vec[3] = {}, m[3][3] = {};
        uint64_t n = 0;
        int b = 0;
        acceld_span s {};
        if (acceld_value_double(v, c_locale(), &d))
            FUZZ_CHECK(std::isfinite(d), text);
        acceld_value_count(v, &n);
        acceld_value_bool(v, &b);
        acceld_value_string(v, &s);
        acceld_value_vec3(v, c_locale(), vec);
        acceld_value_matrix3(v, c_locale(), m);
        if (value.is_object()) {
            acceld_span inner {};
            FUZZ_CHECK(acceld_line_find(v, "x", &inner) >= 0, text);
        }
    }

    if (j.contains("class") && j["class"].is_string()) {
        const std::string& cls = j["class"].get_ref<const std::string&>();
        if (cls.size() < sizeof line.cls - 1 && cls.find('\0') == std::string::npos)
            FUZZ_CHECK(cls == line.cls, text);
    }
    check_string(line.message, j, "message", text);
    check_string(line.instruction, j, "instruction", text);
    check_string(line.code, j, "code", text);

    acceld_sample s;
    if (acceld_line_sample(&line, &s) != 0)
        return 0;
    FUZZ_CHECK(std::string_view(line.cls) == "SAMPLE", text);
    FUZZ_CHECK(j["seq"].is_number_unsigned() && j["seq"].get<uint64_t>() == s.seq, text);
    const double scalars[] = { s.time, s.mono, s.pitch, s.roll };
    const char* names[] = { "time", "mono", "pitch", "roll" };
    for (int i = 0; i < 4; ++i) {
        FUZZ_CHECK(std::isfinite(scalars[i]), text);
        FUZZ_CHECK(j[names[i]].is_number() && j[names[i]].get<double>() == scalars[i], text);
    }
    if (s.fields & ACCELD_FIELD_INCLINATION)
        FUZZ_CHECK(j["inclination"].is_number() && j["inclination"].get<double>() == s.inclination, text);
    for (int i = 0; i < 3; ++i) {
        FUZZ_CHECK(std::isfinite(s.g[i]) && j["g"][i].get<double>() == s.g[i], text);
        if (s.fields & ACCELD_FIELD_RAW)
            FUZZ_CHECK(std::isfinite(s.raw[i]) && j["raw"][i].get<double>() == s.raw[i], text);
        if (s.fields & ACCELD_FIELD_MS2)
            FUZZ_CHECK(std::isfinite(s.ms2[i]) && j["ms2"][i].get<double>() == s.ms2[i], text);
    }
    FUZZ_CHECK(s.calibrated == j["calibrated"].get<bool>(), text);
    FUZZ_CHECK(s.dropped == (j.contains("dropped") ? j["dropped"].get<uint64_t>() : 0), text);
    FUZZ_CHECK(((s.flags & ACCELD_SAMPLE_GAP) != 0) == (j.contains("gap") && j["gap"].get<bool>()), text);
    for (double reserved : s.reserved)
        FUZZ_CHECK(reserved == 0, text);
    return 0;
}
