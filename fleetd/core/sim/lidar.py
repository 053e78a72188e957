"""Planar LiDAR geometry: beam directions, ray segments for a batch ray test, range noise."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fleetd.core.geometry import Pose2D


@dataclass(frozen=True, slots=True)
class LidarSpec:
    """A 360° planar LiDAR (turtlebot3's LDS-01 defaults).

    Attributes
    ----------
    beams : int
        Beams per sweep, evenly spaced over a full turn starting at angle 0.
    range_min_m, range_max_m : float
        Valid measurement interval, m.
    noise_std_m : float
        Standard deviation of the Gaussian range noise, m.
    rate_hz : float
        Sweeps per second.
    mount_height_m : float
        Height of the scan plane above the floor, m.
    ray_start_m : float
        Distance from the robot centre where rays start, m: just outside the robot's own body
        (0.1 m radius) so a robot never sees itself, and inside ``range_min_m``, so nothing
        from ``range_min_m`` on is hidden.
    """

    beams: int = 360
    range_min_m: float = 0.12
    range_max_m: float = 3.5
    noise_std_m: float = 0.01
    rate_hz: float = 5.0
    mount_height_m: float = 0.12
    ray_start_m: float = 0.11

    def angles(self) -> np.ndarray:
        """(beams,) float64 beam angles, rad, in [0, 2*pi)."""
        return np.arange(self.beams) * (2.0 * np.pi / self.beams)


def ray_segments(spec: LidarSpec, poses: list[Pose2D]) -> tuple[np.ndarray, np.ndarray]:
    """Return the 3-D start and end points of every beam of every robot, for one batch ray test.

    Parameters
    ----------
    spec : LidarSpec
        The LiDAR every robot carries.
    poses : list of Pose2D
        World poses of the robots (R of them).

    Returns
    -------
    starts, ends : (R * beams, 3) float64, m
        Beam segments, robot-major.
    """
    headings = np.array([pose.theta for pose in poses])[:, None] + spec.angles()[None, :]
    centres = np.array([[pose.x, pose.y] for pose in poses], dtype=np.float64).reshape(-1, 2)
    direction = np.stack((np.cos(headings), np.sin(headings)), axis=-1)
    height = np.full((*headings.shape, 1), spec.mount_height_m)
    starts = np.concatenate((centres[:, None, :] + spec.ray_start_m * direction, height), axis=-1)
    ends = np.concatenate((centres[:, None, :] + spec.range_max_m * direction, height), axis=-1)
    return starts.reshape(-1, 3), ends.reshape(-1, 3)


def ranges_from_fractions(
    spec: LidarSpec, hit_fraction: np.ndarray, hit: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Turn batch ray-test results into noisy LaserScan ranges.

    Parameters
    ----------
    spec : LidarSpec
        The LiDAR.
    hit_fraction : (N,) float64
        Fraction along each segment where the ray hit.
    hit : (N,) bool
        Whether each ray hit anything.
    rng : numpy.random.Generator
        Source of the range noise.

    Returns
    -------
    (N,) float64, m
        Ranges with Gaussian noise, ``inf`` for no return or a return outside the valid interval.
    """
    span = spec.range_max_m - spec.ray_start_m
    ranges = spec.ray_start_m + hit_fraction * span
    if spec.noise_std_m > 0.0:
        ranges = ranges + rng.normal(0.0, spec.noise_std_m, size=ranges.shape)
    valid = hit & (ranges >= spec.range_min_m) & (ranges < spec.range_max_m)
    return np.where(valid, ranges, np.inf)
