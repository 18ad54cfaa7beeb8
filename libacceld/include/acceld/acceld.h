// SPDX-License-Identifier: MIT
// libacceld: read calibrated tilt from acceld's Unix socket in C (and C++, and any language with a C FFI).
// The whole API; libacceld(3) is the same text as a manual page.
#ifndef ACCELD_ACCELD_H
#define ACCELD_ACCELD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/*
 * Overview
 *
 *     struct acceld_client *c = acceld_open(NULL, &err); // $ACCELD_SOCKET, else /run/acceld/acceld.sock
 *     struct acceld_sample s;
 *     acceld_read(c, &s, 1000);                          // the latest sample
 *     acceld_watch(c, 10, 0);                            // a stream at 10 Hz
 *     while (acceld_next(c, &s, -1) == 0)
 *         printf("pitch %.2f roll %.2f\n", s.pitch, s.roll);
 *     acceld_close(c);
 *
 * Errors. Every function that can fail returns 0 (or a length) on success and a negative code on
 * failure: -errno for system errors (-ENOENT: no socket at the path, -ECONNREFUSED: no daemon behind it,
 * -EACCES: not in the socket's group, -ETIMEDOUT, -EINTR: a signal interrupted a wait, -ECONNRESET: the
 * daemon closed the connection, -EPROTO: the daemon sent something that is not the protocol), or one of
 * the ACCELD_E_* codes below when the daemon answered with an ERROR object. acceld_strerror() names any
 * of them; acceld_error_message() gives the daemon's own words for the last ERROR.
 *
 * Timeouts are in milliseconds: -1 waits for ever, 0 does not wait at all.
 *
 * Versions. Functions and flags marked "since 0.2" are in symbol version ACCELD_0.2 (a program that
 * uses them needs libacceld0 0.2.0); the structures of 0.1 keep their size and layout.
 *
 * Threads. A handle is used by one thread at a time: the library takes no lock, so calls on the same
 * handle from two threads at once must be serialised by the caller (or each thread opens its own
 * handle; handles are independent). The library has no global state; acceld_strerror() may be called
 * from any thread. The progress callback of acceld_calibrate() runs in the calling thread. The library
 * installs no signal handler and never raises SIGPIPE.
 *
 * Memory. acceld_open() allocates the handle and its buffers; nothing is allocated per sample. Strings
 * the library returns (status, calibration, messages) belong to the handle and stay valid until the
 * next call on it.
 */

/* The daemon's ERROR codes (docs/PROTOCOL.md), as returned values. */
enum acceld_error {
    ACCELD_E_BAD_REQUEST = -1000, /* "bad_request": a field of the wrong type or out of range */
    ACCELD_E_UNKNOWN_COMMAND = -1001, /* "unknown_command" */
    ACCELD_E_LINE_TOO_LONG = -1002, /* "line_too_long" */
    ACCELD_E_BUSY = -1003, /* "busy": a calibration is already running, or too many native watchers */
    ACCELD_E_TOO_MANY_CLIENTS = -1004, /* "too_many_clients": the daemon refused the connection */
    ACCELD_E_PERMISSION = -1005, /* "permission": only root and socket.admin_group may do this */
    ACCELD_E_UNAVAILABLE = -1006, /* "unavailable": no sample yet, the sensor is absent, nothing to cancel */
    ACCELD_E_FAILED = -1007, /* "failed": the fit refused the data, or saving it failed */
    ACCELD_E_DAEMON = -1099, /* an ERROR code this version of the library does not know */
};

/* A description of any code these functions return: an ACCELD_E_* code or a negative errno. The string
 * is static. */
const char* acceld_strerror(int error);

/* struct acceld_sample.flags */
#define ACCELD_SAMPLE_SATURATED (1u << 0) /* a device sample in the block sat at the end of the range */
#define ACCELD_SAMPLE_GAP (1u << 1) /* device samples were lost just before this one */
/* a zero reference applies: g and the angles are relative to it (the device frame's: frame_*) */
#define ACCELD_SAMPLE_REFERENCE (1u << 2)

