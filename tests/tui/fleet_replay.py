"""The recorded fleet (tests/data/tui_fleet.json) and replaying it into an app as the link would."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleetd.api.client import Notification
from tui.connection import message_for
from tui.map_data import decode_map
from tui.messages import LinkUp, MapArrived, TasksListed

if TYPE_CHECKING:
    from textual.app import App

FIXTURE = Path(__file__).resolve().parents[1] / "data" / "tui_fleet.json"
"""One snapshot, its map, the task list and a few events, recorded by record_tui_fixture.py."""


def load_fleet_fixture() -> dict[str, Any]:
    """The recorded daemon messages."""
    return json.loads(FIXTURE.read_text())


def replay(app: App, recorded: dict[str, Any]) -> None:
    """Post the recorded messages as the daemon link would have (same messages, same order)."""
    app.post_message(LinkUp("/run/fleetd/fleetd.sock"))
    app.post_message(message_for(Notification("snapshot", recorded["snapshot"])))
    app.post_message(MapArrived(decode_map(recorded["map"])))
    app.post_message(TasksListed(recorded["tasks"]))
    for event in recorded["events"]:
        app.post_message(message_for(Notification("event", event)))
