"""A real ``fleetd run --headless`` process for tests: started on a small world, always reaped."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from collections.abc import Iterator, Sequence

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


@dataclass(frozen=True, slots=True)
class DaemonProcess:
    """The running daemon, its socket, its queue file and its config file (if any)."""

    process: subprocess.Popen[bytes]
    socket: Path
    database: Path
    config: Path | None


@contextlib.contextmanager
def running_daemon(
    directory: Path,
    *,
    robots: int = 2,
    size_m: float = 8.0,
    settings: Sequence[str] = (),
    config_text: str | None = None,
    timeout_s: float = 90.0,
) -> Iterator[DaemonProcess]:
    """Start a daemon on a ``size_m`` office (seed 1) and wait for its socket.

    ``settings`` are extra ``--set KEY=VALUE`` overrides; ``config_text`` is written to
    ``directory/fleetd.toml`` and passed with ``--config``. The process is killed and reaped
    on exit if the test did not stop it.
    """
    sock = directory / "run" / "fleetd.sock"
    database = directory / "tasks.db"
    command = [
        sys.executable, "-m", "fleetd", "run", "--headless", "--robots", str(robots),
        "--set", f"world.size_m={size_m}", "--set", "world.seed=1",
        "--socket", str(sock), "--database", str(database),
    ]  # fmt: skip
    config = None
    if config_text is not None:
        config = directory / "fleetd.toml"
        config.write_text(config_text)
        command += ["--config", str(config)]
    for setting in settings:
        command += ["--set", setting]
    process = subprocess.Popen(
        command, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    try:
        deadline = time.monotonic() + timeout_s
        while not sock.exists():
            if process.poll() is not None:
                raise AssertionError(process.communicate()[1].decode())
            if time.monotonic() > deadline:
                raise AssertionError("the daemon did not open its socket")
            time.sleep(0.1)
        yield DaemonProcess(process, sock, database, config)
    finally:
        if process.poll() is None:
            process.kill()
        process.communicate()  # reaps it and closes its pipes
