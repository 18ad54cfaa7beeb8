# SPDX-License-Identifier: MIT
"""The protocol without the I/O, shared by :class:`acceld.Client` and :class:`acceld.AsyncClient`:
framing of the daemon's lines, the objects read from them (:class:`Sample`, :class:`Progress`,
:class:`Version`, :class:`Reference`, :class:`Steady`, :class:`Alarm`), the requests, and the
bookkeeping of a watch and of a session (what the stream sends while a request waits for its answer
is kept for it, in order; no sample is delivered twice)."""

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


def _cls(obj: Mapping[str, Any]) -> str:
    cls = obj.get("class")
    return cls if isinstance(cls, str) else "object"


def _number(obj: Mapping[str, Any], key: str) -> float:
    v = obj.get(key)
    if type(v) not in _NUMBER or not math.isfinite(v):
        raise ProtocolError(f"{_cls(obj)}: {key!r} is not a finite number")
    return float(v)


def _optional_number(obj: Mapping[str, Any], key: str) -> float | None:
    return _number(obj, key) if key in obj else None


def _count(obj: Mapping[str, Any], key: str) -> int:
    v = obj.get(key)
    if type(v) is not int or v < 0:
        raise ProtocolError(f"{_cls(obj)}: {key!r} is not a count")
    return v


def _vector(obj: Mapping[str, Any], key: str) -> Vector:
    v = obj.get(key)
    if type(v) is not list or len(v) != 3:
        raise ProtocolError(f"{_cls(obj)}: {key!r} is not three numbers")
    x, y, z = v
    if (type(x) not in _NUMBER or type(y) not in _NUMBER or type(z) not in _NUMBER
            or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z))):
        raise ProtocolError(f"{_cls(obj)}: {key!r} is not three finite numbers")
    return (float(x), float(y), float(z))


def _flag(obj: Mapping[str, Any], key: str) -> bool:
    v = obj.get(key, False)
    if type(v) is not bool:
        raise ProtocolError(f"{_cls(obj)}: {key!r} is not true or false")
    return v


def _text(obj: Mapping[str, Any], key: str) -> str:
    v = obj.get(key, "")
    if not isinstance(v, str):
        raise ProtocolError(f"{_cls(obj)}: {key!r} is not a string")
    return v


def _required(obj: Mapping[str, Any], cls: str, *keys: str) -> None:
    if obj.get("class") != cls:
        raise ProtocolError(f"not a {cls}")
    for key in keys:
        if key not in obj:
            raise ProtocolError(f"{cls}: no {key!r}")


def _extra(obj: Mapping[str, Any], known: frozenset[str]) -> Mapping[str, Any]:
    return {} if obj.keys() <= known else {k: v for k, v in obj.items() if k not in known}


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
            extra=_extra(obj, _SAMPLE_MEMBERS),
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
class Angles:
    """A tilt with its standard errors, degrees (a zero reference's offset and surface)."""

    pitch: float
    roll: float
    pitch_se: float
    roll_se: float

    @classmethod
    def from_object(cls, obj: Any, what: str) -> Angles:
        if not isinstance(obj, dict):
            raise ProtocolError(f"LEVEL: {what!r} is not an object")
        return cls(_number(obj, "pitch"), _number(obj, "roll"), _number(obj, "pitch_se"), _number(obj, "roll_se"))


Matrix = tuple[Vector, Vector, Vector]


@dataclass(frozen=True, slots=True)
class Reference:
    """One LEVEL object: the zero reference (docs/LEVEL.md). ``reference``: one applies to the angles now;
    ``method``, ``created``, ``made_under``, ``offset`` and ``rotation`` (``g_ref = R g_dev``, rows) are
    set when one is recorded, ``surface`` and ``placements_apart`` for a reversal; ``saved`` at the end
    of a session. ``raw`` is the whole object (the captures it was computed from too)."""

    reference: bool
    path: str = ""
    report: str = ""
    method: str | None = None
    created: str | None = None
    made_under: str | None = None
    offset: Angles | None = None
    surface: Angles | None = None
    placements_apart: float | None = None
    rotation: Matrix | None = None
    saved: bool = False
    raw: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_object(cls, obj: Mapping[str, Any]) -> Reference:
        _required(obj, "LEVEL", "reference")
        rotation = None
        if "rotation" in obj:
            rows = obj["rotation"]
            if type(rows) is not list or len(rows) != 3:
                raise ProtocolError("LEVEL: 'rotation' is not three rows")
            r0, r1, r2 = (_vector({"class": "LEVEL", "row": row}, "row") for row in rows)
            rotation = (r0, r1, r2)

        def optional_text(key: str) -> str | None:
            return _text(obj, key) if key in obj else None

        return cls(
            reference=_flag(obj, "reference"),
            path=_text(obj, "path"),
            report=_text(obj, "report"),
            method=optional_text("method"),
            created=optional_text("created"),
            made_under=optional_text("made_under"),
            offset=Angles.from_object(obj["offset"], "offset") if "offset" in obj else None,
            surface=Angles.from_object(obj["surface"], "surface") if "surface" in obj else None,
            placements_apart=_optional_number(obj, "placements_apart"),
            rotation=rotation,
            saved=_flag(obj, "saved"),
            raw=dict(obj),
        )


