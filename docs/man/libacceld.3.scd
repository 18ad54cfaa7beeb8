libacceld(3)
; SPDX-License-Identifier: MIT

# NAME

libacceld - read calibrated tilt from acceld in C

# SYNOPSIS

```
#include <acceld/acceld.h>

struct acceld_client *acceld_open(const char *path, int *error);
void acceld_close(struct acceld_client *client);
int acceld_fd(const struct acceld_client *client);
const char *acceld_release(const struct acceld_client *client);
void acceld_protocol_version(const struct acceld_client *client, int *major, int *minor);

int acceld_read(struct acceld_client *client, struct acceld_sample *sample, int timeout_ms);
int acceld_watch(struct acceld_client *client, double rate_hz, unsigned flags);
int acceld_unwatch(struct acceld_client *client);
int acceld_next(struct acceld_client *client, struct acceld_sample *sample, int timeout_ms);
int acceld_reconnect(struct acceld_client *client, int timeout_ms);

int acceld_status(struct acceld_client *client, const char **json, int timeout_ms);
int acceld_request(struct acceld_client *client, const char *request_json,
                   const char **reply, int timeout_ms);
int acceld_calibrate(struct acceld_client *client,
                     const struct acceld_calibrate_options *options,
                     acceld_progress_fn progress, void *user,
                     const char **calibration_json);

const char *acceld_strerror(int error);
const char *acceld_error_message(const struct acceld_client *client);

/* since 0.2 */
int acceld_level(struct acceld_client *client, struct acceld_reference *reference,
                 int timeout_ms);
int acceld_level_zero(struct acceld_client *client, const char *method,
                      acceld_progress_fn progress, void *user,
                      struct acceld_reference *reference);
int acceld_level_clear(struct acceld_client *client, struct acceld_reference *reference,
                       int timeout_ms);
int acceld_read_steady(struct acceld_client *client, double seconds,
                       struct acceld_steady *steady, int timeout_ms);
int acceld_next_event(struct acceld_client *client, struct acceld_event *event,
                      int timeout_ms);
```

Compile and link with *cc prog.c $(pkg-config --cflags --libs acceld)*.

# DESCRIPTION

*libacceld* is the client library of *acceld*(8), the daemon that serves calibrated pitch, roll and
acceleration from an ADXL345 accelerometer on a Unix socket. It speaks the daemon's protocol
(newline-delimited JSON) so that a program deals in plain structures: it connects, reads the
greeting, frames and checks every line the daemon sends (a line that is not the protocol is refused,
never trusted), turns the daemon's errors into return values, keeps the samples of a stream that
arrive while a request waits for its answer, and reports the loss of the daemon. It is plain C with
no dependency but the C library; the handle is opaque, nothing is allocated per sample, and only the
*acceld_\** functions are exported (symbol versions *ACCELD_0* and, for the functions of release
0.2, *ACCELD_0.2*; SONAME *libacceld.so.0*).

*acceld_open*() connects to _path_, or with NULL to *$ACCELD_SOCKET* when it is set and not empty,
else to _/run/acceld/acceld.sock_, and waits up to 10 s for the daemon's VERSION greeting (a
socket-activated daemon starts on the first connection). On failure it returns NULL with the reason
in *\*error*. *acceld_close*() closes the connection and frees the handle.

*acceld_read*() asks for the latest sample. *acceld_watch*() starts a stream: a sample each time at
least 1/_rate_hz_ seconds have passed since the previous one, or every sample when _rate_hz_ is 0
(flag *ACCELD_WATCH_RAW*: uncalibrated g). *acceld_next*() returns the stream's next sample.
*acceld_unwatch*() ends the stream.

*acceld_fd*() is the socket's descriptor, for a program's own *poll*(2) or *epoll*(7) loop: when it
is readable, call *acceld_next*(_client_, &_sample_, 0) until it returns *-EAGAIN*, since one read
may bring several samples. It changes when the connection is made again; do not read from it or
close it.

*acceld_status*() returns the daemon's STATUS object as one line of JSON. *acceld_request*() sends
any request (one line of JSON, without the newline) and returns its answer, for the requests that
have no function of their own. The strings both return belong to the handle and stay valid until
the next call on it.

*acceld_calibrate*() runs a calibration session on the daemon, calling _progress_ with each
PROGRESS object (a *struct acceld_progress*: _state_, _instruction_, _message_, _pose_, _poses_,
_fraction_ and the whole line as _json_); a non-zero return from the callback cancels the session.
When a signal interrupts the wait, the callback is called again with the last PROGRESS, so that a
callback that checks a flag set by a signal handler can cancel at once. The result, the daemon's
CALIBRATION object, goes to *\*calibration_json*. _options_ may be NULL; otherwise set its _size_ to
*sizeof(struct acceld_calibrate_options)* and fill what differs from the daemon's defaults:
_method_, _poses_, _free_mode_ with _duration_s_, _dry_run_. Calibrating is for root and the members
of the daemon's admin group.

