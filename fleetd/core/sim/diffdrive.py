"""Differential-drive kinematics: wheel speeds from body twists and odometry from wheel turns."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba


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


@numba.njit(cache=True, nogil=True)
def wheel_encoder_step(
    encoders, wheel_angles, wheel_radius_m, wheel_separation_m, distances, rotations, twists
):  # pragma: no cover - compiled
    """One step of wheel odometry for ``N`` robots from their encoders, in place.

    Each wheel's turn times the wheel radius is its travel; the body moves by the mean of the
    two and turns by their difference over the wheel separation.

    Parameters
    ----------
    encoders : (N, 4) float64
        Left wheel angle (rad) and speed (rad/s), right wheel angle and speed, now.
    wheel_angles : (N, 2) float64
        Left and right angles at the previous step; replaced by the current ones.
    wheel_radius_m, wheel_separation_m : float
        Wheel geometry.
    distances, rotations : (N,) float64
        Out: the body's distance (m) and heading change (rad) over the step.
    twists : (N, 2) float64
        Out: the body's linear (m/s) and angular (rad/s) speed now.
    """
    for i in range(encoders.shape[0]):
        left, left_speed, right, right_speed = encoders[i]
        left_m = (left - wheel_angles[i, 0]) * wheel_radius_m
        right_m = (right - wheel_angles[i, 1]) * wheel_radius_m
        distances[i] = 0.5 * (left_m + right_m)
        rotations[i] = (right_m - left_m) / wheel_separation_m
        wheel_angles[i, 0], wheel_angles[i, 1] = left, right
        twists[i, 0] = 0.5 * wheel_radius_m * (left_speed + right_speed)
        twists[i, 1] = wheel_radius_m * (right_speed - left_speed) / wheel_separation_m


@numba.njit(cache=True, nogil=True)
def integrate_body_increments(poses_xyt, distances, rotations):  # pragma: no cover - compiled
    """Advance ``N`` odometry poses ``(x, y, theta)`` by one step's body motion, in place.

    Midpoint integration: the step's distance is laid along the heading halfway through its
    turn; headings are wrapped to [-pi, pi).

    Parameters
    ----------
    poses_xyt : (N, 3) float64
        Poses before the step (m, rad); replaced by the poses after it.
    distances, rotations : (N,) float64
        Each body's distance (m) along its heading and heading change (rad) over the step.
    """
    for i in range(poses_xyt.shape[0]):
        theta = poses_xyt[i, 2]
        heading = theta + 0.5 * rotations[i]
        poses_xyt[i, 0] = poses_xyt[i, 0] + distances[i] * math.cos(heading)
        poses_xyt[i, 1] = poses_xyt[i, 1] + distances[i] * math.sin(heading)
        poses_xyt[i, 2] = (theta + rotations[i] + math.pi) % (2.0 * math.pi) - math.pi
