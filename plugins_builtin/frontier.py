"""The `frontier` exploration strategy: frontier clusters scored by traversable distance and gain.

Each robot's distance field over the merged costmap gives its traversable distance to every
frontier goal at once; cost = distance_weight * distance - gain_weight * frontier length (m)
- area_gain_weight * unknown area (m^2) within area_radius_m of the goal (a square window,
from a summed-area table), and the allocator plugin assigns robots to frontiers. The area term
prices what a robot would see there, not only how wide the opening is: with an exclusive
allocator, the unknown area around another robot's goal is taken off a frontier's gain for
everyone else, so robots spread over regions rather than over the pieces of one opening
(25 m office, 4 robots, close starts, seeds 0-4: T99 median 512 s -> 428 s).

Hysteresis: a robot whose frontier still exists gets ``switch_margin_m`` off that frontier's
cost, so it only switches for a clearly better one, and it follows the frontier as it recedes.
Frontiers near another robot's goal lose ``claim_discount`` of their length gain; failed goals
are blacklisted by the mission.

Frontiers longer than ``max_frontier_length_m`` (0: no limit) are split into runs so an exclusive
allocator can send two robots to one long opening; robots such an allocator leaves without a
frontier (fewer frontiers than robots) get a second round, so at most two robots share one.
Frontiers of fewer than ``min_frontier_cells`` cells (0.4 m by default) are ignored. A larger
minimum (explore_lite's 0.75 m) saves the tail spent on pockets of ragged walls, but the
doorway of a start room seen at a slant can be shorter than that, and exploration then ends
before it began (25 m office, seed 3, 2 robots: complete at 28 s with 5.6 % coverage).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from fleetd.core.allocation.protocol import Assignment
from fleetd.core.exploration.frontiers import Frontier, detect_frontiers
from fleetd.core.exploration.protocol import ExplorationDecision, ExplorationView, RobotSnapshot
from fleetd.core.exploration.unknown_area import overlap_counts, summed_area, window_counts
from fleetd.core.geometry import Pose2D
from fleetd.core.planning.coarse_distance import distance_matrix
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options

_DEFAULTS: dict[str, float] = {
    "min_frontier_cells": 8,
    "distance_weight": 1.0,
    "gain_weight": 0.5,
    "keep_radius_m": 1.0,
    "switch_margin_m": 2.0,
    "goal_update_m": 0.5,
    "claim_radius_m": 2.5,
    "claim_discount": 0.8,
    "distance_coarsening": 3,
    "max_frontier_length_m": 4.0,
    "area_gain_weight": 0.6,
    "area_radius_m": 2.0,
}


class FrontierStrategy:
    """Frontier-based exploration (Yamauchi 1997; explore_lite's cost; allocator-coordinated)."""

    name = "frontier"

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = checked_options("frontier", options, _DEFAULTS)
        settings = {**_DEFAULTS, **options}
        for key, value in settings.items():
            if not isinstance(value, int | float) or isinstance(value, bool) or value < 0:
                raise ValueError(f"frontier: option {key!r} must be a number >= 0, got {value!r}")
        self.min_frontier_cells = int(settings["min_frontier_cells"])
        self.distance_weight = float(settings["distance_weight"])
        self.gain_weight = float(settings["gain_weight"])
        self.keep_radius_m = float(settings["keep_radius_m"])
        self.switch_margin_m = float(settings["switch_margin_m"])
        self.goal_update_m = float(settings["goal_update_m"])
        self.claim_radius_m = float(settings["claim_radius_m"])
        self.claim_discount = float(settings["claim_discount"])
        self.distance_coarsening = max(1, int(settings["distance_coarsening"]))
        self.max_frontier_length_m = float(settings["max_frontier_length_m"]) or math.inf
        self.area_gain_weight = float(settings["area_gain_weight"])
        self.area_radius_m = float(settings["area_radius_m"])

    def decide(self, view: ExplorationView) -> ExplorationDecision:
        """Detect frontiers and (re)assign every robot to one."""
        found = detect_frontiers(
            view.occupancy,
            view.spec,
            view.costmap.passable(),
            min_cells=self.min_frontier_cells,
            max_length_m=self.max_frontier_length_m,
        )
        goals_xy = np.array([f.goal_xy for f in found]).reshape(-1, 2)
        blocked = view.blacklist.blocked(goals_xy, view.now_s)
        # places that failed a few times are given up; ones that failed recently wait
        waiting = bool((blocked & ~view.blacklist.abandoned(goals_xy)).any())
        frontiers = [f for f, out in zip(found, blocked, strict=True) if not out]
        points = goals_xy[~blocked]
        everyone = tuple(robot.name for robot in view.robots)
        if not frontiers or not view.robots:
            return ExplorationDecision(idle=everyone, complete=not waiting, candidate_points=points)
        distance = self._distance_matrix(view, frontiers)
        if not np.isfinite(distance).any():
            return ExplorationDecision(
                idle=everyone,
                complete=not waiting,
                candidates=len(frontiers),
                candidate_points=points,
            )

        current = self._current_frontiers(view.robots, frontiers)
        cost = self.distance_weight * distance - self.gain_weight * self._gains(
            view, frontiers, points
        )
        if self.area_gain_weight > 0.0:
            cost -= self.area_gain_weight * self._area_gains(view, frontiers)
        for robot_index, frontier_index in current.items():
            cost[robot_index, frontier_index] -= self.switch_margin_m
        finite = np.isfinite(cost)
        cost = np.where(finite, cost - cost[finite].min() + 1.0, np.inf)

        goals: dict[str, Pose2D] = {}
        assigned: set[str] = set()
        for assignment in self._assign(view, cost, frontiers):
            robot = view.robots[assignment.robot]
            frontier = frontiers[assignment.target]
            assigned.add(robot.name)
            goal = _goal_pose(frontier)
            unchanged = (
                current.get(assignment.robot) == assignment.target
                and robot.goal is not None
                and math.hypot(goal.x - robot.goal.x, goal.y - robot.goal.y) < self.goal_update_m
            )
            if not unchanged:
                goals[robot.name] = goal
        idle = tuple(name for name in everyone if name not in assigned)
        return ExplorationDecision(
            goals=goals,
            idle=idle,
            complete=False,
            candidates=len(frontiers),
            candidate_points=points,
        )

    def _assign(
        self, view: ExplorationView, cost: np.ndarray, frontiers: list[Frontier]
    ) -> list[Assignment]:
        """The allocator's assignment; robots an exclusive one left out get a second round.

        With more robots than frontiers an exclusive allocator leaves robots idle; each of them
        is better off heading for the unexplored side of a frontier another robot has than
        waiting. The second round runs the allocator again for those robots alone, on costs
        where the taken frontiers have lost ``claim_discount`` of their gain.
        """
        first = view.allocator.assign(cost)
        if not getattr(view.allocator, "exclusive", True):
            return first
        placed = {assignment.robot for assignment in first}
        left = [
            row for row in range(len(cost)) if row not in placed and np.isfinite(cost[row]).any()
        ]
        if not left:
            return first
        taken = sorted({assignment.target for assignment in first})
        again = cost[left].copy()
        gains = np.array([frontiers[t].size_cells for t in taken]) * view.spec.resolution
        again[:, taken] += self.gain_weight * self.claim_discount * gains
        second = [
            Assignment(left[a.robot], a.target, float(cost[left[a.robot], a.target]))
            for a in view.allocator.assign(again)
        ]
        return first + second

    def _distance_matrix(self, view: ExplorationView, frontiers: list[Frontier]) -> np.ndarray:
        """(R, F) traversable distance (m) from each robot to each goal; inf if unreachable.

        Distances come from a coarsened costmap; a robot that reaches no goal there is checked
        again at full resolution, so coarsening never ends exploration early."""
        return distance_matrix(
            view.costmap,
            [(robot.pose.x, robot.pose.y) for robot in view.robots],
            np.array([f.goal_rc for f in frontiers]),
            factor=self.distance_coarsening,
        )

    def _current_frontiers(
        self, robots: tuple[RobotSnapshot, ...], frontiers: list[Frontier]
    ) -> dict[int, int]:
        """Robot index -> index of the frontier its current goal still belongs to."""
        current: dict[int, int] = {}
        for robot_index, robot in enumerate(robots):
            if robot.goal is None or robot.needs_goal:
                continue
            gaps = [frontier.distance_to(robot.goal.x, robot.goal.y) for frontier in frontiers]
            nearest = int(np.argmin(gaps))
            if gaps[nearest] <= self.keep_radius_m:
                current[robot_index] = nearest
        return current

    def _gains(
        self, view: ExplorationView, frontiers: list[Frontier], points: np.ndarray
    ) -> np.ndarray:
        """(R, F) information gain, m of frontier, discounted near other robots' goals."""
        base = np.array([f.size_cells for f in frontiers], dtype=np.float64) * view.spec.resolution
        gains = np.tile(base, (len(view.robots), 1))
        if not getattr(view.allocator, "exclusive", True):
            return gains  # an uncoordinated baseline knows nothing of the other robots' goals
        for index, robot in enumerate(view.robots):
            if robot.goal is None:
                continue
            near = np.hypot(points[:, 0] - robot.goal.x, points[:, 1] - robot.goal.y)
            claimed = near <= self.claim_radius_m
            others = np.arange(len(view.robots)) != index
            gains[np.ix_(others, claimed)] *= 1.0 - self.claim_discount
        return gains

    def _area_gains(self, view: ExplorationView, frontiers: list[Frontier]) -> np.ndarray:
        """(R, F) unknown area (m^2) around each frontier goal, less what lies around the
        other robots' goals (for coordinated allocators)."""
        table = summed_area(view.occupancy < 0)
        half = max(1, round(self.area_radius_m / view.spec.resolution))
        goals_rc = np.array([f.goal_rc for f in frontiers])
        cell_area = view.spec.resolution**2
        area = window_counts(table, goals_rc, half).astype(np.float64) * cell_area
        gains = np.tile(area, (len(view.robots), 1))
        if not getattr(view.allocator, "exclusive", True):
            return gains
        claimed = [
            (index, robot.goal) for index, robot in enumerate(view.robots) if robot.goal is not None
        ]
        if not claimed:
            return gains
        goal_xy = np.array([(goal.x, goal.y) for _, goal in claimed])
        rows, cols = view.spec.world_to_cell(goal_xy[:, 0], goal_xy[:, 1])
        shared = overlap_counts(table, goals_rc, np.column_stack((rows, cols)), half) * cell_area
        for column, (owner, _) in enumerate(claimed):
            others = np.arange(len(view.robots)) != owner
            gains[others] -= shared[:, column]
        return np.maximum(gains, 0.0)


def _goal_pose(frontier: Frontier) -> Pose2D:
    """Goal at the frontier's goal cell, facing the cluster's centroid."""
    heading = math.atan2(
        frontier.centroid_xy[1] - frontier.goal_xy[1], frontier.centroid_xy[0] - frontier.goal_xy[0]
    )
    return Pose2D(frontier.goal_xy[0], frontier.goal_xy[1], heading)


@hookimpl
def fleetd_register_exploration_strategies(register):
    """Register the `frontier` strategy."""
    register("frontier", FrontierStrategy)
