"""Navigation tasks: their states and value objects, and the checks a goal must pass."""

from __future__ import annotations

from fleetd.core.tasks.goals import check_finite_goal, check_goal
from fleetd.core.tasks.model import Recovery, Task, TaskAssignment, TaskError, TaskStatus

__all__ = [
    "Recovery",
    "Task",
    "TaskAssignment",
    "TaskError",
    "TaskStatus",
    "check_finite_goal",
    "check_goal",
]
