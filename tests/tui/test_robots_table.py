"""Rows of the robots table."""

from __future__ import annotations

from rich.text import Text

from tui.widgets.robots_table import robot_cells


def _robot(**extra):
    return {"name": "bot2", "pose": {"x": 1.0, "y": -2.0, "theta": 0.0}, "state": "active", **extra}


def test_a_robot_on_the_merged_map_shows_its_navigator_state_and_pose():
    cells = robot_cells(2, _robot(merged=True, task=7, distance_m=3.25, recoveries=1))
    assert [str(cell) for cell in cells] == [
        "2",
        "bot2",
        "active",
        "1.0, -2.0 0°",
        "7",
        "3.2 m",
        "1",
    ]


def test_an_unmerged_robot_says_so_and_its_own_frame_pose_is_dimmed():
    _, _, state, pose, *_ = robot_cells(0, _robot(merged=False))
    assert str(state) == "unmerged"
    assert isinstance(pose, Text) and "dim" in str(pose.style)
    # offline and manual still say more than unmerged
    assert str(robot_cells(0, _robot(merged=False, online=False))[2]) == "offline"
    assert str(robot_cells(0, _robot(merged=False, manual=True))[2]) == "manual"
