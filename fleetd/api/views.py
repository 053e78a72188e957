"""The API's JSON objects of robots and tasks (see docs/control-api.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from datetime import datetime

    from fleetd.core.fleet.agent import RobotAgent
    from fleetd.core.fleet.mission import FleetMission
    from fleetd.core.tasks.model import Task

PATH_POINTS = 64
"""Most points of a robot's plan a robot object carries."""


def robot_view(agent: RobotAgent, mission: FleetMission) -> dict[str, Any]:
    """A robot as ``robots.list`` shows it (the fleet must be still): pose, goal and path in the
    frame it navigates in, the shared one once ``merged``, its own map's before."""
    pose = agent.working_pose
    active = mission.tasks.active.get(agent.name)
    navigator = agent.navigator
    goal = navigator.goal if navigator.active else None
    return {
        "name": agent.name,
        "pose": {"x": round(pose.x, 3), "y": round(pose.y, 3), "theta": round(pose.theta, 4)},
        "state": navigator.status.value,
        "task": None if active is None else active.task_id,
        "goal": None if goal is None else {"x": round(goal.x, 3), "y": round(goal.y, 3)},
        "path": path_points(navigator.controller.remaining_path) if goal is not None else [],
        "distance_m": round(agent.path_length_m, 2),
        "recoveries": navigator.recoveries_total,
        "merged": agent.merged,
        "manual": agent.name in mission.manual,
        "online": agent.name not in mission.tasks.disabled,
    }


def exploration_state(mission: FleetMission) -> str:
    """``complete``, ``paused`` or ``running``: the ``exploration`` of ``status``."""
    if mission.exploration_complete:
        return "complete"
    return "paused" if mission.exploration_paused else "running"


def path_points(path_xy: np.ndarray, limit: int = PATH_POINTS) -> list[list[float]]:
    """At most ``limit`` points of an ``(N, 2)`` path, evenly picked, ends kept, in cm steps."""
    if len(path_xy) == 0:
        return []
    if len(path_xy) > limit:
        path_xy = path_xy[np.linspace(0, len(path_xy) - 1, limit).round().astype(int)]
    return np.round(path_xy, 2).tolist()


def task_view(task: Task, now: datetime) -> dict[str, Any]:
    """A task as the API shows it; ``now`` is the queue clock's time, for its age."""
    return {
        "id": task.id,
        "x": task.x,
        "y": task.y,
        "status": task.status.value,
        "priority": task.priority,
        "bot": task.bot,
        "attempts": task.attempts,
        "added_at": task.added_at.isoformat(),
        "age_s": round((now - task.added_at).total_seconds(), 1),
        "error_code": task.error_code,
        "message": task.message,
    }
