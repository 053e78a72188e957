"""What the map view draws over the occupancy: robots' paths and goals, frontier and task goals.

Paths and goals are painted into the view's pixels (numpy); robots are text markers (a
heading arrow and the robot's index) placed on terminal cells.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from tui.map_render import (
    FRONTIER_GOAL,
    HEADING_GLYPHS,
    PATH,
    ROBOT_GOAL,
    TASK_GOAL,
    heading_octants,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

    from tui.viewport import Viewport


@dataclass(frozen=True, slots=True)
class RobotMarker:
    """A robot's label on the view: ``text`` starts at terminal cell ``(column, row)``."""

    column: int
    row: int
    text: str
    index: int
    name: str
    manual: bool
    online: bool


@dataclass(frozen=True, slots=True)
class Overlays:
    """What the last snapshot adds to the map, in the shared frame (m)."""

    robots: tuple[dict[str, Any], ...] = ()
    frontier_goals: tuple[tuple[float, float], ...] = ()
    task_goals: tuple[tuple[float, float], ...] = ()


def overlays_from_snapshot(snapshot: dict[str, Any]) -> Overlays:
    """The overlays a ``snapshot`` notification describes (tasks: pending and active ones)."""
    tasks = snapshot.get("tasks") or ()
    return Overlays(
        robots=tuple(snapshot.get("robots") or ()),
        frontier_goals=tuple(tuple(goal[:2]) for goal in snapshot.get("frontier_goals") or ()),
        task_goals=tuple((task["x"], task["y"]) for task in tasks),
    )


def densify_polyline(points_m: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points along a polyline no farther apart than ``spacing_m``.

    Parameters
    ----------
    points_m : (N, 2) float
        Vertices, m.
    spacing_m : float
        Largest gap between returned points, m (> 0).

    Returns
    -------
    (M, 2) float
        The vertices and points interpolated between them, in order.
    """
    points_m = np.asarray(points_m, dtype=float).reshape(-1, 2)
    if len(points_m) < 2:
        return points_m
    starts = points_m[:-1]
    deltas = np.diff(points_m, axis=0)
    steps = np.maximum(1, np.ceil(np.hypot(deltas[:, 0], deltas[:, 1]) / spacing_m)).astype(int)
    segment = np.repeat(np.arange(len(steps)), steps)
    step = np.arange(steps.sum()) - np.repeat(np.cumsum(steps) - steps, steps)
    fraction = (step / steps[segment])[:, None]
    samples = starts[segment] + deltas[segment] * fraction
    return np.vstack([samples, points_m[-1:]])


def paint_points(pixels: np.ndarray, points_m: np.ndarray, viewport: Viewport, code: int) -> None:
    """Set the view pixels holding ``points_m`` (N, 2) to class ``code``; others are ignored."""
    points_m = np.asarray(points_m, dtype=float).reshape(-1, 2)
    if not len(points_m):
        return
    pixel_row, pixel_col = viewport.world_to_pixel(points_m[:, 0], points_m[:, 1])
    inside = (
        (pixel_row >= 0)
        & (pixel_row < pixels.shape[0])
        & (pixel_col >= 0)
        & (pixel_col < pixels.shape[1])
    )
    pixels[pixel_row[inside], pixel_col[inside]] = code


def on_merged_map(robot: dict[str, Any]) -> bool:
    """Whether a robot object's pose, goal and path are in the merged map's frame.

    A robot whose map is not merged yet (``merged`` false, with the ``overlap`` merger) reports
    them in its own map's frame, which the merged map does not show.
    """
    return robot.get("merged", True) is not False


def paint_overlays(pixels: np.ndarray, overlays: Overlays, viewport: Viewport) -> np.ndarray:
    """A copy of the view's ``pixels`` (2 rows, columns) uint8 with paths and goals painted in
    (of the robots :func:`on_merged_map`)."""
    painted = pixels.copy()
    spacing_m = 0.5 * viewport.pixel_m
    placed = [robot for robot in overlays.robots if on_merged_map(robot)]
    for robot in placed:
        path = robot.get("path") or ()
        if len(path) >= 2:
            paint_points(painted, densify_polyline(np.array(path), spacing_m), viewport, PATH)
    goals = [(bot["goal"]["x"], bot["goal"]["y"]) for bot in placed if bot.get("goal")]
    paint_points(painted, np.array(goals), viewport, ROBOT_GOAL)
    paint_points(painted, np.array(overlays.frontier_goals), viewport, FRONTIER_GOAL)
    paint_points(painted, np.array(overlays.task_goals), viewport, TASK_GOAL)
    return painted


def robot_markers(robots: Sequence[dict[str, Any]], viewport: Viewport) -> list[RobotMarker]:
    """Labels of the robots inside the view: heading arrow + index, e.g. ``↑1`` (robots not
    :func:`on_merged_map` are left out; the others keep their index)."""
    if not robots:
        return []
    x_m = np.array([robot["pose"]["x"] for robot in robots])
    y_m = np.array([robot["pose"]["y"] for robot in robots])
    octants = heading_octants(np.array([robot["pose"]["theta"] for robot in robots]))
    columns, rows = viewport.world_to_cell(x_m, y_m)
    markers = []
    for index, robot in enumerate(robots):
        column, row = int(columns[index]), int(rows[index])
        if not (on_merged_map(robot) and viewport.contains_cell(column, row)):
            continue
        text = f"{HEADING_GLYPHS[octants[index]]}{index}"[: viewport.columns - column]
        markers.append(
            RobotMarker(
                column,
                row,
                text,
                index,
                robot["name"],
                bool(robot.get("manual")),
                bool(robot.get("online", True)),
            )
        )
    return markers
