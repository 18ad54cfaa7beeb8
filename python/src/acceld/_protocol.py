# SPDX-License-Identifier: MIT
"""The protocol without the I/O, shared by :class:`acceld.Client` and :class:`acceld.AsyncClient`:
framing of the daemon's lines, the objects read from them (:class:`Sample`, :class:`Progress`,
:class:`Version`), the requests, and the bookkeeping of a watch (samples that arrive while a request
waits for its answer are kept for the stream; none is delivered twice)."""

from __future__ import annotations

import collections
import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

from .errors import Cancelled, ProtocolError, error_from

DEFAULT_SOCKET = "/run/acceld/acceld.sock"
PROTOCOL_MAJOR = 1
# The longest line the daemon sends (a STATUS) is a few KiB; anything past this is not acceld.
MAX_LINE = 1 << 20
# Samples kept while a request waits for its answer: seconds of a 40 Hz stream.
QUEUE_CAPACITY = 1024

Vector = tuple[float, float, float]


class _Default:
    """The type of DEFAULT: "the client's own timeout", as distinct from None, "wait for ever"."""

    def __repr__(self) -> str:
        return "DEFAULT"


DEFAULT: Any = _Default()


def socket_path(path: str | os.PathLike[str] | None) -> str:
    """The socket to use: `path`, else $ACCELD_SOCKET, else /run/acceld/acceld.sock."""
    if path is not None and os.fspath(path):
        return os.fspath(path)
    return os.environ.get("ACCELD_SOCKET") or DEFAULT_SOCKET


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def parse_line(line: bytes) -> dict[str, Any]:
    """One line as a JSON object; ProtocolError for anything else (NaN and Infinity included)."""
    try:
        obj = json.loads(line, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as e:
        raise ProtocolError(f"the daemon sent a line that is not JSON: {e}") from None
    if not isinstance(obj, dict):
        raise ProtocolError("the daemon sent a line that is not a JSON object")
    return obj


_NUMBER = (int, float)  # by exact type: a bool is an int to isinstance, not a number here


def _number(obj: Mapping[str, Any], key: str) -> float:
    v = obj.get(key)
    if type(v) not in _NUMBER or not math.isfinite(v):
        raise ProtocolError(f"SAMPLE: {key!r} is not a finite number")
    return float(v)


def _count(obj: Mapping[str, Any], key: str) -> int:
    v = obj.get(key)
    if type(v) is not int or v < 0:
        raise ProtocolError(f"SAMPLE: {key!r} is not a count")
    return v


def _vector(obj: Mapping[str, Any], key: str) -> Vector:
    v = obj.get(key)
    if type(v) is not list or len(v) != 3:
        raise ProtocolError(f"SAMPLE: {key!r} is not three numbers")
    x, y, z = v
    if (type(x) not in _NUMBER or type(y) not in _NUMBER or type(z) not in _NUMBER
            or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z))):
        raise ProtocolError(f"SAMPLE: {key!r} is not three finite numbers")
    return (float(x), float(y), float(z))


def _flag(obj: Mapping[str, Any], key: str) -> bool:
    v = obj.get(key, False)
    if type(v) is not bool:
        raise ProtocolError(f"SAMPLE: {key!r} is not true or false")
    return v


_SAMPLE_MEMBERS = frozenset(
    {"class", "seq", "time", "mono", "raw", "g", "ms2", "pitch", "roll", "inclination", "calibrated", "health", "averaged",
     "saturated", "gap", "dropped", "reference", "frame_pitch", "frame_roll", "frame_inclination"}
)


