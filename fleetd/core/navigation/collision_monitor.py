"""A last line of defence on raw LiDAR points, between the navigator and the wheels.

Like Nav2's collision_monitor in its ``approach`` mode: the commanded twist is rolled forward
for ``time_before_collision_s``; if the robot's body would come within ``margin_m`` of a laser
return on the way (and closer than it is now), the twist is scaled down so the predicted
contact stays at least that far ahead, down to a stop. Rotating in place never moves the body
of a round robot, and motion away from a close point is always allowed, so the monitor cannot
trap the robot. Costmaps plan around obstacles; the monitor covers what they miss: an obstacle
that moved since the last costmap update, or another robot whose position is not known (before
its map is merged).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D


@dataclass(frozen=True, slots=True)
class CollisionMonitorSettings:
    """How close the body may come to a laser return, and how far ahead to look.

    Attributes
    ----------
    footprint_radius_m : float
        Radius of the robot's round footprint, m.
    margin_m : float
        Extra clearance kept between the footprint and any return, m.
    time_before_collision_s : float
        The twist is slowed so a predicted contact is never nearer in time than this, s.
    time_step_s : float
        Step of the forward roll-out, s.
    """

    footprint_radius_m: float = 0.105
    margin_m: float = 0.05
    time_before_collision_s: float = 1.0
    time_step_s: float = 0.1

    def __post_init__(self) -> None:
        if not (self.footprint_radius_m > 0.0 and self.margin_m >= 0.0):
            raise ValueError(
                f"need footprint_radius_m > 0 and margin_m >= 0, got "
                f"{self.footprint_radius_m}, {self.margin_m}"
            )
        if not 0.0 < self.time_step_s <= self.time_before_collision_s:
            raise ValueError(
                f"need 0 < time_step_s <= time_before_collision_s, got "
                f"{self.time_step_s}, {self.time_before_collision_s}"
            )


def rollout(linear: float, angular: float, times_s: np.ndarray) -> np.ndarray:
    """``(K, 2)`` body-centre positions (m, robot frame at t = 0) under a constant twist."""
    if abs(angular) < 1e-9:
        return np.column_stack((linear * times_s, np.zeros_like(times_s)))
    radius = linear / angular
    heading = angular * times_s
    return np.column_stack((radius * np.sin(heading), radius * (1.0 - np.cos(heading))))


def points_in_body_frame(points_xy: np.ndarray, pose: Pose2D) -> np.ndarray:
    """``(N, 2)`` points given in the frame of ``pose`` expressed in the robot's own frame."""
    cos_t, sin_t = math.cos(pose.theta), math.sin(pose.theta)
    dx = points_xy[:, 0] - pose.x
    dy = points_xy[:, 1] - pose.y
    return np.column_stack((cos_t * dx + sin_t * dy, -sin_t * dx + cos_t * dy))


def limit_twist(
    linear: float,
    angular: float,
    points_xy: np.ndarray,
    settings: CollisionMonitorSettings,
) -> tuple[float, float]:
    """The commanded twist, slowed so the body keeps clear of the given points.

    Parameters
    ----------
    linear, angular : float
        Commanded twist, m/s and rad/s (REP-103: x forward, CCW positive).
    points_xy : (N, 2) float
        Laser returns in the robot frame, m.
    settings : CollisionMonitorSettings
        Footprint, margin and look-ahead.

    Returns
    -------
    (float, float)
        ``(linear, angular)`` scaled by one factor in [0, 1]: 1 when nothing is in the way,
        ``(t_contact - step) / time_before_collision`` when a contact is predicted at
        ``t_contact``, 0 when the very next step would already be too close.
    """
    if linear == 0.0 or len(points_xy) == 0:
        return linear, angular
    clearance = settings.footprint_radius_m + settings.margin_m
    horizon = settings.time_before_collision_s
    reach = clearance + abs(linear) * horizon
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    points = points[np.hypot(points[:, 0], points[:, 1]) <= reach]
    if len(points) == 0:
        return linear, angular
    now = float(np.hypot(points[:, 0], points[:, 1]).min())
    steps = math.ceil(horizon / settings.time_step_s - 1e-9)
    times = settings.time_step_s * np.arange(1, steps + 1)
    centres = rollout(linear, angular, times)
    gaps = np.hypot(
        centres[:, None, 0] - points[None, :, 0], centres[:, None, 1] - points[None, :, 1]
    ).min(axis=1)
    # a contact: inside the clearance and closer than now (moving away is always allowed)
    contact = np.flatnonzero(gaps < min(clearance, now))
    if len(contact) == 0:
        return linear, angular
    scale = max(0.0, (times[contact[0]] - settings.time_step_s) / horizon)
    return linear * scale, angular * scale
