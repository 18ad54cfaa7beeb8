# SPDX-License-Identifier: MIT
"""The blocking client: :class:`Client` and the iterator :class:`Watch`."""

from __future__ import annotations

import os
import select
import socket
import time
from types import TracebackType
from typing import Any, Callable, Generic, Iterator, Literal, Mapping, TypeVar, cast, overload

from . import _protocol as proto
from .errors import AcceldError, Cancelled, ConnectionLost, DaemonError, ProtocolError, Timeout
from ._protocol import DEFAULT, Alarm, Progress, Reference, Sample, Session, SessionKind, Steady, Version

# How long a calibration may go without a word from the daemon, and how long a cancel may take.
CALIBRATION_SILENCE_S = 5.0  # then `status` is asked, and the wait goes on while it is answered
ALIVE_TIMEOUT_S = 5.0
CANCEL_TIMEOUT_S = 10.0
RETRY_S = 0.1

ProgressCallback = Callable[[Progress], object]
_M = TypeVar("_M")  # what a Watch yields: Sample, Alarm, or either


def _deadline(timeout: float | None) -> float | None:
    return None if timeout is None else time.monotonic() + timeout


def _left(deadline: float | None) -> float | None:
    return None if deadline is None else max(0.0, deadline - time.monotonic())


class Client:
    """A connection to acceld's socket.

    ``path`` is the socket (None: ``$ACCELD_SOCKET``, else ``/run/acceld/acceld.sock``); ``timeout`` the
    default for each request's answer, in seconds (None: wait for ever). The constructor connects and
    reads the daemon's greeting (:attr:`version`). A Client is used by one thread at a time.

    A connection the daemon closed while the client was idle (``socket.idle_timeout_s``, a restart) is
    made again before the next request. A watch whose daemon goes away raises :class:`ConnectionLost`,
    or with ``reconnect=True`` connects again and goes on."""

    def __init__(self, path: str | os.PathLike[str] | None = None, *, timeout: float | None = 10.0) -> None:
        self.path = proto.socket_path(path)
        self.timeout = timeout
        self._session = Session()
        self._sock: socket.socket | None = None
        self._broken = False  # a request's answer did not come: out of step, connect again
        self.version: Version = self._connect(_deadline(10.0 if timeout is None else max(timeout, 10.0)))

    # ----- connection ------------------------------------------------------------------------

    def _connect(self, deadline: float | None) -> Version:
        self._drop()
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            sock.settimeout(_left(deadline))
            sock.connect(self.path)
        except OSError:
            sock.close()
            raise
        self._sock = sock
        self._session.reset()
        try:
            version = proto.version_from(self._object(deadline))
        except ConnectionLost:
            self._drop()
            raise ConnectionRefusedError(f"acceld closed {self.path} before greeting") from None
        except BaseException:
            self._drop()
            raise
        self.version = version
        return version

    def _drop(self) -> None:
        if self._sock is not None:
            self._sock.close()
        self._sock = None
        self._broken = False

    def close(self) -> None:
        """Closes the connection (a watch ends with it)."""
        self._session.stop_watch()
        self._drop()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def fileno(self) -> int:
        """The socket's descriptor (-1 when closed), for select/poll; it changes on reconnection."""
        return self._sock.fileno() if self._sock is not None else -1

    def reconnect(self, timeout: float | None = 30.0) -> None:
        """Connects again, retrying while there is no daemon (a restart, socket activation), for up
        to `timeout` seconds; a watch is resumed."""
        deadline = _deadline(timeout)
        while True:
            try:
                self._connect(deadline)
                if self._session.watch is not None:
                    self._transact(self._session.watch.line, "WATCH", _left(deadline) or 5.0)
                return
            except (FileNotFoundError, ConnectionRefusedError, ConnectionLost):
                left = _left(deadline)
                if left is not None and left <= 0:
                    raise
                time.sleep(RETRY_S if left is None else min(RETRY_S, left))

    # ----- lines -----------------------------------------------------------------------------

    def _object(self, deadline: float | None) -> dict[str, Any]:
        """The next object from the daemon; Timeout, ConnectionLost, ProtocolError."""
        while True:
            obj = self._session.take()
            if obj is not None:
                return obj
            if self._sock is None:
                raise ConnectionLost("not connected")
            self._sock.settimeout(_left(deadline))
            try:
                data = self._sock.recv(65536)
            except socket.timeout:
                raise Timeout("acceld did not answer in time") from None
            except (ConnectionResetError, BrokenPipeError):
                data = b""
            if not data:
                raise ConnectionLost("acceld closed the connection")
            self._session.feed(data)

    def _object_skipping_garbage(self, deadline: float | None) -> dict[str, Any]:
        while True:
            try:
                return self._object(deadline)
            except ProtocolError:
                continue

    def _ensure_connected(self) -> None:
        idle = self._sock is not None and not self._broken and self._session.watch is None
        if idle:
            # What came since the last answer is not for this request; an idle connection the daemon
            # closed has left its ERROR and the end of the stream here.
            assert self._sock is not None
            while select.select([self._sock], [], [], 0)[0]:
                try:
                    data = self._sock.recv(65536)
                except OSError:
                    data = b""
                if not data:
                    self._drop()
                    break
            self._session.buffer.clear()
        if self._sock is None or self._broken:
            self._connect(_deadline(10.0))
            if self._session.watch is not None:
                self._transact(self._session.watch.line, "WATCH", 5.0)

    def _send(self, line: bytes) -> None:
        for attempt in (0, 1):
            self._ensure_connected()
            assert self._sock is not None
            try:
                self._sock.settimeout(10.0)
                self._sock.sendall(line)
                return
            except (BrokenPipeError, ConnectionResetError):
                self._drop()
                if self._session.watch is not None or attempt == 1:
                    raise ConnectionLost("acceld closed the connection") from None
            except OSError:
                self._broken = True
                raise

    def _transact(self, line: bytes, want: str | None, timeout: float | None) -> dict[str, Any]:
        """Sends a request and returns its answer (class `want`, or the first object that is not a
        sample of the watch); an ERROR raises its DaemonError."""
        self._send(line)
        deadline = _deadline(timeout)
        while True:
            try:
                obj = self._object_skipping_garbage(deadline)
            except Timeout:
                self._broken = True
                raise
            if self._session.answer(obj, want):
                return obj

    def _timeout(self, timeout: float | None) -> float | None:
        return self.timeout if timeout is DEFAULT else timeout

    # ----- requests --------------------------------------------------------------------------

    def read(self, timeout: float | None = DEFAULT) -> Sample:
        """The latest sample. :class:`Unavailable` before the daemon's first one. On a watching client,
        the first sample that arrives after the request; the stream goes on unchanged."""
        return Sample.from_object(self._transact(proto.request_line("read"), "SAMPLE", self._timeout(timeout)))

    def status(self, timeout: float | None = DEFAULT) -> dict[str, Any]:
        """The daemon's STATUS object."""
        return self._transact(proto.request_line("status"), "STATUS", self._timeout(timeout))

    def calibration(self, timeout: float | None = DEFAULT) -> dict[str, Any]:
        """The calibration in force (a CALIBRATION object)."""
        return self._transact(proto.request_line("calibration"), "CALIBRATION", self._timeout(timeout))

    def request(self, request: Mapping[str, Any], timeout: float | None = DEFAULT) -> dict[str, Any]:
        """Any request, for those this class has no method for; its answer (not a sample of a watch)."""
        fields = dict(request)
        cmd = fields.pop("cmd", None)
        if not isinstance(cmd, str):
            raise ValueError("a request needs a 'cmd'")
        return self._transact(proto.request_line(cmd, **fields), None, self._timeout(timeout))

    def read_steady(self, seconds: float, timeout: float | None = DEFAULT) -> Steady:
        """A steady reading: the mean of the next `seconds` of samples (0.1..3600), with the standard
        errors of its angles. `timeout` counts from the request (by default `seconds` plus the client's
        timeout). :class:`Unavailable` when the samples stopped meanwhile."""
        line = proto.steady_line(seconds)
        t = self._timeout(timeout)
        if timeout is DEFAULT and t is not None:
            t += seconds
        return Steady.from_object(self._transact(line, "STEADY", t))

    def level(self, timeout: float | None = DEFAULT) -> Reference:
        """The zero reference in force (docs/LEVEL.md)."""
        return Reference.from_object(self._transact(proto.request_line("level"), "LEVEL", self._timeout(timeout)))

    def level_clear(self, timeout: float | None = DEFAULT) -> Reference:
        """Withdraws the zero reference (root and the admin group only); the daemon's answer."""
        obj = self._transact(proto.request_line("level_clear"), "LEVEL", self._timeout(timeout))
        return Reference.from_object(obj)

    @overload
    def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: Literal[False] = False,
              timeout: float | None = None, reconnect: bool = False,
              reconnect_timeout: float | None = 30.0) -> Watch[Sample]: ...

    @overload
    def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: Literal[True], samples: Literal[True] = True,
              timeout: float | None = None, reconnect: bool = False,
              reconnect_timeout: float | None = 30.0) -> Watch[Sample | Alarm]: ...

    @overload
    def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: Literal[True], samples: Literal[False],
              timeout: float | None = None, reconnect: bool = False,
              reconnect_timeout: float | None = 30.0) -> Watch[Alarm]: ...

    def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: bool = False, samples: bool = True,
              timeout: float | None = None, reconnect: bool = False,
              reconnect_timeout: float | None = 30.0) -> Watch[Any]:
        """Starts a stream of samples, at most `rate_hz` a second (0: every sample), and returns it as an
        iterator of :class:`Sample`. `timeout` bounds the wait for each sample (None: for ever). With
        `reconnect`, a daemon that goes away is waited for (up to `reconnect_timeout` seconds) and the
        stream resumes; without it :class:`ConnectionLost` ends the iteration. Closing the iterator (or
        leaving its ``with`` block) ends the watch.

        With ``alarms=True`` the stream carries the tilt alarms too, as :class:`Alarm` objects among
        the samples in the daemon's order (each limit's state first, then one at each raise and
        clear); with ``samples=False`` as well, the alarms alone."""
        request = proto.watch_request(rate_hz, raw, alarms, samples)
        previous = self._session.watch
        self._session.watch = request
        try:
            self._transact(request.line, "WATCH", self.timeout or 5.0)
        except BaseException:
            self._session.watch = previous
            raise
        return Watch(self, timeout, reconnect, reconnect_timeout)

    def unwatch(self) -> None:
        """Ends the stream."""
        self._session.stop_watch()
        if self._sock is not None:
            self._transact(proto.request_line("unwatch"), "WATCH", self._timeout(DEFAULT))

    def _next_message(self, timeout: float | None) -> Sample | Alarm:
        if self._session.watch is None:
            raise RuntimeError("not watching")
        if self._broken:
            self._ensure_connected()
        m = self._session.queued()
        if m is not None:
            return m
        deadline = _deadline(timeout)
        while True:
            m = self._session.stream(self._object(deadline))
            if m is not None:
                return m

    def calibrate(self, progress: ProgressCallback | None = None, *, method: str | None = None,
                  poses: int | None = None, free: bool = False, duration: float | None = None,
                  dry_run: bool = False) -> dict[str, Any]:
        """Runs a calibration session (root and the admin group only), calling ``progress`` with each
        :class:`Progress`; returns the daemon's CALIBRATION object. An exception from the callback (or
        KeyboardInterrupt) cancels the session on the daemon before it propagates."""
        line = proto.calibrate_line(method, poses, free, duration, dry_run)
        return self._run_session(line, proto.CALIBRATION_SESSION, progress)

    def level_zero(self, progress: ProgressCallback | None = None, *, method: str | None = None) -> Reference:
        """Makes a new zero reference (root and the admin group only): `method` "relative" (None: the
        daemon's default, relative: the orientation now becomes zero), "level_surface" or "reversal".
        The session runs as :meth:`calibrate`'s does; returns the new reference."""
        line = proto.request_line("level_zero", method=method)
        return Reference.from_object(self._run_session(line, proto.LEVEL_SESSION, progress))

    def _run_session(self, line: bytes, kind: SessionKind, progress: ProgressCallback | None) -> dict[str, Any]:
        obj = self._transact(line, None, CANCEL_TIMEOUT_S)
        try:
            while True:
                step = self._session.session_step(obj, kind.end)
                if isinstance(step, Progress):
                    if progress is not None:
                        progress(step)
                elif step is not None:
                    return step
                obj = self._session_object()
        except (Cancelled, ConnectionLost, DaemonError):
            raise
        except Timeout:
            self._broken = True
            raise
        except BaseException:
            self._cancel(kind)
            raise

    def _session_object(self) -> dict[str, Any]:
        """The session's next object. A person may take minutes over a pose, and the daemon says nothing
        meanwhile: a silence is asked about with `status`, and the wait goes on for as long as the daemon
        answers (the session's end would come on this connection). Timeout when it does not."""
        asked = False
        while True:
            try:
                obj = self._object_skipping_garbage(_deadline(ALIVE_TIMEOUT_S if asked else CALIBRATION_SILENCE_S))
            except Timeout:
                if asked:
                    raise
                assert self._sock is not None
                self._sock.settimeout(ALIVE_TIMEOUT_S)
                self._sock.sendall(proto.request_line("status"))
                asked = True
                continue
            if asked and obj.get("class") == "STATUS":
                asked = False
                continue
            return obj

    def _cancel(self, kind: SessionKind) -> None:
        """Cancels the running session and waits (bounded) for the daemon to confirm it."""
        try:
            assert self._sock is not None
            self._sock.sendall(proto.request_line(kind.cancel))
            deadline = _deadline(CANCEL_TIMEOUT_S)
            while not self._session.ends_cancel(self._object_skipping_garbage(deadline), kind.end):
                pass
        except (OSError, AcceldError):
            self._broken = True


class Watch(Iterator[_M], Generic[_M]):
    """The stream of a :meth:`Client.watch`: an iterator of :class:`Sample` (and :class:`Alarm` when the
    watch asked for alarms), and a context manager."""

    def __init__(self, client: Client, timeout: float | None, reconnect: bool,
                 reconnect_timeout: float | None) -> None:
        self._client = client
        self._timeout = timeout
        self._reconnect = reconnect
        self._reconnect_timeout = reconnect_timeout
        self._closed = False

    def __iter__(self) -> Watch[_M]:
        return self

    def __next__(self) -> _M:
        if self._closed:
            raise StopIteration
        while True:
            try:
                return cast(_M, self._client._next_message(self._timeout))
            except ConnectionLost:
                if not self._reconnect:
                    raise
                self._client.reconnect(self._reconnect_timeout)

    def close(self) -> None:
        """Ends the watch (the connection stays open for requests)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._client.unwatch()
        except (OSError, AcceldError):
            self._client._session.stop_watch()

    def __enter__(self) -> Watch[_M]:
        return self

    def __exit__(self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

