"""The app fed recorded daemon messages (no socket): header, tables, map cache, keys, staleness."""

from __future__ import annotations

import copy
from pathlib import Path

from tests.tui.fleet_replay import replay
from tui.app import FleetApp
from tui.messages import LinkDown, SnapshotArrived
from tui.screens.help_screen import KEY_HELP, HelpScreen
from tui.widgets.header_bar import HeaderBar
from tui.widgets.map_view import MapView
from tui.widgets.robots_table import RobotsTable
from tui.widgets.tasks_table import TasksTable

SIZE = (120, 36)


def _offline_app() -> FleetApp:
    return FleetApp(Path("/nonexistent/fleetd.sock"), connect=False)


def _header(app: FleetApp) -> str:
    return str(app.query_one(HeaderBar).render())


async def test_the_recorded_fleet_fills_header_tables_and_map(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        assert "DISCONNECTED" in _header(app)  # nothing is presented as live before a connection
        replay(app, fleet_fixture)
        await pilot.pause()
        status = fleet_fixture["snapshot"]["status"]
        header = _header(app)
        assert "sim 0:15.0" in header and "robots 2/2 online" in header
        assert f"coverage {100 * status['coverage']:.1f} %" in header
        assert "exploring" in header and "queue 0 pending, 1 active" in header
        robots = app.query_one(RobotsTable)
        assert robots.row_count == 2
        assert robots.get_row("bot0")[1] == "bot0"
        tasks = app.query_one(TasksTable)
        assert tasks.row_count == len(fleet_fixture["tasks"])
        # ages count on the daemon's clock: deterministic for a recording
        assert tasks.get_row("1")[4] == "14 s"
        map_view = app.query_one(MapView)
        assert map_view.grid is not None and map_view.grid.version == status["map_version"]
        assert map_view.render_count >= 1


async def test_an_identical_snapshot_redraws_nothing_and_a_move_one_row(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        replay(app, fleet_fixture)
        await pilot.pause()
        map_view = app.query_one(MapView)
        robots = app.query_one(RobotsTable)
        renders, rows_built = map_view.render_count, robots.rebuilt_rows
        app.post_message(SnapshotArrived(copy.deepcopy(fleet_fixture["snapshot"])))
        await pilot.pause()
        assert map_view.render_count == renders
        assert robots.rebuilt_rows == rows_built
        moved = copy.deepcopy(fleet_fixture["snapshot"])
        moved["robots"][0]["pose"]["x"] += 1.0
        app.post_message(SnapshotArrived(moved))
        await pilot.pause()
        assert map_view.render_count == renders + 1
        assert robots.rebuilt_rows == rows_built + 1  # only bot0's row, in place
        assert (
            app.query_one(RobotsTable)
            .get_row("bot0")[3]
            .startswith(f"{moved['robots'][0]['pose']['x']:.1f},")
        )


async def test_zoom_pan_and_fit_change_the_view(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        replay(app, fleet_fixture)
        await pilot.pause()
        map_view = app.query_one(MapView)
        fitted = map_view.viewport
        await pilot.press("plus")
        assert map_view.viewport.pixel_m < fitted.pixel_m
        assert not map_view.auto_fit
        centre = map_view.viewport.centre_m
        await pilot.press("right")  # the map has focus: arrows pan
        assert map_view.viewport.centre_m[0] > centre[0]
        assert map_view.viewport.centre_m[1] == centre[1]
        await pilot.press("up")
        assert map_view.viewport.centre_m[1] > centre[1]
        await pilot.press("c")
        assert map_view.viewport == fitted


async def test_follow_keeps_the_selected_robot_in_the_middle(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        replay(app, fleet_fixture)
        await pilot.pause()
        await pilot.press("1", "f")
        map_view = app.query_one(MapView)
        assert map_view.following == "bot1" == map_view.selected
        moved = copy.deepcopy(fleet_fixture["snapshot"])
        pose = moved["robots"][1]["pose"]
        pose["x"] += 0.8
        app.post_message(SnapshotArrived(moved))
        await pilot.pause()
        column, row = map_view.viewport.world_to_cell(pose["x"], pose["y"])
        assert abs(int(column) - map_view.viewport.columns // 2) <= 1
        assert abs(int(row) - map_view.viewport.rows // 2) <= 1


async def test_losing_the_daemon_marks_everything_stale(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        replay(app, fleet_fixture)
        await pilot.pause()
        assert "DISCONNECTED" not in _header(app)
        app.post_message(LinkDown("the daemon hung up", 0.4))
        await pilot.pause()
        header = app.query_one(HeaderBar)
        assert header.has_class("-disconnected")
        assert "DISCONNECTED" in _header(app) and "retry in 0.4 s" in _header(app)
        assert "last seen at sim 0:15.0" in _header(app)
        assert app.query_one(MapView).stale
        assert app.query_one(RobotsTable).has_class("-stale")
        assert "STALE" in str(app.query_one(TasksTable).border_title)
        # a snapshot still queued from before the loss does not bring the header back to life
        app.post_message(SnapshotArrived(fleet_fixture["snapshot"]))
        await pilot.pause()
        assert "DISCONNECTED" in _header(app)


async def test_teleop_needs_a_connection_and_arrows_do_not_drive_outside_it(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        replay(app, fleet_fixture)
        await pilot.pause()
        app.connected = False
        await pilot.press("0", "t")
        assert not app.teleop.active
        assert app.teleop_sender.sent == 0


async def test_help_opens_and_closes_and_lists_every_bound_key():
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("question_mark")
        assert isinstance(app.screen, HelpScreen)
        await pilot.press("escape")
        assert not isinstance(app.screen, HelpScreen)
    documented = {part for _, rows in KEY_HELP for keys, _ in rows for part in keys.split(" / ")}
    for binding in FleetApp.BINDINGS:
        shown = binding.key_display or binding.key
        first = {"question_mark": "?", "plus,equals_sign": "+", "minus": "-", "escape": "esc"}
        key = first.get(binding.key, shown)
        if key.isdigit():
            key = "0-9"
        if binding.action.startswith("drive("):
            continue  # the arrows and space have their own rows
        assert key in documented, binding


async def test_the_robots_table_cursor_selects_the_robot_by_keys_and_click(fleet_fixture):
    app = _offline_app()
    async with app.run_test(size=SIZE) as pilot:
        replay(app, fleet_fixture)
        await pilot.pause()
        robots = app.query_one(RobotsTable)
        robots.focus()
        await pilot.press("down")
        assert app.selected_bot == "bot1" == app.query_one(MapView).selected
        await pilot.press("up")
        assert app.selected_bot == "bot0"
        await pilot.click(RobotsTable, offset=(4, 3))  # border, header, bot0, then bot1
        assert app.selected_bot == "bot1" == app.query_one(MapView).selected
