# SPDX-License-Identifier: MIT
# acceld.Client against the real daemon (conftest.py): read, watch at several rates, timeouts, a restart
# under a watch, the daemon's errors, a slow consumer, requests while watching, calibration.
from __future__ import annotations

import math
import os
import statistics
import threading
import time

import pytest

import acceld
from conftest import FAST_CALIBRATION


def read_when_ready(c: acceld.Client) -> acceld.Sample:
    """The latest sample, once the daemon has its first."""
    for _ in range(100):
        try:
            return c.read()
        except acceld.Unavailable:
            time.sleep(0.02)
    return c.read()


def test_read_gives_the_latest_sample(daemon):
    with acceld.Client(daemon.socket) as c:
        assert c.version.proto_major == 1
        assert c.version.release
        s = read_when_ready(c)
    assert isinstance(s, acceld.Sample)
    assert s.seq >= 0 and s.averaged == 5
    assert math.hypot(*s.g) == pytest.approx(1.0, abs=0.15)  # uncalibrated: the paper's errors
    assert s.calibrated is False and s.health is None
    assert s.averaged == 5 and s.raw is not None and s.ms2 is not None
    assert s.ms2[2] == pytest.approx(s.g[2] * 9.80665, abs=1e-3)
    assert abs(s.mono - time.monotonic()) < 1.0
    assert abs(s.time - time.time()) < 2.0
    assert abs(s.pitch) < 10 and abs(s.roll) < 10
    assert s.inclination == pytest.approx(math.degrees(math.acos(s.g[2] / math.hypot(*s.g))), abs=1e-2)
    assert s.extra == {}


def test_the_socket_comes_from_acceld_socket_when_no_path_is_given(daemon, monkeypatch):
    monkeypatch.setenv("ACCELD_SOCKET", daemon.socket)
    with acceld.Client() as c:
        assert read_when_ready(c).mono > 0


def test_no_daemon_is_a_plain_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        acceld.Client(tmp_path / "none.sock")


def test_a_refused_connection_is_too_many_clients(start_daemon):
    d = start_daemon("[socket]\nmax_clients = 1\nadmin_reserve = 0\n")
    with acceld.Client(d.socket):
        with pytest.raises(acceld.TooManyClients) as e:
            acceld.Client(d.socket)
    assert e.value.code == acceld.ErrorCode.TOO_MANY_CLIENTS == "too_many_clients"


@pytest.mark.parametrize("rate", [0, 100, 20])
def test_watch_at_several_rates(start_daemon, rate):
    d = start_daemon("[sensor]\nrate_hz = 400\n")
    n = {0: 200, 100: 60, 20: 15}[rate]
    with acceld.Client(d.socket) as c:
        samples = []
        for s in c.watch(rate_hz=rate, timeout=3):
            samples.append(s)
            if len(samples) == n:
                break
    dt = [b.mono - a.mono for a, b in zip(samples, samples[1:])]
    period = 1 / 400 if rate == 0 else 1 / rate
    assert statistics.median(dt) == pytest.approx(period, rel=0.3)
    assert all(b.seq > a.seq for a, b in zip(samples, samples[1:]))
    if rate == 0:  # every sample, but those the device lost (flagged)
        assert all(b.seq == a.seq + 1 or b.gap for a, b in zip(samples, samples[1:])), "every sample at rate 0"


def test_a_sample_wait_times_out_and_the_stream_goes_on(daemon):
    with acceld.Client(daemon.socket) as c:
        w = c.watch(rate_hz=1, timeout=0.15)  # one a second
        first = next(w)
        start = time.monotonic()
        with pytest.raises(acceld.Timeout):
            next(w)
        assert time.monotonic() - start >= 0.14
        assert isinstance(acceld.Timeout("x"), TimeoutError)
        w2 = c.watch(rate_hz=1, timeout=3)
        assert next(w2).seq > first.seq


def test_a_restart_under_a_watch_is_reported(start_daemon):
    d = start_daemon()
    with acceld.Client(d.socket) as c:
        w = c.watch(timeout=3)
        for _ in range(5):
            next(w)
        d.stop()
        with pytest.raises(acceld.ConnectionLost):
            for _ in range(1000):  # what was sent before the end comes first
                next(w)


def test_reconnect_resumes_the_watch_after_a_restart(start_daemon):
    d = start_daemon()
    with acceld.Client(d.socket) as c:
        w = c.watch(timeout=5, reconnect=True, reconnect_timeout=20)
        for _ in range(5):
            next(w)
        d.stop()
        stopped = time.monotonic()
        start_daemon(directory=d.directory)
        # What the old daemon sent before it stopped comes first; then the new one's stream.
        after = []
        for s in w:
            if s.mono > stopped:
                after.append(s)
            if len(after) == 5:
                break
    assert all(b.seq == a.seq + 1 or b.gap for a, b in zip(after, after[1:]))


