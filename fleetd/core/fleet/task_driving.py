"""Navigation tasks a mission drives: which robot holds which task, and how each one ended."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from fleetd.core.navigation.navigator import GoalOptions
from fleetd.core.navigation.result import NavStatus
from fleetd.core.planning.result import PlanStatus

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.navigation.result import NavResult

TASK_GOAL = GoalOptions(relax_radius_m=0.2)
"""A task goal within a robot's radius of a wall is reached as near as the robot fits; the
recoveries are the navigator's configured ones."""

NAV_UNKNOWN = 9000
"""Nav2 NavigateToPose ``UNKNOWN`` error code: the robot itself failed (disabled)."""

_UNFIXABLE = frozenset({int(PlanStatus.GOAL_OUTSIDE_MAP), int(PlanStatus.GOAL_OCCUPIED)})


@dataclass(frozen=True, slots=True)
class TaskOutcome:
    """How a robot's run at a task ended.

    Attributes
    ----------
    task_id : int
        The task.
    bot : str
        The robot that ran it.
    status : NavStatus
        SUCCEEDED, FAILED or CANCELED.
    error_code : int
        0, or the Nav2 code of the failure (3xx planning, 1xx following, 9000 robot down).
    error_name : str
        Its symbolic name.
    message : str
        Why, for people.
    distance_m : float
        Distance the robot drove for the task, m.
    recoveries : int
        Recovery behaviours it ran.
    duration_s : float
        Sim time from taking the task to the end, s.
    retryable : bool
        Whether another attempt (by another robot) may succeed: False for goals outside the
        map or inside a wall, and for successes and cancellations.
    robot_ok : bool
        Whether the robot can take another task (False once it is disabled).
    """

    task_id: int
    bot: str
    status: NavStatus
    error_code: int
    error_name: str
    message: str
    distance_m: float
    recoveries: int
    duration_s: float
    retryable: bool
    robot_ok: bool = True


@dataclass(slots=True)
class ActiveTask:
    """A task a robot is driving.

    Attributes
    ----------
    task_id : int
        The task.
    goal : Pose2D
        Its goal in the shared frame.
    started_s : float
        Sim time the robot took it, s.
    path_at_start_m : float
        The robot's odometer when it took it, m.
    """

    task_id: int
    goal: Pose2D
    started_s: float
    path_at_start_m: float


def outcome_of(
    bot: str,
    task: ActiveTask,
    result: NavResult,
    now_s: float,
    path_now_m: float,
) -> TaskOutcome:
    """The outcome of a task whose navigation goal finished with ``result``."""
    retryable = result.status is NavStatus.FAILED and result.error_code not in _UNFIXABLE
    return TaskOutcome(
        task_id=task.task_id,
        bot=bot,
        status=result.status,
        error_code=result.error_code,
        error_name=result.error_name,
        message=result.message,
        distance_m=path_now_m - task.path_at_start_m,
        recoveries=result.recoveries,
        duration_s=now_s - task.started_s,
        retryable=retryable,
    )


def interrupted(
    bot: str,
    task: ActiveTask,
    now_s: float,
    path_now_m: float,
    message: str,
    *,
    robot_ok: bool,
) -> TaskOutcome:
    """The outcome of a task taken from its robot: canceled, or failed with the robot down."""
    status = NavStatus.CANCELED if robot_ok else NavStatus.FAILED
    return TaskOutcome(
        task_id=task.task_id,
        bot=bot,
        status=status,
        error_code=0 if robot_ok else NAV_UNKNOWN,
        error_name="NONE" if robot_ok else "UNKNOWN",
        message=message,
        distance_m=path_now_m - task.path_at_start_m,
        recoveries=0,
        duration_s=now_s - task.started_s,
        retryable=not robot_ok,
        robot_ok=robot_ok,
    )
