# SPDX-License-Identifier: MIT
"""The exceptions of the acceld package: the daemon's ERROR codes, each as its own class, and the
failures of the connection itself."""

from __future__ import annotations

import enum
from typing import Any, Mapping


class ErrorCode(enum.StrEnum):
    """The ``code`` of the daemon's ERROR objects (docs/PROTOCOL.md)."""

    BAD_REQUEST = "bad_request"
    UNKNOWN_COMMAND = "unknown_command"
    LINE_TOO_LONG = "line_too_long"
    BUSY = "busy"
    TOO_MANY_CLIENTS = "too_many_clients"
    PERMISSION = "permission"
    UNAVAILABLE = "unavailable"
    FAILED = "failed"


class AcceldError(Exception):
    """Base class of every error this package raises."""


class ConnectionLost(AcceldError, ConnectionError):
    """The daemon closed the connection (it stopped or restarted)."""


class ProtocolError(AcceldError):
    """The daemon sent something that is not the protocol (or this is not acceld's socket)."""


class Timeout(AcceldError, TimeoutError):
    """No answer, or no sample, within the time allowed."""


class Cancelled(AcceldError):
    """The calibration session was cancelled."""


class DaemonError(AcceldError):
    """The daemon answered with an ERROR object. ``code`` is its code (an :class:`ErrorCode` when this
    version knows it, else the string as sent), ``message`` its explanation."""

    code: ErrorCode | str
    message: str

    def __init__(self, code: ErrorCode | str, message: str) -> None:
        super().__init__(f"{message} ({code})" if message else str(code))
        self.code = code
        self.message = message


class BadRequest(DaemonError):
    """A field of the wrong type or out of range, an unknown field or method."""


class UnknownCommand(DaemonError):
    """The command names no command the daemon has."""


class LineTooLong(DaemonError):
    """The request was longer than ``socket.max_line_bytes``."""


class Busy(DaemonError):
    """A calibration is already running, or too many clients watch natively."""


class TooManyClients(DaemonError):
    """The daemon already serves ``socket.max_clients`` clients."""


class PermissionDenied(DaemonError, PermissionError):
    """Only root and the members of ``socket.admin_group`` may do this."""


class Unavailable(DaemonError):
    """No sample yet, the sensor is absent, or nothing to cancel."""


class Failed(DaemonError):
    """The request was fine but the work failed (the fit refused the data, saving failed)."""


_BY_CODE: dict[str, type[DaemonError]] = {
    ErrorCode.BAD_REQUEST: BadRequest,
    ErrorCode.UNKNOWN_COMMAND: UnknownCommand,
    ErrorCode.LINE_TOO_LONG: LineTooLong,
    ErrorCode.BUSY: Busy,
    ErrorCode.TOO_MANY_CLIENTS: TooManyClients,
    ErrorCode.PERMISSION: PermissionDenied,
    ErrorCode.UNAVAILABLE: Unavailable,
    ErrorCode.FAILED: Failed,
}


def error_from(obj: Mapping[str, Any]) -> DaemonError:
    """The exception for an ERROR object."""
    raw_code = obj.get("code")
    message = obj.get("message")
    message = message if isinstance(message, str) else ""
    if not isinstance(raw_code, str):
        return DaemonError("", message)
    try:
        code = ErrorCode(raw_code)
    except ValueError:
        return DaemonError(raw_code, message)
    return _BY_CODE[code](code, message)