@dataclass(frozen=True, slots=True)
class Sample:
    """One SAMPLE (docs/PROTOCOL.md): degrees, g, seconds. ``extra`` holds the members this version of
    the package does not know, so that fields the protocol adds are there before the package names them."""

    seq: int
    time: float
    mono: float
    g: Vector
    pitch: float
    roll: float
    calibrated: bool
    raw: Vector | None = None
    ms2: Vector | None = None
    averaged: int | None = None
    health: str | None = None
    inclination: float | None = None
    saturated: bool = False
    gap: bool = False
    dropped: int = 0
    # A zero reference applies (docs/LEVEL.md): g and the angles are relative to it, and the frame_ ones
    # are the device frame's.
    reference: bool = False
    frame_pitch: float | None = None
    frame_roll: float | None = None
    frame_inclination: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_object(cls, obj: Mapping[str, Any]) -> Sample:
        """A SAMPLE object, checked: ProtocolError when a member is missing or has the wrong type."""
        if obj.get("class") != "SAMPLE":
            raise ProtocolError("not a SAMPLE")
        calibrated = obj.get("calibrated")
        if not isinstance(calibrated, bool):
            raise ProtocolError("SAMPLE: 'calibrated' is not true or false")
        health = obj.get("health")
        if health is not None and not isinstance(health, str):
            raise ProtocolError("SAMPLE: 'health' is not a string")
        return cls(
            seq=_count(obj, "seq"),
            time=_number(obj, "time"),
            mono=_number(obj, "mono"),
            g=_vector(obj, "g"),
            pitch=_number(obj, "pitch"),
            roll=_number(obj, "roll"),
            calibrated=calibrated,
            raw=_vector(obj, "raw") if "raw" in obj else None,
            ms2=_vector(obj, "ms2") if "ms2" in obj else None,
            averaged=_count(obj, "averaged") if "averaged" in obj else None,
            health=health,
            inclination=_number(obj, "inclination") if "inclination" in obj else None,
            saturated=_flag(obj, "saturated"),
            gap=_flag(obj, "gap"),
            dropped=_count(obj, "dropped") if "dropped" in obj else 0,
            reference=_flag(obj, "reference"),
            frame_pitch=_number(obj, "frame_pitch") if "frame_pitch" in obj else None,
            frame_roll=_number(obj, "frame_roll") if "frame_roll" in obj else None,
            frame_inclination=_number(obj, "frame_inclination") if "frame_inclination" in obj else None,
            extra={} if obj.keys() <= _SAMPLE_MEMBERS else {k: v for k, v in obj.items() if k not in _SAMPLE_MEMBERS},
        )


@dataclass(frozen=True, slots=True)
class Progress:
    """One PROGRESS object of a calibration session."""

    state: str
    instruction: str = ""
    message: str = ""
    pose: int = 0
    poses: int = 0
    fraction: float = 0.0
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_object(cls, obj: Mapping[str, Any]) -> Progress:
        def text(key: str) -> str:
            v = obj.get(key, "")
            return v if isinstance(v, str) else ""

        def whole(key: str) -> int:
            v = obj.get(key, 0)
            return v if isinstance(v, int) and not isinstance(v, bool) else 0

        fraction = obj.get("fraction", 0.0)
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)):
            fraction = 0.0
        return cls(text("state"), text("instruction"), text("message"), whole("pose"), whole("poses"),
                   float(fraction), dict(obj))


@dataclass(frozen=True, slots=True)
class Version:
    """The daemon's VERSION greeting."""

    release: str
    proto_major: int
    proto_minor: int


def version_from(obj: Mapping[str, Any]) -> Version:
    """The greeting: VERSION, or the ERROR the daemon sends instead (too_many_clients)."""
    if obj.get("class") == "ERROR":
        raise error_from(obj)
    major, minor = obj.get("proto_major"), obj.get("proto_minor", 0)
    if obj.get("class") != "VERSION" or not isinstance(major, int) or not isinstance(minor, int):
        raise ProtocolError("the daemon did not greet with VERSION: is this acceld's socket?")
    if major != PROTOCOL_MAJOR:
        raise ProtocolError(f"the daemon speaks protocol {major}, this package {PROTOCOL_MAJOR}")
    release = obj.get("release")
    return Version(release if isinstance(release, str) else "", major, minor)


def request_line(cmd: str, **fields: Any) -> bytes:
    """A request: "cmd" and the fields that are not None."""
    obj: dict[str, Any] = {"cmd": cmd}
    obj.update({k: v for k, v in fields.items() if v is not None})
    return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode() + b"\n"


def watch_line(rate_hz: float, raw: bool) -> bytes:
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) or not math.isfinite(rate_hz):
        raise ValueError("rate_hz must be a finite number")
    return request_line("watch", rate_hz=rate_hz, raw=True if raw else None)


