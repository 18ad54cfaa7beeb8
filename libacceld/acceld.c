// SPDX-License-Identifier: MIT
// libacceld: the connection, the requests and the stream (see include/acceld/acceld.h). One
// non-blocking socket, one receive buffer split into lines in place, and a fixed queue for the samples
// of a watch that arrive while a request waits for its answer.
#define _GNU_SOURCE
#include "acceld/acceld.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "client.h"
#include "line_parser.h"

_Static_assert(sizeof(struct acceld_sample) == 224, "struct acceld_sample is part of the ABI");
_Static_assert(sizeof(struct acceld_alarm) == 128, "struct acceld_alarm is part of the ABI");
_Static_assert(sizeof(struct acceld_event) == 8 + 224 + 128 + 64, "struct acceld_event is part of the ABI");
_Static_assert(sizeof(struct acceld_steady) == 8 * 18 + 8 + sizeof(const char*) + 64,
    "struct acceld_steady is part of the ABI");
_Static_assert(sizeof(struct acceld_reference) == 8 + 6 * sizeof(const char*) + 8 * 18 + 64,
    "struct acceld_reference is part of the ABI");

static const unsigned kWatchFlags = ACCELD_WATCH_RAW | ACCELD_WATCH_ALARMS | ACCELD_WATCH_NO_SAMPLES;

static const char kDefaultSocket[] = "/run/acceld/acceld.sock";

// ----- time -------------------------------------------------------------------------------------

int64_t now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

int64_t deadline_after(int timeout_ms)
{
    return timeout_ms < 0 ? INT64_MAX : now_ms() + timeout_ms;
}

int remaining_ms(int64_t deadline)
{
    if (deadline == INT64_MAX)
        return -1;
    const int64_t left = deadline - now_ms();
    return left <= 0 ? 0 : left > 3600000 ? 3600000 : (int)left;
}

// ----- errors -----------------------------------------------------------------------------------

ACCELD_EXPORT const char* acceld_strerror(int error)
{
    switch (error) {
    case 0:
        return "success";
    case ACCELD_E_BAD_REQUEST:
        return "the daemon refused the request as malformed or out of range (bad_request)";
    case ACCELD_E_UNKNOWN_COMMAND:
        return "the daemon does not know the command (unknown_command)";
    case ACCELD_E_LINE_TOO_LONG:
        return "the request was longer than the daemon accepts (line_too_long)";
    case ACCELD_E_BUSY:
        return "the daemon is busy: a calibration is running, or too many native watchers (busy)";
    case ACCELD_E_TOO_MANY_CLIENTS:
        return "the daemon serves as many clients as it may (too_many_clients)";
    case ACCELD_E_PERMISSION:
        return "only root and the members of the daemon's admin group may do this (permission)";
    case ACCELD_E_UNAVAILABLE:
        return "not available now: no sample yet, no sensor, or nothing to cancel (unavailable)";
    case ACCELD_E_FAILED:
        return "the daemon could not do it: the fit refused the data, or saving failed (failed)";
    case ACCELD_E_DAEMON:
        return "the daemon answered with an error this library does not know";
    default:
        break;
    }
    if (error < 0 && error > -4096) {
        const char* text = strerrordesc_np(-error);
        if (text)
            return text;
    }
    return "unknown error";
}

ACCELD_EXPORT const char* acceld_error_message(const struct acceld_client* client)
{
    return client ? client->message : "";
}

// ----- the receive buffer -----------------------------------------------------------------------

// The next whole line from the buffer: 1 (cut in place, NUL-terminated), 0 when none is complete, or
// -EPROTO when a line longer than the buffer was dropped.
static int take_line(struct acceld_client* c, char** line, size_t* n)
{
    for (;;) {
        char* begin = c->in + c->start;
        char* nl = memchr(begin, '\n', c->len - c->start);
        if (c->discarding) {
            if (!nl) {
                c->start = c->len = 0;
                return 0;
            }
            c->discarding = 0;
            c->start = (size_t)(nl + 1 - c->in);
            return -EPROTO;
        }
        if (!nl) {
            if (c->start > 0) { // keep the partial line at the front, for the next read
                memmove(c->in, begin, c->len - c->start);
                c->len -= c->start;
                c->start = 0;
            }
            if (c->len == kLineMax) {
                c->discarding = 1;
                continue;
            }
            return 0;
        }
        *nl = '\0';
        *line = begin;
        *n = (size_t)(nl - begin);
        c->start = (size_t)(nl + 1 - c->in);
        if (c->start == c->len)
            c->start = c->len = 0;
        return 1;
    }
}

