// SPDX-License-Identifier: MIT
// Inside libacceld: the handle and the line I/O its files share (acceld.c: the connection, requests and
// stream; calibrate.c: the sessions, calibration and zero reference; level.c: the zero reference,
// steady readings and alarms). Not installed; only the acceld_* functions of libacceld.map leave the
// shared object.
#ifndef ACCELD_CLIENT_H
#define ACCELD_CLIENT_H

#include <locale.h>
#include <stddef.h>
#include <stdint.h>

#include "acceld/acceld.h"
#include "line_parser.h"

#define ACCELD_EXPORT __attribute__((visibility("default")))

enum {
    kLineMax = 64 * 1024, // the longest line the daemon sends (STATUS) is a few KiB
    kQueueCapacity = 256, // samples kept while a request waits: seconds of a 40 Hz stream
    kAlarmQueueCapacity = 64, // alarms kept meanwhile: [alarm] has five limits, each changes seldom
    kStringsMax = 8192, // the strings of the last LEVEL or STEADY handed out
    kOpenTimeoutMs = 10000,
    kWatchTimeoutMs = 5000,
    // A person may take minutes over a pose and the daemon says nothing meanwhile: after this silence
    // the library asks `status`, and waits on for as long as the daemon answers within kAliveTimeoutMs.
    kCalibrationSilenceMs = 5000,
    kAliveTimeoutMs = 5000,
    kCancelTimeoutMs = 10000,
    kRetryMs = 100,
};

struct acceld_client {
    int fd;
    char* path;
    locale_t c_locale;
    // Received bytes: [start, len) not yet taken; a line is cut in place at its newline.
    char* in;
    size_t start, len;
    int discarding; // inside a line longer than the buffer, until its newline
    int peer_closed; // the daemon closed its end (the buffer may still hold whole lines)
    int broken; // this side gave up on the connection (a request timed out): reconnect before the next
    int watching;
    double watch_rate;
    unsigned watch_flags;
    int have_seq;
    uint64_t last_seq; // the last sample acceld_next() delivered: it delivers only newer ones
    struct acceld_sample* queue;
    size_t queue_head, queue_len;
    uint64_t queue_lost; // queued samples given up for newer ones, told in the next one's `dropped`
    struct acceld_alarm alarms[kAlarmQueueCapacity]; // the watch's ALARMs that came while a request waited
    size_t alarm_head, alarm_len;
    uint64_t alarms_lost;
    struct acceld_line line; // the line just parsed
    char* reply; // the last reply handed out (status, request, calibration)
    size_t reply_cap;
    char release[32];
    int proto_major, proto_minor;
    char message[1024]; // the last ERROR's message
    char progress_state[32], progress_instruction[512], progress_message[1024];
    char strings[kStringsMax];
};

// Monotonic milliseconds; a deadline that many from now (INT64_MAX for a negative timeout); what is left.
int64_t now_ms(void);
int64_t deadline_after(int timeout_ms);
int remaining_ms(int64_t deadline);

// The next line, parsed into c->line: 0, or -EPROTO (a line that is not a JSON object; skipped),
// -ECONNRESET when the daemon closed the connection and no whole line is left, -ETIMEDOUT, -EINTR.
int next_line(struct acceld_client* c, int64_t deadline, char** text, size_t* n);
// Whether the line just parsed is of class `cls`.
int is_class(const struct acceld_client* c, const char* cls);
// An ERROR line's code as a return value, its message kept for acceld_error_message().
int daemon_error(struct acceld_client* c);
// Keeps a reply's text in the handle for the caller (*out); -ENOMEM.
int keep_reply(struct acceld_client* c, const char* text, size_t n, const char** out);
// Keeps what belongs to the watch's stream (a SAMPLE, an ALARM when the watch asked for them) for
// acceld_next() and acceld_next_event(): 1 when the line just parsed (text[0, n)) was one, else 0.
int keep_streamed(struct acceld_client* c, const char* text, size_t n);
// The ALARM in text[0, n): 0, or -EPROTO when it is not a well-formed one (level.c).
int alarm_from_line(const struct acceld_client* c, const char* text, size_t n, struct acceld_alarm* alarm);
// Sends all of data by the deadline: 0, -EPIPE, -ECONNRESET, -ETIMEDOUT, -EINTR.
int send_all(struct acceld_client* c, const char* data, size_t n, int64_t deadline);
// Formats a request in the "C" locale (a decimal point, whatever the program's LC_NUMERIC).
__attribute__((format(printf, 4, 5))) int format_request(
    struct acceld_client* c, char* buf, size_t cap, const char* fmt, ...);
// Sends a request and waits for its answer (class `want`, or NULL: the first object that is not a
// sample of the watch) or an ERROR, left parsed in c->line with its text in *text.
int transact(struct acceld_client* c, const char* request, size_t n, const char* want, int timeout_ms,
    char** text, size_t* len);
// A session (calibrate, level_zero): sends the request, calls `progress` for each PROGRESS, sends
// `cancel` (a whole request line) when it asks to, and ends at the object of class `end`, left parsed
// in c->line with its text in *text. -ECANCELED once the daemon confirmed a cancel; see
// acceld_calibrate() for the waiting.
int run_session(struct acceld_client* c, const char* request, size_t n, const char* end, const char* cancel,
    acceld_progress_fn progress, void* user, char** text, size_t* len);

#endif
