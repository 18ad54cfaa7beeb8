// SPDX-License-Identifier: MIT
// See line_parser.h. The JSON itself is json_scan.c's; this is what the client reads of it.
#define _GNU_SOURCE
#include "line_parser.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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
                long u = json_hex4(p);
                p += 4;
                if (u >= 0xD800 && u <= 0xDBFF && end - p >= 6 && p[0] == '\\' && p[1] == 'u') {
                    const long low = json_hex4(p + 2);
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
        if (step == 6 && json_hex4(p + 2) == 0)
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
        ok = json_read_u64(v, n, &line->seq);
        break;
    case ACCELD_KEY_AVERAGED:
        ok = json_read_u64(v, n, &line->averaged) && line->averaged <= UINT32_MAX;
        break;
    case ACCELD_KEY_DROPPED:
        ok = json_read_u64(v, n, &line->dropped);
        break;
    case ACCELD_KEY_TIME:
        ok = json_read_double(v, n, loc, &line->time);
        break;
    case ACCELD_KEY_MONO:
        ok = json_read_double(v, n, loc, &line->mono);
        break;
    case ACCELD_KEY_PITCH:
        ok = json_read_double(v, n, loc, &line->pitch);
        break;
    case ACCELD_KEY_ROLL:
        ok = json_read_double(v, n, loc, &line->roll);
        break;
    case ACCELD_KEY_INCLINATION:
        ok = json_read_double(v, n, loc, &line->inclination);
        break;
    case ACCELD_KEY_FRAME_PITCH:
        ok = json_read_double(v, n, loc, &line->frame_pitch);
        break;
    case ACCELD_KEY_FRAME_ROLL:
        ok = json_read_double(v, n, loc, &line->frame_roll);
        break;
    case ACCELD_KEY_FRAME_INCLINATION:
        ok = json_read_double(v, n, loc, &line->frame_inclination);
        break;
    case ACCELD_KEY_FRACTION:
        ok = json_read_double(v, n, loc, &line->fraction);
        break;
    case ACCELD_KEY_RAW:
        ok = v[0] == '[' && json_read_vec3(v, n, loc, line->raw);
        break;
    case ACCELD_KEY_G:
        ok = v[0] == '[' && json_read_vec3(v, n, loc, line->g);
        break;
    case ACCELD_KEY_MS2:
        ok = v[0] == '[' && json_read_vec3(v, n, loc, line->ms2);
        break;
    case ACCELD_KEY_POSE:
        ok = json_read_i64(v, n, &line->pose);
        break;
    case ACCELD_KEY_POSES:
        ok = json_read_i64(v, n, &line->poses);
        break;
    case ACCELD_KEY_PROTO_MAJOR:
        ok = json_read_i64(v, n, &line->proto_major);
        break;
    case ACCELD_KEY_PROTO_MINOR:
        ok = json_read_i64(v, n, &line->proto_minor);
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

int acceld_line_parse(struct acceld_line* line, const char* text, size_t len, locale_t c_locale)
{
    memset(line, 0, sizeof *line);
    struct json_members m;
    int r = json_members_begin(&m, text, len);
    struct acceld_span key, value;
    while (r == 0 && (r = json_members_next(&m, &key, &value)) == 1) {
        const uint32_t bit = key_bit(key.p, key.n);
        if (bit)
            take_member(line, bit, value.p, value.n, c_locale);
        r = 0;
    }
    if (r < 0)
        return r;
    return json_skip_ws(m.p, m.end) == m.end ? 0 : -EPROTO;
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
    struct json_members m;
    int r = json_members_begin(&m, object.p, object.n);
    int found = 0;
    struct acceld_span k, v;
    while (r == 0 && (r = json_members_next(&m, &k, &v)) == 1) {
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
    return json_read_double(value.p, value.n, c_locale, out);
}

int acceld_value_count(struct acceld_span value, uint64_t* out)
{
    return json_read_u64(value.p, value.n, out);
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
    return json_read_vec3(value.p, value.n, c_locale, out);
}

static int row_element(const char* p, size_t n, locale_t loc, void* out, int i)
{
    return json_read_vec3(p, n, loc, ((double(*)[3])out)[i]);
}

int acceld_value_matrix3(struct acceld_span value, locale_t c_locale, double out[3][3])
{
    return json_read_array(value.p, value.n, c_locale, 3, row_element, out);
}