// Waits until the socket has data (or the deadline), and reads what it has. 0 when bytes were added or
// the daemon closed its end; -ETIMEDOUT, -EINTR, -errno.
static int fill(struct acceld_client* c, int64_t deadline)
{
    if (c->fd < 0)
        return -ENOTCONN;
    struct pollfd pfd = { .fd = c->fd, .events = POLLIN };
    const int r = poll(&pfd, 1, remaining_ms(deadline));
    if (r < 0)
        return -errno;
    if (r == 0)
        return -ETIMEDOUT;
    const ssize_t got = recv(c->fd, c->in + c->len, kLineMax - c->len, MSG_DONTWAIT);
    if (got > 0) {
        c->len += (size_t)got;
        return 0;
    }
    if (got == 0) {
        c->peer_closed = 1;
        return 0;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK)
        return 0;
    if (errno == ECONNRESET || errno == EPIPE) {
        c->peer_closed = 1;
        return 0;
    }
    return -errno;
}

// The next line, parsed into c->line: 0, or -EPROTO (a line that is not a JSON object; skipped),
// -ECONNRESET when the daemon closed the connection and no whole line is left, -ETIMEDOUT, -EINTR.
int next_line(struct acceld_client* c, int64_t deadline, char** text, size_t* n)
{
    for (;;) {
        const int t = take_line(c, text, n);
        if (t < 0)
            return t;
        if (t == 1)
            return acceld_line_parse(&c->line, *text, *n, c->c_locale);
        if (c->peer_closed)
            return -ECONNRESET;
        const int r = fill(c, deadline);
        if (r < 0)
            return r;
    }
}

int is_class(const struct acceld_client* c, const char* cls)
{
    return strcmp(c->line.cls, cls) == 0;
}

// An ERROR line's code as a return value, its message kept for acceld_error_message().
int daemon_error(struct acceld_client* c)
{
    acceld_line_string(c->line.message, c->message, sizeof c->message);
    return acceld_line_error_code(c->line.code);
}

int keep_reply(struct acceld_client* c, const char* text, size_t n, const char** out)
{
    if (n + 1 > c->reply_cap) {
        char* bigger = realloc(c->reply, n + 1);
        if (!bigger)
            return -ENOMEM;
        c->reply = bigger;
        c->reply_cap = n + 1;
    }
    memcpy(c->reply, text, n);
    c->reply[n] = '\0';
    if (out)
        *out = c->reply;
    return (int)(n > INT32_MAX ? INT32_MAX : n);
}

// ----- the sample queue -------------------------------------------------------------------------

// The slot for one more element of a ring of `cap` (head, len); the oldest gives way when it is full.
static size_t ring_push(size_t* head, size_t* len, size_t cap, uint64_t* lost)
{
    if (*len == cap) {
        *head = (*head + 1) % cap;
        --*len;
        ++*lost;
    }
    return (*head + (*len)++) % cap;
}

// Keeps the SAMPLE just parsed for acceld_next().
static void queue_sample(struct acceld_client* c)
{
    struct acceld_sample s;
    if (acceld_line_sample(&c->line, &s) == 0)
        c->queue[ring_push(&c->queue_head, &c->queue_len, kQueueCapacity, &c->queue_lost)] = s;
}

// An ALARM of the watch, kept likewise in a ring of its own, so that alarms never give way to samples.
static void queue_alarm(struct acceld_client* c, const char* text, size_t n)
{
    struct acceld_alarm a;
    if (alarm_from_line(c, text, n, &a) == 0)
        c->alarms[ring_push(&c->alarm_head, &c->alarm_len, kAlarmQueueCapacity, &c->alarms_lost)] = a;
}

static int watching_samples(const struct acceld_client* c)
{
    return c->watching && !(c->watch_flags & ACCELD_WATCH_NO_SAMPLES);
}

static int watching_alarms(const struct acceld_client* c)
{
    return c->watching && (c->watch_flags & ACCELD_WATCH_ALARMS);
}

int keep_streamed(struct acceld_client* c, const char* text, size_t n)
{
    if (watching_samples(c) && is_class(c, "SAMPLE")) {
        queue_sample(c);
        return 1;
    }
    if (watching_alarms(c) && is_class(c, "ALARM")) {
        queue_alarm(c, text, n);
        return 1;
    }
    return 0;
}

