"""``FleetApp(socket, daemon=...)``: the daemon runs in the app's loop and stops on quit."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import pytest

from fleetd.config import load_config
from fleetd.daemon import FleetDaemon
from fleetd.plugins.manager import PluginManager
from tui.app import FleetApp
from tui.widgets.header_bar import HeaderBar

if TYPE_CHECKING:
    from pathlib import Path

pytestmark = pytest.mark.slow


def _daemon(directory: Path) -> FleetDaemon:
    config = load_config(None).with_overrides(
        {
            "robots.count": 2,
            "world.size_m": 8.0,
            "world.seed": 1,
            "sim.realtime": True,
            "run.socket": str(directory / "fleetd.sock"),
            "run.state_dir": str(directory),
            "run.max_sim_time_s": 1e7,
        },
        source="test",
    )
    plugins = PluginManager()
    plugins.load()
    return FleetDaemon(config, plugins, directory / "tasks.db", handle_signals=False)


async def test_the_app_runs_the_daemon_until_quit_and_exits_with_its_code(tmp_path):
    daemon = _daemon(tmp_path)
    app = FleetApp(daemon.socket, daemon=daemon)
    async with app.run_test(size=(120, 36)) as pilot:
        deadline = time.monotonic() + 30.0
        while not str(app.query_one(HeaderBar).render()).startswith("fleetd │ sim"):
            assert time.monotonic() < deadline, "the in-process daemon never came up"
            await pilot.pause(0.1)
        assert daemon.socket.exists()
        await pilot.press("q")
        deadline = time.monotonic() + 30.0
        while app.is_running:
            assert time.monotonic() < deadline, "quitting did not stop the daemon"
            await pilot.pause(0.1)
    assert app.return_code == 0
    assert app.daemon_exit_code == 0
    assert not daemon.socket.exists()  # the daemon shut down cleanly and removed its socket
