"""The robots: name, state, pose, current task, distance driven, recoveries."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rich.text import Text

from tui.formatting import pose_text
from tui.map_overlays import on_merged_map
from tui.widgets.line_table import LineTable

if TYPE_CHECKING:
    from collections.abc import Sequence


def robot_state(robot: dict[str, Any]) -> Text:
    """The state cell: ``offline``, ``manual`` and ``unmerged`` override the navigator's state."""
    if not robot.get("online", True):
        return Text("offline", style="bold red")
    if robot.get("manual"):
        return Text("manual", style="bold dark_orange")
    if not on_merged_map(robot):
        return Text("unmerged", style="yellow")
    return Text(str(robot.get("state", "?")))


def robot_cells(index: int, robot: dict[str, Any]) -> tuple[str | Text, ...]:
    """One row of the robots table; the pose of a robot not on the merged map, which is in its
    own map's frame, is dimmed."""
    task = robot.get("task")
    pose = pose_text(robot["pose"])
    return (
        str(index),
        str(robot["name"]),
        robot_state(robot),
        pose if on_merged_map(robot) else Text(pose, style="dim italic"),
        "—" if task is None else str(task),
        f"{robot.get('distance_m', 0.0):.1f} m",
        str(robot.get("recoveries", "—")),
    )


class RobotsTable(LineTable):
    """One row per robot, keyed by name; the cursor row is the robot teleop drives."""

    COLUMNS = (
        ("index", "#", 1),
        ("name", "name", 5),
        ("state", "state", 9),
        ("pose", "x, y, θ", 15),
        ("task", "task", 4),
        ("distance", "driven", 7),
        ("recoveries", "rec", 3),
    )

    def show_robots(self, robots: Sequence[dict[str, Any]]) -> None:
        """Update the rows in place from a snapshot's robot objects."""
        self.sync_rows(
            {robot["name"]: robot_cells(index, robot) for index, robot in enumerate(robots)}
        )