static void clear_stream(struct acceld_client* c)
{
    c->queue_head = c->queue_len = 0;
    c->queue_lost = 0;
    c->have_seq = 0;
    c->alarm_head = c->alarm_len = 0;
    c->alarms_lost = 0;
}

// Hands out a sample of the stream unless acceld_next() already delivered it or a newer one.
static int deliver(struct acceld_client* c, const struct acceld_sample* s, struct acceld_sample* out)
{
    if (c->have_seq && s->seq <= c->last_seq)
        return 0;
    *out = *s;
    out->dropped += c->queue_lost;
    c->queue_lost = 0;
    c->have_seq = 1;
    c->last_seq = s->seq;
    return 1;
}

// ----- connecting -------------------------------------------------------------------------------

static void disconnect(struct acceld_client* c)
{
    if (c->fd >= 0)
        close(c->fd);
    c->fd = -1;
    c->start = c->len = 0;
    c->discarding = 0;
    c->peer_closed = 0;
    c->broken = 0;
}

int send_all(struct acceld_client* c, const char* data, size_t n, int64_t deadline)
{
    while (n > 0) {
        const ssize_t sent = send(c->fd, data, n, MSG_NOSIGNAL | MSG_DONTWAIT);
        if (sent > 0) {
            data += sent;
            n -= (size_t)sent;
            continue;
        }
        if (sent < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            struct pollfd pfd = { .fd = c->fd, .events = POLLOUT };
            const int r = poll(&pfd, 1, remaining_ms(deadline));
            if (r < 0)
                return -errno;
            if (r == 0)
                return -ETIMEDOUT;
            continue;
        }
        if (sent < 0 && errno == EINTR)
            continue;
        return sent < 0 ? -errno : -EIO;
    }
    return 0;
}

// One attempt: a socket, connect, and the greeting. 0, or -errno / an ACCELD_E_* code.
static int connect_once(struct acceld_client* c, int64_t deadline)
{
    disconnect(c);
    struct sockaddr_un addr;
    memset(&addr, 0, sizeof addr);
    addr.sun_family = AF_UNIX;
    if (strlen(c->path) >= sizeof addr.sun_path)
        return -ENAMETOOLONG;
    memcpy(addr.sun_path, c->path, strlen(c->path));
    c->fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (c->fd < 0)
        return -errno;
    if (connect(c->fd, (const struct sockaddr*)&addr, sizeof addr) != 0) {
        int e = errno;
        if (e == EAGAIN || e == EINPROGRESS) { // the listen backlog is full: wait for room
            struct pollfd pfd = { .fd = c->fd, .events = POLLOUT };
            const int r = poll(&pfd, 1, remaining_ms(deadline));
            socklen_t len = sizeof e;
            if (r == 0)
                e = ETIMEDOUT;
            else if (r < 0 || getsockopt(c->fd, SOL_SOCKET, SO_ERROR, &e, &len) != 0)
                e = errno;
        }
        if (e != 0) {
            disconnect(c);
            return -e;
        }
    }
    // The greeting: VERSION, or an ERROR (too_many_clients) before the daemon hangs up.
    char* text;
    size_t n;
    int r;
    do
        r = next_line(c, deadline, &text, &n);
    while (r == -EINTR);
    if (r == 0 && is_class(c, "ERROR"))
        r = daemon_error(c);
    else if (r == 0 && !(is_class(c, "VERSION") && (c->line.ok & ACCELD_KEY_PROTO_MAJOR)))
        r = -EPROTO;
    else if (r == 0 && c->line.proto_major != 1)
        r = -EPROTONOSUPPORT;
    if (r != 0) {
        disconnect(c);
        return r == -ECONNRESET ? -ECONNREFUSED : r;
    }
    acceld_line_string(c->line.release, c->release, sizeof c->release);
    c->proto_major = (int)c->line.proto_major;
    c->proto_minor = (c->line.ok & ACCELD_KEY_PROTO_MINOR) ? (int)c->line.proto_minor : 0;
    return 0;
}

