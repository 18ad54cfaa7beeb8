# SPDX-License-Identifier: MIT
"""The asyncio client: :class:`AsyncClient` and its stream :class:`AsyncWatch`, the same requests as
:class:`acceld.Client` as coroutines."""

from __future__ import annotations

import asyncio
import inspect
import os
from types import TracebackType
from typing import Any, AsyncIterator, Awaitable, Callable, Generic, Literal, Mapping, TypeVar, cast, overload

from . import _protocol as proto
from ._protocol import DEFAULT, Alarm, Progress, Reference, Sample, Session, SessionKind, Steady, Version
from .errors import AcceldError, Cancelled, ConnectionLost, DaemonError, ProtocolError, Timeout

CALIBRATION_SILENCE_S = 5.0  # then `status` is asked, and the wait goes on while it is answered
ALIVE_TIMEOUT_S = 5.0
CANCEL_TIMEOUT_S = 10.0
RETRY_S = 0.1

AsyncProgressCallback = Callable[[Progress], Awaitable[object] | object]
_M = TypeVar("_M")  # what an AsyncWatch yields: Sample, Alarm, or either


class AsyncClient:
    """A connection to acceld's socket for asyncio programs::

        async with AsyncClient() as c:
            print((await c.read()).pitch)
            async for s in c.watch(10):
                ...

    ``path`` and ``timeout`` as for :class:`acceld.Client`. Connects in ``__aenter__`` (or
    :meth:`connect`). One task at a time uses a client."""

    def __init__(self, path: str | os.PathLike[str] | None = None, *, timeout: float | None = 10.0) -> None:
        self.path = proto.socket_path(path)
        self.timeout = timeout
        self.version: Version | None = None
        self._session = Session()
        self._reader: asyncio.StreamReader | None = None
        self._writer: asyncio.StreamWriter | None = None
        self._broken = False

    async def connect(self) -> AsyncClient:
        await self._connect(10.0 if self.timeout is None else max(self.timeout, 10.0))
        return self

    async def _connect(self, timeout: float | None) -> None:
        await self._drop()
        async with asyncio.timeout(timeout):
            reader, writer = await asyncio.open_unix_connection(self.path, limit=proto.MAX_LINE)
        self._reader, self._writer = reader, writer
        self._session.reset()
        try:
            self.version = proto.version_from(await self._object(timeout))
        except ConnectionLost:
            await self._drop()
            raise ConnectionRefusedError(f"acceld closed {self.path} before greeting") from None
        except BaseException:
            await self._drop()
            raise

    async def _drop(self) -> None:
        writer, self._writer, self._reader = self._writer, None, None
        self._broken = False
        if writer is not None:
            writer.close()
            try:
                await writer.wait_closed()
            except OSError:
                pass

    async def close(self) -> None:
        self._session.stop_watch()
        await self._drop()

    async def __aenter__(self) -> AsyncClient:
        return await self.connect()

    async def __aexit__(self, et: type[BaseException] | None, e: BaseException | None,
                        tb: TracebackType | None) -> None:
        await self.close()

    async def reconnect(self, timeout: float | None = 30.0) -> None:
        """Connects again, retrying while there is no daemon; a watch is resumed."""
        loop = asyncio.get_running_loop()
        deadline = None if timeout is None else loop.time() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - loop.time())
            try:
                await self._connect(left)
                if self._session.watch is not None:
                    await self._transact(self._session.watch.line, "WATCH", 5.0)
                return
            except (FileNotFoundError, ConnectionRefusedError, ConnectionLost):
                if left is not None and left <= RETRY_S:
                    raise
                await asyncio.sleep(RETRY_S)

    # ----- lines -----------------------------------------------------------------------------

    async def _object(self, timeout: float | None) -> dict[str, Any]:
        try:
            async with asyncio.timeout(timeout):
                while True:
                    try:
                        obj = self._session.take()
                    except ProtocolError:
                        continue
                    if obj is not None:
                        return obj
                    if self._reader is None:
                        raise ConnectionLost("not connected")
                    try:
                        data = await self._reader.read(65536)
                    except (ConnectionResetError, BrokenPipeError):
                        data = b""
                    if not data:
                        raise ConnectionLost("acceld closed the connection")
                    self._session.feed(data)
        except TimeoutError:
            raise Timeout("acceld did not answer in time") from None

    async def _ensure_connected(self) -> None:
        if self._reader is not None and not self._broken and self._session.watch is None:
            # What came since the last answer is not for this request; an idle connection the daemon
            # closed has left its ERROR and the end of the stream.
            self._session.buffer.clear()
            if self._reader.at_eof() or (self._writer is not None and self._writer.is_closing()):
                await self._drop()
            else:
                while True:
                    try:
                        async with asyncio.timeout(0):
                            data = await self._reader.read(65536)
                    except TimeoutError:
                        break
                    if not data:
                        await self._drop()
                        break
                self._session.buffer.clear()
        if self._reader is None or self._broken:
            await self._connect(10.0)
            if self._session.watch is not None:
                await self._transact(self._session.watch.line, "WATCH", 5.0)

    async def _send(self, line: bytes) -> None:
        for attempt in (0, 1):
            await self._ensure_connected()
            assert self._writer is not None
            try:
                self._writer.write(line)
                await self._writer.drain()
                return
            except (BrokenPipeError, ConnectionResetError):
                await self._drop()
                if self._session.watch is not None or attempt == 1:
                    raise ConnectionLost("acceld closed the connection") from None

    async def _transact(self, line: bytes, want: str | None, timeout: float | None) -> dict[str, Any]:
        await self._send(line)
        loop = asyncio.get_running_loop()
        deadline = None if timeout is None else loop.time() + timeout
        while True:
            try:
                obj = await self._object(None if deadline is None else max(0.0, deadline - loop.time()))
            except Timeout:
                self._broken = True
                raise
            if self._session.answer(obj, want):
                return obj

    # ----- requests --------------------------------------------------------------------------

    def _timeout(self, timeout: float | None) -> float | None:
        return self.timeout if timeout is DEFAULT else timeout

    async def read(self, timeout: float | None = DEFAULT) -> Sample:
        """The latest sample (see :meth:`acceld.Client.read`); `timeout` in seconds, None: for ever."""
        t = self._timeout(timeout)
        return Sample.from_object(await self._transact(proto.request_line("read"), "SAMPLE", t))

    async def status(self, timeout: float | None = DEFAULT) -> dict[str, Any]:
        t = self._timeout(timeout)
        return await self._transact(proto.request_line("status"), "STATUS", t)

    async def calibration(self, timeout: float | None = DEFAULT) -> dict[str, Any]:
        t = self._timeout(timeout)
        return await self._transact(proto.request_line("calibration"), "CALIBRATION", t)

    async def request(self, request: Mapping[str, Any], timeout: float | None = DEFAULT) -> dict[str, Any]:
        fields = dict(request)
        cmd = fields.pop("cmd", None)
        if not isinstance(cmd, str):
            raise ValueError("a request needs a 'cmd'")
        t = self._timeout(timeout)
        return await self._transact(proto.request_line(cmd, **fields), None, t)

    async def read_steady(self, seconds: float, timeout: float | None = DEFAULT) -> Steady:
        """A steady reading (see :meth:`acceld.Client.read_steady`)."""
        line = proto.steady_line(seconds)
        t = self._timeout(timeout)
        if timeout is DEFAULT and t is not None:
            t += seconds
        return Steady.from_object(await self._transact(line, "STEADY", t))

    async def level(self, timeout: float | None = DEFAULT) -> Reference:
        """The zero reference in force."""
        t = self._timeout(timeout)
        return Reference.from_object(await self._transact(proto.request_line("level"), "LEVEL", t))

    async def level_clear(self, timeout: float | None = DEFAULT) -> Reference:
        """Withdraws the zero reference (root and the admin group only)."""
        t = self._timeout(timeout)
        return Reference.from_object(await self._transact(proto.request_line("level_clear"), "LEVEL", t))

    @overload
    async def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: Literal[False] = False,
                    timeout: float | None = None, reconnect: bool = False,
                    reconnect_timeout: float | None = 30.0) -> AsyncWatch[Sample]: ...

    @overload
    async def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: Literal[True],
                    samples: Literal[True] = True, timeout: float | None = None, reconnect: bool = False,
                    reconnect_timeout: float | None = 30.0) -> AsyncWatch[Sample | Alarm]: ...

    @overload
    async def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: Literal[True],
                    samples: Literal[False], timeout: float | None = None, reconnect: bool = False,
                    reconnect_timeout: float | None = 30.0) -> AsyncWatch[Alarm]: ...

    async def watch(self, rate_hz: float = 0.0, *, raw: bool = False, alarms: bool = False, samples: bool = True,
                    timeout: float | None = None, reconnect: bool = False,
                    reconnect_timeout: float | None = 30.0) -> AsyncWatch[Any]:
        """Starts a stream (see :meth:`acceld.Client.watch`, alarms too); ``async for s in await
        c.watch(10)``, or ``async with await c.watch(10) as w``."""
        request = proto.watch_request(rate_hz, raw, alarms, samples)
        previous = self._session.watch
        self._session.watch = request
        try:
            await self._transact(request.line, "WATCH", self.timeout or 5.0)
        except BaseException:
            self._session.watch = previous
            raise
        return AsyncWatch(self, timeout, reconnect, reconnect_timeout)

    async def unwatch(self) -> None:
        self._session.stop_watch()
        if self._reader is not None:
            await self._transact(proto.request_line("unwatch"), "WATCH", self.timeout)

    async def _next_message(self, timeout: float | None) -> Sample | Alarm:
        if self._session.watch is None:
            raise RuntimeError("not watching")
        if self._broken:
            await self._ensure_connected()
        m = self._session.queued()
        if m is not None:
            return m
        loop = asyncio.get_running_loop()
        deadline = None if timeout is None else loop.time() + timeout
        while True:
            left = None if deadline is None else max(0.0, deadline - loop.time())
            m = self._session.stream(await self._object(left))
            if m is not None:
                return m

    async def calibrate(self, progress: AsyncProgressCallback | None = None, *, method: str | None = None,
                        poses: int | None = None, free: bool = False, duration: float | None = None,
                        dry_run: bool = False) -> dict[str, Any]:
        """A calibration session (see :meth:`acceld.Client.calibrate`); `progress` may be a plain
        function or a coroutine function. Cancelling the task cancels the session on the daemon."""
        line = proto.calibrate_line(method, poses, free, duration, dry_run)
        return await self._run_session(line, proto.CALIBRATION_SESSION, progress)

    async def level_zero(self, progress: AsyncProgressCallback | None = None, *,
                         method: str | None = None) -> Reference:
        """A new zero reference (see :meth:`acceld.Client.level_zero`)."""
        line = proto.request_line("level_zero", method=method)
        return Reference.from_object(await self._run_session(line, proto.LEVEL_SESSION, progress))

    async def _run_session(self, line: bytes, kind: SessionKind,
                           progress: AsyncProgressCallback | None) -> dict[str, Any]:
        obj = await self._transact(line, None, CANCEL_TIMEOUT_S)
        try:
            while True:
                step = self._session.session_step(obj, kind.end)
                if isinstance(step, Progress):
                    if progress is not None:
                        result = progress(step)
                        if inspect.isawaitable(result):
                            await result
                elif step is not None:
                    return step
                obj = await self._session_object()
        except (Cancelled, ConnectionLost, DaemonError):
            raise
        except Timeout:
            self._broken = True
            raise
        except BaseException:
            await asyncio.shield(self._cancel(kind))
            raise

    async def _session_object(self) -> dict[str, Any]:
        """The session's next object, asking `status` after a silence (see Client._session_object)."""
        asked = False
        while True:
            try:
                obj = await self._object(ALIVE_TIMEOUT_S if asked else CALIBRATION_SILENCE_S)
            except Timeout:
                if asked:
                    raise
                assert self._writer is not None
                self._writer.write(proto.request_line("status"))
                await self._writer.drain()
                asked = True
                continue
            if asked and obj.get("class") == "STATUS":
                asked = False
                continue
            return obj

    async def _cancel(self, kind: SessionKind) -> None:
        try:
            assert self._writer is not None
            self._writer.write(proto.request_line(kind.cancel))
            await self._writer.drain()
            while not self._session.ends_cancel(await self._object(CANCEL_TIMEOUT_S), kind.end):
                pass
        except (OSError, AcceldError):
            self._broken = True


