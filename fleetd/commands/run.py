"""``fleetd run``: the fleet as a daemon, controlled through its socket (and the TUI)."""

from __future__ import annotations

import asyncio
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from fleetd.commands.serve import database_path
from fleetd.daemon import FleetDaemon

if TYPE_CHECKING:
    from collections.abc import Callable

    from fleetd.config import FleetConfig
    from fleetd.plugins.manager import PluginManager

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
        config, plugins, database_path(config), reload_config=_reloading(reload_config, overrides)
    )
    code = run_tui(daemon.socket, daemon=daemon)
    sys.stderr.write(f"fleetd: log in {log_file}\n")
    return code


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