# THE ZERO REFERENCE, STEADY READINGS AND ALARMS (since 0.2)

A zero reference is an orientation that reads pitch = roll = 0 (the daemon's *level*, see
_/usr/share/doc/acceld/LEVEL.md_). *acceld_level*() fills a *struct acceld_reference* with the one in
force: _flags_ (*ACCELD_REFERENCE_APPLIES*: the angles are relative to it now;
*ACCELD_REFERENCE_RECORDED*: _method_, _created_, _made_under_, the _offset_\*_ angles with their
standard errors and the _rotation_ matrix are set; *ACCELD_REFERENCE_SURFACE*: a reversal's
_surface_\* and _placements_apart_; *ACCELD_REFERENCE_SAVED*: the end of a session), the daemon's
_path_ and _report_ in words, and the whole LEVEL line as _json_. Its strings belong to the handle
and stay valid until the next call on it.

*acceld_level_zero*() makes a new one, by _method_ "relative" (NULL: the daemon's default, the
orientation now becomes zero), "level_surface" or "reversal"; the session runs as a calibration's:
_progress_ for each PROGRESS, a non-zero return cancels it (*-ECANCELED*, the reference in force
unchanged), and the new reference goes to *\*reference* (may be NULL). *acceld_level_clear*()
withdraws it. Both are for root and the members of the daemon's admin group.

*acceld_read_steady*() is the mean of the next _seconds_ of samples (0.1 to 3600) as a *struct
acceld_steady*: _pitch_, _roll_, _inclination_ and _g_ of the window's mean vector, their standard
errors _pitch_se_, _roll_se_ and _inclination_se_ (allowing for the correlation between samples),
_samples_ and _effective_samples_, _duration_s_, _mono_ and _end_mono_, and _flags_
(*ACCELD_STEADY_STILL*, else _message_ says what moved; *ACCELD_STEADY_CALIBRATED*,
*ACCELD_STEADY_REFERENCE*, *ACCELD_STEADY_FRAME_ANGLES* with _frame_pitch_, _frame_roll_ and
_frame_inclination_). Its _timeout_ms_ counts from the request: leave room for the averaging.

*acceld_watch*() with *ACCELD_WATCH_ALARMS* adds the tilt alarms (*[alarm]* in *acceld.toml*(5)) to
the stream: first each configured limit's state, then one at each raise and clear; with
*ACCELD_WATCH_NO_SAMPLES* as well (and a rate of 0), the alarms alone. *acceld_next_event*() reads
such a stream: a *struct acceld_event* whose _kind_ is *ACCELD_EVENT_SAMPLE* (_sample_ is set) or
*ACCELD_EVENT_ALARM* (_alarm_ is set), in the daemon's order, an ALARM before the SAMPLE that decided
it. A *struct acceld_alarm* has the _limit_ ("pitch_max"...), the _angle_ it watches, its _threshold_,
the _state_ (*ACCELD_ALARM_UNKNOWN*, *ACCELD_ALARM_CLEAR*, *ACCELD_ALARM_RAISED*), _flags_
(*ACCELD_ALARM_CHANGE*: a raise or a clear as it happens, else a state stated;
*ACCELD_ALARM_DECIDED*: _seq_, _time_, _mono_ and _value_ are those of the sample that decided it).
*acceld_next*() is unchanged: a handle that never asks for alarms gets none, and it passes over the
alarms of one that did, so a program that asks for them reads with *acceld_next_event*(). ALARMs
that arrive while a request waits are kept, with the samples, and delivered in order.

A program that uses these functions needs *libacceld0* 0.2.0 or later; a 0.1 library refuses the
new watch flags with *-EINVAL*.

# THE SAMPLE

