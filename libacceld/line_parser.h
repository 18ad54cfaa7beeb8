// SPDX-License-Identifier: MIT
// The library's reader of the daemon's lines: a strict, allocation-free JSON check of one line (an
// object, as RFC 8259 has it, with valid UTF-8), which keeps the members the client needs from every
// class. Input is hostile by assumption: any byte string is either refused or read, never overrun.
#ifndef ACCELD_LINE_PARSER_H
#define ACCELD_LINE_PARSER_H

#include <locale.h>
#include <stddef.h>
#include <stdint.h>

#include "acceld/acceld.h"
#include "json_scan.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Bits of acceld_line.ok: the member was present with the type and shape its class gives it. */
enum {
    ACCELD_KEY_CLASS = 1u << 0,
    ACCELD_KEY_SEQ = 1u << 1,
    ACCELD_KEY_TIME = 1u << 2,
    ACCELD_KEY_MONO = 1u << 3,
    ACCELD_KEY_RAW = 1u << 4,
    ACCELD_KEY_G = 1u << 5,
    ACCELD_KEY_MS2 = 1u << 6,
    ACCELD_KEY_PITCH = 1u << 7,
    ACCELD_KEY_ROLL = 1u << 8,
    ACCELD_KEY_CALIBRATED = 1u << 9,
    ACCELD_KEY_HEALTH = 1u << 10,
    ACCELD_KEY_AVERAGED = 1u << 11,
    ACCELD_KEY_SATURATED = 1u << 12,
    ACCELD_KEY_GAP = 1u << 13,
    ACCELD_KEY_DROPPED = 1u << 14,
    ACCELD_KEY_CODE = 1u << 15,
    ACCELD_KEY_MESSAGE = 1u << 16,
    ACCELD_KEY_STATE = 1u << 17,
    ACCELD_KEY_INSTRUCTION = 1u << 18,
    ACCELD_KEY_POSE = 1u << 19,
    ACCELD_KEY_POSES = 1u << 20,
    ACCELD_KEY_FRACTION = 1u << 21,
    ACCELD_KEY_RELEASE = 1u << 22,
    ACCELD_KEY_PROTO_MAJOR = 1u << 23,
    ACCELD_KEY_PROTO_MINOR = 1u << 24,
    ACCELD_KEY_INCLINATION = 1u << 25,
    ACCELD_KEY_REFERENCE = 1u << 26,
    ACCELD_KEY_FRAME_PITCH = 1u << 27,
    ACCELD_KEY_FRAME_ROLL = 1u << 28,
    ACCELD_KEY_FRAME_INCLINATION = 1u << 29,
};

/* The members of one line that the client reads; the rest is checked and passed over. */
struct acceld_line {
    uint32_t seen; /* ACCELD_KEY_* present, whatever their value */
    uint32_t ok; /* ACCELD_KEY_* present and well-formed */
    char cls[16]; /* "class", decoded; "" when absent or longer */
    uint64_t seq, averaged, dropped;
    double time, mono, pitch, roll, inclination, fraction;
    double frame_pitch, frame_roll, frame_inclination;
    double raw[3], g[3], ms2[3];
    int64_t pose, poses, proto_major, proto_minor;
    int calibrated, saturated, gap, reference;
    struct acceld_span health, code, message, state, instruction, release;
};

/*
 * Checks that text[0, len) is one JSON object (whitespace around it allowed) and fills *line with its
 * members. Numbers are read in the "C" locale given (`c_locale`, from newlocale), whatever the
 * caller's. Returns 0, or -EPROTO when the text is not a JSON object (then *line is unspecified).
 */
int acceld_line_parse(struct acceld_line* line, const char* text, size_t len, locale_t c_locale);

/* The SAMPLE in a parsed line: 0, or -EPROTO when the line is not a well-formed SAMPLE (a member the
 * protocol requires is missing, or one has the wrong type, or a number is not finite). */
int acceld_line_sample(const struct acceld_line* line, struct acceld_sample* sample);

/*
 * A string member, decoded (escapes to UTF-8) into buf, cut on a character boundary to fit cap - 1
 * bytes, NUL-terminated (cap > 0). A \u0000 ends the string. Returns the length written.
 */
size_t acceld_line_string(struct acceld_span value, char* buf, size_t cap);

/* The daemon's ERROR code name ("busy") as an ACCELD_E_* value. */
int acceld_line_error_code(struct acceld_span code);

/*
 * Members by name, for the objects read whole and seldom (LEVEL, STEADY, ALARM), so that the per-sample
 * pass above stays as it is. `object` is the text of a JSON object: a line acceld_line_parse() accepted,
 * or an object-valued member found in one. Returns 1 with *value the member's value as written (a
 * string with its quotes), the last one when a key is repeated; 0 when there is none; -EPROTO when the
 * text is not an object. An escaped key names the member it decodes to.
 */
int acceld_line_find(struct acceld_span object, const char* key, struct acceld_span* value);

/* A found value of the type asked for: 1 with *out, 0 for a value of another type or out of range (a
 * number must be finite; a count a non-negative integer; a string's span is without its quotes, to be
 * decoded with acceld_line_string; a matrix three arrays of three numbers). */
int acceld_value_double(struct acceld_span value, locale_t c_locale, double* out);
int acceld_value_count(struct acceld_span value, uint64_t* out);
int acceld_value_bool(struct acceld_span value, int* out);
int acceld_value_string(struct acceld_span value, struct acceld_span* out);
int acceld_value_vec3(struct acceld_span value, locale_t c_locale, double out[3]);
int acceld_value_matrix3(struct acceld_span value, locale_t c_locale, double out[3][3]);

#ifdef __cplusplus
}
#endif

#endif