def test_the_daemons_errors_are_exceptions_with_their_codes(daemon):
    with acceld.Client(daemon.socket) as c:
        read_when_ready(c)
        with pytest.raises(acceld.BadRequest) as e:
            c.watch(rate_hz=5000)
        assert e.value.code == "bad_request" and "rate_hz" in e.value.message
        assert isinstance(e.value, acceld.DaemonError)
        with pytest.raises(acceld.UnknownCommand):
            c.request({"cmd": "levitate"})
        with pytest.raises(acceld.Unavailable):
            c.request({"cmd": "calibrate_cancel"})
        with pytest.raises(acceld.BadRequest) as e:
            c.calibrate(method="magic")
        assert "magic" in e.value.message
        with pytest.raises(ValueError):
            c.watch(rate_hz=math.nan)
        assert c.calibration()["class"] == "CALIBRATION"
        assert c.read().mono > 0, "the connection is still in step"


def test_a_slow_consumer_loses_whole_samples_and_is_told_how_many(start_daemon):
    d = start_daemon("[sensor]\nrate_hz = 1000\n[socket]\nclient_queue_bytes = 16384\n")
    with acceld.Client(d.socket) as c:
        w = c.watch(timeout=3)
        time.sleep(3)  # ~3000 samples: far more than the socket and the daemon's queue hold
        dropped, prev, after_loss, unexplained = 0, None, 0, 0
        for _ in range(5000):  # what the socket held, then past the first loss, to the live stream
            s = next(w)
            if prev is not None:
                # Never more told than lost; the rest is what the device or the daemon's loop lost
                # (its gap flag may be on a sample this client was not sent).
                assert s.seq >= prev + 1 + s.dropped
                unexplained += s.seq - prev - 1 - s.dropped
            dropped += s.dropped
            prev = s.seq
            after_loss += dropped > 0
            if after_loss == 200:
                break
        st = c.status()
    assert dropped > 0
    counters = st["sensor"]["counters"]
    assert unexplained <= (counters["lost_device_samples"] + counters["dropped_partial_blocks"]
                           + st["counters"]["missed_by_daemon"])


def test_status_and_read_while_watching_keep_the_stream_whole(start_daemon):
    d = start_daemon("[sensor]\nrate_hz = 200\n")
    with acceld.Client(d.socket) as c:
        w = c.watch(timeout=3)
        last = [next(w) for _ in range(20)][-1]
        for _ in range(5):
            st = c.status()
            assert st["class"] == "STATUS" and st["clients"]["watching"] == 1
            assert c.read().seq >= last.seq
            for _ in range(20):
                s = next(w)
                # Consecutive, unless the device lost samples (flagged): none lost or repeated here.
                assert s.seq == last.seq + 1 or (s.gap and s.seq > last.seq), "a sample lost or repeated around a request"
                assert s.dropped == 0
                last = s


def test_an_idle_connection_the_daemon_closed_is_made_again(start_daemon):
    d = start_daemon("[socket]\nidle_timeout_s = 1\n")
    with acceld.Client(d.socket) as c:
        before = read_when_ready(c)
        time.sleep(2.5)
        assert c.read().seq > before.seq
        assert c.status()["clients"]["idle_closed"] >= 1


def test_calibrate_reports_progress_and_the_result(start_daemon):
    d = start_daemon(FAST_CALIBRATION)
    seen: list[acceld.Progress] = []
    with acceld.Client(d.socket) as c:
        result = c.calibrate(progress=seen.append, poses=6, dry_run=True)
    assert result["class"] == "CALIBRATION" and result["dry_run"] is True
    assert result["fit"]["poses"] == 6
    states = [p.state for p in seen]
    assert "captured" in states and states[-1] == "done"
    assert any(p.instruction for p in seen)
    assert all(p.raw["class"] == "PROGRESS" for p in seen)


def test_calibrate_waits_while_the_daemon_answers(start_daemon):
    # A person may take minutes over a pose while the daemon says nothing: with the sensor gone for
    # longer than the client's silence, the client asks `status` and waits on with the session.
    d = start_daemon(FAST_CALIBRATION)
    timers: list[threading.Timer] = []

    def fault(which: str) -> None:
        with acceld.Client(d.socket) as admin:
            assert admin.request({"cmd": "simulate_fault", "fault": which})["class"] == "FAULT"

    def vanish_once(p: acceld.Progress) -> None:
        if not timers:
            fault("vanish")
            timers.append(threading.Timer(9.0, fault, ("clear",)))
            timers[0].start()

    with acceld.Client(d.socket) as c:
        result = c.calibrate(progress=vanish_once, poses=6, dry_run=True)
    timers[0].join()
    assert result["class"] == "CALIBRATION" and result["fit"]["poses"] == 6


def test_an_exception_in_the_progress_callback_cancels_the_session(start_daemon):
    d = start_daemon(FAST_CALIBRATION)

    class Stop(Exception):
        pass

    def stop_when_capturing(p: acceld.Progress) -> None:
        if p.state == "capturing":
            raise Stop

    with acceld.Client(d.socket) as c:
        with pytest.raises(Stop):
            c.calibrate(progress=stop_when_capturing, dry_run=True)
        with pytest.raises(acceld.Unavailable):  # nothing left to cancel: the daemon ended it
            c.request({"cmd": "calibrate_cancel"})


def test_the_descriptor_is_the_sockets(daemon):
    with acceld.Client(daemon.socket) as c:
        assert c.fileno() >= 0
        os.fstat(c.fileno())
    assert c.fileno() == -1