/* struct acceld_sample.fields: which of the members that a SAMPLE may lack this one had. */
#define ACCELD_FIELD_RAW (1u << 0)
#define ACCELD_FIELD_MS2 (1u << 1)
#define ACCELD_FIELD_AVERAGED (1u << 2)
#define ACCELD_FIELD_HEALTH (1u << 3)
#define ACCELD_FIELD_INCLINATION (1u << 4)
#define ACCELD_FIELD_FRAME_ANGLES (1u << 5)

/* The calibration's health verdict on calibrated samples (STATUS calibration.health). */
enum acceld_health {
    ACCELD_HEALTH_NONE = 0, /* the sample is not calibrated */
    ACCELD_HEALTH_UNKNOWN = 1, /* not enough still time seen yet (or a verdict this library does not know) */
    ACCELD_HEALTH_OK = 2,
    ACCELD_HEALTH_DRIFTED = 3, /* the offset has moved since the calibration: recalibrate */
};

/*
 * One SAMPLE object. Its size and layout never change within SONAME libacceld.so.0: fields the protocol
 * adds take the reserved room at the end, each with an ACCELD_FIELD_* bit that says whether the daemon
 * sent it, so a program built against an older header keeps working with a newer library and the
 * reverse. Booleans the protocol adds become ACCELD_SAMPLE_* flags.
 */
struct acceld_sample {
    uint64_t seq; /* output sample number; consecutive unless samples were lost (see dropped, flags) */
    double time; /* Unix seconds when the sample was complete */
    double mono; /* the same instant, CLOCK_MONOTONIC seconds */
    double raw[3]; /* mean raw counts per axis, sensor frame (ACCELD_FIELD_RAW) */
    double g[3]; /* acceleration in g, device frame */
    double ms2[3]; /* the same in m/s^2 (ACCELD_FIELD_MS2) */
    double pitch; /* degrees: atan2(-x, sqrt(y^2 + z^2)) */
    double roll; /* degrees: atan2(y, z) */
    uint64_t dropped; /* messages this client lost just before this one (the daemon's and the library's) */
    uint32_t averaged; /* device samples averaged into this one (ACCELD_FIELD_AVERAGED) */
    uint32_t flags; /* ACCELD_SAMPLE_* */
    uint32_t fields; /* ACCELD_FIELD_* */
    int32_t health; /* enum acceld_health (ACCELD_FIELD_HEALTH) */
    bool calibrated; /* whether a calibration was applied */
    uint8_t reserved_bytes[7];
    double inclination; /* degrees: the z axis's angle from vertical (ACCELD_FIELD_INCLINATION) */
    /* With a zero reference, the angles in the device frame (ACCELD_FIELD_FRAME_ANGLES), degrees. */
    double frame_pitch;
    double frame_roll;
    double frame_inclination;
    double reserved[6]; /* zero; room for the fields the protocol adds */
};

/* An open connection to acceld. */
struct acceld_client;

/*
 * Connects to the daemon's socket at `path` (NULL: $ACCELD_SOCKET when set and not empty, else
 * /run/acceld/acceld.sock) and reads its VERSION greeting, waiting up to 10 s for it (a socket-activated
 * daemon starts on the first connection). Returns the handle, or NULL with the reason in *error (when
 * error is not NULL): -ENOENT, -ECONNREFUSED, -EACCES, -ETIMEDOUT, ACCELD_E_TOO_MANY_CLIENTS,
 * -EPROTONOSUPPORT (the daemon speaks another major version of the protocol), -ENOMEM.
 */
struct acceld_client* acceld_open(const char* path, int* error);

/* Closes the connection and frees the handle. NULL is allowed. */
void acceld_close(struct acceld_client* client);

