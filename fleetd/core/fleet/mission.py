"""The fleet mission: sense, map, merge, explore frontiers and drive navigation tasks.

The mission advances in lockstep with the backend clock, one control period per :meth:`step`,
so a headless run goes as fast as the machine allows and is repeatable for a given seed.
Robots explore until the map is complete; a robot given a task (``mission.tasks.start``)
leaves exploration until the task ends, and once exploration is over every robot serves tasks
(with ``serve_tasks``) instead of the mission ending.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.exploration.blacklist import GoalBlacklist
from fleetd.core.exploration.protocol import ExplorationDecision, ExplorationView, RobotSnapshot
from fleetd.core.fleet.deferred_decisions import DeferredDecisions
from fleetd.core.fleet.manual import ManualControl
from fleetd.core.fleet.solo import SoloExploration
from fleetd.core.fleet.task_driving import TaskBoard
from fleetd.core.fleet.traffic import TrafficManager
from fleetd.core.metrics.coverage import CoverageLog
from fleetd.core.navigation.navigator import GoalOptions
from fleetd.core.navigation.result import NavStatus

if TYPE_CHECKING:
    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.costmap.fleet_costmap import StaticCostmap
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.exploration.protocol import ExplorationStrategy
    from fleetd.core.fleet.agent import RobotAgent
    from fleetd.core.geometry import Pose2D
    from fleetd.core.merging.maps import MapMerger, MergedMap
    from fleetd.core.metrics.coverage import CoverageReference
    from fleetd.core.metrics.map_agreement import MapAgreementReference
    from fleetd.core.sim.backend import RobotBackend

logger = logging.getLogger(__name__)

_IDLE_DECISION_INTERVAL_S = 0.5
_RELOCATION_M = 0.5
_RELOCATION_RAD = 0.1
"""A merged robot's frame that moves farther or turns more at once was re-placed by the
merger, not refined."""
_FRONTIER_GOAL = GoalOptions(max_recoveries=0)
"""A frontier goal that fails is blacklisted and another chosen: no recoveries for it."""


class MissionPhase(Enum):
    """Where the mission stands."""

    EXPLORING = "exploring"
    SERVING = "serving"
    RETURNING = "returning"
    COMPLETE = "complete"
    TIMED_OUT = "timed_out"


@dataclass(frozen=True, slots=True)
class MissionSettings:
    """Rates, phases and stop conditions of a fleet mission.

    Attributes
    ----------
    control_hz : float
        Control cycles per sim second.
    map_update_period_s : float
        Merge maps and hand the merged map to the costmaps this often, s.
    decision_period_s : float
        Re-run the strategy this often even when no robot is idle, s.
    decision_latency_s : float
        Sim time from the state a decision is taken on to its effect, s: the strategy runs in
        the background meanwhile (:mod:`~fleetd.core.fleet.deferred_decisions`); 0 takes and
        applies each decision within its control period.
    coverage_period_s : float
        Sample coverage this often, s.
    until_coverage : float
        Stop once coverage reaches this fraction (1.0: run until no frontier is left).
    max_sim_time_s : float
        Stop after this much sim time.
    return_to_start : bool
        Drive every robot back to its start once exploration completes.
    sensor_range_m : float
        LiDAR range, for the strategy's gain estimates.
    explore : bool
        Start by exploring; False starts serving tasks at once on the map the robots build as
        they drive.
    serve_tasks : bool
        When exploration is over, serve tasks (phase SERVING) instead of completing; the
        caller ends the mission with :meth:`FleetMission.stop`.
    """

    control_hz: float = 10.0
    map_update_period_s: float = 1.0
    decision_period_s: float = 2.0
    decision_latency_s: float = 0.0
    coverage_period_s: float = 1.0
    until_coverage: float = 1.0
    max_sim_time_s: float = 1800.0
    return_to_start: bool = False
    sensor_range_m: float = 3.5
    explore: bool = True
    serve_tasks: bool = False


@dataclass(slots=True)
class MissionStats:
    """Counters the summary reports.

    An exploration goal ends reached, failed or replaced: a later decision gave the robot
    another goal, or left it idle, or a task took the robot, before it got there (frontier
    goals usually end so, as the frontier recedes while the robot drives to it).
    """

    goals_assigned: int = 0
    goals_reached: int = 0
    goals_failed: int = 0
    goals_replaced: int = 0
    decisions: int = 0
    map_updates: int = 0
    failure_codes: dict[str, int] = field(default_factory=dict)


class FleetMission:
    """Explores a world with a fleet until no reachable frontier is left, and drives tasks.

    Parameters
    ----------
    backend : RobotBackend
        The robots (simulated or real).
    agents : list of RobotAgent
        One per robot, named as in the backend.
    strategy, merger, allocator
        The selected plugins.
    static_costmap : StaticCostmap
        The merged map as a costmap, shared by every robot.
    settings : MissionSettings
        Rates and stop conditions.
    reference : CoverageReference, optional
        Ground truth for the coverage metric (simulation only).
    map_reference : MapAgreementReference, optional
        Ground truth for the map-agreement metric (simulation only).
    blacklist : GoalBlacklist, optional
        Failed-goal memory (shared frame).
    shared_frame_in_world : Pose2D, optional
        Pose of the shared frame in the ground truth's frame, for the coverage metric only:
        the identity with known start poses, the first robot's true start when a merger
        estimates the frames.

    Robots whose map is not merged yet explore their own map alone (:class:`SoloExploration`),
    also while the others serve tasks; when the merger places a map, its robot joins the
    coordinated exploration, or takes tasks.
    """

    def __init__(
        self,
        backend: RobotBackend,
        agents: list[RobotAgent],
        strategy: ExplorationStrategy,
        merger: MapMerger,
        allocator: Allocator,
        static_costmap: StaticCostmap,
        settings: MissionSettings | None = None,
        reference: CoverageReference | None = None,
        map_reference: MapAgreementReference | None = None,
        blacklist: GoalBlacklist | None = None,
        shared_frame_in_world: Pose2D | None = None,
    ) -> None:
        self.backend = backend
        self.agents = agents
        self.strategy = strategy
        self.merger = merger
        self.allocator = allocator
        self.static_costmap = static_costmap
        self.settings = settings or MissionSettings()
        self.reference = reference
        self.map_reference = map_reference
        self.blacklist = blacklist or GoalBlacklist()
        self.shared_frame_in_world = shared_frame_in_world
        self.phase = MissionPhase.EXPLORING if self.settings.explore else MissionPhase.SERVING
        self.exploration_complete = not self.settings.explore
        self.tasks = TaskBoard(self)
        self.coverage = CoverageLog()
        self.stats = MissionStats()
        self.merged: MergedMap | None = None
        self.goals: dict[str, Pose2D | None] = {agent.name: None for agent in agents}
        self.frontier_points = np.zeros((0, 2))
        self._dt = 1.0 / self.settings.control_hz
        self._last_map_update_s = -1e9
        self._last_decision_s = -1e9
        self._last_coverage_s = -1e9
        self._shared_complete = False
        self.decisions = DeferredDecisions(self.settings.decision_latency_s)
        """Exploration decisions taken and not yet applied."""
        self.traffic = TrafficManager()
        self.manual = ManualControl()
        self.exploration_paused = False
        """Set by :class:`~fleetd.core.fleet.operator.FleetOperator`: no exploration decisions."""
        self._returning: set[str] = set()
        for agent in agents:
            if not agent.merged:
                agent.solo = SoloExploration(
                    static_costmap.fresh(),
                    GoalBlacklist(self.blacklist.radius_m, self.blacklist.ttl_s),
                )

    @property
    def done(self) -> bool:
        """True once the mission has stopped (complete or out of time)."""
        return self.phase in (MissionPhase.COMPLETE, MissionPhase.TIMED_OUT)

    def step(self) -> None:
        """Advance one control period: physics, sensing, mapping, decisions, control."""
        if self.done:
            return
        self.backend.step(self._dt)
        now = self.backend.time_s
        others = self._others_xy()
        first_scan = False
        rescanned = []
        for agent in self.agents:
            if agent.sense(self.backend, others[agent.name]):
                rescanned.append(agent)
                first_scan |= agent.scans_integrated == 1
        if first_scan or now - self._last_map_update_s >= self.settings.map_update_period_s:
            self._update_maps(now)
            rescanned = self.agents
        for agent in rescanned:
            static = self._static_for(agent)
            if static is not None:
                agent.refresh_costmap(static, others[agent.name])
        self._collect_results(now)
        sensing = all(agent.scans_integrated > 0 for agent in self.agents)
        if sensing and self.merged is not None and not self.exploration_paused:
            if self.phase is MissionPhase.EXPLORING:
                self._decide_when_due(now)
            elif self.phase is MissionPhase.SERVING:
                self._decide_solo_when_due(now)  # to be placed, a robot must map what others did
                self._apply_due_decisions(now)
        for bot in self.manual.expired(now):
            wait = self.manual.release_after_s
            logger.info("%s: no teleop command for %.0f s: back to autonomy", bot, wait)
        self.traffic.update(now, self.agents)
        self._drive(now)
        if now - self._last_coverage_s >= self.settings.coverage_period_s:
            self._sample_coverage(now)
        self._check_stop(now)

    def run(self) -> None:
        """Step until the mission stops."""
        while not self.done:
            self.step()

    def run_for(self, duration_s: float) -> None:
        """Step for ``duration_s`` of sim time, or until the mission stops."""
        end = self.backend.time_s + duration_s - 0.5 * self._dt
        while not self.done and self.backend.time_s < end:
            self.step()

    def stop(self) -> None:
        """End the mission now (a serving mission ends only this way or by its time limit)."""
        if not self.done:
            self.phase = MissionPhase.COMPLETE
            self._check_stop(self.backend.time_s)

    def release(self, bot: str) -> None:
        """Drop a robot's exploration goal and return trip (it was given other work)."""
        self._drop_goal(bot)
        self._returning.discard(bot)

    def _drop_goal(self, bot: str) -> None:
        """Forget a robot's goal; an exploration goal that had not ended counts as replaced."""
        if self.goals.get(bot) is not None and bot not in self._returning:
            self.stats.goals_replaced += 1
        self.goals[bot] = None

    def agent(self, bot: str) -> RobotAgent:
        """The robot named ``bot``; ValueError naming the fleet when there is none."""
        for agent in self.agents:
            if agent.name == bot:
                return agent
        raise ValueError(f"no robot named {bot!r}; robots: {[a.name for a in self.agents]}")

    def schedule_decision(self) -> None:
        """Run the exploration strategy at the next control period (or, while a decision is
        in flight, once it has taken effect)."""
        self._last_decision_s = -1e9

    def schedule_map_update(self) -> None:
        """Merge the maps at the next control period."""
        self._last_map_update_s = -1e9

    def reopen_exploration(self) -> None:
        """Explore again after exploration completed (the world may have changed)."""
        if not self.exploration_complete or self.done:
            return
        self.exploration_complete = False
        self._shared_complete = False
        for agent in self.agents:
            if agent.solo is not None:
                agent.solo.complete = False
        self.phase = MissionPhase.EXPLORING
        self.schedule_decision()
        logger.info("exploration restarted at sim time %.1f s", self.backend.time_s)

    # -- stages ---------------------------------------------------------------------------------

    def _static_for(self, agent: RobotAgent) -> Costmap | None:
        """The static costmap of the frame the robot works in (a keepout zone the robot is
        inside stays open for it, so that it can drive out)."""
        if agent.solo is not None:
            return agent.solo.static.costmap
        filters = self.static_costmap.filters
        if filters is not None and filters.keepout:
            pose = agent.working_pose
            return self.static_costmap.exempting(filters.zones_holding([(pose.x, pose.y)]))
        return self.static_costmap.costmap

    def _others_xy(self) -> dict[str, list[tuple[float, float]]]:
        """For each robot, the shared-frame positions of the other merged robots."""
        placed = {
            agent.name: (pose.x, pose.y)
            for agent in self.agents
            if (pose := agent.shared_pose) is not None
        }
        return {
            agent.name: [xy for name, xy in placed.items() if name != agent.name]
            for agent in self.agents
        }

    def _update_maps(self, now: float) -> None:
        self._last_map_update_s = now
        self.merged = self.merger.merge([agent.robot_map() for agent in self.agents])
        for agent in self.agents:
            frame = self.merged.frames.get(agent.name)
            if frame is None:
                continue
            if not agent.merged:
                logger.info("%s: map merged at sim time %.1f s", agent.name, now)
                agent.adopt_shared_frame(frame, now)
                self._drop_goal(agent.name)  # a goal in its own map's frame
            elif not agent.frame_in_shared.within(frame, _RELOCATION_M, _RELOCATION_RAD):
                logger.info("%s: map moved in the shared frame at sim time %.1f s", agent.name, now)
                agent.relocate(frame)
                self.schedule_decision()
            else:
                agent.frame_in_shared = frame  # refined
        self.static_costmap.update_from_map(self.merged.occupancy(), self.merged.spec)
        for agent in self.agents:
            if agent.solo is not None:
                agent.solo.static.update_from_map(agent.mapper.occupancy(), agent.mapper.spec)
        self.stats.map_updates += 1

    def _collect_results(self, now: float) -> None:
        for agent in self.agents:
            navigator = agent.navigator
            if navigator.status not in (NavStatus.SUCCEEDED, NavStatus.FAILED):
                continue
            if self.traffic.is_yielding(agent.name):
                continue  # the give-way owns the navigator until it hands the goal back
            result = navigator.last_result
            if result is not None and self.tasks.finished(agent, result, now):
                continue
            goal = self.goals.get(agent.name)
            if result is not None and result.succeeded:
                self.stats.goals_reached += 1
            elif result is not None:
                self.stats.goals_failed += 1
                codes = self.stats.failure_codes
                codes[result.error_name] = codes.get(result.error_name, 0) + 1
                blacklist = agent.solo.blacklist if agent.solo is not None else self.blacklist
                if goal is not None:
                    blacklist.add(goal.x, goal.y, now)
                logger.debug("%s: goal failed: %s", agent.name, result.message)
            navigator.status = NavStatus.IDLE
            self.goals[agent.name] = None
            self._returning.discard(agent.name)

    def _decision_due(self, now: float, last_s: float, idle: bool) -> bool:
        since = now - last_s
        return since >= self.settings.decision_period_s or (
            idle and since >= _IDLE_DECISION_INTERVAL_S
        )

    def _decide_when_due(self, now: float) -> None:
        merged = list(self._exploring_merged().values())
        idle = any(self.goals[a.name] is None for a in merged)
        shared = DeferredDecisions.SHARED
        if (
            merged
            and not self.decisions.in_flight(shared)
            and self._decision_due(now, self._last_decision_s, idle)
        ):
            self._decide_shared(now, merged)
        self._decide_solo_when_due(now)
        self._apply_due_decisions(now)
        solo_done = all(agent.solo is None or agent.solo.complete for agent in self.agents)
        busy = any(goal is not None for goal in self.goals.values())
        if self._shared_complete and solo_done and not busy:
            self._finish_exploration(now)

    def _decide_solo_when_due(self, now: float) -> None:
        """Robots not merged yet explore their own maps, in every phase that decides."""
        for agent in self.agents:
            solo = agent.solo
            if solo is None or not self._autonomous(agent):
                continue
            if self.decisions.in_flight(agent.name):
                continue
            if self._decision_due(now, solo.last_decision_s, self.goals[agent.name] is None):
                self._decide_solo(now, agent, solo)

    def _decide_shared(self, now: float, agents: list[RobotAgent]) -> None:
        assert self.merged is not None
        self._last_decision_s = now
        costmap = self.static_costmap.costmap
        assert costmap is not None
        robots = tuple(
            RobotSnapshot(a.name, a.working_pose, self.goals[a.name], self.goals[a.name] is None)
            for a in agents
        )
        view = ExplorationView(
            now_s=now,
            occupancy=self.merged.occupancy(),
            spec=self.merged.spec,
            costmap=costmap,
            robots=robots,
            allocator=self.allocator,
            blacklist=self.blacklist.snapshot(),
            sensor_range_m=self.settings.sensor_range_m,
        )
        self.decisions.submit(DeferredDecisions.SHARED, self.strategy, view)

    def _decide_solo(self, now: float, agent: RobotAgent, solo: SoloExploration) -> None:
        solo.last_decision_s = now
        costmap = solo.static.costmap
        if costmap is None:
            return
        occupancy, spec = agent.mapper.occupancy(), agent.mapper.spec
        if costmap.spec != spec:
            # the map grew at a scan since the last map update: the costmap must cover it too
            costmap = solo.static.update_from_map(occupancy, spec)
        goal = self.goals[agent.name]
        view = ExplorationView(
            now_s=now,
            occupancy=occupancy,
            spec=spec,
            costmap=costmap,
            robots=(RobotSnapshot(agent.name, agent.map_pose, goal, goal is None),),
            allocator=self.allocator,
            blacklist=solo.blacklist.snapshot(),
            sensor_range_m=self.settings.sensor_range_m,
        )
        self.decisions.submit(agent.name, self.strategy, view)

    def _apply_due_decisions(self, now: float) -> None:
        """Put into effect the decisions whose time has come."""
        for due in self.decisions.due(now):
            decision = due.decision
            self.stats.decisions += 1
            if due.key == DeferredDecisions.SHARED:
                self._apply(decision, self._exploring_merged(), self.blacklist, now)
                if decision.candidate_points is not None:
                    self.frontier_points = decision.candidate_points
                self._shared_complete = decision.complete
                continue
            agent = self.agent(due.key)
            if agent.solo is None:
                continue  # merged since: the shared decisions have it now
            exploring = {agent.name: agent} if self._autonomous(agent) else {}
            self._apply(decision, exploring, agent.solo.blacklist, now)
            agent.solo.complete = decision.complete

    def _exploring_merged(self) -> dict[str, RobotAgent]:
        """The robots on the merged map that exploration decides for now."""
        return {
            agent.name: agent
            for agent in self.agents
            if agent.solo is None
            and agent.name not in self.tasks.active
            and self._autonomous(agent)
        }

    def _autonomous(self, agent: RobotAgent) -> bool:
        """Neither teleoperated nor out of service (a robot not merged yet, which cannot take
        tasks, explores its own map whenever it is autonomous)."""
        return agent.name not in self.tasks.disabled and agent.name not in self.manual

    def _apply(
        self,
        decision: ExplorationDecision,
        agents: dict[str, RobotAgent],
        blacklist: GoalBlacklist,
        now: float,
    ) -> None:
        """Start or cancel the goals of ``agents`` as a decision says.

        Robots a decision names that are not in ``agents`` took other work since it was asked
        for. A goal that failed since (``blacklist`` has it now) is not tried again at once.
        """
        goals_xy = np.array([(goal.x, goal.y) for goal in decision.goals.values()])
        failed = blacklist.blocked(goals_xy, now)
        for (name, goal), failed_since in zip(decision.goals.items(), failed, strict=True):
            agent = agents.get(name)
            if agent is None or failed_since or self.traffic.is_yielding(name):
                continue
            self._drop_goal(name)
            agent.navigator.start(goal, now, agent.working_pose, _FRONTIER_GOAL)
            self.goals[name] = goal
            self.stats.goals_assigned += 1
        for name in decision.idle:
            agent = agents.get(name)
            if agent is None:
                continue
            if self.goals.get(name) is not None and not self.traffic.is_yielding(name):
                agent.navigator.cancel(now, "no frontier left for this robot")
                agent.navigator.status = NavStatus.IDLE
                self._drop_goal(name)

    def _finish_exploration(self, now: float) -> None:
        self.exploration_complete = True
        self.decisions.discard()
        logger.info("exploration complete at sim time %.1f s", now)
        if self.settings.serve_tasks:
            self.phase = MissionPhase.SERVING
            return
        if not self.settings.return_to_start:
            self.phase = MissionPhase.COMPLETE
            return
        self.phase = MissionPhase.RETURNING
        for agent in self.agents:
            start = agent.start_in_working_frame
            agent.navigator.start(start, now, agent.working_pose)
            self.goals[agent.name] = start
            self._returning.add(agent.name)

    def _drive(self, now: float) -> None:
        for agent in self.agents:
            if agent.name in self.manual and agent.name not in self.tasks.disabled:
                linear, angular = self.manual.velocity(agent.name, now)
                guarded = agent.guard(linear, angular, every_return=True)
                self.backend.command_velocity(agent.name, *guarded)
                continue
            costmap = agent.current_costmap()
            down = agent.name in self.tasks.disabled
            if costmap is None or not agent.navigator.active or down:
                self.backend.command_velocity(agent.name, 0.0, 0.0)
                continue
            linear, angular = agent.navigator.update(now, agent.working_pose, costmap, self._dt)
            self.backend.command_velocity(agent.name, *agent.guard(linear, angular))

    def _sample_coverage(self, now: float) -> None:
        self._last_coverage_s = now
        if self.reference is not None and self.merged is not None:
            coverage = self.reference.coverage(
                self.merged.observed, self.merged.spec, self.shared_frame_in_world
            )
            self.coverage.record(now, coverage)

    def _check_stop(self, now: float) -> None:
        if self.phase is MissionPhase.RETURNING and not self._returning:
            self.phase = MissionPhase.COMPLETE
        if (
            self.phase is MissionPhase.EXPLORING
            and self.reference is not None
            and self.settings.until_coverage < 1.0
            and self.coverage.latest >= self.settings.until_coverage
        ):
            self.phase = MissionPhase.COMPLETE
        if not self.done and now >= self.settings.max_sim_time_s:
            self.phase = MissionPhase.TIMED_OUT
        if self.done:
            for agent in self.agents:
                agent.navigator.cancel(now, "mission over")
                self.backend.command_velocity(agent.name, 0.0, 0.0)
            if self.reference is not None and self.merged is not None:
                self._sample_coverage(now)
