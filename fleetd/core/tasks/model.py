"""Navigation tasks as the queue holds them: states, value objects and request errors."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from datetime import datetime

    from fleetd.core.geometry import Pose2D


class TaskStatus(Enum):
    """Where a task is in its life: waiting, driven by a robot, or finished for good."""

    PENDING = "pending"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELED = "canceled"

    @property
    def terminal(self) -> bool:
        """True for the states a task never leaves."""
        return self in _TERMINAL


_TERMINAL = frozenset({TaskStatus.SUCCEEDED, TaskStatus.FAILED, TaskStatus.CANCELED})


class TaskError(ValueError):
    """A task request that cannot be carried out; nothing was changed.

    Parameters
    ----------
    field : str
        The request field or task id that was wrong (``"x"``, ``"key"``, ``"task 12"``).
    message : str
        What was wrong and what would be right.
    code : int
        A Nav2-style error code for goal problems (e.g. 304 GOAL_OUTSIDE_MAP), 0 otherwise.
    """

    def __init__(self, field: str, message: str, code: int = 0) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message
        self.code = code


@dataclass(frozen=True, slots=True)
class Task:
    """One navigation task: drive a robot to (x, y) in the shared map frame.

    Attributes
    ----------
    id : int
        Queue id; a task keeps it from submission to its terminal state.
    x, y : float
        Goal position in the shared (merged-map) frame, m.
    status : TaskStatus
        Current state.
    priority : int
        Higher is served first among pending tasks (default 0).
    key : str or None
        The client's idempotency key: submitting it again returns this task.
    attempts : int
        Times a robot gave the task back unfinished (fault, no progress, crash).
    added_at : datetime
        When the task was submitted (UTC).
    started_at : datetime or None
        When its current or last robot took it.
    finished_at : datetime or None
        When it reached a terminal state.
    bot : str or None
        Namespace of the robot holding it (active) or that ended it.
    bot_initial_pose : Pose2D or None
        That robot's pose in the shared frame when it took the task.
    error_code : int
        0, or the Nav2 error code it failed with.
    message : str
        Why it failed, was canceled, or waits (e.g. no robot can reach it yet).
    distance_m : float
        Distance driven for it, m (set when it finishes).
    recoveries : int
        Recovery behaviours run for it.
    """

    id: int
    x: float
    y: float
    status: TaskStatus
    priority: int
    key: str | None
    attempts: int
    added_at: datetime
    started_at: datetime | None = None
    finished_at: datetime | None = None
    bot: str | None = None
    bot_initial_pose: Pose2D | None = None
    error_code: int = 0
    message: str = ""
    distance_m: float = 0.0
    recoveries: int = 0


@dataclass(frozen=True, slots=True)
class TaskAssignment:
    """One robot given one pending task by an allocation cycle.

    Attributes
    ----------
    task_id : int
        The pending task.
    bot : str
        Namespace of an available robot.
    initial_pose : Pose2D
        The robot's pose in the shared frame as it takes the task.
    """

    task_id: int
    bot: str
    initial_pose: Pose2D


@dataclass(frozen=True, slots=True)
class Recovery:
    """What the queue did on start-up with the state a previous run left.

    Attributes
    ----------
    requeued : tuple of int
        Active tasks whose robot is gone, back to pending.
    resumed : tuple of int
        Active tasks kept by the same robot, which drives them again.
    available : tuple of str
        Robots registered as available.
    """

    requeued: tuple[int, ...]
    resumed: tuple[int, ...]
    available: tuple[str, ...]