ACCELD_EXPORT struct acceld_client* acceld_open(const char* path, int* error)
{
    int dummy;
    int* err = error ? error : &dummy;
    if (!path || !*path) {
        path = secure_getenv("ACCELD_SOCKET");
        if (!path || !*path)
            path = kDefaultSocket;
    }
    struct acceld_client* c = calloc(1, sizeof *c);
    if (!c) {
        *err = -ENOMEM;
        return NULL;
    }
    c->fd = -1;
    c->path = strdup(path);
    c->in = malloc(kLineMax + 1);
    c->queue = calloc(kQueueCapacity, sizeof *c->queue);
    c->c_locale = newlocale(LC_NUMERIC_MASK, "C", (locale_t)0);
    if (!c->path || !c->in || !c->queue || c->c_locale == (locale_t)0) {
        acceld_close(c);
        *err = -ENOMEM;
        return NULL;
    }
    const int r = connect_once(c, deadline_after(kOpenTimeoutMs));
    if (r != 0) {
        acceld_close(c);
        *err = r;
        return NULL;
    }
    *err = 0;
    return c;
}

ACCELD_EXPORT void acceld_close(struct acceld_client* client)
{
    if (!client)
        return;
    disconnect(client);
    if (client->c_locale != (locale_t)0)
        freelocale(client->c_locale);
    free(client->path);
    free(client->in);
    free(client->queue);
    free(client->reply);
    free(client);
}

ACCELD_EXPORT int acceld_fd(const struct acceld_client* client)
{
    return client ? client->fd : -1;
}

ACCELD_EXPORT const char* acceld_release(const struct acceld_client* client)
{
    return client ? client->release : "";
}

ACCELD_EXPORT void acceld_protocol_version(const struct acceld_client* client, int* major, int* minor)
{
    if (major)
        *major = client ? client->proto_major : 0;
    if (minor)
        *minor = client ? client->proto_minor : 0;
}

// ----- requests ---------------------------------------------------------------------------------

// Formats a request in the "C" locale (a decimal point, whatever the program's LC_NUMERIC).
int format_request(struct acceld_client* c, char* buf, size_t cap, const char* fmt, ...)
{
    const locale_t previous = uselocale(c->c_locale);
    va_list args;
    va_start(args, fmt);
    const int n = vsnprintf(buf, cap, fmt, args);
    va_end(args);
    uselocale(previous);
    return n < 0 || (size_t)n >= cap ? -EINVAL : n;
}

static int send_watch(struct acceld_client* c, int64_t deadline);

// Before a request: a connection the daemon closed while the handle was idle (its idle timeout, a
// restart) or that this side gave up on is made again, once, without waiting; a watch is resumed. A
// watching handle whose daemon went away is left for acceld_next() to report.
static int ensure_connected(struct acceld_client* c)
{
    if (c->fd >= 0 && !c->broken && !c->peer_closed && !c->watching) {
        // Whatever came since the last answer is not for the next request (an idle connection's
        // ERROR before the daemon closed it); reading it also tells whether the daemon is still there.
        struct pollfd pfd = { .fd = c->fd, .events = POLLIN };
        while (!c->peer_closed && poll(&pfd, 1, 0) == 1) {
            c->start = c->len = 0;
            if (fill(c, now_ms()) < 0)
                break;
        }
        c->start = c->len = 0;
    }
    if (c->fd >= 0 && !c->broken && !c->peer_closed)
        return 0;
    if (c->watching && c->peer_closed && !c->broken)
        return -ECONNRESET;
    const int r = connect_once(c, deadline_after(kOpenTimeoutMs));
    if (r != 0)
        return r;
    // Whatever the old connection still held belongs to it.
    clear_stream(c);
    return c->watching ? send_watch(c, deadline_after(kWatchTimeoutMs)) : 0;
}

// Sends one request line and waits for its answer: an object of class `want` (NULL: the first that is
// not a sample of the watch) or an ERROR, left parsed in c->line with its text in *text. Samples of the
// watch that arrive meanwhile are queued. A request whose answer does not come in time leaves the
// connection out of step: it is made again before the next request.
int transact(struct acceld_client* c, const char* request, size_t n, const char* want, int timeout_ms,
    char** text, size_t* len)
{
    const int64_t deadline = deadline_after(timeout_ms);
    int r;
    for (int attempt = 0;; ++attempt) {
        if ((r = ensure_connected(c)) != 0)
            return r;
        r = send_all(c, request, n, deadline);
        if (r == 0)
            r = send_all(c, "\n", 1, deadline);
        if (r == -EPIPE || r == -ECONNRESET) {
            c->peer_closed = 1;
            if (!c->watching && attempt == 0)
                continue; // closed between the check and the request: once more, on a new connection
            return -ECONNRESET;
        }
        if (r != 0) {
            c->broken = 1;
            return r;
        }
        break;
    }
    for (;;) {
        r = next_line(c, deadline, text, len);
        if (r == -EPROTO)
            continue; // not an object: not an answer either
        if (r != 0) {
            if (r != -ECONNRESET)
                c->broken = 1;
            return r;
        }
        const int streamed = keep_streamed(c, *text, *len);
        if (is_class(c, "ERROR"))
            return daemon_error(c);
        if (want ? is_class(c, want) : !streamed)
            return 0;
    }
}

