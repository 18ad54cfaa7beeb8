// SPDX-License-Identifier: MIT
// Recording loader: a single pass over the text with std::from_chars, so that 50k lines take milliseconds.
#include "calib/recording.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/regular_file.h"

namespace acceld::calib {
namespace {

constexpr size_t kMaxFileBytes = size_t { 1 } << 30;

std::string lower(std::string_view s)
{
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
    return out;
}

std::string_view trim(std::string_view s)
{
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '"' || s.front() == '\''))
        s.remove_prefix(1);
    while (!s.empty()
        && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '"' || s.back() == '\''))
        s.remove_suffix(1);
    return s;
}

// Splits a line into fields: on the delimiter, or on runs of blanks when the delimiter is ' '.
void split(std::string_view line, char delimiter, std::vector<std::string_view>& fields)
{
    fields.clear();
    if (delimiter == ' ') {
        size_t i = 0;
        while (i < line.size()) {
            while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r'))
                ++i;
            if (i >= line.size())
                break;
            const size_t start = i;
            while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r')
                ++i;
            fields.push_back(line.substr(start, i - start));
        }
        return;
    }
    size_t start = 0;
    while (true) {
        const size_t end = line.find(delimiter, start);
        fields.push_back(trim(line.substr(start, end == std::string_view::npos ? end : end - start)));
        if (end == std::string_view::npos)
            break;
        start = end + 1;
    }
}

// ';' first: a file separated by ';' (a spreadsheet's export in much of Europe) writes its decimals
// with ',', "0,12;-0,03;9,81".
char guess_delimiter(std::string_view line)
{
    for (char d : { ';', ',', '\t' })
        if (line.find(d) != std::string_view::npos)
            return d;
    return ' ';
}

// The common decimal form, [+-]digits[.digits][(e|E)[+-]digits], with at most 19 significant digits:
// when the digits make an integer m <= 2^53 and the power of ten is within 10^22, both are exact doubles
// and one multiplication or division rounds m x 10^e correctly (Clinger's fast path), as from_chars
// would. Returns the end of the number, or nullptr when the text is not in that form or m is too large
// (the caller then asks from_chars).
const char* fast_decimal(const char* p, const char* end, double& value)
{
    static constexpr double kPowers[] = { 1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12,
        1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22 };
    bool negative = false;
    if (p < end && (*p == '-' || *p == '+')) {
        negative = *p == '-';
        ++p;
    }
    // Leading zeros are not significant digits: skipped before the digits are counted, in the integer
    // part and, when it is zero, at the start of the fraction.
    auto digit = [&](const char* q) { return q < end && static_cast<unsigned>(*q - '0') <= 9; };
    uint64_t m = 0; // wraps past 19 digits, which are refused below
    const char* const integer = p;
    while (p < end && *p == '0')
        ++p;
    const char* significant = p;
    for (; digit(p); ++p)
        m = 10 * m + static_cast<uint64_t>(*p - '0');
    ptrdiff_t digits = p - significant;
    bool any = p > integer;
    int exponent = 0;
    if (p < end && *p == '.') {
        ++p;
        const char* const fraction = p;
        if (m == 0)
            while (p < end && *p == '0')
                ++p;
        significant = p;
        for (; digit(p); ++p)
            m = 10 * m + static_cast<uint64_t>(*p - '0');
        digits += p - significant;
        if (p == fraction)
            return nullptr;
        if (p - fraction > 10000)
            return nullptr;
        exponent = -static_cast<int>(p - fraction);
        any = true;
    }
    if (!any || digits > 19)
        return nullptr;
    if (p < end && (*p == 'e' || *p == 'E')) {
        ++p;
        bool minus = false;
        if (p < end && (*p == '-' || *p == '+')) {
            minus = *p == '-';
            ++p;
        }
        int e = 0;
        const char* first = p;
        for (; p < end && *p >= '0' && *p <= '9' && e < 10000; ++p)
            e = 10 * e + (*p - '0');
        if (p == first || (p < end && *p >= '0' && *p <= '9'))
            return nullptr;
        exponent += minus ? -e : e;
    }
    if (m > (uint64_t { 1 } << 53) || exponent < -22 || exponent > 22)
        return nullptr;
    const double v = static_cast<double>(m);
    value = exponent < 0 ? v / kPowers[-exponent] : v * kPowers[exponent];
    if (negative)
        value = -value;
    return p;
}