*struct acceld_sample* is one SAMPLE object of the protocol: _seq_, _time_ (Unix seconds), _mono_
(CLOCK_MONOTONIC seconds), _raw_[3] (counts), _g_[3], _ms2_[3], _pitch_, _roll_ and
_inclination_ (degrees; the z axis's angle from vertical),
_calibrated_, _health_ (*ACCELD_HEALTH_NONE*, *ACCELD_HEALTH_UNKNOWN*, *ACCELD_HEALTH_OK*,
*ACCELD_HEALTH_DRIFTED*), _averaged_, _flags_
(*ACCELD_SAMPLE_SATURATED*, *ACCELD_SAMPLE_GAP*, *ACCELD_SAMPLE_REFERENCE*: a zero reference applies,
so _g_ and the angles are relative to it) and _dropped_, the messages this client lost just
before this one; with a zero reference, _frame_pitch_, _frame_roll_ and _frame_inclination_ are the
device frame's angles. _fields_ says which of the members a SAMPLE may lack were present
(*ACCELD_FIELD_RAW*, *ACCELD_FIELD_MS2*, *ACCELD_FIELD_AVERAGED*, *ACCELD_FIELD_HEALTH*,
*ACCELD_FIELD_INCLINATION*, *ACCELD_FIELD_FRAME_ANGLES*).

Its size and layout never change within *libacceld.so.0*: fields the protocol adds take the reserved
room at its end, each with an *ACCELD_FIELD_\** bit, so that programs built against an older header
work with a newer library and the reverse.

# RETURN VALUE

Functions that can fail return 0 (*acceld_status*() and *acceld_request*(): the length of the
answer) on success, and a negative code on failure: *-errno* for the system's errors, or one of the
daemon's ERROR codes:

*ACCELD_E_BAD_REQUEST* (bad_request)
	A field of the wrong type or out of range, an unknown field or method.

*ACCELD_E_UNKNOWN_COMMAND* (unknown_command)
	No such command.

*ACCELD_E_LINE_TOO_LONG* (line_too_long)
	The request was longer than the daemon accepts.

*ACCELD_E_BUSY* (busy)
	A calibration or level session is already running, a steady read already waits on this
	connection, or too many clients watch natively.

*ACCELD_E_TOO_MANY_CLIENTS* (too_many_clients)
	The daemon serves as many clients as it may, and refused the connection.

*ACCELD_E_PERMISSION* (permission)
	Only root and the members of the daemon's admin group may do this.

*ACCELD_E_UNAVAILABLE* (unavailable)
	No sample yet, no sensor, nothing to cancel, or a steady read's samples stopped.

*ACCELD_E_FAILED* (failed)
	The fit refused the data, a zero could not be computed, or saving failed.

*ACCELD_E_DAEMON*
	An ERROR code this version of the library does not know.

*acceld_error_message*() gives the daemon's own words for the last ERROR. The system's errors
include *-ENOENT* (no socket at the path), *-ECONNREFUSED* (no daemon behind it), *-EACCES* (not in
the socket's group), *-ETIMEDOUT*, *-EAGAIN* (*acceld_next*() with no wait and no sample),
*-EINTR* (a signal interrupted a wait), *-ECONNRESET* (the daemon closed the connection), *-EPROTO*
(a line that is not the protocol; it is skipped), *-EPROTONOSUPPORT* (another major version of the
protocol), *-ECANCELED* (the calibration or level session was cancelled) and *-EINVAL*. *acceld_strerror*() names
any code.

# THE DAEMON GOING AWAY

When the daemon stops or restarts under a stream, *acceld_next*() returns what it had sent, then
*-ECONNRESET*, every time, until *acceld_reconnect*() connects again (retrying every 100 ms for up to
its timeout while there is no daemon) and resumes the watch. The library does not reconnect a stream
behind the program's back: the samples of the time without a daemon are gone, and a restarted
daemon counts _seq_ from the start. A handle that is not watching and whose connection the daemon
closed (its idle timeout, *socket.idle_timeout_s*, or a restart) is connected again, once, before
the next request.

A program that reads its stream more slowly than the daemon sends it loses whole samples, never
parts of one: the daemon drops them once the client's queue is full, and the next sample's
_dropped_ says how many.

# THREADS

A handle is used by one thread at a time: the library takes no lock, so calls on the same handle
from two threads must be serialised by the program, or each thread opens its own handle. Handles are
independent, the library has no global state, and *acceld_strerror*() may be called from any
thread. The progress callback runs in the thread that called *acceld_calibrate*() or
*acceld_level_zero*(). The library
installs no signal handler and never raises SIGPIPE.

# EXAMPLE

```
#include <acceld/acceld.h>
#include <stdio.h>

int main(void)
{
	int error;
	struct acceld_client *c = acceld_open(NULL, &error);
	if (!c) {
		fprintf(stderr, "acceld: %s\\n", acceld_strerror(error));
		return 69;
	}
	struct acceld_sample s;
	if (acceld_watch(c, 10, 0) == 0)
		while (acceld_next(c, &s, 5000) == 0)
			printf("pitch %+7.2f  roll %+7.2f\\n", s.pitch, s.roll);
	acceld_close(c);
	return 0;
}
```

More in _/usr/share/doc/libacceld-dev/examples/_: _tilt.c_, and _level.c_, a bubble level in a
*poll*(2) loop.

# SEE ALSO

*acceld*(8), *accelctl*(1), *pkg-config*(1)

The socket protocol: _/usr/share/doc/acceld/PROTOCOL.md_. The Python client: the *acceld* module
(package *python3-acceld*).
