// SPDX-License-Identifier: MIT
// The strict JSON scanner under the line parser: values as RFC 8259 has them (strings with valid UTF-8 and
// their escapes, numbers, literals, nested values), the number and fixed-array readers, and an object's
// members one at a time. Allocation-free; input is hostile by assumption: any byte string is either
// refused or read, never overrun. Internal to libacceld (its version script exports none of it).
#ifndef ACCELD_JSON_SCAN_H
#define ACCELD_JSON_SCAN_H

#include <locale.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* A value's text in the line: a string's without its quotes and with its escapes, a number's as written. */
struct acceld_span {
    const char* p;
    size_t n;
};

const char* json_skip_ws(const char* p, const char* end);

/* Four hex digits at p (p + 4 <= end checked by the caller); -1 when they are not. */
long json_hex4(const char* p);

/* A finite number (read in the locale given), a non-negative or a signed integer that fits 64 bits, at
 * p[0, n) as written: 1 with *out, 0 for anything else. */
int json_read_double(const char* p, size_t n, locale_t loc, double* out);
int json_read_u64(const char* p, size_t n, uint64_t* out);
int json_read_i64(const char* p, size_t n, int64_t* out);

/* An array of exactly `count` elements at p[0, n) (from its bracket), each read by `element` (element i
 * into out); [a, b, c] of three finite numbers. 1, or 0 for anything else. */
typedef int (*json_element_fn)(const char* p, size_t n, locale_t loc, void* out, int i);
int json_read_array(const char* p, size_t n, locale_t loc, int count, json_element_fn element, void* out);
int json_read_vec3(const char* p, size_t n, locale_t loc, double out[3]);

/* An object's members, one at a time: json_members_begin() at its text, then json_members_next() until 0,
 * after which `p` is just past the closing brace. */
struct json_members {
    const char* p;
    const char* end;
    int last; // the closing brace was reached
};
int json_members_begin(struct json_members* m, const char* text, size_t len);
/* 1 with the next member's key (its text between the quotes) and value (as written), 0 after the last,
 * -EPROTO for text that is not JSON. */
int json_members_next(struct json_members* m, struct acceld_span* key, struct acceld_span* value);

#ifdef __cplusplus
}
#endif

#endif