/*
 * The socket's file descriptor, for the caller's own poll/epoll loop: when it is readable, call
 * acceld_next(client, &sample, 0) until it returns -EAGAIN (the library may hold several samples from
 * one read). The descriptor changes when the connection is re-established (acceld_reconnect(), or a
 * request after the daemon closed an idle connection): take it again after those. Do not read from it
 * or close it yourself. -1 when not connected.
 */
int acceld_fd(const struct acceld_client* client);

/* The daemon's release ("0.2.0") and protocol version from its VERSION greeting. */
const char* acceld_release(const struct acceld_client* client);
void acceld_protocol_version(const struct acceld_client* client, int* major, int* minor);

/*
 * The latest sample (the "read" request). ACCELD_E_UNAVAILABLE before the daemon's first sample.
 * On a handle that is watching, the answer is the first sample that arrives after the request (the
 * daemon's latest either way), and the stream goes on unchanged: acceld_next() never delivers a sample
 * twice.
 */
int acceld_read(struct acceld_client* client, struct acceld_sample* sample, int timeout_ms);

/* acceld_watch() flags */
#define ACCELD_WATCH_RAW (1u << 0) /* uncalibrated g (mount x counts / LSB per g) */
/* Since 0.2 (a 0.1 library refuses them with -EINVAL): the tilt alarms as well, read with
 * acceld_next_event(); and with ALARMS, no samples at all (rate_hz and RAW are then not allowed). */
#define ACCELD_WATCH_ALARMS (1u << 1)
#define ACCELD_WATCH_NO_SAMPLES (1u << 2)

/*
 * Starts a stream of samples (the "watch" request): one each time at least 1/rate_hz has passed since the
 * previous, or every sample with rate_hz = 0. The daemon checks the rate (0..3200 Hz:
 * ACCELD_E_BAD_REQUEST outside it); a NaN or infinite rate, or an unknown flag, is -EINVAL here. A new
 * watch replaces the previous one. Waits up to 5 s for the daemon's answer.
 *
 * With ACCELD_WATCH_ALARMS the stream carries the tilt alarms too: first each configured limit's
 * state, then one ALARM at each raise and clear (docs/LEVEL.md), read with acceld_next_event().
 * ACCELD_WATCH_ALARMS | ACCELD_WATCH_NO_SAMPLES watches the alarms alone (rate_hz must be 0).
 */
int acceld_watch(struct acceld_client* client, double rate_hz, unsigned flags);

/* Ends the stream (the "unwatch" request); samples already received are discarded. */
int acceld_unwatch(struct acceld_client* client);

/*
 * The next sample of the stream, waiting up to timeout_ms: 0 with *sample filled; -EAGAIN when
 * timeout_ms is 0 and none is there yet; -ETIMEDOUT when none came in time; -EINVAL when the handle is
 * not watching samples (no watch, or ACCELD_WATCH_NO_SAMPLES); -EPROTO for a line that is not a
 * well-formed SAMPLE (it is skipped: the next call goes on with the next line); -ECONNRESET when the
 * daemon closed the connection (it stopped or restarted).
 *
 * The library does not reconnect a stream behind the caller's back: after -ECONNRESET, the samples of
 * the time without a connection are gone, and acceld_reconnect() connects again and resumes the watch
 * (its seq numbers start again if the daemon restarted). A consumer slower than the stream loses whole
 * samples, never parts of one: the daemon drops them once this client's queue is full, and the next
 * sample's `dropped` says how many.
 */
int acceld_next(struct acceld_client* client, struct acceld_sample* sample, int timeout_ms);

/*
 * Connects again to the same socket, retrying every 100 ms for up to timeout_ms while there is no
 * daemon (-ENOENT, -ECONNREFUSED: a restart, or socket activation starting it), and resumes the watch
 * the handle had. 0 when connected; the descriptor (acceld_fd) has changed. After a failure the handle
 * has no connection (acceld_next: -ENOTCONN) until a later acceld_reconnect succeeds.
 */
int acceld_reconnect(struct acceld_client* client, int timeout_ms);

