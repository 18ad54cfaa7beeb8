# SPDX-License-Identifier: MIT
"""Read calibrated tilt from acceld, the ADXL345 tilt sensor daemon, over its Unix socket.

    import acceld

    with acceld.Client() as c:                 # $ACCELD_SOCKET, else /run/acceld/acceld.sock
        print(c.read().pitch)
        for s in c.watch(rate_hz=10):
            print(f"pitch {s.pitch:+.2f}  roll {s.roll:+.2f}")

The zero reference (:meth:`Client.level`, :meth:`Client.level_zero`, :meth:`Client.level_clear`),
steady readings (:meth:`Client.read_steady`, a :class:`Steady`) and the tilt alarms
(``watch(alarms=True)``, :class:`Alarm` among the samples) are there too.
:class:`AsyncClient` is the same for asyncio. Errors the daemon answers are :class:`DaemonError`
subclasses carrying its code (:class:`Busy`, :class:`PermissionDenied`, ...). Standard library only.
"""

from ._protocol import DEFAULT_SOCKET, Alarm, Angles, Progress, Reference, Sample, Steady, Version
from .aio import AsyncClient, AsyncWatch
from .client import Client, Watch
from .errors import (
    AcceldError,
    BadRequest,
    Busy,
    Cancelled,
    ConnectionLost,
    DaemonError,
    ErrorCode,
    Failed,
    LineTooLong,
    PermissionDenied,
    ProtocolError,
    Timeout,
    TooManyClients,
    Unavailable,
    UnknownCommand,
)

__version__ = "0.2.0"

__all__ = [
    "DEFAULT_SOCKET",
    "AcceldError",
    "Alarm",
    "Angles",
    "AsyncClient",
    "AsyncWatch",
    "BadRequest",
    "Busy",
    "Cancelled",
    "Client",
    "ConnectionLost",
    "DaemonError",
    "ErrorCode",
    "Failed",
    "LineTooLong",
    "PermissionDenied",
    "Progress",
    "ProtocolError",
    "Reference",
    "Sample",
    "Steady",
    "Timeout",
    "TooManyClients",
    "Unavailable",
    "UnknownCommand",
    "Version",
    "Watch",
]
