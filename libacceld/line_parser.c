// SPDX-License-Identifier: MIT
// See line_parser.h. One pass over the line with bounded iteration (no recursion: nesting is tracked in
// a 64-bit stack, deeper input is refused), every read checked against the end of the line.
#define _GNU_SOURCE
#include "line_parser.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { kMaxDepth = 64, kMaxNumberChars = 64 };

static const char* skip_ws(const char* p, const char* end)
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
static long hex4(const char* p)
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
                const long u = hex4(p + 2);
                if (u < 0 || (u >= 0xDC00 && u <= 0xDFFF))
                    return NULL;
                p += 6;
                if (u >= 0xD800 && u <= 0xDBFF) { // a high surrogate: its low half must follow
                    if (end - p < 6 || p[0] != '\\' || p[1] != 'u')
                        return NULL;
                    const long low = hex4(p + 2);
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
    p = skip_ws(p, end);
    return p < end && *p == ':' ? p + 1 : NULL;
}

// Any value, nested ones included, iteratively: the byte after it, or NULL.
static const char* scan_value(const char* p, const char* end)
{
    uint64_t arrays = 0; // bit d: the container at depth d + 1 is an array
    int depth = 0;
    for (;;) {
        p = skip_ws(p, end);
        if (p >= end)
            return NULL;
        const char c = *p;
        if (c == '{' || c == '[') {
            if (depth == kMaxDepth)
                return NULL;
            const int array = c == '[';
            arrays = array ? arrays | (1ull << depth) : arrays & ~(1ull << depth);
            ++depth;
            p = skip_ws(p + 1, end);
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
            p = skip_ws(p, end);
            if (p >= end)
                return NULL;
            const int array = (int)((arrays >> (depth - 1)) & 1u);
            if (*p == ',') {
                ++p;
                if (!array && !(p = scan_key(skip_ws(p, end), end)))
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

static int read_double(const char* p, size_t n, locale_t loc, double* out)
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
static int read_u64(const char* p, size_t n, uint64_t* out)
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

static int read_i64(const char* p, size_t n, int64_t* out)
{
    const int negative = n > 0 && p[0] == '-';
    uint64_t v = 0;
    if (!read_u64(p + negative, n - (size_t)negative, &v) || v > (uint64_t)INT64_MAX)
        return 0;
    *out = negative ? -(int64_t)v : (int64_t)v;
    return 1;
}

// An array of exactly `count` elements, each of which `element` reads (element i of the array at p[0, n),
// which starts with its bracket).
typedef int (*element_fn)(const char* p, size_t n, locale_t loc, void* out, int i);

static int read_array(const char* p, size_t n, locale_t loc, int count, element_fn element, void* out)
{
    const char* end = p + n;
    if (n == 0 || *p != '[')
        return 0;
    p = skip_ws(p + 1, end);
    for (int i = 0; i < count; ++i) {
        const char* stop = scan_value(p, end);
        if (!stop || !element(p, (size_t)(stop - p), loc, out, i))
            return 0;
        p = skip_ws(stop, end);
        if (p >= end || *p != (i < count - 1 ? ',' : ']'))
            return 0;
        p = skip_ws(p + 1, end);
    }
    return p == end;
}

static int number_element(const char* p, size_t n, locale_t loc, void* out, int i)
{
    return read_double(p, n, loc, &((double*)out)[i]);
}

// [a, b, c]: exactly three finite numbers.
static int read_vec3(const char* p, size_t n, locale_t loc, double out[3])
{
    return read_array(p, n, loc, 3, number_element, out);
}

size_t acceld_line_string(struct acceld_span value, char* buf, size_t cap)
{
    size_t w = 0;
    const char* p = value.p;
    const char* end = value.p + value.n;
    while (p < end) {
        char tmp[4];
        size_t len = 0;
        if (*p == '\\' && end - p >= 2) {
            const char e = p[1];
            p += 2;
            if (e == 'u' && end - p >= 4) {
                long u = hex4(p);
                p += 4;
                if (u >= 0xD800 && u <= 0xDBFF && end - p >= 6 && p[0] == '\\' && p[1] == 'u') {
                    const long low = hex4(p + 2);
                    if (low >= 0xDC00 && low <= 0xDFFF) {
                        u = 0x10000 + ((u - 0xD800) << 10) + (low - 0xDC00);
                        p += 6;
                    }
                }
                if (u <= 0)
                    break;
                if (u < 0x80) {
                    tmp[len++] = (char)u;
                } else if (u < 0x800) {
                    tmp[len++] = (char)(0xC0 | (u >> 6));
                    tmp[len++] = (char)(0x80 | (u & 0x3F));
                } else if (u < 0x10000) {
                    tmp[len++] = (char)(0xE0 | (u >> 12));
                    tmp[len++] = (char)(0x80 | ((u >> 6) & 0x3F));
                    tmp[len++] = (char)(0x80 | (u & 0x3F));
                } else {
                    tmp[len++] = (char)(0xF0 | (u >> 18));
                    tmp[len++] = (char)(0x80 | ((u >> 12) & 0x3F));
                    tmp[len++] = (char)(0x80 | ((u >> 6) & 0x3F));
                    tmp[len++] = (char)(0x80 | (u & 0x3F));
                }
            } else {
                static const char from[] = "\"\\/bfnrt";
                static const char to[] = "\"\\/\b\f\n\r\t";
                const char* at = e ? strchr(from, e) : NULL;
                tmp[len++] = at ? to[at - from] : e;
            }
        } else {
            // Copies one whole UTF-8 character (the line was checked), so that a cut never splits one.
            const unsigned char b = (unsigned char)*p;
            len = b < 0x80 ? 1 : b < 0xE0 ? 2 : b < 0xF0 ? 3 : 4;
            if ((size_t)(end - p) < len)
                len = (size_t)(end - p);
            memcpy(tmp, p, len);
            p += len;
        }
        if (w + len >= cap)
            break;
        memcpy(buf + w, tmp, len);
        w += len;
    }
    if (cap > 0)
        buf[w] = '\0';
    return w;
}

// ----- members ----------------------------------------------------------------------------------

struct key_entry {
    const char* name;
    uint32_t bit;
};

static const struct key_entry kKeys[] = {
    { "class", ACCELD_KEY_CLASS },
    { "seq", ACCELD_KEY_SEQ },
    { "time", ACCELD_KEY_TIME },
    { "mono", ACCELD_KEY_MONO },
    { "raw", ACCELD_KEY_RAW },
    { "g", ACCELD_KEY_G },
    { "ms2", ACCELD_KEY_MS2 },
    { "pitch", ACCELD_KEY_PITCH },
    { "roll", ACCELD_KEY_ROLL },
    { "inclination", ACCELD_KEY_INCLINATION },
    { "reference", ACCELD_KEY_REFERENCE },
    { "frame_pitch", ACCELD_KEY_FRAME_PITCH },
    { "frame_roll", ACCELD_KEY_FRAME_ROLL },
    { "frame_inclination", ACCELD_KEY_FRAME_INCLINATION },
    { "calibrated", ACCELD_KEY_CALIBRATED },
    { "health", ACCELD_KEY_HEALTH },
    { "averaged", ACCELD_KEY_AVERAGED },
    { "saturated", ACCELD_KEY_SATURATED },
    { "gap", ACCELD_KEY_GAP },
    { "dropped", ACCELD_KEY_DROPPED },
    { "code", ACCELD_KEY_CODE },
    { "message", ACCELD_KEY_MESSAGE },
    { "state", ACCELD_KEY_STATE },
    { "instruction", ACCELD_KEY_INSTRUCTION },
    { "pose", ACCELD_KEY_POSE },
    { "poses", ACCELD_KEY_POSES },
    { "fraction", ACCELD_KEY_FRACTION },
    { "release", ACCELD_KEY_RELEASE },
    { "proto_major", ACCELD_KEY_PROTO_MAJOR },
    { "proto_minor", ACCELD_KEY_PROTO_MINOR },
};

// The name a key's text between its quotes (`raw`) stands for: an escaped key still names the member it
// decodes to (into name[cap]). 1 with *k and *n; 0 for a key no name this library reads can match (a
// NUL in it, at which decoding would stop, or one longer than the buffer).
static int key_name(const char* raw, size_t raw_n, char* name, size_t cap, const char** k, size_t* n)
{
    *k = raw;
    *n = raw_n;
    if (!memchr(raw, '\\', raw_n))
        return 1;
    // From escape to escape (an escaped backslash is no escape's start): a \u0000 is a NUL, at which
    // decoding would stop, so no name this library looks up.
    const char* end = raw + raw_n;
    for (const char* p = raw; (p = memchr(p, '\\', (size_t)(end - p))) != NULL;) {
        const size_t step = end - p >= 2 && p[1] == 'u' ? 6 : 2;
        if ((size_t)(end - p) < step)
            break;
        if (step == 6 && hex4(p + 2) == 0)
            return 0;
        p += step;
    }
    const struct acceld_span s = { raw, raw_n };
    *n = acceld_line_string(s, name, cap);
    *k = name;
    return *n < cap - 1;
}

// The key's bit; 0 for a key the client does not read.
static uint32_t key_bit(const char* raw, size_t raw_n)
{
    char name[16];
    const char* k;
    size_t n;
    if (!key_name(raw, raw_n, name, sizeof name, &k, &n))
        return 0;
    for (size_t i = 0; i < sizeof kKeys / sizeof kKeys[0]; ++i)
        if (strlen(kKeys[i].name) == n && memcmp(kKeys[i].name, k, n) == 0)
            return kKeys[i].bit;
    return 0;
}

// Reads one member's value into the line; a value of the wrong type leaves its `ok` bit clear.
static void take_member(struct acceld_line* line, uint32_t bit, const char* v, size_t n, locale_t loc)
{
    const int is_string = n >= 2 && v[0] == '"';
    const struct acceld_span str = { v + 1, n >= 2 ? n - 2 : 0 };
    const int is_bool = (n == 4 && memcmp(v, "true", 4) == 0) || (n == 5 && memcmp(v, "false", 5) == 0);
    int ok = 0;
    line->seen |= bit;
    switch (bit) {
    case ACCELD_KEY_CLASS:
        line->cls[0] = '\0';
        if (is_string) {
            ok = 1;
            if (acceld_line_string(str, line->cls, sizeof line->cls) >= sizeof line->cls - 1)
                line->cls[0] = '\0'; // longer than any class this library knows
        }
        break;
    case ACCELD_KEY_SEQ:
        ok = read_u64(v, n, &line->seq);
        break;
    case ACCELD_KEY_AVERAGED:
        ok = read_u64(v, n, &line->averaged) && line->averaged <= UINT32_MAX;
        break;
    case ACCELD_KEY_DROPPED:
        ok = read_u64(v, n, &line->dropped);
        break;
    case ACCELD_KEY_TIME:
        ok = read_double(v, n, loc, &line->time);
        break;
    case ACCELD_KEY_MONO:
        ok = read_double(v, n, loc, &line->mono);
        break;
    case ACCELD_KEY_PITCH:
        ok = read_double(v, n, loc, &line->pitch);
        break;
    case ACCELD_KEY_ROLL:
        ok = read_double(v, n, loc, &line->roll);
        break;
    case ACCELD_KEY_INCLINATION:
        ok = read_double(v, n, loc, &line->inclination);
        break;
    case ACCELD_KEY_FRAME_PITCH:
        ok = read_double(v, n, loc, &line->frame_pitch);
        break;
    case ACCELD_KEY_FRAME_ROLL:
        ok = read_double(v, n, loc, &line->frame_roll);
        break;
    case ACCELD_KEY_FRAME_INCLINATION:
        ok = read_double(v, n, loc, &line->frame_inclination);
        break;
    case ACCELD_KEY_FRACTION:
        ok = read_double(v, n, loc, &line->fraction);
        break;
    case ACCELD_KEY_RAW:
        ok = v[0] == '[' && read_vec3(v, n, loc, line->raw);
        break;
    case ACCELD_KEY_G:
        ok = v[0] == '[' && read_vec3(v, n, loc, line->g);
        break;
    case ACCELD_KEY_MS2:
        ok = v[0] == '[' && read_vec3(v, n, loc, line->ms2);
        break;
    case ACCELD_KEY_POSE:
        ok = read_i64(v, n, &line->pose);
        break;
    case ACCELD_KEY_POSES:
        ok = read_i64(v, n, &line->poses);
        break;
    case ACCELD_KEY_PROTO_MAJOR:
        ok = read_i64(v, n, &line->proto_major);
        break;
    case ACCELD_KEY_PROTO_MINOR:
        ok = read_i64(v, n, &line->proto_minor);
        break;
    case ACCELD_KEY_CALIBRATED:
        ok = is_bool;
        line->calibrated = v[0] == 't';
        break;
    case ACCELD_KEY_SATURATED:
        ok = is_bool;
        line->saturated = v[0] == 't';
        break;
    case ACCELD_KEY_GAP:
        ok = is_bool;
        line->gap = v[0] == 't';
        break;
    case ACCELD_KEY_REFERENCE:
        ok = is_bool;
        line->reference = v[0] == 't';
        break;
    case ACCELD_KEY_HEALTH:
        ok = is_string;
        line->health = str;
        break;
    case ACCELD_KEY_CODE:
        ok = is_string;
        line->code = str;
        break;
    case ACCELD_KEY_MESSAGE:
        ok = is_string;
        line->message = str;
        break;
    case ACCELD_KEY_STATE:
        ok = is_string;
        line->state = str;
        break;
    case ACCELD_KEY_INSTRUCTION:
        ok = is_string;
        line->instruction = str;
        break;
    case ACCELD_KEY_RELEASE:
        ok = is_string;
        line->release = str;
        break;
    default:
        break;
    }
    // A repeated key counts as its last value, as most JSON readers have it.
    line->ok = ok ? line->ok | bit : line->ok & ~bit;
}

// An object's members, one at a time: members_begin() at its text, then members_next() until 0, after
// which `p` is just past the closing brace.
struct members {
    const char* p;
    const char* end;
    int last; // the closing brace was reached
};

static int members_begin(struct members* m, const char* text, size_t len)
{
    m->end = text + len;
    m->p = skip_ws(text, m->end);
    if (m->p >= m->end || *m->p != '{')
        return -EPROTO;
    m->p = skip_ws(m->p + 1, m->end);
    m->last = m->p < m->end && *m->p == '}';
    if (m->last)
        ++m->p;
    return 0;
}

// 1 with the next member's key (its text between the quotes) and value (as written), 0 after the last,
// -EPROTO for text that is not JSON.
static int members_next(struct members* m, struct acceld_span* key, struct acceld_span* value)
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
    p = skip_ws(key_end, end);
    if (p >= end || *p != ':')
        return -EPROTO;
    value->p = skip_ws(p + 1, end);
    if (!(p = scan_value(value->p, end)))
        return -EPROTO;
    value->n = (size_t)(p - value->p);
    p = skip_ws(p, end);
    if (p >= end)
        return -EPROTO;
    if (*p == '}')
        m->last = 1;
    else if (*p != ',')
        return -EPROTO;
    m->p = m->last ? p + 1 : skip_ws(p + 1, end);
    return 1;
}

int acceld_line_parse(struct acceld_line* line, const char* text, size_t len, locale_t c_locale)
{
    memset(line, 0, sizeof *line);
    struct members m;
    int r = members_begin(&m, text, len);
    struct acceld_span key, value;
    while (r == 0 && (r = members_next(&m, &key, &value)) == 1) {
        const uint32_t bit = key_bit(key.p, key.n);
        if (bit)
            take_member(line, bit, value.p, value.n, c_locale);
        r = 0;
    }
    if (r < 0)
        return r;
    return skip_ws(m.p, m.end) == m.end ? 0 : -EPROTO;
}

static int span_is(struct acceld_span s, const char* word)
{
    return s.n == strlen(word) && memcmp(s.p, word, s.n) == 0;
}

int acceld_line_sample(const struct acceld_line* line, struct acceld_sample* sample)
{
    const uint32_t required = ACCELD_KEY_SEQ | ACCELD_KEY_TIME | ACCELD_KEY_MONO | ACCELD_KEY_G
        | ACCELD_KEY_PITCH | ACCELD_KEY_ROLL | ACCELD_KEY_CALIBRATED;
    if (strcmp(line->cls, "SAMPLE") != 0 || (line->ok & required) != required)
        return -EPROTO;
    // A member the client reads that is there but malformed makes the whole sample suspect.
    const uint32_t sample_keys = required | ACCELD_KEY_RAW | ACCELD_KEY_MS2 | ACCELD_KEY_HEALTH
        | ACCELD_KEY_AVERAGED | ACCELD_KEY_SATURATED | ACCELD_KEY_GAP | ACCELD_KEY_DROPPED
        | ACCELD_KEY_INCLINATION | ACCELD_KEY_REFERENCE | ACCELD_KEY_FRAME_PITCH | ACCELD_KEY_FRAME_ROLL
        | ACCELD_KEY_FRAME_INCLINATION;
    if ((line->seen & sample_keys) != (line->ok & sample_keys))
        return -EPROTO;
    memset(sample, 0, sizeof *sample);
    sample->seq = line->seq;
    sample->time = line->time;
    sample->mono = line->mono;
    memcpy(sample->g, line->g, sizeof sample->g);
    sample->pitch = line->pitch;
    sample->roll = line->roll;
    sample->calibrated = line->calibrated != 0;
    if (line->ok & ACCELD_KEY_RAW) {
        memcpy(sample->raw, line->raw, sizeof sample->raw);
        sample->fields |= ACCELD_FIELD_RAW;
    }
    if (line->ok & ACCELD_KEY_MS2) {
        memcpy(sample->ms2, line->ms2, sizeof sample->ms2);
        sample->fields |= ACCELD_FIELD_MS2;
    }
    if (line->ok & ACCELD_KEY_INCLINATION) {
        sample->inclination = line->inclination;
        sample->fields |= ACCELD_FIELD_INCLINATION;
    }
    if ((line->ok & ACCELD_KEY_FRAME_PITCH) && (line->ok & ACCELD_KEY_FRAME_ROLL)
        && (line->ok & ACCELD_KEY_FRAME_INCLINATION)) {
        sample->frame_pitch = line->frame_pitch;
        sample->frame_roll = line->frame_roll;
        sample->frame_inclination = line->frame_inclination;
        sample->fields |= ACCELD_FIELD_FRAME_ANGLES;
    }
    if (line->ok & ACCELD_KEY_AVERAGED) {
        sample->averaged = (uint32_t)line->averaged;
        sample->fields |= ACCELD_FIELD_AVERAGED;
    }
    if (line->ok & ACCELD_KEY_HEALTH) {
        sample->fields |= ACCELD_FIELD_HEALTH;
        sample->health = span_is(line->health, "ok") ? ACCELD_HEALTH_OK
            : span_is(line->health, "drifted")       ? ACCELD_HEALTH_DRIFTED
                                                     : ACCELD_HEALTH_UNKNOWN;
    }
    if (line->saturated)
        sample->flags |= ACCELD_SAMPLE_SATURATED;
    if (line->gap)
        sample->flags |= ACCELD_SAMPLE_GAP;
    if (line->reference)
        sample->flags |= ACCELD_SAMPLE_REFERENCE;
    sample->dropped = line->dropped;
    return 0;
}

int acceld_line_error_code(struct acceld_span code)
{
    static const struct {
        const char* name;
        int value;
    } kCodes[] = {
        { "bad_request", ACCELD_E_BAD_REQUEST },
        { "unknown_command", ACCELD_E_UNKNOWN_COMMAND },
        { "line_too_long", ACCELD_E_LINE_TOO_LONG },
        { "busy", ACCELD_E_BUSY },
        { "too_many_clients", ACCELD_E_TOO_MANY_CLIENTS },
        { "permission", ACCELD_E_PERMISSION },
        { "unavailable", ACCELD_E_UNAVAILABLE },
        { "failed", ACCELD_E_FAILED },
    };
    for (size_t i = 0; i < sizeof kCodes / sizeof kCodes[0]; ++i)
        if (span_is(code, kCodes[i].name))
            return kCodes[i].value;
    return ACCELD_E_DAEMON;
}

// ----- members by name --------------------------------------------------------------------------

// Whether a key's text between its quotes names `key`.
static int key_is(const char* raw, size_t raw_n, const char* key)
{
    char name[64];
    const char* k;
    size_t n;
    return key_name(raw, raw_n, name, sizeof name, &k, &n) && n == strlen(key) && memcmp(k, key, n) == 0;
}

int acceld_line_find(struct acceld_span object, const char* key, struct acceld_span* value)
{
    struct members m;
    int r = members_begin(&m, object.p, object.n);
    int found = 0;
    struct acceld_span k, v;
    while (r == 0 && (r = members_next(&m, &k, &v)) == 1) {
        if (key_is(k.p, k.n, key)) {
            *value = v;
            found = 1;
        }
        r = 0;
    }
    return r < 0 ? r : found;
}

int acceld_value_double(struct acceld_span value, locale_t c_locale, double* out)
{
    return read_double(value.p, value.n, c_locale, out);
}

int acceld_value_count(struct acceld_span value, uint64_t* out)
{
    return read_u64(value.p, value.n, out);
}

int acceld_value_bool(struct acceld_span value, int* out)
{
    if (value.n == 4 && memcmp(value.p, "true", 4) == 0)
        *out = 1;
    else if (value.n == 5 && memcmp(value.p, "false", 5) == 0)
        *out = 0;
    else
        return 0;
    return 1;
}

int acceld_value_string(struct acceld_span value, struct acceld_span* out)
{
    if (value.n < 2 || value.p[0] != '"')
        return 0;
    out->p = value.p + 1;
    out->n = value.n - 2;
    return 1;
}

int acceld_value_vec3(struct acceld_span value, locale_t c_locale, double out[3])
{
    return read_vec3(value.p, value.n, c_locale, out);
}

static int row_element(const char* p, size_t n, locale_t loc, void* out, int i)
{
    return read_vec3(p, n, loc, ((double(*)[3])out)[i]);
}

int acceld_value_matrix3(struct acceld_span value, locale_t c_locale, double out[3][3])
{
    return read_array(value.p, value.n, c_locale, 3, row_element, out);
}
