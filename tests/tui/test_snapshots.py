"""Screenshots of the main screen, the help screen and the disconnected state.

The app is fed the recorded fleet (tests/data/tui_fleet.json) through the same messages the
daemon link posts, with the connection disabled, so the pictures do not depend on timing.
Regenerate with ``pytest tests/tui/test_snapshots.py --snapshot-update`` and look at them.
"""

from __future__ import annotations

from pathlib import Path

from tests.tui.fleet_replay import load_fleet_fixture, replay
from tui.app import FleetApp
from tui.messages import LinkDown

TERMINAL = (120, 36)


def _app() -> FleetApp:
    return FleetApp(Path("/run/fleetd/fleetd.sock"), connect=False)


async def _replayed(pilot) -> None:
    replay(pilot.app, load_fleet_fixture())
    await pilot.pause()


def test_main_screen(snap_compare):
    assert snap_compare(_app(), terminal_size=TERMINAL, run_before=_replayed)


def test_main_screen_zoomed_in_on_a_selected_robot(snap_compare):
    async def zoomed(pilot) -> None:
        await _replayed(pilot)
        await pilot.press("1", "f", "plus", "plus", "plus")

    assert snap_compare(_app(), terminal_size=TERMINAL, run_before=zoomed)


def test_help_screen(snap_compare):
    assert snap_compare(_app(), terminal_size=TERMINAL, run_before=_replayed, press=["?"])


def test_disconnected_screen(snap_compare):
    async def lost(pilot) -> None:
        await _replayed(pilot)
        pilot.app.post_message(LinkDown("no fleetd daemon at /run/fleetd/fleetd.sock", 2.0))
        await pilot.pause()

    assert snap_compare(_app(), terminal_size=TERMINAL, run_before=lost)