std::optional<double> to_number(std::string_view field, bool decimal_comma = false)
{
    field = trim(field);
    if (!field.empty() && field.front() == '+')
        field.remove_prefix(1);
    double value = 0;
    // from_chars takes no '+' (one was stripped above), fast_decimal would.
    if (!field.empty() && field.front() != '+'
        && fast_decimal(field.data(), field.data() + field.size(), value) == field.data() + field.size())
        return value;
    char buf[64];
    if (decimal_comma && field.find(',') != std::string_view::npos && field.size() < sizeof buf) {
        std::copy(field.begin(), field.end(), buf);
        std::replace(buf, buf + field.size(), ',', '.');
        field = std::string_view(buf, field.size());
    }
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (ec != std::errc() || end != field.data() + field.size() || field.empty())
        return std::nullopt;
    return value;
}

// A whole data line read in place, without finding its end first: fields in the common decimal form,
// separated by the delimiter (blanks around it allowed) or, with ' ', by runs of blanks; fields past the
// needed ones are skipped, as the line-by-line path does. `role_by_field` is the role (0..3 = t, x, y, z;
// -1 none) of each needed field. Returns the start of the next line, or nullptr for anything else (a
// comment, an empty or quoted line, another number form, a decimal comma), which the line-by-line path
// then reads or reports.
const char* fast_record(const char* p, const char* end, char delimiter, const std::vector<int>& role_by_field,
    std::array<double, 4>& values)
{
    const bool spaces = delimiter == ' ';
    auto blank = [&](char c) { return c == ' ' || (c == '\t' && delimiter != '\t'); };
    for (size_t field = 0; field < role_by_field.size(); ++field) {
        if (field > 0 && !spaces) {
            while (p < end && blank(*p))
                ++p;
            if (p == end || *p != delimiter)
                return nullptr;
            ++p;
        }
        while (p < end && blank(*p))
            ++p;
        const int role = role_by_field[field];
        if (role >= 0) {
            double value = 0;
            p = fast_decimal(p, end, value);
            if (!p)
                return nullptr;
            values[static_cast<size_t>(role)] = value;
        } else {
            const char* const token = p;
            while (p < end && *p != delimiter && *p != '\n' && *p != '\r' && !(spaces && *p == '\t'))
                ++p;
            if (p == token)
                return nullptr;
        }
        if (spaces && p < end && *p != ' ' && *p != '\t' && *p != '\r' && *p != '\n')
            return nullptr;
    }
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\r'))
        ++p;
    if (p == end)
        return end;
    if (*p == '\n')
        return p + 1;
    if (!spaces && *p != delimiter)
        return nullptr;
    const void* newline = std::memchr(p, '\n', static_cast<size_t>(end - p));
    return newline ? static_cast<const char*>(newline) + 1 : end;
}

bool looks_numeric(const std::vector<std::string_view>& fields, bool decimal_comma)
{
    return !fields.empty() && std::all_of(fields.begin(), fields.end(), [&](std::string_view f) {
        return to_number(f, decimal_comma).has_value() || lower(trim(f)) == "nan" || lower(trim(f)) == "inf"
            || lower(trim(f)) == "-inf";
    });
}

// Which role a header name plays: 0 = t, 1..3 = x..z, -1 = none. A "(unit)" or "[unit]" suffix is
// returned in `unit`.
int column_role(std::string_view raw, std::string& unit)
{
    std::string name = lower(trim(raw));
    const size_t bracket = name.find_first_of("([");
    if (bracket != std::string::npos) {
        const size_t close = name.find_first_of(")]", bracket);
        unit = name.substr(bracket + 1, close == std::string::npos ? std::string::npos : close - bracket - 1);
        name.erase(bracket);
    }
    std::string key;
    for (char c : name)
        if (std::isalnum(static_cast<unsigned char>(c)))
            key.push_back(c);
    static const std::array<std::string_view, 6> time_names
        = { "t", "time", "timestamp", "ts", "times", "timesec" };
    if (std::find(time_names.begin(), time_names.end(), key) != time_names.end())
        return 0;
    for (const std::string_view prefix : { "time", "timestamp", "t" })
        if (key.starts_with(prefix)
            && (key.substr(prefix.size()) == "s" || key.substr(prefix.size()) == "sec"))
            return 0;
    if (key.size() >= 1) {
        const char axis = key.back();
        const std::string stem = key.substr(0, key.size() - 1);
        static const std::array<std::string_view, 9> stems
            = { "", "a", "acc", "accel", "acceleration", "raw", "accraw", "g", "imuacc" };
        if ((axis == 'x' || axis == 'y' || axis == 'z')
            && std::find(stems.begin(), stems.end(), stem) != stems.end())
            return 1 + (axis - 'x');
    }
    return -1;
}

