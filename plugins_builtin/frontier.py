"""The `frontier` exploration strategy: frontier clusters scored by traversable distance and gain.

Each robot's distance field over the merged costmap gives its traversable distance to every
frontier goal at once; cost = distance_weight * distance - gain_weight * frontier length, and the
allocator plugin assigns robots to goals. Robots keep their goal while its frontier lives
(hysteresis), frontiers near another robot's goal lose gain, failed goals are blacklisted.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from fleetd.core.exploration.frontiers import Frontier, detect_frontiers
from fleetd.core.exploration.protocol import ExplorationDecision, ExplorationView
from fleetd.core.geometry import Pose2D
from fleetd.core.planning.gridsearch import dijkstra_field
from fleetd.plugins import hookimpl

_DEFAULTS: dict[str, float] = {
    "min_frontier_cells": 8,
    "distance_weight": 1.0,
    "gain_weight": 0.5,
    "goal_keep_radius_m": 0.6,
    "claim_radius_m": 2.5,
    "claim_discount": 0.8,
}


class FrontierStrategy:
    """Frontier-based exploration (Yamauchi 1997; explore_lite's cost; allocator-coordinated)."""

    name = "frontier"

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = dict(options or {})
        unknown = sorted(set(options) - set(_DEFAULTS))
        if unknown:
            raise ValueError(
                f"frontier: unknown option {unknown[0]!r}; valid: {', '.join(sorted(_DEFAULTS))}"
            )
        settings = {**_DEFAULTS, **options}
        self.min_frontier_cells = int(settings["min_frontier_cells"])
        self.distance_weight = float(settings["distance_weight"])
        self.gain_weight = float(settings["gain_weight"])
        self.goal_keep_radius_m = float(settings["goal_keep_radius_m"])
        self.claim_radius_m = float(settings["claim_radius_m"])
        self.claim_discount = float(settings["claim_discount"])

    def decide(self, view: ExplorationView) -> ExplorationDecision:
        """Detect frontiers and assign robots that need a goal (or lost theirs) to them."""
        passable = view.costmap.passable()
        frontiers = detect_frontiers(
            view.occupancy, view.spec, passable, min_cells=self.min_frontier_cells
        )
        if frontiers:
            goals_xy = np.array([frontier.goal_xy for frontier in frontiers])
            frontiers = [
                f
                for f, blocked in zip(
                    frontiers, view.blacklist.blocked(goals_xy, view.now_s), strict=True
                )
                if not blocked
            ]
        points = np.array([f.goal_xy for f in frontiers]).reshape(-1, 2)
        if not frontiers or not view.robots:
            return ExplorationDecision(
                idle=tuple(r.name for r in view.robots), complete=True, candidate_points=points
            )

        distance = self._distance_matrix(view, frontiers)
        reachable_any = np.isfinite(distance).any(axis=0)
        if not reachable_any.any():
            return ExplorationDecision(
                idle=tuple(r.name for r in view.robots),
                complete=True,
                candidates=len(frontiers),
                candidate_points=points,
            )

        keep, claimed = self._kept_goals(view, frontiers)
        gain_m = np.array([f.size_cells for f in frontiers]) * view.spec.resolution
        for index in claimed.values():
            near = np.hypot(*(points - points[index]).T) <= self.claim_radius_m
            gain_m[near] *= 1.0 - self.claim_discount
        cost = self.distance_weight * distance - self.gain_weight * gain_m[None, :]
        finite = np.isfinite(cost)
        cost = np.where(finite, cost - cost[finite].min() + 1.0, np.inf)

        taken = set(claimed.values())
        rows = [i for i, robot in enumerate(view.robots) if robot.name not in keep]
        cols = [j for j in range(len(frontiers)) if j not in taken]
        goals: dict[str, Pose2D] = {}
        assigned: set[str] = set()
        if rows and cols:
            sub = cost[np.ix_(rows, cols)]
            for assignment in view.allocator.assign(sub):
                robot = view.robots[rows[assignment.robot]]
                frontier = frontiers[cols[assignment.target]]
                goals[robot.name] = _goal_pose(robot.pose, frontier)
                assigned.add(robot.name)
        idle = tuple(r.name for r in view.robots if r.name not in assigned and r.name not in keep)
        return ExplorationDecision(
            goals=goals,
            idle=idle,
            complete=False,
            candidates=len(frontiers),
            candidate_points=points,
        )

    def _distance_matrix(self, view: ExplorationView, frontiers: list[Frontier]) -> np.ndarray:
        """(R, F) traversable distance (m) from each robot to each goal; inf if unreachable."""
        planning_cost = view.costmap.planning_cost()
        goal_rows = np.array([f.goal_rc[0] for f in frontiers])
        goal_cols = np.array([f.goal_rc[1] for f in frontiers])
        distance = np.full((len(view.robots), len(frontiers)), np.inf)
        for index, robot in enumerate(view.robots):
            row, col = view.spec.world_to_cell(robot.pose.x, robot.pose.y)
            if not view.spec.contains(row, col):
                continue
            field = dijkstra_field(
                planning_cost, np.array([[int(row), int(col)]]), view.spec.resolution, 0.0
            )
            distance[index] = field[goal_rows, goal_cols]
        return distance

    def _kept_goals(
        self, view: ExplorationView, frontiers: list[Frontier]
    ) -> tuple[set[str], dict[str, int]]:
        """Robots that keep their current goal (its frontier still exists), and which frontier."""
        keep: set[str] = set()
        claimed: dict[str, int] = {}
        for robot in view.robots:
            if robot.goal is None or robot.needs_goal:
                continue
            for index, frontier in enumerate(frontiers):
                if _same_goal(robot.goal, frontier, self.goal_keep_radius_m):
                    keep.add(robot.name)
                    claimed[robot.name] = index
                    break
        return keep, claimed


def _same_goal(goal: Pose2D, frontier: Frontier, radius_m: float) -> bool:
    return math.hypot(goal.x - frontier.goal_xy[0], goal.y - frontier.goal_xy[1]) <= radius_m


def _goal_pose(robot_pose: Pose2D, frontier: Frontier) -> Pose2D:
    """Goal at the frontier cell, facing from the robot towards the frontier's centroid."""
    heading = math.atan2(
        frontier.centroid_xy[1] - frontier.goal_xy[1], frontier.centroid_xy[0] - frontier.goal_xy[0]
    )
    if not math.isfinite(heading):
        heading = robot_pose.theta
    return Pose2D(frontier.goal_xy[0], frontier.goal_xy[1], heading)


@hookimpl
def fleetd_register_exploration_strategies(register):
    """Register the `frontier` strategy."""
    register("frontier", FrontierStrategy)
