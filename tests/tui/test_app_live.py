"""The TUI against a real ``fleetd run --headless`` (2 robots, 8 m office, paced to the clock).

Checks go through a second :class:`FleetClient`, never through the app's own view of things.
"""

from __future__ import annotations

import math
import re
import signal
import time
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

from fleetd.api.client import FleetClient
from tests.support.daemon_process import running_daemon
from tui.app import FleetApp
from tui.map_data import decode_map
from tui.map_render import FREE, classify_cells, downsample_classes, view_pixels
from tui.widgets.events_log import EventsLog
from tui.widgets.header_bar import HeaderBar
from tui.widgets.map_view import MapView

if TYPE_CHECKING:
    from collections.abc import Awaitable, Callable, Iterator

    from textual.pilot import Pilot

    from tests.support.daemon_process import DaemonProcess
    from tui.map_data import MapGrid
    from tui.viewport import Viewport

pytestmark = pytest.mark.slow

SIZE = (120, 36)
REALTIME = ("sim.realtime=true",)
"""Paced to the wall clock, as the TUI runs it: teleop's 0.5 s dead-man is 0.5 s of wall time."""
_SIM_TIME = re.compile(r"sim (?:(\d+):)?(\d+):(\d+\.\d)")


@pytest.fixture(scope="module")
def live_daemon(tmp_path_factory) -> Iterator[DaemonProcess]:
    with running_daemon(tmp_path_factory.mktemp("fleet"), settings=REALTIME) as daemon:
        yield daemon


def _header(app: FleetApp) -> str:
    return str(app.query_one(HeaderBar).render())


def _header_sim_s(app: FleetApp) -> float | None:
    match = _SIM_TIME.search(_header(app))
    if match is None or "DISCONNECTED" in _header(app):
        return None
    hours, minutes, seconds = match.groups()
    return int(hours or 0) * 3600 + int(minutes) * 60 + float(seconds)


async def _until(
    pilot: Pilot, condition: Callable[[], Any], what: str, timeout_s: float = 20.0
) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        await pilot.pause(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


async def _until_async(
    pilot: Pilot, condition: Callable[[], Awaitable[Any]], what: str, timeout_s: float = 20.0
) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = await condition()
        if value:
            return value
        await pilot.pause(0.1)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


async def test_the_header_shows_sim_time_advancing_and_the_robots(live_daemon):
    app = FleetApp(live_daemon.socket)
    async with app.run_test(size=SIZE) as pilot:
        first = await _until(pilot, lambda: _header_sim_s(app), "a live header")
        assert "robots 2/2 online" in _header(app)
        await _until(pilot, lambda: (_header_sim_s(app) or 0) >= first + 0.5, "sim time to move")
        assert app.query_one(MapView).grid is not None
        await pilot.press("r")  # a fresh connection on request
        await _until(pilot, lambda: _connections(app) == 2, "a second connection")
        await _until(pilot, lambda: _header_sim_s(app), "a live header again")


def _connections(app: FleetApp) -> int:
    lines = app.query_one(EventsLog).lines
    return sum("connected to the daemon" in line.text for line in lines)


def _free_cell(grid: MapGrid, viewport: Viewport, robots: list[dict]) -> tuple[int, int]:
    """A terminal cell drawn all free, with free neighbours, away from the robots."""
    scaled = downsample_classes(classify_cells(grid.cells), viewport.cells_per_pixel)
    pixels = view_pixels(scaled, viewport)
    free = (pixels[0::2] == FREE) & (pixels[1::2] == FREE)
    rows_total, columns_total = free.shape
    inner = free[1:-1, 1:-1].copy()
    for d_row in (-1, 0, 1):
        for d_col in (-1, 0, 1):
            rows_range = slice(1 + d_row, rows_total - 1 + d_row)
            inner &= free[rows_range, 1 + d_col : columns_total - 1 + d_col]
    rows, columns = np.nonzero(inner)
    x_m, y_m = viewport.cell_centre_m(columns + 1, rows + 1)
    clearance = np.full(len(rows), np.inf)
    for robot in robots:
        clearance = np.minimum(
            clearance, np.hypot(x_m - robot["pose"]["x"], y_m - robot["pose"]["y"])
        )
    assert len(rows), "no free cell on the map yet"
    best = int(np.argmax(clearance))
    return int(columns[best]) + 1, int(rows[best]) + 1


async def test_a_click_on_a_free_cell_adds_a_task_there(live_daemon):
    app = FleetApp(live_daemon.socket)
    checker = await FleetClient.connect(live_daemon.socket)
    try:
        async with app.run_test(size=SIZE) as pilot:
            map_view = app.query_one(MapView)
            await _until(pilot, lambda: map_view.grid is not None and map_view.viewport, "a map")
            await _until(pilot, lambda: (_header_sim_s(app) or 0) > 2.0, "some exploring")
            robots = await checker.call("robots.list")
            before = {task["id"] for task in await checker.call("task.list")}
            viewport = map_view.viewport
            grid = map_view.grid
            column, row = _free_cell(grid, viewport, robots)
            # offset is from the widget's corner: the content starts inside its border
            await pilot.click(MapView, offset=(column + 1, row + 1))

            async def new_tasks():
                return [t for t in await checker.call("task.list") if t["id"] not in before]

            [task] = await _until_async(pilot, new_tasks, "the clicked task")
        # the task's point is drawn at the clicked cell, and lies in a map cell drawn free
        task_column, task_row = viewport.world_to_cell(task["x"], task["y"])
        assert (int(task_column), int(task_row)) == (column, row)
        cell_row = math.floor((task["y"] - grid.origin_y) / grid.resolution)
        cell_col = math.floor((task["x"] - grid.origin_x) / grid.resolution)
        assert 0 <= grid.cells[cell_row, cell_col] < 25
    finally:
        await checker.close()


def _clear_ahead(grid: MapGrid, pose: dict[str, float], distance_m: float = 0.6) -> bool:
    """Whether the map is free along the robot's heading for ``distance_m``."""
    steps = np.arange(0.15, distance_m, grid.resolution / 2)
    x_m = pose["x"] + steps * math.cos(pose["theta"])
    y_m = pose["y"] + steps * math.sin(pose["theta"])
    cols = np.floor((x_m - grid.origin_x) / grid.resolution).astype(int)
    rows = np.floor((y_m - grid.origin_y) / grid.resolution).astype(int)
    inside = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
    if not inside.all():
        return False
    cells = grid.cells[rows, cols]
    return bool(((cells >= 0) & (cells < 25)).all())


async def test_teleop_drives_the_selected_robot_forward_and_gives_it_back(live_daemon):
    app = FleetApp(live_daemon.socket)
    checker = await FleetClient.connect(live_daemon.socket)

    async def robot(name: str) -> dict:
        return next(r for r in await checker.call("robots.list") if r["name"] == name)

    try:
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: _header_sim_s(app), "a live header")
            # a task left by another test could go to the chosen robot, which then refuses
            # teleop (it is serving a task): clear the queue first
            for task in await checker.call("task.list"):
                if task["status"] in ("pending", "active"):
                    await checker.call("task.cancel", id=task["id"])
            free = [r for r in await checker.call("robots.list") if r["task"] is None]
            index = int(free[-1]["name"].removeprefix("bot"))
            name = free[-1]["name"]
            await pilot.press(str(index))
            assert app.selected_bot == name
            await pilot.press("t")
            await _until_async(pilot, lambda: _is_manual(robot, name), "manual control")
            for _ in range(12):  # face open space first: the collision monitor guards walls
                grid = decode_map(await checker.call("map.get"))
                if _clear_ahead(grid, (await robot(name))["pose"]):
                    break
                await pilot.press("left", "left")
                await pilot.pause(0.6)
            await pilot.press("space")
            await pilot.pause(0.6)  # let the turn settle before measuring
            start = (await robot(name))["pose"]
            for _ in range(10):
                await pilot.press("up")
                await pilot.pause(0.1)
            await pilot.pause(0.7)  # the dead-man stops it
            end = await robot(name)
            assert end["manual"]
            along = (end["pose"]["x"] - start["x"]) * math.cos(start["theta"]) + (
                end["pose"]["y"] - start["y"]
            ) * math.sin(start["theta"])
            across = -(end["pose"]["x"] - start["x"]) * math.sin(start["theta"]) + (
                end["pose"]["y"] - start["y"]
            ) * math.cos(start["theta"])
            assert along > 0.1, (start, end["pose"])
            assert abs(across) < along
            await pilot.press("t")
            await _until_async(pilot, lambda: _is_manual(robot, name, False), "autonomy again")
            assert not app.teleop.active
    finally:
        await checker.close()