const char* delimiter_name(char d)
{
    switch (d) {
    case ',':
        return "commas";
    case ';':
        return "semicolons";
    case '\t':
        return "tabs";
    default:
        return "blanks";
    }
}

Error line_error(std::string_view source, size_t line_no, const std::string& what)
{
    return Error(EINVAL, std::string(source) + ":" + std::to_string(line_no) + ": " + what);
}

} // namespace

std::string_view units_name(Units units)
{
    switch (units) {
    case Units::kCounts:
        return "counts";
    case Units::kG:
        return "g";
    case Units::kMetresPerS2:
        return "m/s^2";
    case Units::kUnknown:
        break;
    }
    return "unknown";
}

Units parse_units(std::string_view text)
{
    const std::string u = lower(trim(text));
    if (u == "counts" || u == "count" || u == "lsb" || u == "raw" || u == "adc")
        return Units::kCounts;
    if (u == "g")
        return Units::kG;
    if (u == "m/s^2" || u == "m/s2" || u == "mps2" || u == "m/s/s" || u == "ms-2" || u == "m s^-2")
        return Units::kMetresPerS2;
    return Units::kUnknown;
}

namespace {

// The reader of a recording's lines, fed a piece at a time: the file is read in pieces into one buffer
// (no mapping of the whole file, whose pages would each cost a fault, and no copy of it), and each piece
// ends at a line's end but for the last.
class RecordingParser {
public:
    RecordingParser(std::string_view name, size_t size_hint)
        : source(name)
    {
        rec.source = std::string(name);
        rec.h.reserve(size_hint / 40 + 16);
        fields.reserve(16);
    }

    // Reads the lines of `text`: whole lines, or the input's last part.
    Status feed(std::string_view text);

    Result<Recording> finish()
    {
        if (rec.h.empty())
            return Error(EINVAL, std::string(source) + ": no samples");
        return std::move(rec);
    }

private:
    // One sample of the line just read; its time, when the layout has one, must not go backwards.
    Status add(const std::array<double, 4>& v)
    {
        if (column[0] >= 0) {
            if (!rec.t.empty() && !(v[0] >= rec.t.back()))
                return line_error(source, line_no, "time goes backwards");
            rec.t.push_back(v[0]);
        }
        rec.h.emplace_back(v[1], v[2], v[3]);
        return {};
    }

    void know_layout()
    {
        layout_known = true;
        needed_fields = static_cast<size_t>(*std::max_element(column.begin(), column.end())) + 1;
        role_by_field.assign(needed_fields, -1);
        for (size_t role = 0; role < 4; ++role)
            if (column[role] >= 0)
                role_by_field[static_cast<size_t>(column[role])] = static_cast<int>(role);
    }

