"""``fleetd run``: the fleet as a daemon, controlled through its socket (and the TUI)."""

from __future__ import annotations

import asyncio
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


def run_daemon(
    config: FleetConfig,
    plugins: PluginManager,
    reload_config: Callable[[], FleetConfig] | None = None,
) -> int:
    """Run headless until SIGTERM or SIGINT; 0 on a clean stop.

    ``reload_config`` reads the config again (for SIGHUP and ``config.reload``).
    """
    config = daemon_config(config)
    reload = None if reload_config is None else (lambda: daemon_config(reload_config()))
    daemon = FleetDaemon(config, plugins, database_path(config), reload_config=reload)
    return asyncio.run(daemon.run())
