"""``fleetd run --headless``: the fleet as a daemon, controlled through its socket."""

from __future__ import annotations

import asyncio
from typing import TYPE_CHECKING

from fleetd.commands.serve import database_path
from fleetd.daemon import FleetDaemon

if TYPE_CHECKING:
    from fleetd.config import FleetConfig
    from fleetd.plugins.manager import PluginManager


def run_daemon(config: FleetConfig, plugins: PluginManager) -> int:
    """Run until SIGTERM or SIGINT; 0 on a clean stop."""
    # a serving daemon runs until stopped: the mission's time limit does not end it
    config = config.with_overrides({"run.max_sim_time_s": 1e7}, source="fleetd run")
    return asyncio.run(FleetDaemon(config, plugins, database_path(config)).run())