_STEADY_MEMBERS = frozenset(
    {"class", "average_s", "duration_s", "samples", "effective_samples", "mono", "end_mono", "pitch", "roll",
     "inclination", "pitch_se", "roll_se", "inclination_se", "g", "calibrated", "reference", "still", "message",
     "frame_pitch", "frame_roll", "frame_inclination"}
)


@dataclass(frozen=True, slots=True)
class Steady:
    """One STEADY object: the mean of a window of samples (``read_steady``), degrees and g, with the
    standard errors of the angles (allowing for the correlation between samples). ``still`` false, with
    ``message`` saying what moved, when the device moved or crept over the window."""

    average_s: float
    duration_s: float
    samples: int
    effective_samples: float
    mono: float
    end_mono: float
    g: Vector
    pitch: float
    roll: float
    inclination: float
    pitch_se: float
    roll_se: float
    inclination_se: float
    calibrated: bool
    reference: bool
    still: bool
    message: str = ""
    frame_pitch: float | None = None
    frame_roll: float | None = None
    frame_inclination: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def from_object(cls, obj: Mapping[str, Any]) -> Steady:
        _required(obj, "STEADY", "calibrated", "reference", "still")
        return cls(
            average_s=_number(obj, "average_s"),
            duration_s=_number(obj, "duration_s"),
            samples=_count(obj, "samples"),
            effective_samples=_number(obj, "effective_samples"),
            mono=_number(obj, "mono"),
            end_mono=_number(obj, "end_mono"),
            g=_vector(obj, "g"),
            pitch=_number(obj, "pitch"),
            roll=_number(obj, "roll"),
            inclination=_number(obj, "inclination"),
            pitch_se=_number(obj, "pitch_se"),
            roll_se=_number(obj, "roll_se"),
            inclination_se=_number(obj, "inclination_se"),
            calibrated=_flag(obj, "calibrated"),
            reference=_flag(obj, "reference"),
            still=_flag(obj, "still"),
            message=_text(obj, "message"),
            frame_pitch=_optional_number(obj, "frame_pitch"),
            frame_roll=_optional_number(obj, "frame_roll"),
            frame_inclination=_optional_number(obj, "frame_inclination"),
            extra=_extra(obj, _STEADY_MEMBERS),
        )


_ALARM_MEMBERS = frozenset(
    {"class", "limit", "angle", "threshold", "state", "change", "seq", "time", "mono", "value"}
)


@dataclass(frozen=True, slots=True)
class Alarm:
    """One ALARM object: a tilt limit's state (``clear``, ``raised``, or ``unknown`` before any sample
    was evidence). ``change`` is true for a raise or a clear as it happens, false for a state stated (on
    subscribing). ``seq``, ``time``, ``mono`` and ``value`` are those of the sample that decided it
    (None while unknown)."""

    limit: str
    angle: str
    threshold: float
    state: str
    change: bool
    seq: int | None = None
    time: float | None = None
    mono: float | None = None
    value: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def raised(self) -> bool:
        return self.state == "raised"

    @classmethod
    def from_object(cls, obj: Mapping[str, Any]) -> Alarm:
        _required(obj, "ALARM", "limit", "angle", "state", "change")
        decided = "seq" in obj
        if decided and not {"time", "mono", "value"} <= obj.keys():
            raise ProtocolError("ALARM: 'seq' without the deciding sample's 'time', 'mono' and 'value'")
        return cls(
            limit=_text(obj, "limit"),
            angle=_text(obj, "angle"),
            threshold=_number(obj, "threshold"),
            state=_text(obj, "state"),
            change=_flag(obj, "change"),
            seq=_count(obj, "seq") if decided else None,
            time=_number(obj, "time") if decided else None,
            mono=_number(obj, "mono") if decided else None,
            value=_number(obj, "value") if decided else None,
            extra=_extra(obj, _ALARM_MEMBERS),
        )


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


@dataclass(frozen=True, slots=True)
class WatchRequest:
    """A watch as asked for: its request line (sent again after a reconnection) and what it streams."""

    line: bytes
    alarms: bool = False
    samples: bool = True


def watch_request(rate_hz: float, raw: bool, alarms: bool = False, samples: bool = True) -> WatchRequest:
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) or not math.isfinite(rate_hz):
        raise ValueError("rate_hz must be a finite number")
    if not samples:
        # Alarms alone: the daemon takes neither a rate nor raw samples with them.
        if not alarms or raw or rate_hz != 0:
            raise ValueError("samples=False needs alarms=True, and takes neither rate_hz nor raw")
        return WatchRequest(request_line("watch", alarms=True, samples=False), alarms=True, samples=False)
    line = request_line("watch", rate_hz=rate_hz, raw=True if raw else None, alarms=True if alarms else None)
    return WatchRequest(line, alarms=alarms)


