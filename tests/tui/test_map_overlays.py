"""Overlays on the map view: densified paths, painted goals, robot markers."""

from __future__ import annotations

import math

import numpy as np

from tui.map_overlays import (
    Overlays,
    densify_polyline,
    overlays_from_snapshot,
    paint_overlays,
    robot_markers,
)
from tui.map_render import FREE, FRONTIER_GOAL, PATH, ROBOT_GOAL, TASK_GOAL, UNKNOWN
from tui.viewport import Viewport


def _robot(name, x, y, theta, **extra):
    return {"name": name, "pose": {"x": x, "y": y, "theta": theta}, **extra}


def _viewport() -> Viewport:
    # 0.1 m pixels; terminal cell (c, r) spans x in [0.1 c, 0.1 c + 0.1), y two pixels high
    return Viewport(0.0, 0.0, 0.1, 1, 1, 0, 0, columns=20, rows=10)


def test_densified_polyline_has_no_gap_wider_than_the_spacing_and_keeps_the_vertices():
    vertices = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.35]])
    points = densify_polyline(vertices, 0.1)
    gaps = np.hypot(*np.diff(points, axis=0).T)
    assert gaps.max() <= 0.1 + 1e-12
    for vertex in vertices:
        assert np.isclose(points, vertex).all(axis=1).any()
    assert np.array_equal(points[0], vertices[0])
    assert np.array_equal(points[-1], vertices[-1])


def test_a_single_point_path_is_returned_as_is():
    assert densify_polyline(np.array([[1.0, 2.0]]), 0.1).tolist() == [[1.0, 2.0]]


def test_paths_and_goals_are_painted_where_they_lie_and_the_input_is_untouched():
    viewport = _viewport()
    pixels = np.full((viewport.pixel_rows, viewport.columns), FREE, dtype=np.uint8)
    overlays = Overlays(
        robots=(
            _robot(
                "bot0",
                *(0.25, 0.25, 0.0),
                path=[[0.25, 0.25], [1.25, 0.25]],
                goal={"x": 1.55, "y": 1.55},
            ),
        ),
        frontier_goals=((0.55, 1.85),),
        task_goals=((1.95, 0.05), (50.0, 50.0)),  # the second is outside the view
    )
    painted = paint_overlays(pixels, overlays, viewport)
    assert (pixels == FREE).all()
    # pixel rows count from the top: y in [0.2, 0.3) is row 20 - 1 - 2 = 17
    assert (painted[17, 2:13] == PATH).all()
    assert painted[20 - 1 - 15, 15] == ROBOT_GOAL
    assert painted[20 - 1 - 18, 5] == FRONTIER_GOAL
    assert painted[19, 19] == TASK_GOAL
    assert ((painted != FREE).sum()) == 11 + 3


def test_markers_show_heading_and_index_on_the_cell_of_the_robot():
    viewport = _viewport()
    robots = [
        _robot("bot0", 0.05, 1.95, math.pi / 2),  # top-left cell
        _robot("bot1", 1.05, 0.05, math.pi, manual=True),  # bottom row, column 10
        _robot("bot2", 9.0, 9.0, 0.0),  # outside the view
    ]
    markers = robot_markers(robots, viewport)
    assert [(m.column, m.row, m.text, m.name) for m in markers] == [
        (0, 0, "↑0", "bot0"),
        (10, 9, "←1", "bot1"),
    ]
    assert markers[1].manual and not markers[0].manual


def test_a_marker_at_the_right_edge_is_cut_to_the_view():
    viewport = _viewport()
    [marker] = robot_markers([_robot("bot0", 1.95, 1.0, 0.0)], viewport)
    assert (marker.column, marker.text) == (19, "→")


def test_overlays_from_a_snapshot_take_the_open_tasks_goals():
    snapshot = {
        "robots": [_robot("bot0", 0.0, 0.0, 0.0)],
        "frontier_goals": [[1.0, 2.0]],
        "tasks": [{"id": 3, "x": 4.0, "y": 5.0, "status": "pending"}],
    }
    overlays = overlays_from_snapshot(snapshot)
    assert overlays.frontier_goals == ((1.0, 2.0),)
    assert overlays.task_goals == ((4.0, 5.0),)
    assert overlays.robots[0]["name"] == "bot0"
    assert overlays_from_snapshot({}) == Overlays()


def test_nothing_is_painted_without_overlays():
    viewport = _viewport()
    pixels = np.full((viewport.pixel_rows, viewport.columns), UNKNOWN, dtype=np.uint8)
    assert np.array_equal(paint_overlays(pixels, Overlays(), viewport), pixels)


def test_robots_not_on_the_merged_map_are_not_drawn_and_the_others_keep_their_index():
    # bot0's map is not merged: its pose, path and goal are in its own map's frame
    viewport = _viewport()
    pixels = np.full((viewport.pixel_rows, viewport.columns), FREE, dtype=np.uint8)
    own_frame = _robot(
        "bot0",
        0.25,
        0.25,
        0.0,
        merged=False,
        path=[[0.25, 0.25], [1.25, 0.25]],
        goal={"x": 1.55, "y": 1.55},
    )
    shared = _robot("bot1", 1.05, 0.05, math.pi, merged=True)
    overlays = Overlays(robots=(own_frame, shared))
    assert (paint_overlays(pixels, overlays, viewport) == FREE).all()
    markers = robot_markers(overlays.robots, viewport)
    assert [(m.name, m.text) for m in markers] == [("bot1", "←1")]
