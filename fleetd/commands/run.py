"""``fleetd run``: the fleet as a daemon, controlled through its socket (and the TUI)."""

from __future__ import annotations

import asyncio
import logging
import os
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from fleetd.commands.serve import database_path
from fleetd.daemon import FleetDaemon

if TYPE_CHECKING:
    from collections.abc import Callable

    from fleetd.config import FleetConfig
    from fleetd.plugins.manager import PluginManager

logger = logging.getLogger(__name__)

_RUN_OVERRIDES = {"run.max_sim_time_s": 1e7}
"""A serving daemon runs until stopped: the mission's time limit does not end it."""


def daemon_config(config: FleetConfig) -> FleetConfig:
    """``config`` as a daemon runs it."""
    return config.with_overrides(_RUN_OVERRIDES, source="fleetd run")


def _reloading(
    reload_config: Callable[[], FleetConfig] | None, overrides: dict[str, object]
) -> Callable[[], FleetConfig] | None:
    """``reload_config`` with the run's own overrides applied to what it reads."""
    if reload_config is None:
        return None
    return lambda: daemon_config(reload_config()).with_overrides(overrides, source="fleetd run")


def run_daemon(
    config: FleetConfig,
    plugins: PluginManager,
    reload_config: Callable[[], FleetConfig] | None = None,
) -> int:
    """Run headless until SIGTERM or SIGINT; 0 on a clean stop.

    ``reload_config`` reads the config again (for SIGHUP and ``config.reload``).
    """
    config = daemon_config(config)
    reload = _reloading(reload_config, {})
    daemon = FleetDaemon(config, plugins, database_path(config), reload_config=reload)
    return asyncio.run(daemon.run())


def run_with_tui(
    config: FleetConfig,
    plugins: PluginManager,
    reload_config: Callable[[], FleetConfig] | None = None,
    *,
    fast: bool = False,
) -> int:
    """The daemon and the terminal UI in one process, until the user quits; the exit code.

    The simulation is paced to the wall clock unless ``fast``; log lines go to
    ``fleetd.log`` in ``run.state_dir`` (the UI owns the terminal, and shows them as events).
    """
    from tui.app import run_tui

    overrides: dict[str, object] = {} if fast else {"sim.realtime": True}
    config = daemon_config(config).with_overrides(overrides, source="fleetd run")
    log_file = log_to_file(Path(config.run.state_dir).expanduser() / "fleetd.log")
    daemon = FleetDaemon(
        config,
        plugins,
        database_path(config),
        reload_config=_reloading(reload_config, overrides),
        on_hangup=lambda: _hung_up(daemon),
    )
    code = run_tui(daemon.socket, daemon=daemon)
    sys.stderr.write(f"fleetd: log in {log_file}\n")
    return code


HANGUP_GRACE_S = 3.0
"""Wall seconds the UI has to end after the daemon stopped on a hang-up, before a hard exit."""


def _hung_up(daemon: FleetDaemon) -> None:
    """SIGHUP with the UI in the process: its terminal is gone. Stop the daemon (the UI ends
    with it) instead of leaving the fleet running with nobody to see it.

    The terminal's file descriptors are pointed at /dev/null, so the UI's last writes do not
    fail. The UI may still hang on the terminal it lost (Textual 8's shutdown then blocks
    queueing writes for an output thread that is gone), so once the daemon has stopped
    cleanly the process exits after :data:`HANGUP_GRACE_S` at the latest: with no terminal,
    there is nothing left to restore.
    """
    logger.info("terminal hung up (SIGHUP): stopping")
    null = os.open(os.devnull, os.O_RDWR)
    for descriptor in (0, 1, 2):
        os.dup2(null, descriptor)
    os.close(null)
    daemon.stop()
    threading.Thread(
        target=_exit_after_stop, args=(daemon,), name="fleetd-hangup", daemon=True
    ).start()


def _exit_after_stop(daemon: FleetDaemon) -> None:
    daemon.finished.wait()
    time.sleep(HANGUP_GRACE_S)
    logger.info("the terminal UI did not end after the hang-up: exiting")
    logging.shutdown()
    os._exit(0)


def log_to_file(path: Path) -> Path:
    """Send the process's log lines to ``path`` instead of the terminal (a UI owns it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    root = logging.getLogger()
    for handler in list(root.handlers):
        if isinstance(handler, logging.StreamHandler) and not isinstance(
            handler, logging.FileHandler
        ):
            root.removeHandler(handler)
    file_handler = logging.FileHandler(path, encoding="utf-8")
    file_handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root.addHandler(file_handler)
    return path
