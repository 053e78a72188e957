"""Serve navigation tasks: the durable queue, allocation cycles and the fleet mission in step.

The mission (sync, core) runs in a worker thread one slice of sim time at a time; between
slices, on the event loop, finished task runs are written to the queue, faults are applied and
pending tasks are allocated. Every queue change is one transaction, so a crash at any point
leaves every task in exactly one state.
"""

from __future__ import annotations

import asyncio
import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from fleetd.core.fleet.compute_path import compute_path_to_pose
from fleetd.core.geometry import Pose2D
from fleetd.core.navigation.result import NavStatus
from fleetd.core.planning.result import PlanStatus
from fleetd.core.tasks.allocation import UNREACHABLE, TaskOffer, allocate_tasks
from fleetd.core.tasks.goals import check_goal
from fleetd.core.tasks.model import TaskAssignment, TaskError, TaskStatus
from fleetd.core.world.occupancy_map import OccupancyMap

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping

    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.fleet.mission import FleetMission
    from fleetd.core.fleet.task_driving import TaskOutcome
    from fleetd.core.grid import GridSpec
    from fleetd.core.planning.protocol import Planner
    from fleetd.core.planning.result import PlanResult
    from fleetd.core.tasks.model import Recovery, Task
    from fleetd.store import TaskStore

logger = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class ServiceSettings:
    """How tasks are served.

    Attributes
    ----------
    max_attempts : int
        Robot runs a task may fail retryably before it fails for good.
    allocation_period_s : float
        Sim time between allocation cycles, s.
    unreachable_timeout_s : float
        A pending task no available robot can reach for this long (once exploration is over)
        fails with NO_VALID_PATH, s.
    max_robot_failures : int
        Failed task runs in a row after which a robot is taken out of service.
    allocate_while_exploring : bool
        Give tasks to robots while the fleet explores (False: wait until it is done).
    """

    max_attempts: int = 3
    allocation_period_s: float = 1.0
    unreachable_timeout_s: float = 60.0
    max_robot_failures: int = 2
    allocate_while_exploring: bool = True


@dataclass(frozen=True, slots=True)
class ScheduledFault:
    """A fault to inject at a sim time: ``kind`` is ``"stick"`` or ``"disable"``."""

    at_s: float
    bot: str
    kind: str


@dataclass(slots=True)
class _RobotRecord:
    failures_in_a_row: int = 0
    out_of_service: bool = False


@dataclass(slots=True)
class ServiceStats:
    """Counters for summaries and the UI."""

    cycles: int = 0
    assigned: int = 0
    requeued: int = 0
    last_cycle_s: float = 0.0
    taken_out: list[str] = field(default_factory=list)


