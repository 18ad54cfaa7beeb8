# SPDX-License-Identifier: MIT
# The package's reading of the daemon's objects, without a daemon: what a SAMPLE must be, what else is
# refused, and the requests it writes.
from __future__ import annotations

import json

import pytest

import acceld
from acceld import _protocol as proto

SAMPLE = {"class": "SAMPLE", "seq": 1234, "time": 1797215143.810303, "mono": 2955.925672,
          "raw": [21.40, -34.60, 260.60], "g": [0.00121, -0.00214, 1.00002], "ms2": [0.0119, -0.0210, 9.8067],
          "pitch": -0.069, "roll": -0.123, "calibrated": True, "health": "ok", "averaged": 5}


def test_a_sample_reads_as_the_protocol_has_it():
    s = acceld.Sample.from_object(SAMPLE)
    assert (s.seq, s.pitch, s.roll, s.calibrated, s.health, s.averaged) == (1234, -0.069, -0.123, True, "ok", 5)
    assert s.g == (0.00121, -0.00214, 1.00002) and s.raw == (21.40, -34.60, 260.60)
    assert (s.saturated, s.gap, s.dropped) == (False, False, 0)


def test_members_this_version_does_not_know_are_kept_in_extra():
    s = acceld.Sample.from_object({**SAMPLE, "inclination": 0.14, "unknown_member": {"applied": True}})
    assert s.inclination == 0.14
    assert s.extra == {"unknown_member": {"applied": True}}


def test_a_sample_relative_to_a_zero_reference_keeps_the_frame_angles():
    s = acceld.Sample.from_object({**SAMPLE, "reference": True, "frame_pitch": 2.8, "frame_roll": -1.2,
                                   "frame_inclination": 3.05})
    assert s.reference is True and (s.frame_pitch, s.frame_roll, s.frame_inclination) == (2.8, -1.2, 3.05)
    assert s.extra == {}
    assert acceld.Sample.from_object(SAMPLE).reference is False


@pytest.mark.parametrize("change", [
    {"seq": -1}, {"seq": 1.5}, {"seq": True}, {"seq": "1"}, {"g": [0, 0]}, {"g": [0, "0", 1]},
    {"g": None}, {"pitch": "0"}, {"calibrated": 1}, {"raw": None}, {"averaged": -5}, {"health": 1},
    {"gap": "yes"}, {"dropped": -1}, {"class": "sample"}, {"inclination": "0"}, {"reference": 1},
    {"frame_pitch": "2"},
])
def test_a_malformed_sample_is_a_protocol_error(change):
    with pytest.raises(acceld.ProtocolError):
        acceld.Sample.from_object({**SAMPLE, **change})


def test_a_missing_member_is_a_protocol_error():
    for key in ("seq", "time", "mono", "g", "pitch", "roll", "calibrated"):
        with pytest.raises(acceld.ProtocolError):
            acceld.Sample.from_object({k: v for k, v in SAMPLE.items() if k != key})


@pytest.mark.parametrize("line", [b"", b"[]", b'"x"', b"{", b'{"a":NaN}', b'{"a":Infinity}', b"\xff", b"[" * 100000])
def test_lines_that_are_not_json_objects_are_refused(line):
    with pytest.raises(acceld.ProtocolError):
        proto.parse_line(line)


def test_a_session_cuts_lines_and_goes_on_past_a_bad_one():
    session = proto.Session()
    session.feed(b'{"class":"VERSION"}\nnot json\n{"class":"STA')
    assert session.take() == {"class": "VERSION"}
    with pytest.raises(acceld.ProtocolError):
        session.take()
    assert session.take() is None
    session.feed(b'TUS"}\n')
    assert session.take() == {"class": "STATUS"}


def test_a_line_longer_than_any_the_daemon_sends_is_refused():
    session = proto.Session()
    with pytest.raises(acceld.ProtocolError):
        session.feed(b"x" * (proto.MAX_LINE + 1))


def test_errors_map_to_their_classes_and_keep_unknown_codes():
    assert isinstance(acceld.errors.error_from({"code": "busy", "message": "m"}), acceld.Busy)
    e = acceld.errors.error_from({"code": "permission", "message": "m"})
    assert isinstance(e, acceld.PermissionDenied) and isinstance(e, PermissionError)
    e = acceld.errors.error_from({"code": "teapot", "message": "short and stout"})
    assert type(e) is acceld.DaemonError and e.code == "teapot" and e.message == "short and stout"


def test_requests_are_one_json_line():
    assert json.loads(proto.watch_request(10, False).line) == {"cmd": "watch", "rate_hz": 10}
    assert json.loads(proto.watch_request(0.5, True).line) == {"cmd": "watch", "rate_hz": 0.5, "raw": True}
    assert json.loads(proto.watch_request(5, False, alarms=True).line) == {
        "cmd": "watch", "rate_hz": 5, "alarms": True}
    assert json.loads(proto.watch_request(0, False, alarms=True, samples=False).line) == {
        "cmd": "watch", "alarms": True, "samples": False}
    assert json.loads(proto.steady_line(0.5)) == {"cmd": "read", "average_s": 0.5}
    assert json.loads(proto.calibrate_line("auto", 6, False, None, True)) == {
        "cmd": "calibrate", "method": "auto", "poses": 6, "dry_run": True}
    for bad in (float("nan"), float("inf"), True, "10"):
        with pytest.raises(ValueError):
            proto.watch_request(bad, False)
        with pytest.raises(ValueError):
            proto.steady_line(bad)
    for rate, raw, alarms in ((0, False, False), (5, False, True), (0, True, True)):
        with pytest.raises(ValueError):  # samples=False: alarms alone, no rate, no raw
            proto.watch_request(rate, raw, alarms, samples=False)


