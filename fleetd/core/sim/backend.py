"""The narrow interface between the fleet and its robots, simulated or real."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.sim.messages import LaserScan, Odometry


class RobotBackend(Protocol):
    """What the fleet may do with its robots: send velocities, receive scans and odometry.

    A simulated backend advances its own clock with :meth:`step`; a backend for real robots
    would return when the wall clock has advanced by the same amount. ``true_pose`` serves
    metrics and the ``ground_truth`` pose source only.
    """

    @property
    def time_s(self) -> float:
        """The backend clock, s."""
        ...

    def robot_names(self) -> list[str]:
        """Namespaces of the robots, in spawn order."""
        ...

    def command_velocity(self, name: str, linear: float, angular: float) -> None:
        """Set the body twist of one robot (m/s, rad/s); it holds until the next command."""
        ...

    def step(self, duration_s: float) -> None:
        """Advance the world by ``duration_s`` seconds."""
        ...

    def latest_scan(self, name: str) -> LaserScan | None:
        """The newest scan of one robot, or None before its first sweep."""
        ...

    def odometry(self, name: str) -> Odometry:
        """The wheel odometry of one robot."""
        ...

    def true_pose(self, name: str) -> Pose2D:
        """Ground-truth pose of one robot in the world frame (metrics only)."""
        ...

    def collision_count(self) -> int:
        """Contact events so far between a robot and a wall or another robot."""
        ...
