// SPDX-License-Identifier: MIT
// libacceld's sessions, a calibration (acceld_calibrate) and a zero reference (acceld_level_zero, in
// level.c): the request, the PROGRESS objects to the callback, a cancel, and a wait that lasts as long
// as the daemon answers.
#define _GNU_SOURCE // locale_t, as in acceld.c
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "client.h"

// ----- calibration ------------------------------------------------------------------------------

// Appends `s` as a JSON string (quoted and escaped) to buf at *w; -EINVAL when it does not fit.
static int append_json_string(char* buf, size_t cap, size_t* w, const char* s)
{
    if (*w + 1 >= cap)
        return -EINVAL;
    buf[(*w)++] = '"';
    for (const unsigned char* p = (const unsigned char*)s; *p; ++p) {
        char esc[8];
        size_t n = 0;
        if (*p == '"' || *p == '\\') {
            esc[n++] = '\\';
            esc[n++] = (char)*p;
        } else if (*p < 0x20) {
            n = (size_t)snprintf(esc, sizeof esc, "\\u%04x", *p);
        } else {
            esc[n++] = (char)*p;
        }
        if (*w + n + 1 >= cap)
            return -EINVAL;
        memcpy(buf + *w, esc, n);
        *w += n;
    }
    buf[(*w)++] = '"';
    return 0;
}

static int calibrate_request(
    struct acceld_client* c, const struct acceld_calibrate_options* o, char* buf, size_t cap)
{
    int n = format_request(c, buf, cap, "{\"cmd\":\"calibrate\"");
    if (n < 0)
        return n;
    size_t w = (size_t)n;
    if (o) {
        // A caller built against a later header may set fields this library does not know: refuse
        // those rather than ignore them.
        const size_t known = sizeof *o;
        if (o->size < offsetof(struct acceld_calibrate_options, dry_run) + sizeof o->dry_run)
            return -EINVAL;
        if (o->size > known) {
            const unsigned char* extra = (const unsigned char*)o + known;
            for (size_t i = 0; i < o->size - known; ++i)
                if (extra[i])
                    return -E2BIG;
        }
        if (o->method && *o->method) {
            if ((n = format_request(c, buf + w, cap - w, ",\"method\":")) < 0)
                return n;
            w += (size_t)n;
            if ((n = append_json_string(buf, cap, &w, o->method)) < 0)
                return n;
        }
        if (!isfinite(o->duration_s) || o->duration_s < 0)
            return -EINVAL;
        if ((n = format_request(c, buf + w, cap - w, "%s%s", o->free_mode ? ",\"free\":true" : "",
                 o->dry_run ? ",\"dry_run\":true" : ""))
            < 0)
            return n;
        w += (size_t)n;
        if (o->poses && (n = format_request(c, buf + w, cap - w, ",\"poses\":%u", o->poses)) < 0)
            return n;
        w += o->poses ? (size_t)n : 0;
        if (o->duration_s > 0
            && (n = format_request(c, buf + w, cap - w, ",\"duration\":%.17g", o->duration_s)) < 0)
            return n;
        w += o->duration_s > 0 ? (size_t)n : 0;
    }
    if (w + 2 > cap)
        return -EINVAL;
    buf[w++] = '}';
    buf[w] = '\0';
    return (int)w;
}

// Sends the session's cancel once; the daemon confirms with a PROGRESS "cancelled".
static int cancel_session(struct acceld_client* c, const char* cancel, int* cancel_sent)
{
    if (*cancel_sent)
        return 0;
    *cancel_sent = 1;
    const int r = send_all(c, cancel, strlen(cancel), deadline_after(kCancelTimeoutMs));
    if (r != 0)
        c->broken = 1;
    return r;
}