class TaskService:
    """Drives a fleet mission and a task queue together.

    Parameters
    ----------
    mission : FleetMission
        The fleet (it may be exploring).
    store : TaskStore
        The open queue.
    allocator : Allocator
        The allocator plugin.
    bounds : GridSpec
        The area robots can reach (the world's extent), for goal checks at submission.
    settings : ServiceSettings
        Serving rules.
    faults : list of ScheduledFault
        Faults to inject.
    stick : callable, optional
        Locks a robot's wheels (the simulator's fault switch), for ``"stick"`` faults.
    planners : mapping of str to Planner, optional
        The installed planners, by name, for :meth:`compute_path` requests naming one.
    """

    def __init__(
        self,
        mission: FleetMission,
        store: TaskStore,
        allocator: Allocator,
        bounds: GridSpec,
        settings: ServiceSettings | None = None,
        faults: list[ScheduledFault] | None = None,
        stick: Callable[[str], None] | None = None,
        planners: Mapping[str, Planner] | None = None,
    ) -> None:
        self.mission = mission
        self.store = store
        self.allocator = allocator
        self.bounds = bounds
        self.settings = settings or ServiceSettings()
        self.stats = ServiceStats()
        self._faults = sorted(faults or [], key=lambda fault: fault.at_s)
        self._stick = stick
        self.planners = dict(planners or {})
        self._robots = {agent.name: _RobotRecord() for agent in mission.agents}
        self._failed_by: dict[int, set[str]] = {}
        self._unreachable_since: dict[int, float] = {}
        self._notes: dict[int, str] = {}
        self._known: tuple[object, OccupancyMap] | None = None
        self._last_cycle_s = -1e9

    # -- lifecycle ------------------------------------------------------------------------------

    async def start(self) -> Recovery:
        """Register the fleet with the queue and resume what a previous run left active.

        Active tasks whose robot is in this fleet are driven again from where the robot is
        now; the others go back to pending.
        """
        names = [agent.name for agent in self.mission.agents]
        resumable = all(agent.merged for agent in self.mission.agents)
        recovery = await self.store.register_bots(names, resume=resumable)
        for task_id in recovery.resumed:
            task = await self.store.get(task_id)
            assert task.bot is not None
            self.mission.tasks.start(task.bot, task.id, Pose2D(task.x, task.y))
        return recovery

    async def submit(
        self, x: float, y: float, *, priority: int = 0, key: str | None = None
    ) -> Task:
        """Queue a task after checking its goal against the world and the map built so far.

        Raises
        ------
        TaskError
            A goal that is not finite, outside the world, or inside a known wall; a bad
            priority or key. Nothing is queued.
        """
        check_goal(x, y, self.bounds, self._known_map())
        filters = self.mission.static_costmap.filters
        zone = None if filters is None else filters.keepout_at(x, y)
        if zone is not None:
            raise TaskError(
                "goal",
                f"({x:.3f}, {y:.3f}) lies in keepout zone {zone} (filters.keepout[{zone}])",
                int(PlanStatus.GOAL_OCCUPIED),
            )
        return await self.store.submit(x, y, priority=priority, key=key)

    def _known_map(self) -> OccupancyMap | None:
        """The merged map as occupancy, converted once per map update (not per submission)."""
        merged = self.mission.merged
        if merged is None:
            return None
        if self._known is None or self._known[0] is not merged:
            self._known = (merged, OccupancyMap(merged.occupancy(), merged.spec))
        return self._known[1]

    async def cancel(self, task_id: int, reason: str = "canceled by request") -> Task:
        """Cancel a pending or active task (its robot stops and becomes available)."""
        task = await self.store.get(task_id)
        if task.status is TaskStatus.ACTIVE and task.bot is not None:
            self.mission.tasks.cancel(task.bot, reason)
        return await self.store.cancel(task_id, reason)

    async def compute_path(
        self,
        bot: str,
        goal: Pose2D,
        *,
        start: Pose2D | None = None,
        planner_id: str | None = None,
        timeout_s: float = 1.0,
    ) -> PlanResult:
        """ComputePathToPose for one robot (shared frame); planning runs off the event loop.

        Raises
        ------
        ValueError
            An unknown robot (naming the fleet).
        """
        agent = self.mission.agent(bot)
        return await asyncio.to_thread(
            compute_path_to_pose,
            agent,
            goal,
            start=start,
            planner_id=planner_id,
            planners=self.planners,
            timeout_s=timeout_s,
        )

    async def unfinished(self) -> int:
        """How many tasks are pending or active."""
        counts = await self.store.counts()
        return counts[TaskStatus.PENDING] + counts[TaskStatus.ACTIVE]

    async def advance(self, duration_s: float) -> None:
        """Run the fleet for ``duration_s`` of sim time, then settle results and allocate."""
        await asyncio.to_thread(self.mission.run_for, duration_s)
        self._inject_faults()
        await self.settle()
        await self.allocate_when_due()

    # -- results --------------------------------------------------------------------------------

    async def settle(self) -> None:
        """Write every finished task run to the queue."""
        for outcome in self.mission.tasks.pop_outcomes():
            await self._record(outcome)

    async def _record(self, outcome: TaskOutcome) -> None:
        robot = self._robots[outcome.bot]
        common = {
            "error_code": outcome.error_code,
            "message": outcome.message,
            "distance_m": outcome.distance_m,
            "recoveries": outcome.recoveries,
        }
        if outcome.status is NavStatus.SUCCEEDED:
            robot.failures_in_a_row = 0
            await self.store.finish(outcome.task_id, TaskStatus.SUCCEEDED, **common)
            return
        if outcome.status is NavStatus.CANCELED:
            return  # canceled through the queue, which already recorded it
        if not outcome.retryable:
            await self.store.finish(outcome.task_id, TaskStatus.FAILED, **common)
            return
        if outcome.robot_at_fault:
            # a robot that failed a task is not given it again, nor many tasks in a row
            robot.failures_in_a_row += 1
            self._failed_by.setdefault(outcome.task_id, set()).add(outcome.bot)
        healthy = outcome.robot_ok and robot.failures_in_a_row < self.settings.max_robot_failures
        if not healthy and not robot.out_of_service:
            robot.out_of_service = True
            self.stats.taken_out.append(outcome.bot)
            logger.warning(
                "%s taken out of service after %d failed task run(s) in a row: %s",
                outcome.bot,
                robot.failures_in_a_row,
                outcome.message,
            )
        task = await self.store.requeue(
            outcome.task_id,
            max_attempts=self.settings.max_attempts,
            bot_available=healthy,
            **common,
        )
        self.stats.requeued += task.status is TaskStatus.PENDING
        logger.info(
            "task %d: %s on %s (%s); %s",
            outcome.task_id,
            outcome.error_name,
            outcome.bot,
            outcome.message,
            "back in the queue" if task.status is TaskStatus.PENDING else "failed",
        )

    def _inject_faults(self) -> None:
        now = self.mission.backend.time_s
        while self._faults and self._faults[0].at_s <= now:
            fault = self._faults.pop(0)
            if fault.kind == "disable":
                self.mission.tasks.disable(fault.bot, "disabled by fault injection")
            elif self._stick is not None:
                self._stick(fault.bot)

    # -- allocation -----------------------------------------------------------------------------

    async def allocate_when_due(self) -> None:
        """Run an allocation cycle when one is due and tasks may be given out."""
        mission = self.mission
        now = mission.backend.time_s
        if now - self._last_cycle_s < self.settings.allocation_period_s - 1e-9:
            return
        if not (mission.exploration_complete or self.settings.allocate_while_exploring):
            return
        static = mission.static_costmap
        costmap = static.costmap
        if costmap is None:
            return
        self._last_cycle_s = now
        pending = await self.store.pending()
        if not pending:
            return
        available = set(await self.store.available_bots())
        robots = {
            bot: pose
            for bot, pose in mission.tasks.idle_robots().items()
            if bot in available and not self._robots[bot].out_of_service
        }
        if static.filters is not None and static.filters.keepout:
            # a robot inside a keepout zone may drive out: price its tasks that way
            inside = static.filters.zones_holding([(pose.x, pose.y) for pose in robots.values()])
            costmap = static.exempting(inside) or costmap
        offers = [
            TaskOffer(
                task.id, task.x, task.y, task.priority, frozenset(self._failed_by.get(task.id, ()))
            )
            for task in pending
        ]
        cycle = await asyncio.to_thread(allocate_tasks, costmap, robots, offers, self.allocator)
        self.stats.cycles += 1
        self.stats.last_cycle_s = cycle.elapsed_s
        if cycle.matches:
            assignments = [
                TaskAssignment(match.task_id, match.bot, robots[match.bot])
                for match in cycle.matches
            ]
            for task in await self.store.assign(assignments):
                assert task.bot is not None
                mission.tasks.start(task.bot, task.id, Pose2D(task.x, task.y))
            self.stats.assigned += len(assignments)
        changed = {
            task_id: reason
            for task_id, reason in cycle.waiting.items()
            if self._notes.get(task_id) != reason
        }
        if changed:  # a waiting task's reason is written when it changes, not every cycle
            await self.store.note_pending(changed)
        self._notes = dict(cycle.waiting)
        await self._fail_long_unreachable(cycle.waiting, now)

    async def _fail_long_unreachable(self, waiting: dict[int, str], now: float) -> None:
        for task_id in list(self._unreachable_since):
            if waiting.get(task_id) != UNREACHABLE:
                del self._unreachable_since[task_id]
        if not self.mission.exploration_complete:
            return
        timeout = self.settings.unreachable_timeout_s
        for task_id, reason in waiting.items():
            if reason != UNREACHABLE:
                continue
            since = self._unreachable_since.setdefault(task_id, now)
            if now - since >= timeout:
                del self._unreachable_since[task_id]
                await self.store.fail_pending(
                    task_id,
                    int(PlanStatus.NO_VALID_PATH),
                    f"no robot could reach it for {timeout:.0f} s of sim time",
                )
                logger.info("task %d failed: unreachable for %.0f s", task_id, timeout)