class AsyncWatch(AsyncIterator[_M], Generic[_M]):
    """The stream of :meth:`AsyncClient.watch`: an async iterator of :class:`Sample` (and
    :class:`Alarm` when the watch asked for alarms), and an async context manager that ends the watch."""

    def __init__(self, client: AsyncClient, timeout: float | None, reconnect: bool,
                 reconnect_timeout: float | None) -> None:
        self._client = client
        self._timeout = timeout
        self._reconnect = reconnect
        self._reconnect_timeout = reconnect_timeout
        self._closed = False

    def __aiter__(self) -> AsyncWatch[_M]:
        return self

    async def __anext__(self) -> _M:
        if self._closed:
            raise StopAsyncIteration
        while True:
            try:
                return cast(_M, await self._client._next_message(self._timeout))
            except ConnectionLost:
                if not self._reconnect:
                    raise
                await self._client.reconnect(self._reconnect_timeout)

    async def aclose(self) -> None:
        if self._closed:
            return
        self._closed = True
        try:
            await self._client.unwatch()
        except (OSError, AcceldError):
            self._client._session.stop_watch()

    async def __aenter__(self) -> AsyncWatch[_M]:
        return self

    async def __aexit__(self, et: type[BaseException] | None, e: BaseException | None,
                        tb: TracebackType | None) -> None:
        await self.aclose()
