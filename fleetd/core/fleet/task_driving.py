"""Navigation tasks a mission drives: which robot holds which task, and how each one ended."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING

from fleetd.core.navigation.navigator import GoalOptions
from fleetd.core.navigation.result import NavStatus
from fleetd.core.planning.result import PlanStatus

if TYPE_CHECKING:
    from fleetd.core.fleet.agent import RobotAgent
    from fleetd.core.fleet.mission import FleetMission
    from fleetd.core.geometry import Pose2D
    from fleetd.core.navigation.result import NavResult

logger = logging.getLogger(__name__)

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
    robot_at_fault : bool
        Whether a failure counts against the robot: False when what stood on the goal is not in
        the map (another robot, a passer-by), which the next attempt, by any robot, may not meet.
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
    robot_at_fault: bool = True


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
    *,
    goal_free_on_map: bool = False,
) -> TaskOutcome:
    """The outcome of a task whose navigation goal finished with ``result``.

    A goal that failed as occupied is retried when ``goal_free_on_map``: what stood on it (a
    robot, a moving obstacle) is not in the map and may be gone for the next attempt, and the
    failure is not the robot's.
    """
    occupied_off_map = goal_free_on_map and result.error_code == PlanStatus.GOAL_OCCUPIED
    unfixable = result.error_code in _UNFIXABLE and not occupied_off_map
    retryable = result.status is NavStatus.FAILED and not unfixable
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
        robot_at_fault=not occupied_off_map,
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


class TaskBoard:
    """The navigation tasks of one mission: who holds which, who is down, which runs ended.

    Parameters
    ----------
    mission : FleetMission
        The mission whose robots drive the tasks.
    """

    def __init__(self, mission: FleetMission) -> None:
        self._mission = mission
        self.active: dict[str, ActiveTask] = {}
        self.disabled: set[str] = set()
        self._outcomes: list[TaskOutcome] = []

    def idle_robots(self) -> dict[str, Pose2D]:
        """Robots that may take a task now, with their shared-frame poses.

        Merged, not disabled, not driven by hand, not holding a task; during exploration they
        leave their frontier for the task.
        """
        mission = self._mission
        return {
            agent.name: agent.working_pose
            for agent in mission.agents
            if agent.merged
            and agent.name not in self.active
            and agent.name not in self.disabled
            and agent.name not in mission.manual
        }

    def start(self, bot: str, task_id: int, goal: Pose2D) -> None:
        """Send a robot to a task's goal (shared frame); it stops exploring until the task ends.

        Raises
        ------
        ValueError
            The robot is unknown, disabled, not merged yet, or holds another task.
        """
        mission = self._mission
        agent = mission.agent(bot)
        held = self.active.get(bot)
        why = (
            "is disabled"
            if bot in self.disabled
            else "has no place in the shared map yet"
            if not agent.merged
            else f"holds task {held.task_id}"
            if held is not None
            else ""
        )
        if why:
            raise ValueError(f"{bot} cannot take task {task_id}: it {why}")
        now = mission.backend.time_s
        mission.release(bot)
        self.active[bot] = ActiveTask(task_id, goal, now, agent.path_length_m)
        if not mission.traffic.redirect(bot, goal, TASK_GOAL):
            agent.navigator.start(goal, now, agent.working_pose, TASK_GOAL)
        logger.info("%s: task %d to (%.2f, %.2f)", bot, task_id, goal.x, goal.y)

    def cancel(self, bot: str, reason: str = "canceled") -> TaskOutcome | None:
        """Stop a robot's task; returns its (canceled) outcome, None if it held none."""
        task = self.active.pop(bot, None)
        if task is None:
            return None
        agent = self._stop(bot, reason)
        now = self._mission.backend.time_s
        return interrupted(bot, task, now, agent.path_length_m, reason, robot_ok=True)

    def disable(self, bot: str, reason: str = "disabled") -> None:
        """Fault: the robot stops for good; a task it held fails retryably (robot down)."""
        self.disabled.add(bot)
        self._mission.release(bot)
        agent = self._stop(bot, reason)
        now = self._mission.backend.time_s
        task = self.active.pop(bot, None)
        if task is not None:
            self._outcomes.append(
                interrupted(bot, task, now, agent.path_length_m, reason, robot_ok=False)
            )
        logger.info("fault: %s disabled at sim time %.1f s (%s)", bot, now, reason)

    def _stop(self, bot: str, reason: str) -> RobotAgent:
        agent = self._mission.agent(bot)
        self._mission.traffic.redirect(bot, None, None)
        agent.navigator.cancel(self._mission.backend.time_s, reason)
        agent.navigator.status = NavStatus.IDLE
        return agent

    def finished(self, agent: RobotAgent, result: NavResult, now_s: float) -> bool:
        """Record a robot's ended goal if it was a task's; False when it was not a task."""
        task = self.active.pop(agent.name, None)
        if task is None:
            return False
        outcome = outcome_of(
            agent.name,
            task,
            result,
            now_s,
            agent.path_length_m,
            goal_free_on_map=result.error_code == PlanStatus.GOAL_OCCUPIED
            and agent.navigator.goal_free_on_map(),
        )
        self._outcomes.append(outcome)
        agent.navigator.status = NavStatus.IDLE
        logger.info("%s: task %d %s", agent.name, task.task_id, outcome.status.value)
        return True

    def pop_outcomes(self) -> list[TaskOutcome]:
        """The task runs that ended since the last call, oldest first."""
        outcomes, self._outcomes = self._outcomes, []
        return outcomes
