"""Sensor and odometry messages of a robot backend (sensor_msgs/LaserScan, nav_msgs/Odometry)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fleetd.core.geometry import Pose2D


@dataclass(frozen=True, slots=True)
class LaserScan:
    """One 360° sweep of a planar LiDAR, in the robot's base frame.

    Attributes
    ----------
    stamp_s : float
        Sim time of the sweep, s.
    angles : (N,) float64
        Beam angles, rad, CCW from the robot's x axis.
    ranges : (N,) float64
        Measured ranges, m; ``inf`` where a beam returned nothing within ``range_max``.
    range_min, range_max : float
        Valid measurement interval, m.
    """

    stamp_s: float
    angles: np.ndarray
    ranges: np.ndarray
    range_min: float
    range_max: float

    def endpoints(self, pose: Pose2D) -> np.ndarray:
        """Return (M, 2) world points of the beams that hit something, seen from ``pose``."""
        hit = np.isfinite(self.ranges)
        local = np.column_stack(
            (
                self.ranges[hit] * np.cos(self.angles[hit]),
                self.ranges[hit] * np.sin(self.angles[hit]),
            )
        )
        return pose.transform_points(local)


@dataclass(frozen=True, slots=True)
class Odometry:
    """Wheel odometry: the pose integrated in the robot's odom frame and its body velocity.

    Attributes
    ----------
    stamp_s : float
        Sim time, s.
    pose : Pose2D
        Pose in the odom frame (identity at the robot's start), m and rad.
    linear, angular : float
        Body velocity estimated from the wheels, m/s and rad/s.
    """

    stamp_s: float
    pose: Pose2D
    linear: float
    angular: float
