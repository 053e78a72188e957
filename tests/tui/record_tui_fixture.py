"""Record ``tests/data/tui_fleet.json`` from a real daemon: one snapshot, its map, tasks, events.

The snapshot tests replay it through the app's message handlers, so they do not depend on
live timing. Re-record after a change to the API's objects::

    PYTHONPATH=. python tests/tui/record_tui_fixture.py
"""

from __future__ import annotations

import asyncio
import json
import sys
import tempfile
from pathlib import Path

from fleetd.api.client import FleetClient
from tests.support.daemon_process import running_daemon

FIXTURE = Path(__file__).resolve().parents[1] / "data" / "tui_fleet.json"
RECORD_AT_SIM_S = 12.0
"""Mid-exploration: frontier goals and planned paths are on the map."""


async def _record(socket: Path) -> dict:
    client = await FleetClient.connect(socket)
    try:
        await client.call("subscribe")
        task = await client.call("task.submit", x=1.0, y=-1.0, key="fixture")
        events = []
        async for notification in client.notifications():
            if notification.method == "event":
                events.append(notification.params)
                continue
            snapshot = notification.params
            if snapshot["status"]["sim_time_s"] >= RECORD_AT_SIM_S and snapshot["frontier_goals"]:
                break
        grid = await client.call("map.get")
        snapshot["status"]["map_version"] = grid["version"]  # the picture and its map agree
        tasks = await client.call("task.list")
        return {
            "recorded_with": {"robots": 2, "size_m": 8.0, "seed": 1, "task": task["id"]},
            "snapshot": snapshot,
            "map": grid,
            "tasks": tasks,
            "events": events[-6:],
        }
    finally:
        await client.close()


def main() -> int:
    with tempfile.TemporaryDirectory() as directory, running_daemon(Path(directory)) as daemon:
        fixture = asyncio.run(_record(daemon.socket))
    FIXTURE.write_text(json.dumps(fixture, indent=1) + "\n")
    print(f"wrote {FIXTURE}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