async def _is_manual(robot, name: str, manual: bool = True) -> bool:
    return (await robot(name))["manual"] is manual


async def test_a_hung_or_dead_daemon_is_never_shown_as_live(tmp_path):
    with running_daemon(tmp_path, settings=REALTIME) as daemon:
        app = FleetApp(daemon.socket)
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: _header_sim_s(app), "a live header")
            daemon.process.send_signal(signal.SIGSTOP)  # hung: the socket stays open
            try:
                await _until(pilot, lambda: "NO UPDATES" in _header(app), "NO UPDATES", 8.0)
                assert app.query_one(MapView).stale
            finally:
                daemon.process.send_signal(signal.SIGCONT)
            await _until(pilot, lambda: "NO UPDATES" not in _header(app), "live again", 10.0)
            assert not app.query_one(MapView).stale
            daemon.process.kill()
            daemon.process.wait()
            await _until(pilot, lambda: "DISCONNECTED" in _header(app), "DISCONNECTED", 5.0)
            assert app.query_one(HeaderBar).has_class("-disconnected")
            assert app.query_one(MapView).stale
            assert "retry in" in _header(app) or "retrying now" in _header(app)
            with running_daemon(tmp_path, settings=REALTIME):
                await _until(pilot, lambda: _header_sim_s(app), "the new daemon's header")
                assert not app.query_one(MapView).stale


async def test_p_pauses_and_resumes_exploration_and_s_saves_the_map(
    live_daemon, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # s saves into the working directory
    app = FleetApp(live_daemon.socket)
    checker = await FleetClient.connect(live_daemon.socket)

    async def exploration() -> str:
        return (await checker.call("status"))["exploration"]

    try:
        async with app.run_test(size=SIZE) as pilot:
            await _until(pilot, lambda: _header_sim_s(app), "a live header")
            await _until(pilot, lambda: app.query_one(MapView).grid is not None, "a map")
            assert await exploration() == "running"  # an 8 m office takes ~45 s of sim time
            await pilot.press("p")
            await _until_async(pilot, lambda: _is(exploration, "paused"), "a pause")
            await _until(pilot, lambda: "exploration paused" in _header(app), "the header")
            await pilot.press("p")
            await _until_async(pilot, lambda: _is(exploration, "running"), "a resume")
            await pilot.press("s")
            saved = await _until(pilot, lambda: list(tmp_path.glob("fleetd-map-*/*.yaml")), "a map")
            assert list(saved[0].parent.glob("*.pgm"))  # map_server's pair: yaml + image
    finally:
        await checker.close()


async def _is(read, value: str) -> bool:
    return await read() == value
