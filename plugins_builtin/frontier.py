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
Frontiers near another robot's goal lose ``claim_discount`` of their length gain (and the area
the goals share); a place has one owner, the robot nearest its goal, and only goals still on a
frontier claim (:mod:`fleetd.core.exploration.claims`): mutual claims made two robots with close
goals leave them and come back every other decision (seed 3: T99 556 s -> 480 s). Failed goals
are blacklisted by the mission.

The allocator minimises the sum of ``cost ** assignment_exponent`` (costs shifted to >= 1): with
2 it is a smooth min-max, so no robot is sent across the map while another takes two near
goals; a per-robot allocator's choices do not change (seeds 0-4: mean T99 476 s -> 463 s).

Frontiers longer than ``max_frontier_length_m`` (0: no limit) are split into runs so an exclusive
allocator can send two robots to one long opening; robots such an allocator leaves without a
frontier (fewer frontiers than robots) get further rounds, up to ``max_rounds`` in all, so at
most ``max_rounds`` robots share one.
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
from fleetd.core.exploration.claims import exclusive_claims
from fleetd.core.exploration.frontiers import Frontier, detect_frontiers
from fleetd.core.exploration.protocol import ExplorationDecision, ExplorationView, RobotSnapshot
from fleetd.core.exploration.unknown_area import claimed_area_gains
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
    "assignment_exponent": 2.0,
    "max_rounds": 2,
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
        self.assignment_exponent = max(1.0, float(settings["assignment_exponent"]))
        self.max_rounds = max(1, int(settings["max_rounds"]))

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
        claims = self._claims(view, current, distance)
        cost = self.distance_weight * distance - self.gain_weight * self._gains(
            view, frontiers, points, claims
        )
        if self.area_gain_weight > 0.0:
            cost -= self.area_gain_weight * self._area_gains(view, frontiers, claims)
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
        """The allocator's assignment; robots an exclusive one left out get further rounds.

        ``cost`` is (R, F), >= 1 where finite. The allocator sees ``cost ** assignment_exponent``.
        With more robots than frontiers an exclusive allocator leaves robots idle; each of them
        is better off heading for the unexplored side of a frontier another robot has than
        waiting. Each further round runs the allocator again for the robots still left alone, on
        costs where the taken frontiers have lost ``claim_discount`` of their gain, until every
        robot that reaches a frontier has one (or ``max_rounds`` rounds).
        """
        assignments = self._allocate(view, cost, list(range(len(cost))))
        if not getattr(view.allocator, "exclusive", True):
            return assignments
        lengths = np.array([f.size_cells for f in frontiers]) * view.spec.resolution
        for _ in range(self.max_rounds - 1):
            placed = {assignment.robot for assignment in assignments}
            left = [
                row
                for row in range(len(cost))
                if row not in placed and np.isfinite(cost[row]).any()
            ]
            if not left:
                break
            taken = sorted({assignment.target for assignment in assignments})
            again = cost[left].copy()
            again[:, taken] += self.gain_weight * self.claim_discount * lengths[taken]
            assignments += self._allocate(view, again, left, cost)
        return assignments

    def _allocate(
        self,
        view: ExplorationView,
        cost: np.ndarray,
        rows: list[int],
        reported: np.ndarray | None = None,
    ) -> list[Assignment]:
        """Run the allocator on ``cost ** assignment_exponent`` for robots ``rows`` of the view;
        the assignments name view rows and carry ``reported`` (default ``cost``) entries."""
        reported = cost if reported is None else reported
        return [
            Assignment(rows[a.robot], a.target, float(reported[rows[a.robot], a.target]))
            for a in view.allocator.assign(cost**self.assignment_exponent)
        ]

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

    def _claims(
        self, view: ExplorationView, current: dict[int, int], distance: np.ndarray
    ) -> dict[int, tuple[float, float]]:
        """Robot index -> goal (m) of the robots whose goal claims its surroundings.

        Only a coordinated (exclusive) allocator uses claims. A robot claims only while its
        goal is on a frontier, and one place has one owner (:func:`exclusive_claims`).
        """
        if not getattr(view.allocator, "exclusive", True) or not current:
            return {}
        # a robot has a current frontier only while it has a goal
        owners = [index for index in current if view.robots[index].goal is not None]
        goals = [view.robots[index].goal for index in owners]
        goals_xy = np.array([(goal.x, goal.y) for goal in goals if goal is not None])
        to_go = np.array([distance[i, current[i]] for i in owners])
        kept = exclusive_claims(goals_xy, to_go, self.claim_radius_m)
        return {
            owner: (float(x), float(y))
            for owner, (x, y), keep in zip(owners, goals_xy, kept, strict=True)
            if keep
        }

    def _gains(
        self,
        view: ExplorationView,
        frontiers: list[Frontier],
        points: np.ndarray,
        claims: dict[int, tuple[float, float]],
    ) -> np.ndarray:
        """(R, F) information gain, m of frontier, discounted near other robots' claims."""
        base = np.array([f.size_cells for f in frontiers], dtype=np.float64) * view.spec.resolution
        gains = np.tile(base, (len(view.robots), 1))
        for index, (goal_x, goal_y) in claims.items():
            near = np.hypot(points[:, 0] - goal_x, points[:, 1] - goal_y)
            claimed = near <= self.claim_radius_m
            others = np.arange(len(view.robots)) != index
            gains[np.ix_(others, claimed)] *= 1.0 - self.claim_discount
        return gains

    def _area_gains(
        self,
        view: ExplorationView,
        frontiers: list[Frontier],
        claims: dict[int, tuple[float, float]],
    ) -> np.ndarray:
        """(R, F) unknown area (m^2) around each frontier goal, less what lies around the
        other robots' claimed goals."""
        goals_rc = np.array([f.goal_rc for f in frontiers])
        claimed_rc = {
            owner: tuple(int(v) for v in view.spec.world_to_cell(x, y))
            for owner, (x, y) in claims.items()
        }
        return claimed_area_gains(
            view.occupancy < 0,
            view.spec.resolution,
            goals_rc,
            self.area_radius_m,
            len(view.robots),
            claimed_rc,
        )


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
