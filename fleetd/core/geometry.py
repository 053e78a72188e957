"""Planar rigid-body geometry in REP-103 conventions (metres, radians, CCW positive)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def wrap_angle(angle: float) -> float:
    """Wrap an angle in radians to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Pose2D:
    """A pose in the plane: position (x, y) in metres and heading theta in radians."""

    x: float
    y: float
    theta: float = 0.0

    def compose(self, other: Pose2D) -> Pose2D:
        """Return ``self ⊕ other``: ``other`` given in this pose's frame, moved to the parent."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose2D:
        """Return the pose ``q`` with ``self.compose(q)`` equal to the identity."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance in metres between the two positions."""
        return math.hypot(other.x - self.x, other.y - self.y)

    def within(self, other: Pose2D, distance_m: float, angle_rad: float) -> bool:
        """Whether ``other`` is at most ``distance_m`` away and turned at most ``angle_rad``."""
        turn = abs(wrap_angle(other.theta - self.theta))
        return self.distance_to(other) <= distance_m and turn <= angle_rad

    def transform_points(self, points_xy: np.ndarray) -> np.ndarray:
        """Map points from this pose's frame into the parent frame.

        Parameters
        ----------
        points_xy : (N, 2) float array, m
            Points in the child frame.

        Returns
        -------
        (N, 2) float64 array, m
            The same points in the parent frame.
        """
        c, s = math.cos(self.theta), math.sin(self.theta)
        rotation = np.array([[c, -s], [s, c]])
        return points_xy @ rotation.T + np.array([self.x, self.y])
