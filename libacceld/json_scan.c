// SPDX-License-Identifier: MIT
// See json_scan.h. Bounded iteration (no recursion: nesting is tracked in a 64-bit stack, deeper input is
// refused), every read checked against the end of the text.
#define _GNU_SOURCE
#include "json_scan.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { kMaxDepth = 64, kMaxNumberChars = 64 };

const char* json_skip_ws(const char* p, const char* end)
{
    while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r'))
        ++p;
    return p;
}

static int hex_value(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

// Four hex digits at p (p + 4 <= end checked by the caller); -1 when they are not.
long json_hex4(const char* p)
{
    long v = 0;
    for (int i = 0; i < 4; ++i) {
        const int h = hex_value(p[i]);
        if (h < 0)
            return -1;
        v = v * 16 + h;
    }
    return v;
}

// One UTF-8 sequence starting at p (a byte >= 0x80), as RFC 3629 allows it (no overlong forms, no
// surrogates, nothing past U+10FFFF). The byte after it, or NULL.
static const char* scan_utf8(const char* p, const char* end)
{
    const unsigned char b0 = (unsigned char)p[0];
    int more;
    unsigned char lo = 0x80, hi = 0xBF; // the second byte's range
    if (b0 >= 0xC2 && b0 <= 0xDF) {
        more = 1;
    } else if (b0 >= 0xE0 && b0 <= 0xEF) {
        more = 2;
        if (b0 == 0xE0)
            lo = 0xA0;
        else if (b0 == 0xED)
            hi = 0x9F;
    } else if (b0 >= 0xF0 && b0 <= 0xF4) {
        more = 3;
        if (b0 == 0xF0)
            lo = 0x90;
        else if (b0 == 0xF4)
            hi = 0x8F;
    } else {
        return NULL;
    }
    if (end - p <= more)
        return NULL;
    for (int i = 1; i <= more; ++i) {
        const unsigned char b = (unsigned char)p[i];
        if (b < (i == 1 ? lo : 0x80) || b > (i == 1 ? hi : 0xBF))
            return NULL;
    }
    return p + 1 + more;
}

// A string starting at its opening quote; the byte after its closing quote, or NULL.
static const char* scan_string(const char* p, const char* end)
{
    ++p;
    while (p < end) {
        const unsigned char c = (unsigned char)*p;
        if (c == '"')
            return p + 1;
        if (c < 0x20)
            return NULL;
        if (c == '\\') {
            if (end - p < 2)
                return NULL;
            const char e = p[1];
            if (e == 'u') {
                if (end - p < 6)
                    return NULL;
                const long u = json_hex4(p + 2);
                if (u < 0 || (u >= 0xDC00 && u <= 0xDFFF))
                    return NULL;
                p += 6;
                if (u >= 0xD800 && u <= 0xDBFF) { // a high surrogate: its low half must follow
                    if (end - p < 6 || p[0] != '\\' || p[1] != 'u')
                        return NULL;
                    const long low = json_hex4(p + 2);
                    if (low < 0xDC00 || low > 0xDFFF)
                        return NULL;
                    p += 6;
                }
                continue;
            }
            if (!strchr("\"\\/bfnrt", e) || e == '\0')
                return NULL;
            p += 2;
            continue;
        }
        if (c >= 0x80) {
            p = scan_utf8(p, end);
            if (!p)
                return NULL;
            continue;
        }
        ++p;
    }
    return NULL;
}

static const char* scan_digits(const char* p, const char* end)
{
    const char* start = p;
    while (p < end && *p >= '0' && *p <= '9')
        ++p;
    return p > start ? p : NULL;
}

// A number as JSON writes it: -?(0|[1-9][0-9]*)(.[0-9]+)?([eE][+-]?[0-9]+)?
static const char* scan_number(const char* p, const char* end)
{
    if (p < end && *p == '-')
        ++p;
    if (p < end && *p == '0')
        ++p;
    else if (!(p = scan_digits(p, end)))
        return NULL;
    if (p < end && *p == '.' && !(p = scan_digits(p + 1, end)))
        return NULL;
    if (p < end && (*p == 'e' || *p == 'E')) {
        ++p;
        if (p < end && (*p == '+' || *p == '-'))
            ++p;
        if (!(p = scan_digits(p, end)))
            return NULL;
    }
    return p;
}

static const char* scan_literal(const char* p, const char* end, const char* word)
{
    const size_t n = strlen(word);
    return (size_t)(end - p) >= n && memcmp(p, word, n) == 0 ? p + n : NULL;
}

// A member's key and its colon, from the opening quote: the byte after the colon, or NULL.
static const char* scan_key(const char* p, const char* end)
{
    if (p >= end || *p != '"' || !(p = scan_string(p, end)))
        return NULL;
    p = json_skip_ws(p, end);
    return p < end && *p == ':' ? p + 1 : NULL;
}

// Any value, nested ones included, iteratively: the byte after it, or NULL.
static const char* scan_value(const char* p, const char* end)
{
    uint64_t arrays = 0; // bit d: the container at depth d + 1 is an array
    int depth = 0;
    for (;;) {
        p = json_skip_ws(p, end);
        if (p >= end)
            return NULL;
        const char c = *p;
        if (c == '{' || c == '[') {
            if (depth == kMaxDepth)
                return NULL;
            const int array = c == '[';
            arrays = array ? arrays | (1ull << depth) : arrays & ~(1ull << depth);
            ++depth;
            p = json_skip_ws(p + 1, end);
            if (p < end && *p == (array ? ']' : '}')) {
                ++p;
                --depth;
            } else {
                if (!array && !(p = scan_key(p, end)))
                    return NULL;
                continue; // the first element's value
            }
        } else if (c == '"') {
            p = scan_string(p, end);
        } else if (c == 't') {
            p = scan_literal(p, end, "true");
        } else if (c == 'f') {
            p = scan_literal(p, end, "false");
        } else if (c == 'n') {
            p = scan_literal(p, end, "null");
        } else {
            p = scan_number(p, end);
        }
        if (!p)
            return NULL;
        // After a value: close containers, or go on to the next element.
        for (;;) {
            if (depth == 0)
                return p;
            p = json_skip_ws(p, end);
            if (p >= end)
                return NULL;
            const int array = (int)((arrays >> (depth - 1)) & 1u);
            if (*p == ',') {
                ++p;
                if (!array && !(p = scan_key(json_skip_ws(p, end), end)))
                    return NULL;
                break;
            }
            if (*p != (array ? ']' : '}'))
                return NULL;
            ++p;
            --depth;
        }
    }
}

// ----- values -----------------------------------------------------------------------------------

int json_read_double(const char* p, size_t n, locale_t loc, double* out)
{
    char buf[kMaxNumberChars + 1];
    if (n == 0 || n > kMaxNumberChars || scan_number(p, p + n) != p + n)
        return 0;
    memcpy(buf, p, n);
    buf[n] = '\0';
    char* stop = NULL;
    const double v = strtod_l(buf, &stop, loc);
    if (stop != buf + n || !isfinite(v))
        return 0;
    *out = v;
    return 1;
}

// A non-negative integer without fraction or exponent that fits 64 bits.
int json_read_u64(const char* p, size_t n, uint64_t* out)
{
    if (n == 0 || scan_number(p, p + n) != p + n || p[0] == '-')
        return 0;
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) {
        if (p[i] < '0' || p[i] > '9')
            return 0;
        const uint64_t d = (uint64_t)(p[i] - '0');
        if (v > (UINT64_MAX - d) / 10)
            return 0;
        v = v * 10 + d;
    }
    *out = v;
    return 1;
}

