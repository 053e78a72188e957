"""Differential-drive kinematics: wheel speeds from body twists and odometry from wheel turns."""

from __future__ import annotations

import math
from dataclasses import dataclass

from fleetd.core.geometry import Pose2D, wrap_angle


@dataclass(frozen=True, slots=True)
class DiffDriveGeometry:
    """Wheel geometry and limits of a differential-drive base (turtlebot3 burger defaults).

    Attributes
    ----------
    wheel_radius_m, wheel_separation_m : float
        Wheel radius and the distance between the two wheel contact points, m.
    max_linear_mps, max_angular_radps : float
        Speed limits of the body, m/s and rad/s.
    """

    wheel_radius_m: float = 0.033
    wheel_separation_m: float = 0.160
    max_linear_mps: float = 0.22
    max_angular_radps: float = 2.84

    def clamp_twist(self, linear: float, angular: float) -> tuple[float, float]:
        """Clip a body twist to the speed limits, m/s and rad/s."""
        return (
            max(-self.max_linear_mps, min(self.max_linear_mps, linear)),
            max(-self.max_angular_radps, min(self.max_angular_radps, angular)),
        )

    def wheel_speeds(self, linear: float, angular: float) -> tuple[float, float]:
        """Return (left, right) wheel angular velocities, rad/s, for a body twist."""
        half = 0.5 * self.wheel_separation_m * angular
        return (linear - half) / self.wheel_radius_m, (linear + half) / self.wheel_radius_m


def wheel_increment_to_body(
    delta_left_rad: float, delta_right_rad: float, geometry: DiffDriveGeometry
) -> tuple[float, float]:
    """Return (distance m, rotation rad) of the body for one step's wheel rotations."""
    left_m = delta_left_rad * geometry.wheel_radius_m
    right_m = delta_right_rad * geometry.wheel_radius_m
    return 0.5 * (left_m + right_m), (right_m - left_m) / geometry.wheel_separation_m


def integrate_body_increment(pose: Pose2D, distance_m: float, rotation_rad: float) -> Pose2D:
    """Advance an odometry pose by one step's body motion (midpoint integration).

    Parameters
    ----------
    pose : Pose2D
        Pose before the step, in the odom frame.
    distance_m : float
        Distance driven along the heading during the step, m.
    rotation_rad : float
        Heading change during the step, rad.
    """
    heading = pose.theta + 0.5 * rotation_rad
    return Pose2D(
        pose.x + distance_m * math.cos(heading),
        pose.y + distance_m * math.sin(heading),
        wrap_angle(pose.theta + rotation_rad),
    )
