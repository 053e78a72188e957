"""Right of way between robots: when two block each other, the lower-priority one gives way.

Robots avoid each other through their costmaps, which is enough in rooms and wide corridors. In
a passage too narrow to pass, two robots meeting head-on would both stop and replan forever, so
once a robot has been stuck next to another for ``wait_s`` the one with the lower priority (the
higher index) drives to the nearest spot clear of the other's path, waits until the other has
gone by, then resumes its own goal.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.geometry import Pose2D
from fleetd.core.navigation.navigator import GoalOptions
from fleetd.core.navigation.result import NavStatus
from fleetd.core.planning.gridsearch import dijkstra_field

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.fleet.agent import RobotAgent

logger = logging.getLogger(__name__)


@dataclass(slots=True)
class _Yield:
    """A robot giving way to another."""

    other: str
    resume_goal: Pose2D | None
    started_s: float
    holding: bool = False
    resume_options: GoalOptions | None = None


_GIVE_WAY_GOAL = GoalOptions(relax_radius_m=0.0, max_recoveries=0)
"""A give-way spot is a short hop; if it fails the robot simply holds where it is."""


@dataclass(frozen=True, slots=True)
class TrafficSettings:
    """When and how robots give way.

    Attributes
    ----------
    wait_s : float
        A robot stuck this long with another within ``contact_m`` triggers a give-way, s.
    contact_m : float
        Centre distance under which the other robot may be the blocker (the costmap window), m.
    clearance_m : float
        How far from the other robot's path the yield spot must be, m.
    lookahead_m : float
        How much of the other robot's remaining path is kept clear, m.
    max_yield_s : float
        A give-way that takes longer than this ends and the robot resumes its goal, s.
    cooldown_s : float
        After a give-way between two robots ends, they do not start another for this long, s:
        if the keeper is still stuck, the yielder was not what blocked it, and the keeper's own
        progress checker and recoveries take over.
    """

    wait_s: float = 2.0
    contact_m: float = 3.2
    clearance_m: float = 0.45
    lookahead_m: float = 4.0
    max_yield_s: float = 30.0
    cooldown_s: float = 20.0


class TrafficManager:
    """Detects robots blocking each other and makes the lower-priority one give way."""

    def __init__(self, settings: TrafficSettings | None = None) -> None:
        self.settings = settings or TrafficSettings()
        self.yielding: dict[str, _Yield] = {}
        self.give_ways = 0
        self._cooldown_until: dict[tuple[str, str], float] = {}

    def is_yielding(self, name: str) -> bool:
        """True while the robot is driving to or waiting at a yield spot."""
        return name in self.yielding

    def redirect(self, name: str, goal: Pose2D | None, options: GoalOptions | None) -> bool:
        """Make a yielding robot resume ``goal`` (None: no goal) when its give-way ends.

        Returns False, changing nothing, when the robot is not giving way.
        """
        state = self.yielding.get(name)
        if state is None:
            return False
        state.resume_goal = goal
        state.resume_options = options
        return True

    def update(self, now_s: float, agents: list[RobotAgent]) -> None:
        """Start, progress and end give-ways; call once per control cycle before driving."""
        by_name = {agent.name: agent for agent in agents}
        priority = {agent.name: index for index, agent in enumerate(agents)}
        for name in list(self.yielding):
            self._progress(now_s, by_name[name], by_name[self.yielding[name].other])
        for agent in agents:
            if agent.name in self.yielding or not agent.merged:
                continue
            if agent.navigator.stuck_for(now_s) < self.settings.wait_s:
                continue
            other = self._nearest_merged(agent, agents)
            if other is None:
                continue
            yielder, keeper = sorted((agent, other), key=lambda a: priority[a.name], reverse=True)
            if self._cooldown_until.get((yielder.name, keeper.name), -1.0) > now_s:
                continue
            if yielder.name not in self.yielding:
                self._start(now_s, yielder, keeper)

    def _nearest_merged(self, agent: RobotAgent, agents: list[RobotAgent]) -> RobotAgent | None:
        pose = agent.working_pose
        best, best_distance = None, self.settings.contact_m
        for other in agents:
            if other is agent or not other.merged:
                continue
            distance = pose.distance_to(other.working_pose)
            if distance <= best_distance:
                best, best_distance = other, distance
        return best

    def _start(self, now_s: float, yielder: RobotAgent, keeper: RobotAgent) -> None:
        costmap = yielder.current_costmap()
        if costmap is None:
            return
        route = self._intended_route(keeper)
        spot = yield_spot(
            costmap,
            yielder.working_pose,
            keeper.working_pose,
            route,
            clearance_m=self.settings.clearance_m,
            lookahead_m=self.settings.lookahead_m,
        )
        resume = yielder.navigator.goal if yielder.navigator.active else None
        self.yielding[yielder.name] = _Yield(
            keeper.name, resume, now_s, resume_options=yielder.navigator.goal_options
        )
        self.give_ways += 1
        if spot is None:
            logger.debug("%s: no spot to give way to %s; waiting", yielder.name, keeper.name)
            yielder.navigator.cancel(now_s, f"giving way to {keeper.name}")
            self.yielding[yielder.name].holding = True
            return
        logger.debug("%s gives way to %s at %s", yielder.name, keeper.name, spot)
        yielder.navigator.start(spot, now_s, yielder.working_pose, _GIVE_WAY_GOAL)

    @staticmethod
    def _intended_route(keeper: RobotAgent) -> np.ndarray:
        """Where the keeper wants to go: its plan on the map without the other robots."""
        navigator, static = keeper.navigator, keeper.static_costmap
        if navigator.goal is None or static is None:
            return keeper.navigator.controller.remaining_path
        plan = navigator.planner.plan(static, keeper.working_pose, navigator.goal)
        return plan.path_xy if plan.ok else keeper.navigator.controller.remaining_path

    def _progress(self, now_s: float, yielder: RobotAgent, keeper: RobotAgent) -> None:
        state = self.yielding[yielder.name]
        navigator = yielder.navigator
        if not state.holding and navigator.status is not NavStatus.ACTIVE:
            state.holding = True
            navigator.status = NavStatus.IDLE
        keeper.navigator.hold(now_s)
        passed = not keeper.navigator.active or not _path_near(
            keeper.navigator.controller.remaining_path,
            yielder.working_pose,
            self.settings.clearance_m,
            self.settings.lookahead_m,
        )
        timed_out = now_s - state.started_s > self.settings.max_yield_s
        if (state.holding and passed) or timed_out:
            del self.yielding[yielder.name]
            self._cooldown_until[(yielder.name, keeper.name)] = now_s + self.settings.cooldown_s
            navigator.cancel(now_s, "give-way over")
            navigator.status = NavStatus.IDLE
            if state.resume_goal is not None:
                navigator.start(
                    state.resume_goal, now_s, yielder.working_pose, state.resume_options
                )


def _path_near(path_xy: np.ndarray, pose: Pose2D, clearance_m: float, lookahead_m: float) -> bool:
    """True when the first ``lookahead_m`` of a path pass within ``clearance_m`` of a pose."""
    if len(path_xy) == 0:
        return False
    steps = np.hypot(*np.diff(path_xy, axis=0).T) if len(path_xy) > 1 else np.zeros(0)
    ahead = path_xy[: 1 + int(np.searchsorted(np.cumsum(steps), lookahead_m))]
    return bool((np.hypot(ahead[:, 0] - pose.x, ahead[:, 1] - pose.y) < clearance_m).any())


def yield_spot(
    costmap: Costmap,
    yielder: Pose2D,
    keeper: Pose2D,
    keeper_path_xy: np.ndarray,
    *,
    clearance_m: float = 0.45,
    lookahead_m: float = 4.0,
    max_cost: int = 100,
    search_radius_m: float = 6.0,
) -> Pose2D | None:
    """The nearest reachable place for ``yielder`` that is clear of ``keeper`` and its path.

    Parameters
    ----------
    costmap : Costmap
        The yielder's costmap (the keeper is in it as an obstacle).
    yielder, keeper : Pose2D
        The two robots.
    keeper_path_xy : (M, 2) float64
        The keeper's remaining path, m (may be empty).
    clearance_m : float
        Minimum distance of the spot from the keeper and the first ``lookahead_m`` of its path.
    max_cost : int
        Highest costmap cost of a spot: keeps the waiting robot well away from walls.
    search_radius_m : float
        Only spots within this traversable distance of the yielder are considered, m: the
        search covers a window of the costmap, not the whole map.

    Returns
    -------
    Pose2D or None
        The spot (facing the yielder's current heading), or None when no reachable cell is clear.
    """
    spec = costmap.spec
    row, col = spec.world_to_cell(yielder.x, yielder.y)
    if not spec.contains(row, col):
        return None
    # a path of length <= search_radius_m stays inside this square
    half = math.ceil(search_radius_m / spec.resolution) + 1
    row0, col0 = max(0, int(row) - half), max(0, int(col) - half)
    cost = costmap.planning_cost()[row0 : int(row) + half + 1, col0 : int(col) + half + 1]
    source = np.array([[int(row) - row0, int(col) - col0]])
    field = dijkstra_field(cost, source, spec.resolution, 0.0, max_cost=search_radius_m)
    reach = np.isfinite(field) & (cost <= max_cost)
    rows, cols = np.nonzero(reach)
    if len(rows) == 0:
        return None
    field = field[rows, cols]
    rows, cols = rows + row0, cols + col0
    x, y = spec.cell_to_world(rows, cols)
    guarded = np.array([[keeper.x, keeper.y]])
    if len(keeper_path_xy):
        steps = np.hypot(*np.diff(keeper_path_xy, axis=0).T) if len(keeper_path_xy) > 1 else []
        cut = 1 + int(np.searchsorted(np.cumsum(steps), lookahead_m))
        guarded = np.vstack((guarded, keeper_path_xy[:cut:4]))
    clear = np.ones(len(rows), dtype=bool)
    for gx, gy in guarded:
        clear &= np.hypot(x - gx, y - gy) >= clearance_m
    if not clear.any():
        return None
    distances = field[clear]
    best = int(np.argmin(distances))
    if not math.isfinite(distances[best]):
        return None
    return Pose2D(float(x[clear][best]), float(y[clear][best]), yielder.theta)
