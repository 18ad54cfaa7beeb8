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
*acceld_\** functions are exported (symbol version *ACCELD_0*, SONAME *libacceld.so.0*).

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
	A calibration is already running, or too many clients watch natively.

*ACCELD_E_TOO_MANY_CLIENTS* (too_many_clients)
	The daemon serves as many clients as it may, and refused the connection.

*ACCELD_E_PERMISSION* (permission)
	Only root and the members of the daemon's admin group may do this.

*ACCELD_E_UNAVAILABLE* (unavailable)
	No sample yet, no sensor, or nothing to cancel.

*ACCELD_E_FAILED* (failed)
	The fit refused the data, or saving it failed.

*ACCELD_E_DAEMON*
	An ERROR code this version of the library does not know.

*acceld_error_message*() gives the daemon's own words for the last ERROR. The system's errors
include *-ENOENT* (no socket at the path), *-ECONNREFUSED* (no daemon behind it), *-EACCES* (not in
the socket's group), *-ETIMEDOUT*, *-EAGAIN* (*acceld_next*() with no wait and no sample),
*-EINTR* (a signal interrupted a wait), *-ECONNRESET* (the daemon closed the connection), *-EPROTO*
(a line that is not the protocol; it is skipped), *-EPROTONOSUPPORT* (another major version of the
protocol), *-ECANCELED* (the calibration was cancelled) and *-EINVAL*. *acceld_strerror*() names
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
thread. The progress callback runs in the thread that called *acceld_calibrate*(). The library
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