/*
 * The daemon's STATUS object, as one line of JSON in *json (owned by the handle, valid until the next
 * call on it). Returns its length. Samples of a watch that arrive meanwhile are kept for acceld_next().
 */
int acceld_status(struct acceld_client* client, const char** json, int timeout_ms);

/*
 * Any request, as one line of JSON without the newline (`{"cmd":"calibration"}`), for the requests
 * this API has no function for. *reply is the answer's line (owned by the handle), for requests whose
 * answer is not a SAMPLE. Returns its length, or the ERROR's code.
 */
int acceld_request(
    struct acceld_client* client, const char* request_json, const char** reply, int timeout_ms);

/* What a PROGRESS object of a calibration says (strings valid during the callback only). */
struct acceld_progress {
    const char* state; /* waiting, capturing, captured, rejected, fitting, done, cancelled */
    const char* instruction; /* what to do now ("Lay the device on a face so that..."), or "" */
    const char* message; /* what happened, or "" */
    int pose; /* the pose being captured (1-based), 0 when none */
    int poses; /* how many the session aims for, 0 when not known */
    double fraction; /* progress of the session, 0..1 */
    const char* json; /* the whole PROGRESS line */
};

/* Called for each PROGRESS object; a non-zero return cancels the session. */
typedef int (*acceld_progress_fn)(const struct acceld_progress* progress, void* user);

/* Options of acceld_calibrate(); fields left 0 or NULL take the daemon's defaults. */
struct acceld_calibrate_options {
    uint32_t size; /* sizeof(struct acceld_calibrate_options), for fields later versions add */
    uint32_t poses; /* exactly that many poses (6..26); 0: the session adapts */
    const char* method; /* "auto", "pso", "pso12", "six-position"; NULL: the configured default */
    double duration_s; /* free mode: how long to take still poses */
    bool free_mode; /* take whatever still poses are made, instead of asking for each */
    bool dry_run; /* compute, do not apply */
};

/*
 * Runs a calibration session on the daemon (root and socket.admin_group only: ACCELD_E_PERMISSION),
 * calling `progress` (may be NULL) for each PROGRESS object, until the daemon's CALIBRATION answer,
 * which goes to *calibration_json (may be NULL; owned by the handle). Returns 0; -ECANCELED when the
 * callback cancelled the session (the daemon confirmed it); ACCELD_E_BUSY when another runs;
 * ACCELD_E_FAILED when the fit refused the data; -ETIMEDOUT when the daemon stops answering:
 * while a session waits for the person (which may take any time), the library asks `status` after 5 s
 * of silence and waits on for as long as the daemon answers within 5 s.
 * When a signal interrupts the wait, the callback is called again with the last PROGRESS, so that one
 * that checks a flag set by a signal handler can cancel at once. `options` may be NULL; otherwise its
 * size must be set (-EINVAL without it; -E2BIG for a field set that this library does not know).
 */
int acceld_calibrate(struct acceld_client* client, const struct acceld_calibrate_options* options,
    acceld_progress_fn progress, void* user, const char** calibration_json);

/* ----- Since 0.2: the zero reference, steady readings and tilt alarms --------------------------- */

/*
 * The zero reference (docs/LEVEL.md): an orientation that reads pitch = roll = 0, made on the daemon by
 * acceld_level_zero() and kept there across restarts. While one applies, samples carry
 * ACCELD_SAMPLE_REFERENCE and their angles are relative to it.
 */

/* struct acceld_reference.flags */
#define ACCELD_REFERENCE_APPLIES (1u << 0) /* a reference applies to the angles now ("reference") */
#define ACCELD_REFERENCE_RECORDED (1u << 1) /* one is recorded: method, created, offset, rotation are set */
#define ACCELD_REFERENCE_SURFACE (1u << 2) /* "reversal": surface_* and placements_apart are set */
#define ACCELD_REFERENCE_SAVED (1u << 3) /* the end of a session: the new reference was saved */