static int send_watch(struct acceld_client* c, int64_t deadline)
{
    char request[128];
    const unsigned f = c->watch_flags;
    const int n = (f & ACCELD_WATCH_NO_SAMPLES)
        ? format_request(c, request, sizeof request, "{\"cmd\":\"watch\",\"alarms\":true,\"samples\":false}")
        : format_request(c, request, sizeof request, "{\"cmd\":\"watch\",\"rate_hz\":%.17g%s%s}",
            c->watch_rate, (f & ACCELD_WATCH_RAW) ? ",\"raw\":true" : "",
            (f & ACCELD_WATCH_ALARMS) ? ",\"alarms\":true" : "");
    if (n < 0)
        return n;
    char* text;
    size_t len;
    return transact(c, request, (size_t)n, "WATCH", remaining_ms(deadline), &text, &len);
}

ACCELD_EXPORT int acceld_watch(struct acceld_client* client, double rate_hz, unsigned flags)
{
    if (!client || !isfinite(rate_hz) || (flags & ~kWatchFlags))
        return -EINVAL;
    // Alarms alone: the daemon takes neither a rate nor raw samples with them.
    if ((flags & ACCELD_WATCH_NO_SAMPLES)
        && (!(flags & ACCELD_WATCH_ALARMS) || (flags & ACCELD_WATCH_RAW) || rate_hz != 0))
        return -EINVAL;
    const int was_watching = client->watching;
    const double old_rate = client->watch_rate;
    const unsigned old_flags = client->watch_flags;
    client->watching = 1;
    client->watch_rate = rate_hz;
    client->watch_flags = flags;
    const int r = send_watch(client, deadline_after(kWatchTimeoutMs));
    if (r != 0 && r != -ECONNRESET && r != -ETIMEDOUT) { // refused: the previous watch goes on
        client->watching = was_watching;
        client->watch_rate = old_rate;
        client->watch_flags = old_flags;
    }
    return r;
}

ACCELD_EXPORT int acceld_unwatch(struct acceld_client* client)
{
    if (!client)
        return -EINVAL;
    const int was_watching = client->watching;
    client->watching = 0;
    clear_stream(client);
    if (!was_watching && (client->fd < 0 || client->peer_closed))
        return 0;
    static const char request[] = "{\"cmd\":\"unwatch\"}";
    char* text;
    size_t len;
    const int r = transact(client, request, sizeof request - 1, "WATCH", kWatchTimeoutMs, &text, &len);
    clear_stream(client);
    return r;
}

ACCELD_EXPORT int acceld_read(struct acceld_client* client, struct acceld_sample* sample, int timeout_ms)
{
    if (!client || !sample)
        return -EINVAL;
    static const char request[] = "{\"cmd\":\"read\"}";
    char* text;
    size_t len;
    int r = transact(client, request, sizeof request - 1, "SAMPLE", timeout_ms, &text, &len);
    if (r == 0 && (r = acceld_line_sample(&client->line, sample)) == 0)
        sample->dropped = 0; // a stream's count, not the answer's
    return r;
}

ACCELD_EXPORT int acceld_request(
    struct acceld_client* client, const char* request_json, const char** reply, int timeout_ms)
{
    if (!client || !request_json || strchr(request_json, '\n'))
        return -EINVAL;
    char* text;
    size_t len;
    const int r = transact(client, request_json, strlen(request_json), NULL, timeout_ms, &text, &len);
    return r != 0 ? r : keep_reply(client, text, len, reply);
}

