"""Regulated pure pursuit (Nav2 RPP): follow a path, slow near obstacles, stop when blocked."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.costmap.values import (
    MAX_NON_OBSTACLE,
    NO_INFORMATION,
)
from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.navigation.cost_probe import arc_collides, furthest_visible
from fleetd.core.navigation.path import cumulative_length, resample_polyline
from fleetd.core.navigation.path_probe import first_beyond, nearest_point, path_blocked

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap


@dataclass(frozen=True, slots=True)
class ControllerSettings:
    """Tuning of the regulated pure pursuit controller (names follow Nav2's RPP parameters).

    Attributes
    ----------
    max_linear_mps, max_angular_radps : float
        Speed limits, m/s and rad/s.
    lookahead_time_s : float
        Lookahead distance = speed x this time, clipped to [min_lookahead_m, max_lookahead_m].
    min_lookahead_m, max_lookahead_m : float
        Bounds of the lookahead distance, m.
    goal_tolerance_m : float
        Distance to the path's end at which the goal counts as reached, m.
    approach_slow_radius_m, min_approach_mps : float
        Within this remaining path length the speed falls linearly, not below the minimum.
    regulated_min_radius_m : float
        Turns tighter than this radius slow the robot proportionally.
    obstacle_slow_cost : int
        Costmap cost (0..252) above which the speed falls with the cost under the robot.
    collision_check_distance_m : float
        How far ahead along the path the costmap is checked for a block, m.
    rotate_to_heading_threshold_rad : float
        Rotate in place when the carrot is further off the heading than this, rad.
    collision_check_time_s : float
        How far ahead in time the commanded arc is checked against the costmap, s.
    rotate_gain : float
        Proportional gain of in-place rotation, 1/s.
    linear_accel_mps2 : float
        Limit on the change of the linear command, m/s^2.
    """

    max_linear_mps: float = 0.22
    max_angular_radps: float = 1.8
    lookahead_time_s: float = 2.0
    min_lookahead_m: float = 0.25
    max_lookahead_m: float = 0.9
    goal_tolerance_m: float = 0.15
    approach_slow_radius_m: float = 0.4
    min_approach_mps: float = 0.05
    regulated_min_radius_m: float = 0.9
    obstacle_slow_cost: int = 120
    collision_check_distance_m: float = 0.6
    rotate_to_heading_threshold_rad: float = 0.8
    collision_check_time_s: float = 1.0
    rotate_gain: float = 2.5
    linear_accel_mps2: float = 2.5


class FollowStatus(Enum):
    """What the controller concluded this cycle."""

    FOLLOWING = "following"
    ARRIVED = "arrived"
    BLOCKED = "blocked"
    NO_PATH = "no_path"


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """One control cycle's velocity command and status."""

    linear: float
    angular: float
    status: FollowStatus
    remaining_m: float


_PATH_SPACING_M = 0.05
_ALIGNED_RAD = 0.15
_MIN_CHECK_M = 0.3
_BLOCK_CHECK_START_M = 0.12
_CLOSEST_SEARCH_WINDOW = 60


class RegulatedPurePursuit:
    """A path follower for a differential-drive robot.

    Parameters
    ----------
    settings : ControllerSettings
        Tuning.
    """

    def __init__(self, settings: ControllerSettings | None = None) -> None:
        self.settings = settings or ControllerSettings()
        self._path = np.zeros((0, 2))
        self._arc = np.zeros(0)
        self._index = 0
        self._last_linear = 0.0

    @property
    def path(self) -> np.ndarray:
        """The (N, 2) path being followed, resampled at 5 cm."""
        return self._path

    @property
    def remaining_path(self) -> np.ndarray:
        """The (M, 2) part of the path still ahead of the robot, m."""
        return self._path[self._index :]

    def set_path(self, path_xy: np.ndarray) -> None:
        """Start following a new (N, 2) world path (m)."""
        self._path = np.ascontiguousarray(
            resample_polyline(np.asarray(path_xy, dtype=np.float64), _PATH_SPACING_M)
        )
        self._arc = np.ascontiguousarray(cumulative_length(self._path), dtype=np.float64)
        self._index = 0

    def clear(self) -> None:
        """Forget the path; the next cycle commands a stop."""
        self.set_path(np.zeros((0, 2)))
        self._last_linear = 0.0

    def compute(self, pose: Pose2D, costmap: Costmap, dt: float) -> ControlOutput:
        """Compute the velocity command for the current pose.

        Parameters
        ----------
        pose : Pose2D
            Robot pose in the costmap's frame.
        costmap : Costmap
            The latest costmap (for blocking and speed regulation).
        dt : float
            Control period, s (for acceleration limiting).
        """
        settings = self.settings
        if len(self._path) == 0:
            return self._stop(FollowStatus.NO_PATH, 0.0)
        self._advance_index(pose)
        remaining = float(self._arc[-1] - self._arc[self._index])
        end = self._path[-1]
        if math.hypot(end[0] - pose.x, end[1] - pose.y) <= settings.goal_tolerance_m:
            return self._stop(FollowStatus.ARRIVED, 0.0)
        if self._blocked_ahead(costmap):
            return self._stop(FollowStatus.BLOCKED, remaining)

        lookahead = _clamp(
            abs(self._last_linear) * settings.lookahead_time_s,
            settings.min_lookahead_m,
            settings.max_lookahead_m,
        )
        carrot = self._visible_carrot(pose, lookahead, costmap)
        dx, dy = carrot[0] - pose.x, carrot[1] - pose.y
        carrot_distance = math.hypot(dx, dy)
        cos_t, sin_t = math.cos(pose.theta), math.sin(pose.theta)
        local_x, local_y = cos_t * dx + sin_t * dy, -sin_t * dx + cos_t * dy
        bearing = math.atan2(local_y, local_x)
        if abs(bearing) > settings.rotate_to_heading_threshold_rad:
            return self._turn_in_place(bearing, remaining)

        distance_sq = max(local_x * local_x + local_y * local_y, 1e-9)
        curvature = 2.0 * local_y / distance_sq
        linear = settings.max_linear_mps
        if abs(curvature) > 1e-9:
            radius = 1.0 / abs(curvature)
            if radius < settings.regulated_min_radius_m:
                linear *= radius / settings.regulated_min_radius_m
        linear *= self._cost_scale(pose, costmap)
        if remaining < settings.approach_slow_radius_m:
            linear = min(
                linear,
                max(
                    settings.min_approach_mps,
                    settings.max_linear_mps * remaining / settings.approach_slow_radius_m,
                ),
            )
        max_change = settings.linear_accel_mps2 * dt
        linear = _clamp(linear, self._last_linear - max_change, self._last_linear + max_change)
        angular = linear * curvature
        if abs(angular) > settings.max_angular_radps:
            scale = settings.max_angular_radps / abs(angular)
            linear, angular = linear * scale, angular * scale
        # a carrot nearer than the lookahead (a bend, the path's end) also ends the check
        horizon = min(remaining, carrot_distance) if carrot_distance < lookahead else remaining
        if self._arc_collides(pose, linear, angular, costmap, horizon):
            # pure pursuit cuts corners: turn towards the carrot in place, or replan if aligned
            if abs(bearing) < _ALIGNED_RAD:
                return self._stop(FollowStatus.BLOCKED, remaining)
            return self._turn_in_place(bearing, remaining)
        self._last_linear = linear
        return ControlOutput(linear, angular, FollowStatus.FOLLOWING, remaining)

    # -- internals ------------------------------------------------------------------------------

    def _turn_in_place(self, bearing: float, remaining: float) -> ControlOutput:
        """Rotate towards a bearing (rad, robot frame) without moving forward."""
        self._last_linear = 0.0
        limit = self.settings.max_angular_radps
        angular = _clamp(self.settings.rotate_gain * bearing, -limit, limit)
        return ControlOutput(0.0, angular, FollowStatus.FOLLOWING, remaining)

    def _stop(self, status: FollowStatus, remaining: float) -> ControlOutput:
        self._last_linear = 0.0
        return ControlOutput(0.0, 0.0, status, remaining)

    def _advance_index(self, pose: Pose2D) -> None:
        self._index = nearest_point(self._path, self._index, _CLOSEST_SEARCH_WINDOW, pose.x, pose.y)

    def _visible_carrot(self, pose: Pose2D, lookahead: float, costmap: Costmap) -> np.ndarray:
        """The point the robot steers at: the first path point ``lookahead`` away or more, or
        the furthest path point before it that a straight line from the robot reaches without
        crossing an obstacle's inscribed cost.

        Pure pursuit cuts corners: where the path bends round a wall's end, the usual carrot
        lies behind the wall and every arc towards it runs into the wall. A nearer carrot that
        the robot can see keeps it on the path up to the bend, where it turns in place."""
        ahead = self._path[self._index :]
        last = first_beyond(self._path, self._index, pose.x, pose.y, lookahead) - self._index
        visible = furthest_visible(costmap, pose, ahead, last)
        return ahead[visible if visible >= 0 else last]

    def _arc_collides(
        self, pose: Pose2D, linear: float, angular: float, costmap: Costmap, horizon_m: float
    ) -> bool:
        """Nav2 RPP's collision check: would driving the command for ``collision_check_time_s``
        (and at least ``_MIN_CHECK_M`` of travel) bring the robot's centre into collision (by
        the rule of :mod:`~fleetd.core.navigation.cost_probe`)?

        The check stops ``horizon_m`` ahead, at the path's end or at a carrot nearer than the
        lookahead: the robot stops at the end and turns at such a carrot, so a wall just
        beyond either must not block the approach to it."""
        if abs(linear) < 1e-4:
            return False
        travel = max(abs(linear) * self.settings.collision_check_time_s, _MIN_CHECK_M)
        travel = min(travel, max(horizon_m, costmap.spec.resolution))
        return arc_collides(costmap, pose, linear, angular, travel)

    def _blocked_ahead(self, costmap: Costmap) -> bool:
        origin = self._arc[self._index]
        low = origin + _BLOCK_CHECK_START_M
        high = origin + self.settings.collision_check_distance_m
        return path_blocked(costmap, self._path, self._arc, low, high)

    def _cost_scale(self, pose: Pose2D, costmap: Costmap) -> float:
        row, col = costmap.spec.world_to_cell(pose.x, pose.y)
        if not costmap.spec.contains(row, col):
            return 1.0
        cost = int(costmap.cost[row, col])
        slow = self.settings.obstacle_slow_cost
        if cost == NO_INFORMATION or cost <= slow:
            return 1.0
        fraction = min(1.0, (cost - slow) / max(1, MAX_NON_OBSTACLE - slow))
        return 1.0 - 0.6 * fraction


def _clamp(value: float, low: float, high: float) -> float:
    """``value`` limited to ``[low, high]`` (``np.clip``'s rule: ``high`` wins if they cross)."""
    return float(min(max(value, low), high))


def heading_error(pose: Pose2D, target_theta: float) -> float:
    """Signed heading error (rad) from the pose's heading to a target heading."""
    return wrap_angle(target_theta - pose.theta)
