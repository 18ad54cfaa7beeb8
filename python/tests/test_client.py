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


FAST_LEVEL = "[level]\ncapture_s = 0.5\n[calibration]\nstill_window_s = 0.3\n"
# pitch_max above the simulated device's pitch (about -5 degrees uncalibrated); a drift of -0.3 g in x
# takes it to about +12.
ALARM_CONFIG = "[alarm]\npitch_max = 3.0\nhold_s = 0.2\n"


def drift(path, offset_g: float) -> None:
    """Moves the simulated device's x offset (as temperature would); 0 ends it."""
    with acceld.Client(path) as admin:
        fault = {"fault": "clear"} if offset_g == 0 else {"fault": "drift", "axis": "x", "offset_g": offset_g}
        assert admin.request({"cmd": "simulate_fault", **fault})["class"] == "FAULT"


def test_level_zero_then_level_shows_it_samples_carry_it_and_clear_withdraws_it(start_daemon):
    d = start_daemon(FAST_LEVEL)
    with acceld.Client(d.socket) as c:
        before = read_when_ready(c)
        assert not before.reference
        none = c.level()
        assert not none.reference and none.method is None and none.path.endswith("level.json") and none.report
        seen: list[acceld.Progress] = []
        ref = c.level_zero(progress=seen.append)
        assert ref.reference and ref.saved and ref.method == "relative" and ref.created
        assert "capturing" in [p.state for p in seen] and seen[-1].state == "done"
        assert ref.offset is not None and ref.offset.pitch == pytest.approx(before.pitch, abs=0.5)
        assert ref.rotation is not None
        for i in range(3):  # a rotation: orthonormal rows
            for j in range(3):
                assert sum(a * b for a, b in zip(ref.rotation[i], ref.rotation[j])) == pytest.approx(float(i == j))
        now = c.level()
        assert now.reference and now.created == ref.created and now.offset == ref.offset
        s = c.read()
        assert s.reference and abs(s.pitch) < 0.5 and s.frame_pitch == pytest.approx(ref.offset.pitch, abs=0.5)
        cleared = c.level_clear()
        assert not cleared.reference and cleared.report
        assert not c.read().reference


def test_level_errors_and_a_cancelled_session(start_daemon):
    d = start_daemon("[level]\ncapture_s = 5\n[calibration]\nstill_window_s = 0.3\n")
    with acceld.Client(d.socket) as c:
        read_when_ready(c)
        with pytest.raises(acceld.BadRequest) as e:
            c.level_zero(method="bogus")
        assert "method" in e.value.message

        def stop_at_capture(p: acceld.Progress) -> None:
            if p.state == "capturing":
                raise KeyboardInterrupt

        with pytest.raises(KeyboardInterrupt):
            c.level_zero(progress=stop_at_capture)
        assert c.request({"cmd": "status"})["level"]["session"]["running"] is False  # cancelled on the daemon
        assert not c.level().reference


def test_a_steady_read_and_its_timeout(daemon):
    with acceld.Client(daemon.socket) as c:
        s = read_when_ready(c)
        t0 = time.monotonic()
        st = c.read_steady(0.5)
        assert time.monotonic() - t0 >= 0.45
        assert isinstance(st, acceld.Steady) and st.average_s == 0.5 and 15 <= st.samples <= 25
        assert st.still and st.message == "" and not st.reference and not st.calibrated
        assert st.pitch == pytest.approx(s.pitch, abs=0.5) and 0 < st.pitch_se < 0.1
        assert st.end_mono - st.mono == pytest.approx(st.duration_s, abs=1e-3)
        assert st.extra == {}
        with pytest.raises(acceld.BadRequest) as e:
            c.read_steady(0.01)
        assert "average_s" in e.value.message
        with pytest.raises(ValueError):
            c.read_steady(float("nan"))
        with pytest.raises(acceld.Timeout):
            c.read_steady(3.0, timeout=0.2)
        assert c.read_steady(0.2).samples > 0  # on a new connection


def test_alarms_come_among_the_samples_in_the_daemons_order(start_daemon):
    d = start_daemon(ALARM_CONFIG)
    with acceld.Client(d.socket) as c:
        assert read_when_ready(c).pitch < 2.0
        with c.watch(0, alarms=True, timeout=5) as w:
            first = next(w)
            assert isinstance(first, acceld.Alarm) and first.limit == "pitch_max" and first.angle == "pitch"
            assert not first.change and not first.raised and first.threshold == 3.0
            drift(d.socket, -0.3)
            # A request waits while the raise comes: it is kept, in order, for the stream.
            c.read_steady(1.0)
            before: list[acceld.Sample] = []
            for m in w:
                if isinstance(m, acceld.Alarm) and m.change:
                    raised = m
                    break
                if isinstance(m, acceld.Sample):
                    before.append(m)
            assert raised.raised and raised.value is not None and raised.value > 3.0
            assert all(s.seq < raised.seq for s in before)
            after = next(w)
            assert isinstance(after, acceld.Sample) and after.seq == raised.seq, "the deciding sample follows it"
            drift(d.socket, 0)
            cleared = next(m for m in w if isinstance(m, acceld.Alarm) and m.change)
            assert cleared.state == "clear" and cleared.value is not None and cleared.value < 2.5


def test_alarms_alone(start_daemon):
    d = start_daemon(ALARM_CONFIG)
    with acceld.Client(d.socket, timeout=5) as c:
        read_when_ready(c)
        with pytest.raises(ValueError):
            c.watch(5, alarms=True, samples=False)
        with c.watch(alarms=True, samples=False, timeout=5) as w:
            assert isinstance(next(w), acceld.Alarm)
            drift(d.socket, -0.3)
            raised = next(m for m in w if m.change)
            assert raised.raised
        with c.watch(0, alarms=True, samples=False, timeout=0.3) as w:
            assert isinstance(next(w), acceld.Alarm)  # the state on subscribing: raised, no change
            with pytest.raises(acceld.Timeout):
                next(w)  # nothing else: no samples
