# SPDX-License-Identifier: MIT
# The Python examples, run as a user runs them, against the real daemon.
from __future__ import annotations

import csv
import io
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "examples"
SRC = pathlib.Path(__file__).resolve().parents[1] / "src"


def run(args, daemon, **kw):
    env = {**os.environ, "ACCELD_SOCKET": daemon.socket, "PYTHONPATH": str(SRC)}
    return subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, timeout=60, **kw)


def test_tilt_py_prints_pitch_and_roll(daemon):
    p = run([str(EXAMPLES / "tilt.py"), "3"], daemon)
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 3
    assert all(re.fullmatch(r"pitch [ +-]+\d+\.\d\d  roll [ +-]+\d+\.\d\d  uncalibrated", line) for line in lines), lines


def test_tilt_py_says_when_there_is_no_daemon(tmp_path):
    env = {**os.environ, "ACCELD_SOCKET": str(tmp_path / "none.sock"), "PYTHONPATH": str(SRC)}
    p = subprocess.run([sys.executable, str(EXAMPLES / "tilt.py")], env=env, capture_output=True, text=True)
    assert p.returncode != 0 and "tilt.py:" in p.stderr


def test_the_logger_writes_csv_rows_and_survives_a_restart(start_daemon, tmp_path):
    d = start_daemon()
    out = tmp_path / "tilt.csv"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    logger = subprocess.Popen([sys.executable, str(EXAMPLES / "tilt_logger.py"), "--rate", "20", "--socket",
                               d.socket, "--output", str(out)], env=env, stderr=subprocess.PIPE, text=True)
    try:
        def rows() -> list[dict[str, str]]:
            return list(csv.DictReader(io.StringIO(out.read_text()))) if out.exists() else []

        deadline = time.monotonic() + 20
        while len(rows()) < 10 and time.monotonic() < deadline:
            time.sleep(0.1)
        d.stop()
        start_daemon(directory=d.directory)
        before = len(rows())
        while len(rows()) < before + 10 and time.monotonic() < deadline + 20:
            time.sleep(0.1)
        logger.send_signal(signal.SIGTERM)
        assert logger.wait(10) == 0, logger.stderr.read() if logger.stderr else ""
    finally:
        if logger.poll() is None:
            logger.kill()
    table = rows()
    assert len(table) >= before + 10, "the logger went on after the restart"
    assert list(table[0]) == ["utc", "seq", "pitch_deg", "roll_deg", "gx", "gy", "gz", "calibrated", "lost_before"]
    for row in table:
        assert abs(float(row["pitch_deg"])) < 90 and row["calibrated"] in ("0", "1")
        assert row["utc"].endswith("+00:00")