    std::string_view source;
    Recording rec;
    std::array<int, 4> column { -1, -1, -1, -1 }; // field index of t, x, y, z
    char delimiter = ' ';
    bool decimal_comma = false;
    bool layout_known = false;
    size_t needed_fields = 0;
    std::vector<std::string_view> fields;
    std::vector<int> role_by_field; // of the needed fields, once the layout is known
    size_t line_no = 0;
};

Status RecordingParser::feed(std::string_view text)
{
    static constexpr std::array<const char*, 4> kRoleNames = { "t", "x", "y", "z" };
    size_t pos = 0;
    while (pos < text.size()) {
        if (layout_known && !decimal_comma) {
            std::array<double, 4> v {};
            const char* next
                = fast_record(text.data() + pos, text.data() + text.size(), delimiter, role_by_field, v);
            if (next) {
                ++line_no;
                pos = static_cast<size_t>(next - text.data());
                if (auto added = add(v); !added)
                    return added;
                continue;
            }
        }
        size_t end = text.find('\n', pos);
        if (end == std::string_view::npos)
            end = text.size();
        std::string_view line = text.substr(pos, end - pos);
        pos = end + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r')
            line.remove_suffix(1);
        const std::string_view content = trim(line);
        if (content.empty() || content.front() == '#')
            continue;

        if (!layout_known) {
            delimiter = guess_delimiter(content);
            decimal_comma = delimiter == ';';
            split(content, delimiter, fields);
            if (looks_numeric(fields, decimal_comma)) {
                if (fields.size() == 4)
                    column = { 0, 1, 2, 3 };
                else if (fields.size() == 3)
                    column = { -1, 0, 1, 2 };
                else
                    return line_error(source, line_no,
                        "expected 3 (x y z) or 4 (t x y z) numeric columns without a header, found "
                            + std::to_string(fields.size()));
            } else {
                std::string unit;
                for (size_t i = 0; i < fields.size(); ++i) {
                    std::string this_unit;
                    const int role = column_role(fields[i], this_unit);
                    if (role < 0)
                        continue;
                    if (column[static_cast<size_t>(role)] >= 0)
                        return line_error(source, line_no,
                            std::string("header names column ") + kRoleNames[static_cast<size_t>(role)]
                                + " twice");
                    column[static_cast<size_t>(role)] = static_cast<int>(i);
                    if (role > 0 && !this_unit.empty())
                        unit = this_unit;
                }
                if (column[1] < 0 || column[2] < 0 || column[3] < 0)
                    return line_error(source, line_no,
                        "the first line is neither 3 or 4 numbers nor a header naming the x, y and z columns "
                        "(e.g. \"t,x,y,z\" or \"ax,ay,az\"); found "
                            + quoted_excerpt(content) + ", " + std::to_string(fields.size()) + " field"
                            + (fields.size() == 1 ? "" : "s") + " separated by " + delimiter_name(delimiter)
                            + ", first "
                            + quoted_excerpt(fields.empty() ? std::string_view() : fields.front(), 20));
                if (!unit.empty())
                    rec.units = parse_units(unit);
                if (column[0] >= 0)
                    rec.t.reserve(rec.h.capacity());
                know_layout();
                continue;
            }
            if (column[0] >= 0)
                rec.t.reserve(rec.h.capacity());
            know_layout();
        }

        std::array<double, 4> v {};
        split(content, delimiter, fields);
        if (fields.size() < needed_fields)
            return line_error(source, line_no,
                "expected at least " + std::to_string(needed_fields) + " columns, found "
                    + std::to_string(fields.size()));
        for (size_t role = 0; role < 4; ++role) {
            if (column[role] < 0)
                continue;
            const std::string_view f = fields[static_cast<size_t>(column[role])];
            const auto number = to_number(f, decimal_comma);
            if (!number)
                return line_error(source, line_no,
                    std::string("column ") + kRoleNames[role] + ": " + quoted_excerpt(f)
                        + " is not a number");
            if (!std::isfinite(*number))
                return line_error(source, line_no,
                    std::string("column ") + kRoleNames[role] + ": not a finite number (" + quoted_excerpt(f)
                        + ")");
            v[role] = *number;
        }
        if (auto added = add(v); !added)
            return added;
    }
    return {};
}

} // namespace

Result<Recording> parse_recording(std::string_view text, std::string_view source)
{
    RecordingParser parser(source, text.size());
    if (auto fed = parser.feed(text); !fed)
        return fed.error();
    return parser.finish();
}

Result<Recording> load_recording(const std::string& path)
{
    // Non-blocking and regular files only: `fit --input FIFO` or `--replay /dev/zero` is refused, not hung.
    auto file = RegularFile::open(path, kMaxFileBytes);
    if (!file)
        return file.error();
    if (file->size() == 0)
        return Error(EINVAL, path + ": empty file");
    RecordingParser parser(path, file->size());
    // 64 KiB pieces: read(2) copies from the page cache into the same few pages, which costs less than
    // mapping the file (a page-table entry per 4 KiB of it). A line longer than the buffer grows it.
    std::vector<char> buffer(64 * 1024);
    size_t held = 0; // the start of a line, carried to the next piece
    size_t total = 0;
    while (true) {
        if (held == buffer.size())
            buffer.resize(2 * buffer.size());
        const ssize_t got = ::read(file->fd(), buffer.data() + held, buffer.size() - held);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0)
            return Error::from_errno(errno, "reading " + path);
        if (got == 0)
            break;
        total += static_cast<size_t>(got);
        if (total > kMaxFileBytes)
            return Error(EFBIG, path + ": larger than " + std::to_string(kMaxFileBytes >> 20) + " MiB");
        const size_t filled = held + static_cast<size_t>(got);
        const void* last = ::memrchr(buffer.data(), '\n', filled);
        if (!last) {
            held = filled;
            continue;
        }
        const size_t whole = static_cast<size_t>(static_cast<const char*>(last) - buffer.data()) + 1;
        if (auto fed = parser.feed(std::string_view(buffer.data(), whole)); !fed)
            return fed.error();
        std::memmove(buffer.data(), buffer.data() + whole, filled - whole);
        held = filled - whole;
    }
    if (held > 0)
        if (auto fed = parser.feed(std::string_view(buffer.data(), held)); !fed)
            return fed.error();
    return parser.finish();
}

} // namespace acceld::calib
