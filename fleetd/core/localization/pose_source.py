"""Pose sources: the seam between a robot's sensors and its mapping.

A pose source returns the robot's pose in its own map frame, whose origin is the robot's start
pose (REP-105: map and odom coincide at start). ``ground_truth`` reads the simulator (for
mapping without drift); ``odometry`` integrates the wheels; ``plicp`` corrects odometry by
matching each scan to the robot's map (:mod:`fleetd.core.localization.scan_matching`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from fleetd.core.localization.scan_matching import PlicpPoseSource

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.mapping.logodds_map import LogOddsMap
    from fleetd.core.sim.backend import RobotBackend
    from fleetd.core.sim.messages import LaserScan


class PoseSource(Protocol):
    """Estimates one robot's pose in its map frame."""

    name: str

    def estimate(self, backend: RobotBackend, robot: str, scan: LaserScan | None) -> Pose2D:
        """Return the current pose estimate; ``scan`` is the newest scan, if one arrived."""
        ...

    def mapped(self, pose: Pose2D, ranges: np.ndarray, scan: LaserScan) -> None:
        """Learn from a scan as the map integrated it: at ``pose``, with ``ranges`` (the
        other robots' returns dropped)."""
        ...


class GroundTruthPoseSource:
    """The simulator's true pose, expressed in the robot's map frame (no drift)."""

    name = "ground_truth"

    def __init__(self, start_in_world: Pose2D) -> None:
        self._world_to_map = start_in_world.inverse()

    def estimate(self, backend: RobotBackend, robot: str, scan: LaserScan | None) -> Pose2D:
        """Ground truth pose in the map frame."""
        return self._world_to_map.compose(backend.true_pose(robot))

    def mapped(self, pose: Pose2D, ranges: np.ndarray, scan: LaserScan) -> None:
        """Nothing to learn: the simulator knows."""


class OdometryPoseSource:
    """Wheel odometry alone: drifts as the wheels slip and integrate errors."""

    name = "odometry"

    def estimate(self, backend: RobotBackend, robot: str, scan: LaserScan | None) -> Pose2D:
        """Odometry pose (the odom frame is the map frame)."""
        return backend.odometry(robot).pose

    def mapped(self, pose: Pose2D, ranges: np.ndarray, scan: LaserScan) -> None:
        """Nothing to learn: the wheels do not look."""


POSE_SOURCES = ("ground_truth", "odometry", "plicp")
"""Names accepted by :func:`make_pose_source`."""


def make_pose_source(name: str, start_in_world: Pose2D, mapper: LogOddsMap) -> PoseSource:
    """Build the pose source called ``name`` for a robot starting at ``start_in_world`` that
    maps into ``mapper``.

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones.
    """
    if name == "ground_truth":
        return GroundTruthPoseSource(start_in_world)
    if name == "odometry":
        return OdometryPoseSource()
    if name == "plicp":
        return PlicpPoseSource(mapper)
    raise ValueError(f"unknown pose source {name!r}; known: {', '.join(POSE_SOURCES)}")
