# SPDX-License-Identifier: MIT
# acceld.AsyncClient against the real daemon: the same requests as coroutines, a stream as an async
# iterator, errors, a restart under a watch, and a calibration cancelled with its task.
from __future__ import annotations

import asyncio
import time

import pytest

import acceld
from conftest import FAST_CALIBRATION


async def read_when_ready(c: acceld.AsyncClient) -> acceld.Sample:
    for _ in range(100):
        try:
            return await c.read()
        except acceld.Unavailable:
            await asyncio.sleep(0.02)
    return await c.read()


def test_read_watch_and_status(start_daemon):
    d = start_daemon("[sensor]\nrate_hz = 200\n")

    async def main() -> None:
        async with acceld.AsyncClient(d.socket) as c:
            assert c.version is not None and c.version.proto_major == 1
            assert (await read_when_ready(c)).mono > 0
            samples = []
            async with await c.watch(rate_hz=0, timeout=3) as w:
                async for s in w:
                    samples.append(s)
                    if len(samples) == 10:
                        st = await c.status()  # a request in the middle of the stream
                        assert st["class"] == "STATUS"
                    if len(samples) == 30:
                        break
            assert all(b.seq == a.seq + 1 or (b.gap and b.seq > a.seq) for a, b in zip(samples, samples[1:]))

    asyncio.run(main())


def test_errors_and_timeouts(daemon):
    async def main() -> None:
        async with acceld.AsyncClient(daemon.socket) as c:
            await read_when_ready(c)
            with pytest.raises(acceld.BadRequest):
                await c.watch(rate_hz=-1)
            with pytest.raises(acceld.UnknownCommand):
                await c.request({"cmd": "levitate"})
            w = await c.watch(rate_hz=1, timeout=0.15)
            await w.__anext__()
            with pytest.raises(acceld.Timeout):
                await w.__anext__()
            await w.aclose()
            assert (await c.calibration())["class"] == "CALIBRATION"

    asyncio.run(main())


def test_a_restart_under_a_watch(start_daemon):
    d = start_daemon()

    async def main() -> None:
        async with acceld.AsyncClient(d.socket) as c:
            w = await c.watch(timeout=3)
            for _ in range(3):
                await w.__anext__()
            d.stop()
            with pytest.raises(acceld.ConnectionLost):
                for _ in range(1000):
                    await w.__anext__()
            stopped = time.monotonic()
            start_daemon(directory=d.directory)
            await c.reconnect(timeout=20)
            s = await w.__anext__()
            assert s.mono > stopped

    asyncio.run(main())


def test_cancelling_the_task_cancels_the_calibration(start_daemon):
    d = start_daemon(FAST_CALIBRATION)

    async def main() -> None:
        async with acceld.AsyncClient(d.socket) as c:
            capturing = asyncio.Event()

            async def note(p: acceld.Progress) -> None:
                if p.state == "capturing":
                    capturing.set()

            task = asyncio.create_task(c.calibrate(progress=note, dry_run=True))
            await asyncio.wait_for(capturing.wait(), 30)
            task.cancel()
            with pytest.raises(asyncio.CancelledError):
                await task
            with pytest.raises(acceld.Unavailable):  # the daemon ended the session
                await c.request({"cmd": "calibrate_cancel"})

    asyncio.run(main())


def test_level_steady_and_alarms(start_daemon):
    d = start_daemon("[level]\ncapture_s = 0.5\n[calibration]\nstill_window_s = 0.3\n"
                     "[alarm]\npitch_max = 3.0\nhold_s = 0.2\n")

    async def main() -> None:
        async with acceld.AsyncClient(d.socket) as c:
            await read_when_ready(c)
            states: list[str] = []

            async def note(p: acceld.Progress) -> None:
                states.append(p.state)

            ref = await c.level_zero(note)
            assert ref.reference and ref.saved and ref.method == "relative" and states[-1] == "done"
            assert (await c.level()).created == ref.created
            st = await c.read_steady(0.5)
            assert st.reference and st.still and abs(st.pitch) < 0.5 and st.frame_pitch is not None
            assert not (await c.level_clear()).reference
            with pytest.raises(acceld.BadRequest):
                await c.level_zero(method="bogus")
            async with await c.watch(0, alarms=True, timeout=5) as w:
                kinds = []
                async for m in w:
                    kinds.append(type(m))
                    if len(kinds) == 5:
                        break
                assert kinds[0] is acceld.Alarm and set(kinds[1:]) == {acceld.Sample}

    asyncio.run(main())