int run_session(struct acceld_client* c, const char* request, size_t n, const char* end, const char* cancel,
    acceld_progress_fn progress, void* user, char** text_out, size_t* len_out)
{
    char* text;
    size_t len;
    // The first answer: a PROGRESS (the session started) or an ERROR (busy, permission, bad_request);
    // the loop below takes whichever object comes first.
    int r = transact(c, request, n, NULL, kAliveTimeoutMs, &text, &len);
    if (r != 0)
        return r;
    int cancel_sent = 0;
    int have_progress = 0;
    int asked_alive = 0;
    struct acceld_progress p = { 0 };
    int64_t deadline = deadline_after(kCalibrationSilenceMs);
    for (;;) {
        if (r == -ETIMEDOUT && !cancel_sent && !asked_alive) {
            // Silent: waiting for the person, or gone? The session's end would come on this
            // connection, so a daemon that answers is one whose session still runs.
            static const char status[] = "{\"cmd\":\"status\"}\n";
            if ((r = send_all(c, status, sizeof status - 1, deadline_after(kAliveTimeoutMs))) != 0) {
                c->broken = 1;
                return r;
            }
            asked_alive = 1;
            deadline = deadline_after(kAliveTimeoutMs);
            do
                r = next_line(c, deadline, &text, &len);
            while (r == -EPROTO);
            continue;
        }
        if (r == 0 && asked_alive && is_class(c, "STATUS")) {
            asked_alive = 0;
            deadline = deadline_after(kCalibrationSilenceMs);
            do
                r = next_line(c, deadline, &text, &len);
            while (r == -EPROTO);
            continue;
        }
        if (r == -EINTR) {
            // A signal: the callback is asked again with the last PROGRESS, so that one that checks a
            // flag set by a signal handler can cancel at once.
            if (progress && have_progress && progress(&p, user) != 0
                && (r = cancel_session(c, cancel, &cancel_sent)) != 0)
                return r;
        } else if (r != 0) {
            if (r != -ECONNRESET)
                c->broken = 1; // the session may still run on the daemon; this connection is out of step
            return r;
        } else if (is_class(c, end)) {
            *text_out = text;
            *len_out = len;
            return 0;
        } else if (is_class(c, "ERROR")) {
            r = daemon_error(c);
            if (!(cancel_sent && r == ACCELD_E_UNAVAILABLE))
                return r;
            // The cancel came after the session's end: its result is on its way.
        } else if (is_class(c, "PROGRESS")) {
            acceld_line_string(c->line.state, c->progress_state, sizeof c->progress_state);
            if (strcmp(c->progress_state, "cancelled") == 0)
                return -ECANCELED;
            acceld_line_string(c->line.instruction, c->progress_instruction, sizeof c->progress_instruction);
            acceld_line_string(c->line.message, c->progress_message, sizeof c->progress_message);
            const struct acceld_line* l = &c->line;
            p.state = c->progress_state;
            p.instruction = c->progress_instruction;
            p.message = c->progress_message;
            p.pose = (l->ok & ACCELD_KEY_POSE) && l->pose > 0 && l->pose < 1000 ? (int)l->pose : 0;
            p.poses = (l->ok & ACCELD_KEY_POSES) && l->poses > 0 && l->poses < 1000 ? (int)l->poses : 0;
            p.fraction = (l->ok & ACCELD_KEY_FRACTION) ? l->fraction : 0;
            p.json = text;
            have_progress = 1;
            if (progress && progress(&p, user) != 0 && (r = cancel_session(c, cancel, &cancel_sent)) != 0)
                return r;
            p.json = ""; // the line's text is gone once the next is read
        } else {
            keep_streamed(c, text, len);
        }
        if (!cancel_sent)
            deadline = deadline_after(kCalibrationSilenceMs); // the daemon is still talking
        else if (deadline > now_ms() + kCancelTimeoutMs)
            deadline = deadline_after(kCancelTimeoutMs);
        do
            r = next_line(c, deadline, &text, &len);
        while (r == -EPROTO);
    }
}

ACCELD_EXPORT int acceld_calibrate(struct acceld_client* client,
    const struct acceld_calibrate_options* options, acceld_progress_fn progress, void* user,
    const char** calibration_json)
{
    if (!client)
        return -EINVAL;
    char request[512];
    const int n = calibrate_request(client, options, request, sizeof request);
    if (n < 0)
        return n;
    char* text;
    size_t len;
    const int r = run_session(client, request, (size_t)n, "CALIBRATION", "{\"cmd\":\"calibrate_cancel\"}\n",
        progress, user, &text, &len);
    if (r != 0)
        return r;
    return keep_reply(client, text, len, calibration_json) < 0 ? -ENOMEM : 0;
}