/*
 * One LEVEL object. Fixed size, filled by the library (no allocation); the strings belong to the handle
 * and stay valid until the next call on it ("" when the daemon did not send them). What a program needs
 * to act on is here; the rest (the raw captures it was computed from) is in `json`.
 */
struct acceld_reference {
    uint32_t flags; /* ACCELD_REFERENCE_* */
    uint32_t reserved_flags;
    const char* method; /* "relative", "level_surface" or "reversal" */
    const char* created; /* when it was made, ISO-8601 UTC */
    const char* made_under; /* the calibration in force then, in words */
    const char* path; /* the daemon's level.json */
    const char* report; /* what happened to it (loaded, saved, withdrawn...), in words */
    const char* json; /* the whole LEVEL line */
    /* The zero direction's tilt in the device frame, degrees, with standard errors. */
    double offset_pitch, offset_roll, offset_pitch_se, offset_roll_se;
    /* ACCELD_REFERENCE_SURFACE: the surface's tilt seen from the first placement, and the angle
     * between the two placements' readings, degrees. */
    double surface_pitch, surface_roll, surface_pitch_se, surface_roll_se;
    double placements_apart;
    double rotation[3][3]; /* R, rows: g_ref = R g_dev; the identity when none is recorded */
    double reserved[8]; /* zero; room for what LEVEL adds */
};

/* The zero reference in force (the "level" request). */
int acceld_level(struct acceld_client* client, struct acceld_reference* reference, int timeout_ms);

/*
 * Makes a new zero reference (the "level_zero" request; root and socket.admin_group only:
 * ACCELD_E_PERMISSION). `method` is "relative" (NULL: the daemon's default, relative: the orientation
 * now becomes zero), "level_surface" (the board's mounting offset, on a surface known to be level) or
 * "reversal" (two placements half a turn apart on any flat surface); the daemon refuses other names
 * (ACCELD_E_BAD_REQUEST), and this library anything but lower-case letters and '_' (-EINVAL). The session
 * runs as acceld_calibrate()'s does: `progress` (may be NULL) for each PROGRESS ("waiting", "capturing",
 * "turn", "captured", "rejected", "done"), a non-zero return cancels it (-ECANCELED, the reference in force
 * unchanged), no time limit while the daemon answers. The new reference goes to *reference (may be NULL;
 * ACCELD_REFERENCE_SAVED set). ACCELD_E_BUSY when a calibration or level session runs; ACCELD_E_FAILED when
 * no zero could be computed or saved.
 */
int acceld_level_zero(struct acceld_client* client, const char* method, acceld_progress_fn progress,
    void* user, struct acceld_reference* reference);

/* Withdraws the zero reference (the "level_clear" request; admins only): angles are the device frame's
 * again. *reference (may be NULL) is the daemon's answer, without ACCELD_REFERENCE_APPLIES. */
int acceld_level_clear(struct acceld_client* client, struct acceld_reference* reference, int timeout_ms);

/* struct acceld_steady.flags */
#define ACCELD_STEADY_STILL (1u << 0) /* the device stayed still over the window (else see message) */
#define ACCELD_STEADY_CALIBRATED (1u << 1)
#define ACCELD_STEADY_REFERENCE (1u << 2) /* the angles are relative to the zero reference */
#define ACCELD_STEADY_FRAME_ANGLES (1u << 3) /* frame_* are set (with a reference) */

/* One STEADY object: the mean of a window of samples and how well it is known. */
struct acceld_steady {
    double average_s; /* asked for */
    double duration_s; /* the first to the last sample's time */
    uint64_t samples; /* how many */
    double effective_samples; /* the pitch series' count over its integrated autocorrelation time */
    double mono, end_mono; /* the first and last sample's CLOCK_MONOTONIC time */
    double g[3]; /* the window's mean vector, g (calibrated and relative to a reference as SAMPLE's) */
    double pitch, roll, inclination; /* of the mean vector, degrees */
    double pitch_se, roll_se, inclination_se; /* standard errors, degrees */
    double frame_pitch, frame_roll, frame_inclination; /* the device frame's view (STEADY_FRAME_ANGLES) */
    uint32_t flags; /* ACCELD_STEADY_* */
    uint32_t reserved_flags;
    const char* message; /* without ACCELD_STEADY_STILL: what moved, in words; else "" (the handle's) */
    double reserved[8]; /* zero */
};