ACCELD_EXPORT int acceld_status(struct acceld_client* client, const char** json, int timeout_ms)
{
    if (!client)
        return -EINVAL;
    static const char request[] = "{\"cmd\":\"status\"}";
    char* text;
    size_t len;
    const int r = transact(client, request, sizeof request - 1, "STATUS", timeout_ms, &text, &len);
    return r != 0 ? r : keep_reply(client, text, len, json);
}

// ----- the stream -------------------------------------------------------------------------------

// The next message of the stream: ACCELD_EVENT_SAMPLE with *sample filled, or, when `alarm` is not NULL,
// ACCELD_EVENT_ALARM with *alarm; or a negative code. Queued alarms go before the queued samples they
// came before (an ALARM precedes the SAMPLE that decided it); without `alarm` they are passed over.
static int next_message(
    struct acceld_client* c, struct acceld_sample* sample, struct acceld_alarm* alarm, int timeout_ms)
{
    if (c->broken) {
        const int r = ensure_connected(c);
        if (r != 0)
            return r;
    }
    for (;;) {
        const struct acceld_sample* s = c->queue_len > 0 ? &c->queue[c->queue_head] : NULL;
        if (c->alarm_len > 0) {
            const struct acceld_alarm* a = &c->alarms[c->alarm_head];
            if (!s || !(a->flags & ACCELD_ALARM_DECIDED) || a->seq <= s->seq) {
                c->alarm_head = (c->alarm_head + 1) % kAlarmQueueCapacity;
                --c->alarm_len;
                if (!alarm)
                    continue;
                *alarm = *a;
                alarm->dropped = c->alarms_lost;
                c->alarms_lost = 0;
                return ACCELD_EVENT_ALARM;
            }
        }
        if (!s)
            break;
        c->queue_head = (c->queue_head + 1) % kQueueCapacity;
        --c->queue_len;
        if (deliver(c, s, sample))
            return ACCELD_EVENT_SAMPLE;
    }
    const int64_t deadline = deadline_after(timeout_ms);
    for (;;) {
        char* text;
        size_t n;
        int r = next_line(c, deadline, &text, &n);
        if (r == -ETIMEDOUT && timeout_ms == 0)
            return -EAGAIN;
        if (r != 0)
            return r;
        if (is_class(c, "SAMPLE") && watching_samples(c)) {
            struct acceld_sample got;
            if ((r = acceld_line_sample(&c->line, &got)) != 0)
                return r;
            if (deliver(c, &got, sample))
                return ACCELD_EVENT_SAMPLE;
        } else if (is_class(c, "ALARM") && alarm && watching_alarms(c)) {
            if ((r = alarm_from_line(c, text, n, alarm)) != 0)
                return r;
            alarm->dropped = c->alarms_lost;
            c->alarms_lost = 0;
            return ACCELD_EVENT_ALARM;
        } else if (is_class(c, "ERROR")) {
            return daemon_error(c);
        }
        // Other classes (a late WATCH answer, objects this library does not know) are passed over.
    }
}

ACCELD_EXPORT int acceld_next(struct acceld_client* client, struct acceld_sample* sample, int timeout_ms)
{
    if (!client || !sample || !watching_samples(client))
        return -EINVAL;
    const int r = next_message(client, sample, NULL, timeout_ms);
    return r < 0 ? r : 0;
}

ACCELD_EXPORT int acceld_next_event(struct acceld_client* client, struct acceld_event* event, int timeout_ms)
{
    if (!client || !event || !client->watching)
        return -EINVAL;
    memset(event, 0, sizeof *event);
    const int r = next_message(client, &event->sample, &event->alarm, timeout_ms);
    if (r < 0)
        return r;
    event->kind = r;
    return 0;
}

ACCELD_EXPORT int acceld_reconnect(struct acceld_client* client, int timeout_ms)
{
    if (!client)
        return -EINVAL;
    const int64_t deadline = deadline_after(timeout_ms);
    for (;;) {
        int r = connect_once(client, deadline);
        if (r == 0) {
            clear_stream(client);
            if (!client->watching)
                return 0;
            r = send_watch(client, deadline_after(kWatchTimeoutMs));
            if (r != -ECONNRESET)
                return r;
        }
        if (r != -ENOENT && r != -ECONNREFUSED && r != -ECONNRESET && r != -EAGAIN)
            return r;
        if (remaining_ms(deadline) == 0)
            return r;
        const int wait = remaining_ms(deadline);
        poll(NULL, 0, wait < 0 || wait > kRetryMs ? kRetryMs : wait);
    }
}