int json_read_i64(const char* p, size_t n, int64_t* out)
{
    const int negative = n > 0 && p[0] == '-';
    uint64_t v = 0;
    if (!json_read_u64(p + negative, n - (size_t)negative, &v) || v > (uint64_t)INT64_MAX)
        return 0;
    *out = negative ? -(int64_t)v : (int64_t)v;
    return 1;
}

// An array of exactly `count` elements, each of which `element` reads (element i of the array at p[0, n),
// which starts with its bracket).

int json_read_array(const char* p, size_t n, locale_t loc, int count, json_element_fn element, void* out)
{
    const char* end = p + n;
    if (n == 0 || *p != '[')
        return 0;
    p = json_skip_ws(p + 1, end);
    for (int i = 0; i < count; ++i) {
        const char* stop = scan_value(p, end);
        if (!stop || !element(p, (size_t)(stop - p), loc, out, i))
            return 0;
        p = json_skip_ws(stop, end);
        if (p >= end || *p != (i < count - 1 ? ',' : ']'))
            return 0;
        p = json_skip_ws(p + 1, end);
    }
    return p == end;
}

static int number_element(const char* p, size_t n, locale_t loc, void* out, int i)
{
    return json_read_double(p, n, loc, &((double*)out)[i]);
}

// [a, b, c]: exactly three finite numbers.
int json_read_vec3(const char* p, size_t n, locale_t loc, double out[3])
{
    return json_read_array(p, n, loc, 3, number_element, out);
}

// An object's members, one at a time: json_members_begin() at its text, then json_members_next() until 0,
// after which `p` is just past the closing brace.

int json_members_begin(struct json_members* m, const char* text, size_t len)
{
    m->end = text + len;
    m->p = json_skip_ws(text, m->end);
    if (m->p >= m->end || *m->p != '{')
        return -EPROTO;
    m->p = json_skip_ws(m->p + 1, m->end);
    m->last = m->p < m->end && *m->p == '}';
    if (m->last)
        ++m->p;
    return 0;
}

// 1 with the next member's key (its text between the quotes) and value (as written), 0 after the last,
// -EPROTO for text that is not JSON.
int json_members_next(struct json_members* m, struct acceld_span* key, struct acceld_span* value)
{
    if (m->last)
        return 0;
    const char* end = m->end;
    const char* p = m->p;
    const char* key_end = p < end && *p == '"' ? scan_string(p, end) : NULL; // after its closing quote
    if (!key_end)
        return -EPROTO;
    key->p = p + 1;
    key->n = (size_t)(key_end - 1 - key->p);
    p = json_skip_ws(key_end, end);
    if (p >= end || *p != ':')
        return -EPROTO;
    value->p = json_skip_ws(p + 1, end);
    if (!(p = scan_value(value->p, end)))
        return -EPROTO;
    value->n = (size_t)(p - value->p);
    p = json_skip_ws(p, end);
    if (p >= end)
        return -EPROTO;
    if (*p == '}')
        m->last = 1;
    else if (*p != ',')
        return -EPROTO;
    m->p = m->last ? p + 1 : json_skip_ws(p + 1, end);
    return 1;
}