def steady_line(seconds: float) -> bytes:
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not math.isfinite(seconds):
        raise ValueError("seconds must be a finite number")
    return request_line("read", average_s=seconds)


@dataclass(frozen=True, slots=True)
class SessionKind:
    """A session of the daemon: the class of its answer, and the command that cancels it."""

    end: str
    cancel: str


CALIBRATION_SESSION = SessionKind("CALIBRATION", "calibrate_cancel")
LEVEL_SESSION = SessionKind("LEVEL", "level_cancel")


def calibrate_line(method: str | None, poses: int | None, free: bool, duration: float | None,
                   dry_run: bool) -> bytes:
    return request_line("calibrate", method=method, poses=poses, free=True if free else None,
                        duration=duration, dry_run=True if dry_run else None)


class Session:
    """The state of one client, whatever does its I/O: received bytes cut into lines, and the watch."""

    def __init__(self) -> None:
        self.buffer = bytearray()
        self.watch: WatchRequest | None = None  # resumed after a reconnection
        # What the watch sent while a request waited, in the order it came (an ALARM before the
        # SAMPLE that decided it).
        self._queue: collections.deque[Sample | Alarm] = collections.deque()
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

    def _streamed(self, obj: dict[str, Any]) -> Sample | Alarm | None:
        """The message of the watch in `obj`, or None when it is none (ProtocolError when malformed)."""
        cls = obj.get("class")
        if self.watch is None:
            return None
        if cls == "SAMPLE" and self.watch.samples:
            return Sample.from_object(obj)
        if cls == "ALARM" and self.watch.alarms:
            return Alarm.from_object(obj)
        return None

    def answer(self, obj: dict[str, Any], want: str | None) -> bool:
        """Whether `obj` answers the request waiting for class `want` (None: any object but a message
        of the watch); an ERROR raises. Messages of the watch are queued for the stream."""
        cls = obj.get("class")
        streamed = False
        try:
            message = self._streamed(obj)
            if message is not None:
                self._keep(message)
                streamed = True
        except ProtocolError:
            streamed = cls in ("SAMPLE", "ALARM")
        if cls == "ERROR":
            raise error_from(obj)
        if want is not None:
            return cls == want
        return not streamed

    def _keep(self, m: Sample | Alarm) -> None:
        if len(self._queue) == QUEUE_CAPACITY:
            # The oldest sample gives way; alarms are answers the daemon never drops, nor does this.
            at = next((i for i, q in enumerate(self._queue) if isinstance(q, Sample)), 0)
            del self._queue[at]
            self._lost += 1
        self._queue.append(m)

    def _deliver(self, m: Sample | Alarm) -> Sample | Alarm | None:
        if isinstance(m, Alarm):
            return m
        if self._last_seq is not None and m.seq <= self._last_seq:
            return None  # delivered already (a read's answer is a sample of the stream too)
        self._last_seq = m.seq
        if self._lost:
            m = dataclasses.replace(m, dropped=m.dropped + self._lost)
            self._lost = 0
        return m

    def queued(self) -> Sample | Alarm | None:
        """A message kept while a request waited, or None."""
        while self._queue:
            m = self._deliver(self._queue.popleft())
            if m is not None:
                return m
        return None

    def stream(self, obj: dict[str, Any]) -> Sample | Alarm | None:
        """The message of the watch in `obj`, or None for an object the stream passes over; an ERROR
        raises."""
        if obj.get("class") == "ERROR":
            raise error_from(obj)
        m = self._streamed(obj)
        return None if m is None else self._deliver(m)

    def session_step(self, obj: dict[str, Any], end: str) -> dict[str, Any] | Progress | None:
        """One object of a session (calibrate, level_zero): its answer of class `end` (the end), a
        Progress to report, or None for an object the session passes over (a message of a watch is
        queued). An ERROR raises its DaemonError, a PROGRESS "cancelled" :class:`Cancelled`."""
        cls = obj.get("class")
        if cls == end:
            return obj
        if cls == "PROGRESS":
            p = Progress.from_object(obj)
            if p.state == "cancelled":
                raise Cancelled(p.message or "session cancelled")
            return p
        self.answer(obj, None)  # queues a message of the watch; raises for an ERROR
        return None

    @staticmethod
    def ends_cancel(obj: dict[str, Any], end: str) -> bool:
        """Whether `obj` ends the wait after a cancel: the confirmation, or the session's end."""
        cls = obj.get("class")
        return (cls == "PROGRESS" and obj.get("state") == "cancelled") or cls in (end, "ERROR")

    def stop_watch(self) -> None:
        self.watch = None
        self._queue.clear()
        self._lost = 0
        self._last_seq = None