def test_a_stream_never_delivers_a_sample_twice():
    session = proto.Session()
    session.watch = proto.watch_request(0, False)
    assert session.stream({**SAMPLE, "seq": 5}).seq == 5
    assert session.stream({**SAMPLE, "seq": 5}) is None  # a read's answer, already streamed
    assert session.stream({**SAMPLE, "seq": 6}).seq == 6
    assert session.stream({"class": "WATCH", "enable": True}) is None
    with pytest.raises(acceld.Unavailable):
        session.stream({"class": "ERROR", "code": "unavailable", "message": "idle"})


ALARM = {"class": "ALARM", "limit": "pitch_max", "angle": "pitch", "threshold": 5.0, "state": "raised",
         "change": True, "seq": 7, "time": 1797215143.8, "mono": 2955.9, "value": 5.123}


def test_alarms_are_kept_in_the_streams_order_and_only_when_asked_for():
    session = proto.Session()
    session.watch = proto.watch_request(0, False)
    assert session.stream(ALARM) is None  # a watch without alarms passes them over
    session.watch = proto.watch_request(0, False, alarms=True)
    # A request waits: what the watch sends meanwhile is kept, in order, and is no answer.
    assert session.answer({**SAMPLE, "seq": 6}, None) is False
    assert session.answer(ALARM, None) is False
    assert session.answer({**SAMPLE, "seq": 7}, None) is False
    assert session.answer({"class": "STATUS"}, None) is True
    got = [session.queued() for _ in range(3)]
    assert [type(m) for m in got] == [acceld.Sample, acceld.Alarm, acceld.Sample]
    a = got[1]
    assert isinstance(a, acceld.Alarm) and a.raised and a.change and a.seq == 7 and a.value == 5.123
    assert session.queued() is None
    unknown = acceld.Alarm.from_object({"class": "ALARM", "limit": "roll_min", "angle": "roll", "threshold": -3,
                                        "state": "unknown", "change": False})
    assert unknown.seq is None and unknown.value is None and not unknown.raised
    with pytest.raises(acceld.ProtocolError):
        acceld.Alarm.from_object({k: v for k, v in ALARM.items() if k != "value"})
    with pytest.raises(acceld.ProtocolError):
        acceld.Alarm.from_object({**ALARM, "change": "yes"})


def test_level_and_steady_objects_are_checked():
    level = {"class": "LEVEL", "reference": True, "path": "/x/level.json", "report": "loaded", "method": "reversal",
             "created": "2026-12-19T10:00:00Z", "made_under": "auto",
             "offset": {"pitch": 2.0, "roll": -1.5, "pitch_se": 0.004, "roll_se": 0.004},
             "surface": {"pitch": 0.8, "roll": 0.3, "pitch_se": 0.003, "roll_se": 0.003}, "placements_apart": 1.7,
             "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "captures": []}
    r = acceld.Reference.from_object(level)
    assert r.reference and r.method == "reversal" and r.offset == acceld.Angles(2.0, -1.5, 0.004, 0.004)
    assert r.surface is not None and r.placements_apart == 1.7 and r.rotation[2] == (0.0, 0.0, 1.0)
    assert r.raw["captures"] == [] and not r.saved
    none = acceld.Reference.from_object({"class": "LEVEL", "reference": False, "path": "p", "report": "none"})
    assert none.method is None and none.offset is None and none.rotation is None
    for bad in ({**level, "reference": "yes"}, {**level, "rotation": [[1, 0, 0], [0, 1, 0]]},
                {**level, "offset": {"pitch": 1}}, {k: v for k, v in level.items() if k != "reference"}):
        with pytest.raises(acceld.ProtocolError):
            acceld.Reference.from_object(bad)
    steady = {"class": "STEADY", "average_s": 1.0, "duration_s": 0.975, "samples": 40, "effective_samples": 38.5,
              "mono": 1.0, "end_mono": 1.975, "pitch": 0.8, "roll": 0.3, "inclination": 0.85, "pitch_se": 0.005,
              "roll_se": 0.005, "inclination_se": 0.005, "g": [-0.014, 0.005, 1.0], "calibrated": True,
              "reference": False, "still": False, "message": "moved"}
    st = acceld.Steady.from_object(steady)
    assert st.samples == 40 and not st.still and st.message == "moved" and st.frame_pitch is None
    for bad in ({**steady, "samples": -1}, {**steady, "pitch_se": None}, {**steady, "still": 1}):
        with pytest.raises(acceld.ProtocolError):
            acceld.Steady.from_object(bad)