def calibrate_line(method: str | None, poses: int | None, free: bool, duration: float | None,
                   dry_run: bool) -> bytes:
    return request_line("calibrate", method=method, poses=poses, free=True if free else None,
                        duration=duration, dry_run=True if dry_run else None)


class Session:
    """The state of one client, whatever does its I/O: received bytes cut into lines, and the watch."""

    def __init__(self) -> None:
        self.buffer = bytearray()
        self.watch: bytes | None = None  # the watch request to resume after a reconnection
        self._queue: collections.deque[Sample] = collections.deque()
        self._lost = 0
        self._last_seq: int | None = None

    def reset(self) -> None:
        """A new connection: nothing of the old one is kept."""
        self.buffer.clear()
        self._queue.clear()
        self._lost = 0
        self._last_seq = None

    def feed(self, data: bytes) -> None:
        self.buffer += data
        if len(self.buffer) > MAX_LINE and b"\n" not in self.buffer:
            self.buffer.clear()
            raise ProtocolError(f"the daemon sent a line longer than {MAX_LINE} bytes")

    def take(self) -> dict[str, Any] | None:
        """The next whole line's object, or None; ProtocolError for a line that is not one (the line is
        consumed, so the next call goes on)."""
        end = self.buffer.find(b"\n")
        if end < 0:
            return None
        line = bytes(self.buffer[:end])
        del self.buffer[: end + 1]
        return parse_line(line)

    def answer(self, obj: dict[str, Any], want: str | None) -> bool:
        """Whether `obj` answers the request waiting for class `want` (None: any object but a sample
        of the watch); an ERROR raises. Samples of the watch are queued for the stream."""
        cls = obj.get("class")
        if cls == "SAMPLE" and self.watch is not None:
            try:
                self._queue_sample(Sample.from_object(obj))
            except ProtocolError:
                pass
        if cls == "ERROR":
            raise error_from(obj)
        if want is not None:
            return cls == want
        return not (cls == "SAMPLE" and self.watch is not None)

    def _queue_sample(self, s: Sample) -> None:
        if len(self._queue) == QUEUE_CAPACITY:
            self._queue.popleft()
            self._lost += 1
        self._queue.append(s)

    def _deliver(self, s: Sample) -> Sample | None:
        if self._last_seq is not None and s.seq <= self._last_seq:
            return None  # delivered already (a read's answer is a sample of the stream too)
        self._last_seq = s.seq
        if self._lost:
            s = dataclasses.replace(s, dropped=s.dropped + self._lost)
            self._lost = 0
        return s

    def queued(self) -> Sample | None:
        """A sample kept while a request waited, or None."""
        while self._queue:
            s = self._deliver(self._queue.popleft())
            if s is not None:
                return s
        return None

    def stream(self, obj: dict[str, Any]) -> Sample | None:
        """The sample of the watch in `obj`, or None for an object the stream passes over; an ERROR
        raises."""
        cls = obj.get("class")
        if cls == "SAMPLE":
            return self._deliver(Sample.from_object(obj))
        if cls == "ERROR":
            raise error_from(obj)
        return None

    def calibration_step(self, obj: dict[str, Any]) -> dict[str, Any] | Progress | None:
        """One object of a calibration session: the CALIBRATION answer (the end), a Progress to report,
        or None for an object the session passes over (a sample of a watch is queued). An ERROR raises
        its DaemonError, a PROGRESS "cancelled" :class:`Cancelled`."""
        cls = obj.get("class")
        if cls == "CALIBRATION":
            return obj
        if cls == "PROGRESS":
            p = Progress.from_object(obj)
            if p.state == "cancelled":
                raise Cancelled(p.message or "calibration cancelled")
            return p
        if cls in ("SAMPLE", "ERROR"):
            self.answer(obj, "SAMPLE")  # queues a sample of the watch; raises for an ERROR
        return None

    @staticmethod
    def ends_cancel(obj: dict[str, Any]) -> bool:
        """Whether `obj` ends the wait after calibrate_cancel: the confirmation, or the session's end."""
        cls = obj.get("class")
        return (cls == "PROGRESS" and obj.get("state") == "cancelled") or cls in ("CALIBRATION", "ERROR")

    def stop_watch(self) -> None:
        self.watch = None
        self._queue.clear()
        self._lost = 0
        self._last_seq = None

