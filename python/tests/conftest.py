# SPDX-License-Identifier: MIT
# The real acceld on the simulated sensor, on a socket and state directory of the test's own: the
# daemon the package's tests talk to. $ACCELD_BINARY names the daemon (CTest sets it to the build's).
from __future__ import annotations

import os
import pathlib
import signal
import socket
import subprocess
import sys
import time
from typing import Callable, Iterator

import pytest

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "src"))  # the package under test, not an installed one

FAST_CALIBRATION = "[calibration]\ncapture_s = 0.6\nstill_window_s = 0.3\n[simulation]\nmove_s = 0.3\n"


def acceld_binary() -> str:
    binary = os.environ.get("ACCELD_BINARY") or str(HERE.parents[1] / "build" / "daemon" / "acceld")
    if not os.access(binary, os.X_OK):
        pytest.fail(f"no acceld at {binary}: build it, or set ACCELD_BINARY")
    return binary


class Daemon:
    """acceld --simulate in `directory`; start() waits (bounded) until it greets on its socket."""

    def __init__(self, directory: pathlib.Path, config: str = "") -> None:
        self.directory = directory
        self.socket = str(directory / "acceld.sock")
        self.config = config
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> Daemon:
        state = self.directory / "state"
        state.mkdir(exist_ok=True)
        args = [acceld_binary(), "--simulate", "--socket", self.socket, "--state-dir", str(state),
                "--log-level", "warning"]
        if self.config:
            config = self.directory / "acceld.toml"
            config.write_text(self.config)
            args += ["--config", str(config)]
        log = open(self.directory / "acceld.log", "ab")
        env = {k: v for k, v in os.environ.items() if k not in ("NOTIFY_SOCKET", "LISTEN_FDS", "LISTEN_PID")}
        self.process = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log, stderr=log, env=env)
        log.close()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                pytest.fail(f"acceld exited ({self.process.returncode}): {self.log()}")
            try:
                with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                    s.settimeout(2)
                    s.connect(self.socket)
                    if b'"VERSION"' in s.recv(4096):
                        return self
            except OSError:
                pass
            time.sleep(0.02)
        pytest.fail(f"acceld did not answer on {self.socket}: {self.log()}")

    def stop(self) -> None:
        if self.process is None:
            return
        self.process.send_signal(signal.SIGTERM)
        try:
            self.process.wait(5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(5)
        self.process = None

    def log(self) -> str:
        path = self.directory / "acceld.log"
        return path.read_text(errors="replace") if path.exists() else ""


@pytest.fixture
def start_daemon(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Callable[..., Daemon]]:
    """start_daemon(config="") -> a running Daemon; start_daemon(config, directory=d.directory) starts
    another on the same socket (a restart). All are stopped at the end of the test."""
    daemons: list[Daemon] = []

    def start(config: str = "", directory: pathlib.Path | None = None) -> Daemon:
        # A short path: a Unix socket's must fit 108 bytes.
        d = Daemon(directory or pathlib.Path(tmp_path_factory.mktemp("acceld")), config)
        daemons.append(d)
        return d.start()

    yield start
    for d in daemons:
        d.stop()


@pytest.fixture
def daemon(start_daemon: Callable[..., Daemon]) -> Daemon:
    return start_daemon()