/*
 * A steady reading (the "read" request with average_s): the mean of the next `seconds` of samples
 * (0.1..3600: ACCELD_E_BAD_REQUEST outside it; NaN or infinity: -EINVAL), with standard errors that
 * allow for the correlation between samples. timeout_ms counts from the request, so it must leave room
 * for the averaging itself (-1: wait as long as it takes). ACCELD_E_UNAVAILABLE when the samples
 * stopped meanwhile; on a watching handle, the stream's samples are kept for acceld_next() meanwhile
 * (past 256 the oldest give way, as for any request: acceld_next()'s `dropped` tells).
 */
int acceld_read_steady(
    struct acceld_client* client, double seconds, struct acceld_steady* steady, int timeout_ms);

/* struct acceld_alarm.state */
enum acceld_alarm_state {
    ACCELD_ALARM_UNKNOWN = 0, /* no sample has been evidence yet (or a state this library does not know) */
    ACCELD_ALARM_CLEAR = 1,
    ACCELD_ALARM_RAISED = 2,
};

/* struct acceld_alarm.flags */
#define ACCELD_ALARM_CHANGE (1u << 0) /* a raise or a clear as it happens; else a state stated */
#define ACCELD_ALARM_DECIDED (1u << 1) /* seq, time, mono and value are the deciding sample's */

/* One ALARM object: one tilt limit's state. */
struct acceld_alarm {
    char limit[24]; /* its key in [alarm]: "pitch_max", "pitch_min", "roll_max", "roll_min", "inclination_max"
                     */
    char angle[16]; /* the angle it watches: "pitch", "roll", "inclination" */
    int32_t state; /* enum acceld_alarm_state */
    uint32_t flags; /* ACCELD_ALARM_* */
    double threshold; /* the limit, degrees */
    uint64_t seq; /* the sample that decided the state (ACCELD_ALARM_DECIDED) */
    double time, mono;
    double value; /* the angle then, degrees */
    uint64_t dropped; /* alarms this library gave up just before this one (its queue was full) */
    double reserved[4]; /* zero */
};

/* struct acceld_event.kind */
enum acceld_event_kind {
    ACCELD_EVENT_SAMPLE = 1, /* .sample is set */
    ACCELD_EVENT_ALARM = 2, /* .alarm is set */
};

/* What acceld_next_event() delivers: one message of the stream, its kind saying which member is set
 * (the other is zero). Kinds a later library adds come only to watches that ask for them. */
struct acceld_event {
    int32_t kind; /* enum acceld_event_kind */
    uint32_t reserved_flags;
    struct acceld_sample sample;
    struct acceld_alarm alarm;
    double reserved[8];
};

/*
 * The next message of the stream, sample or alarm, in the daemon's order (an ALARM comes before the
 * SAMPLE that decided it), with acceld_next()'s return values and rules. acceld_next() stays the call
 * for samples alone, and is unchanged: a handle that never asks for ACCELD_WATCH_ALARMS gets no ALARM,
 * and acceld_next() passes over the ALARMs of one that did, so a program that asks for alarms reads
 * with this function. Why a second call rather than a wider acceld_next(): struct acceld_sample is part
 * of the 0.1 ABI, and a program built against it must not get anything else in it. ALARMs are answers
 * the daemon never drops; those that arrive while a request waits are kept (a few dozen, far more than
 * the limits), with the stream's samples, and delivered in order.
 */
int acceld_next_event(struct acceld_client* client, struct acceld_event* event, int timeout_ms);

/* The message of the daemon's last ERROR answer on this handle ("" when none). */
const char* acceld_error_message(const struct acceld_client* client);

#ifdef __cplusplus
}
#endif

#endif
