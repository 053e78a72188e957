"""``fleetd run`` with its terminal UI in a real pseudo-terminal: closing the terminal ends it."""

from __future__ import annotations

import fcntl
import os
import select
import struct
import subprocess
import sys
import termios
import threading
import time

import pytest

from tests.support.daemon_process import ENV, ROOT

pytestmark = pytest.mark.slow

# the child becomes the leader of a new session whose controlling terminal is the pty, as a
# shell in a terminal window is, then runs fleetd in its place (same process)
_TAKE_TERMINAL = (
    "import fcntl, os, sys, termios; fcntl.ioctl(0, termios.TIOCSCTTY, 0); "
    "os.execv(sys.executable, [sys.executable, '-m', 'fleetd', *sys.argv[1:]])"
)


def _drain(master: int, stop: threading.Event) -> None:
    """Read what the UI draws, so that it never blocks on a full terminal."""
    while not stop.is_set():
        ready, _, _ = select.select([master], [], [], 0.1)
        if ready:
            try:
                os.read(master, 65536)
            except OSError:
                return


def test_closing_the_terminal_stops_the_daemon_and_the_process_exits(tmp_path):
    state = tmp_path / "state"
    master, slave = os.openpty()
    fcntl.ioctl(master, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    command = [
        sys.executable, "-c", _TAKE_TERMINAL, "run", "--robots", "2",
        "--set", "world.size_m=8.0", "--set", "world.seed=1",
        "--set", f"run.state_dir={state}", "--socket", str(state / "fleetd.sock"),
    ]  # fmt: skip
    env = {**ENV, "TERM": "xterm-256color"}
    process = subprocess.Popen(
        command, cwd=ROOT, env=env, stdin=slave, stdout=slave, stderr=slave, start_new_session=True
    )
    os.close(slave)
    stop = threading.Event()
    reader = threading.Thread(target=_drain, args=(master, stop), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 90.0
        while not (state / "fleetd.sock").exists():
            assert process.poll() is None, "fleetd run ended before its daemon started"
            assert time.monotonic() < deadline, "the daemon did not open its socket"
            time.sleep(0.1)
        time.sleep(2.0)  # the UI is up and drawing
        stop.set()
        reader.join()
        os.close(master)  # the terminal window is closed: SIGHUP to its session
        master = -1
        code = process.wait(timeout=60.0)
    finally:
        stop.set()
        if master >= 0:
            os.close(master)
        if process.poll() is None:
            process.kill()
            process.wait()
    assert code == 0
    assert not (state / "fleetd.sock").exists(), "the daemon did not stop cleanly"
    log = (state / "fleetd.log").read_text()
    assert "terminal hung up" in log
    assert "fleetd stopped at sim time" in log
