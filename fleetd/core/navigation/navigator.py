"""A NavigateToPose-like navigator: plan, follow, replan, check progress, recover, report."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from fleetd.core.geometry import Pose2D
from fleetd.core.navigation.controller import FollowStatus, RegulatedPurePursuit
from fleetd.core.navigation.goal_relax import nearest_passable
from fleetd.core.navigation.recovery import (
    RecoveryKind,
    RecoverySettings,
    RunningRecovery,
    begin_recovery,
)
from fleetd.core.navigation.result import FollowErrorCode, NavResult, NavStatus
from fleetd.core.planning.result import PlanStatus

if TYPE_CHECKING:
    from collections.abc import Callable

    from fleetd.core.costmap.values import Costmap
    from fleetd.core.planning.protocol import Planner
    from fleetd.core.planning.result import PlanResult
    from fleetd.core.planning.smoothing import PathSmoother, SmoothResult

logger = logging.getLogger(__name__)

# Planning failures that no retry can fix: the goal itself is wrong (an occupied goal only when
# the map itself has no room there, see Navigator.map_costmap).
_FATAL_PLAN_CODES = frozenset({PlanStatus.GOAL_OUTSIDE_MAP, PlanStatus.GOAL_OCCUPIED})


@dataclass(frozen=True, slots=True)
class NavigatorSettings:
    """Replanning, progress checking and retry limits.

    Attributes
    ----------
    replan_period_s : float
        Replan on the latest costmap this often while following, s.
    min_replan_interval_s : float
        Never replan more often than this, even when blocked, s.
    progress_timeout_s, progress_min_distance_m : float
        Fail with FAILED_TO_MAKE_PROGRESS when the robot moved less than the distance over the
        timeout (Nav2's SimpleProgressChecker).
    max_planning_failures : int
        Consecutive planning failures before the goal fails.
    planner_timeout_s : float
        Time budget handed to the planner.
    backup_speed_mps, backup_duration_s : float
        The back-up recovery when the robot's own cell is an obstacle on the map.
    goal_relax_radius_m : float
        When the goal cell is not passable, plan to the nearest passable cell within this
        radius instead (0 keeps goals strict, as NavigateToPose does; exploration relaxes them).
    max_hold_s : float
        Waiting for traffic (:meth:`Navigator.hold`) suspends the progress checker for at most
        this long without progress, s.
    recovery : RecoverySettings
        The recoveries run in turn on a recoverable failure (no progress, repeated planning
        failures) before the goal fails; ``max_recoveries`` is the default per goal.
    """

    replan_period_s: float = 2.0
    min_replan_interval_s: float = 0.5
    progress_timeout_s: float = 12.0
    progress_min_distance_m: float = 0.1
    max_planning_failures: int = 8
    planner_timeout_s: float = 1.0
    backup_speed_mps: float = -0.08
    backup_duration_s: float = 1.5
    goal_relax_radius_m: float = 0.0
    max_hold_s: float = 60.0
    recovery: RecoverySettings = field(default_factory=RecoverySettings)


@dataclass(frozen=True, slots=True)
class GoalOptions:
    """Per-goal overrides of :class:`NavigatorSettings` (None keeps the setting).

    Attributes
    ----------
    relax_radius_m : float or None
        Plan to the nearest passable cell within this radius of a blocked goal.
    max_recoveries : int or None
        Recoveries allowed for this goal.
    """

    relax_radius_m: float | None = None
    max_recoveries: int | None = None


class Navigator:
    """Drives one robot to one goal at a time; call :meth:`update` every control cycle.

    Parameters
    ----------
    planner : Planner
        The global planner plugin.
    controller : RegulatedPurePursuit
        The path follower.
    settings : NavigatorSettings
        Limits.
    smoother : PathSmoother or None
        Smooths every plan before the controller follows it; None follows plans as planned.
    """

    def __init__(
        self,
        planner: Planner,
        controller: RegulatedPurePursuit | None = None,
        settings: NavigatorSettings | None = None,
        smoother: PathSmoother | None = None,
    ) -> None:
        self.planner = planner
        self.controller = controller or RegulatedPurePursuit()
        self.settings = settings or NavigatorSettings()
        self.smoother = smoother
        self.last_smoothing: SmoothResult | None = None
        self.clear_obstacles: Callable[[], None] | None = None
        """Called by the ``CLEAR_COSTMAP`` recovery: drop the robot's obstacle marks."""
        self.map_costmap: Callable[[], Costmap | None] | None = None
        """The costmap of the map alone (no LiDAR marks, no other robots). A goal blocked on
        the full costmap but free on this one is blocked by something that may move: a goal
        given recoveries retries planning, with the recoveries, instead of failing at once.
        None: every blocked goal fails at once."""
        self.goal_options = GoalOptions()
        """The options the current (or last) goal was started with."""
        self.status = NavStatus.IDLE
        self.goal: Pose2D | None = None
        self.last_result: NavResult | None = None
        self.last_plan: PlanResult | None = None
        self.recoveries_total = 0
        """Recovery behaviours run over every goal so far (the UI's counter)."""
        self._reset_goal_state(0.0, None)

    def _reset_goal_state(self, now_s: float, pose: Pose2D | None) -> None:
        self._started_s = now_s
        self._last_plan_s = -1e9
        self._plan_failures = 0
        self._replan_requested = True
        self._distance_m = 0.0
        self._last_pose = pose
        self._progress_anchor = (now_s, pose)
        self._backup_until_s = -1.0
        self._recoveries = 0
        self._replans = 0
        self._stuck_since_s: float | None = None
        self._relax_radius_m = self.settings.goal_relax_radius_m
        self._recoveries_left = self.settings.recovery.max_recoveries
        self._next_recovery = 0
        self._running: RunningRecovery | None = None
        self._held_since_s: float | None = None

    # -- goal lifecycle -------------------------------------------------------------------------

    def start(
        self, goal: Pose2D, now_s: float, pose: Pose2D, options: GoalOptions | None = None
    ) -> None:
        """Accept a new goal, replacing any active one (which is reported canceled).

        ``options`` override the settings for this goal (exploration relaxes goals and skips
        recoveries: a failed frontier is simply dropped for another).
        """
        if self.status is NavStatus.ACTIVE:
            self._finish(NavStatus.CANCELED, 0, "NONE", "preempted by a new goal", now_s)
        self.goal = goal
        self.status = NavStatus.ACTIVE
        self.controller.clear()
        self._reset_goal_state(now_s, pose)
        self.goal_options = options or GoalOptions()
        if self.goal_options.relax_radius_m is not None:
            self._relax_radius_m = self.goal_options.relax_radius_m
        if self.goal_options.max_recoveries is not None:
            self._recoveries_left = self.goal_options.max_recoveries

    def use_planner(self, planner: Planner) -> None:
        """Plan with ``planner`` from now on; an active goal is replanned at the next cycle."""
        self.planner = planner
        self._replan_requested = True

    def replan(self) -> None:
        """Drop the path being followed and plan again at the next cycle (the robot's pose in
        the frame of the goal jumped, e.g. its map was placed elsewhere)."""
        self.controller.clear()
        self._replan_requested = True

    def cancel(self, now_s: float, reason: str = "canceled") -> None:
        """Cancel the active goal, if any."""
        if self.status is NavStatus.ACTIVE:
            self._finish(NavStatus.CANCELED, 0, "NONE", reason, now_s)

    @property
    def active(self) -> bool:
        """True while a goal is being pursued."""
        return self.status is NavStatus.ACTIVE

    @property
    def distance_m(self) -> float:
        """Distance driven for the current (or last) goal, m."""
        return self._distance_m

    # -- the control cycle ----------------------------------------------------------------------

    def update(
        self, now_s: float, pose: Pose2D, costmap: Costmap, dt: float
    ) -> tuple[float, float]:
        """Run one control cycle and return the (linear, angular) command, m/s and rad/s."""
        if self.status is not NavStatus.ACTIVE or self.goal is None:
            return 0.0, 0.0
        self._track_distance(pose)
        if now_s < self._backup_until_s:
            return self.settings.backup_speed_mps, 0.0
        if self._running is not None:
            if now_s < self._running.until_s:
                return self._running.linear, self._running.angular
            self._end_recovery(now_s, pose)
        if self._progress_failed(now_s, pose):
            self._recover_or_fail(
                now_s,
                pose,
                FollowErrorCode.FAILED_TO_MAKE_PROGRESS,
                FollowErrorCode.FAILED_TO_MAKE_PROGRESS.name,
                f"moved less than {self.settings.progress_min_distance_m} m in "
                f"{self.settings.progress_timeout_s} s",
            )
            return 0.0, 0.0
        due = now_s - self._last_plan_s >= self.settings.replan_period_s
        allowed = now_s - self._last_plan_s >= self.settings.min_replan_interval_s
        if (self._replan_requested or due) and allowed and not self._plan(now_s, pose, costmap):
            return self._stuck(now_s)
        if self.status is not NavStatus.ACTIVE:
            return 0.0, 0.0
        output = self.controller.compute(pose, costmap, dt)
        if output.status is FollowStatus.ARRIVED:
            self._finish(NavStatus.SUCCEEDED, 0, "NONE", "goal reached", now_s)
            return 0.0, 0.0
        if output.status in (FollowStatus.BLOCKED, FollowStatus.NO_PATH):
            self._replan_requested = True
            return self._stuck(now_s)
        self._stuck_since_s = None
        return output.linear, output.angular

    def _stuck(self, now_s: float) -> tuple[float, float]:
        """Stop this cycle, remembering since when the robot could not drive."""
        if self._stuck_since_s is None and self._running is None:
            self._stuck_since_s = now_s
        return 0.0, 0.0

    def stuck_for(self, now_s: float) -> float:
        """How long (s) the robot has been stopped by a blocked path or failed plans; 0 if not."""
        if self.status is not NavStatus.ACTIVE or self._stuck_since_s is None:
            return 0.0
        return now_s - self._stuck_since_s

    def hold(self, now_s: float) -> None:
        """The robot is waiting on purpose (for traffic): restart the progress checker and
        forget planning failures, which the waiting causes.

        Holds add up while the robot makes no progress; beyond ``max_hold_s`` of them the
        progress checker runs again, so no traffic pattern can keep a goal alive for ever.
        """
        if self._held_since_s is None:
            self._held_since_s = now_s
        if now_s - self._held_since_s > self.settings.max_hold_s:
            return
        self._progress_anchor = (now_s, self._last_pose)
        self._plan_failures = 0

    def _plan(self, now_s: float, pose: Pose2D, costmap: Costmap) -> bool:
        """Plan from the current pose; False when the cycle must not drive."""
        assert self.goal is not None
        self._last_plan_s = now_s
        goal = self.goal
        if self._relax_radius_m > 0.0:
            goal = nearest_passable(costmap, goal, self._relax_radius_m) or goal
        result = self.planner.plan(costmap, pose, goal, timeout_s=self.settings.planner_timeout_s)
        self.last_plan = result
        if result.ok:
            path = result.path_xy
            if self.smoother is not None:
                self.last_smoothing = self.smoother.smooth(path, costmap)
                path = self.last_smoothing.path_xy
            self.controller.set_path(path)
            self._plan_failures = 0
            self._replan_requested = False
            self._replans += 1
            return True
        self._plan_failures += 1
        self.controller.clear()
        if result.status in _FATAL_PLAN_CODES and not self._blocked_off_map(result.status):
            self._finish(
                NavStatus.FAILED, int(result.status), result.status.name, result.message, now_s
            )
            return False
        if self._plan_failures > self.settings.max_planning_failures:
            self._recover_or_fail(
                now_s, pose, int(result.status), result.status.name, result.message
            )
            return False
        if result.status is PlanStatus.START_OCCUPIED:
            logger.debug("start occupied (%s): backing up", result.message)
            self._recoveries += 1
            self.recoveries_total += 1
            self._backup_until_s = now_s + self.settings.backup_duration_s
        self._replan_requested = True
        return False

    def goal_free_on_map(self) -> bool:
        """Whether the goal (or a cell within its relax radius) is free on :attr:`map_costmap`.

        False without a map costmap or a goal."""
        costmap = None if self.map_costmap is None else self.map_costmap()
        if costmap is None or self.goal is None:
            return False
        return nearest_passable(costmap, self.goal, self._relax_radius_m) is not None

    def _blocked_off_map(self, status: PlanStatus) -> bool:
        """A goal the planner found occupied, though the map has room there: a robot or an
        obstacle the map does not hold stands on it, and may move. Only goals given recoveries
        wait for that; the others (frontiers, give-way spots) fail at once and are replaced."""
        if status is not PlanStatus.GOAL_OCCUPIED:
            return False
        budget = self.goal_options.max_recoveries
        if budget is None:
            budget = self.settings.recovery.max_recoveries
        return budget > 0 and self.goal_free_on_map()

    def _recover_or_fail(
        self, now_s: float, pose: Pose2D, code: int, name: str, message: str
    ) -> None:
        """Run the next recovery behaviour, or fail the goal once none is left."""
        sequence = self.settings.recovery.sequence
        if self._recoveries_left <= 0 or not sequence:
            tried = f" after {self._recoveries} recovery(ies)" if self._recoveries else ""
            self._finish(NavStatus.FAILED, code, name, f"{message}{tried}", now_s)
            return
        kind = sequence[self._next_recovery % len(sequence)]
        self._next_recovery += 1
        self._recoveries_left -= 1
        self._recoveries += 1
        self.recoveries_total += 1
        logger.debug("recovery %s after %s: %s", kind.value, name, message)
        self.controller.clear()
        if kind is RecoveryKind.CLEAR_COSTMAP and self.clear_obstacles is not None:
            self.clear_obstacles()
        self._running = begin_recovery(kind, now_s, self.settings.recovery)
        if self._running.until_s <= now_s:
            self._end_recovery(now_s, pose)

    def _end_recovery(self, now_s: float, pose: Pose2D) -> None:
        """A recovery finished: plan afresh and give the robot a new progress window."""
        self._running = None
        self._plan_failures = 0
        self._replan_requested = True
        self._last_plan_s = -1e9
        self._progress_anchor = (now_s, pose)
        self._stuck_since_s = None

    @property
    def recovering(self) -> RecoveryKind | None:
        """The recovery behaviour running now, if any."""
        return None if self._running is None else self._running.kind

    def _track_distance(self, pose: Pose2D) -> None:
        if self._last_pose is not None:
            self._distance_m += self._last_pose.distance_to(pose)
        self._last_pose = pose

    def _progress_failed(self, now_s: float, pose: Pose2D) -> bool:
        anchor_s, anchor_pose = self._progress_anchor
        if (
            anchor_pose is None
            or anchor_pose.distance_to(pose) >= self.settings.progress_min_distance_m
        ):
            self._progress_anchor = (now_s, pose)
            self._held_since_s = None
            return False
        return now_s - anchor_s > self.settings.progress_timeout_s

    def _finish(self, status: NavStatus, code: int, name: str, message: str, now_s: float) -> None:
        self.status = status
        self.controller.clear()
        self.last_result = NavResult(
            status=status,
            error_code=int(code),
            error_name=name,
            message=message,
            duration_s=now_s - self._started_s,
            distance_m=self._distance_m,
            recoveries=self._recoveries,
            replans=self._replans,
        )
        logger.debug("navigation %s: %s", status.value, message)
