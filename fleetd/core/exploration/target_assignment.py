"""Pricing exploration targets per robot (distance, unknown area, hysteresis), allocating them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.allocation.protocol import Assignment
from fleetd.core.exploration.unknown_area import claimed_area_gains
from fleetd.core.geometry import Pose2D

if TYPE_CHECKING:
    from fleetd.core.exploration.protocol import ExplorationView


@dataclass(frozen=True, slots=True)
class TargetPricing:
    """How a strategy prices a (robot, target) pair.

    cost = ``distance_weight`` * traversable distance (m) - ``gain_weight`` * unknown area (m^2)
    within ``gain_radius_m`` of the target (0: the sensor range), less ``switch_margin_m`` for
    the target a robot already drives to (its goal within ``keep_radius_m``). A robot's goal is
    only sent again when it moved by ``goal_update_m`` or more. The allocator minimises the sum
    of ``cost ** assignment_exponent``; an exclusive one gets up to ``max_rounds`` rounds, so
    robots it left without a target share the taken ones.
    """

    distance_weight: float = 1.0
    gain_weight: float = 0.2
    gain_radius_m: float = 0.0
    keep_radius_m: float = 1.0
    switch_margin_m: float = 2.0
    goal_update_m: float = 0.5
    assignment_exponent: float = 2.0
    max_rounds: int = 2


@dataclass(frozen=True, slots=True)
class TargetChoice:
    """The outcome of :func:`assign_targets`.

    Attributes
    ----------
    goals : dict of str to Pose2D
        New goals, only for robots whose goal changes.
    idle : tuple of str
        Robots the allocator left without a target.
    """

    goals: dict[str, Pose2D]
    idle: tuple[str, ...]


def unknown_area_gains(view: ExplorationView, goals_rc: np.ndarray, radius_m: float) -> np.ndarray:
    """(R, C) float64 unknown area (m^2) in the square of half-side ``radius_m`` around each target.

    With an exclusive allocator, the area a target shares with another robot's current goal is
    taken off its gain for every robot but that one, so robots spread over regions.

    Parameters
    ----------
    view : ExplorationView
        The map, robots and allocator.
    goals_rc : (C, 2) int
        Target cells.
    radius_m : float
        Half-side of the window, m.
    """
    claims: dict[int, tuple[int, int]] = {}
    if getattr(view.allocator, "exclusive", True):
        for index, robot in enumerate(view.robots):
            if robot.goal is not None:
                row, col = view.spec.world_to_cell(robot.goal.x, robot.goal.y)
                claims[index] = (int(row), int(col))
    return claimed_area_gains(
        view.occupancy < 0, view.spec.resolution, goals_rc, radius_m, len(view.robots), claims
    )


def assign_targets(
    view: ExplorationView,
    goals_xy: np.ndarray,
    goals_rc: np.ndarray,
    distance: np.ndarray,
    pricing: TargetPricing,
) -> TargetChoice:
    """Price every (robot, target) pair and let the view's allocator choose.

    Parameters
    ----------
    view : ExplorationView
        Robots, map and allocator.
    goals_xy : (C, 2) float64, m
        Target positions (goal points).
    goals_rc : (C, 2) int
        Their cells.
    distance : (R, C) float64, m
        Traversable distance from each robot to each target, ``inf`` where unreachable (at least
        one finite).
    pricing : TargetPricing
        The weights.

    Returns
    -------
    TargetChoice
        New goals (facing away from the robot) and the robots left idle.
    """
    radius_m = pricing.gain_radius_m or view.sensor_range_m
    gains = unknown_area_gains(view, goals_rc, radius_m)
    cost = pricing.distance_weight * distance - pricing.gain_weight * gains
    current: dict[int, int] = {}
    for index, robot in enumerate(view.robots):
        if robot.goal is None or robot.needs_goal:
            continue
        gaps = np.hypot(goals_xy[:, 0] - robot.goal.x, goals_xy[:, 1] - robot.goal.y)
        nearest = int(np.argmin(gaps))
        if gaps[nearest] <= pricing.keep_radius_m:
            current[index] = nearest
            cost[index, nearest] -= pricing.switch_margin_m
    finite = np.isfinite(cost)
    cost = np.where(finite, cost - cost[finite].min() + 1.0, np.inf)
    exponent = max(1.0, pricing.assignment_exponent)
    assignments = _allocate(view, cost, list(range(len(cost))), exponent)
    if getattr(view.allocator, "exclusive", True):
        for _ in range(pricing.max_rounds - 1):
            placed = {a.robot for a in assignments}
            left = [row for row in range(len(cost)) if row not in placed and finite[row].any()]
            if not left:
                break
            taken = sorted({a.target for a in assignments})
            again = cost[left].copy()
            again[:, taken] += pricing.gain_weight * gains[np.ix_(left, taken)]
            assignments += _allocate(view, again, left, exponent)
    goals: dict[str, Pose2D] = {}
    assigned: set[str] = set()
    for assignment in assignments:
        robot = view.robots[assignment.robot]
        x, y = (float(v) for v in goals_xy[assignment.target])
        assigned.add(robot.name)
        if (
            current.get(assignment.robot) == assignment.target
            and robot.goal is not None
            and math.hypot(x - robot.goal.x, y - robot.goal.y) < pricing.goal_update_m
        ):
            continue
        goals[robot.name] = Pose2D(x, y, math.atan2(y - robot.pose.y, x - robot.pose.x))
    idle = tuple(robot.name for robot in view.robots if robot.name not in assigned)
    return TargetChoice(goals, idle)


def _allocate(
    view: ExplorationView, cost: np.ndarray, rows: list[int], exponent: float
) -> list[Assignment]:
    """The allocator's choice on ``cost ** exponent`` for robots ``rows``, in view rows."""
    return [
        Assignment(rows[a.robot], a.target, float(cost[a.robot, a.target]))
        for a in view.allocator.assign(cost**exponent)
    ]
