"""Value objects passed to and returned by map mergers."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec


def occupancy_from_log_odds(log_odds: np.ndarray, observed: np.ndarray) -> np.ndarray:
    """Convert log-odds to nav_msgs/OccupancyGrid values.

    Parameters
    ----------
    log_odds : (H, W) float32
        Log-odds of occupancy.
    observed : (H, W) bool
        Cells any beam has touched.

    Returns
    -------
    (H, W) int8
        ``round(100 * p)`` where observed, -1 elsewhere.
    """
    probability = 1.0 / (1.0 + np.exp(-log_odds.astype(np.float32)))
    values = np.rint(probability * 100.0).astype(np.int8)
    values[~observed] = -1
    return values


@dataclass(frozen=True, slots=True)
class RobotMap:
    """One robot's grid in its own map frame.

    Attributes
    ----------
    name : str
        Robot namespace.
    log_odds : (H, W) float32
        Log-odds grid.
    observed : (H, W) bool
        Cells touched by any beam.
    spec : GridSpec
        Geometry in the robot's map frame.
    frame_in_world : Pose2D or None
        The robot map frame's pose in the shared frame when known (known start poses), else None.
    """

    name: str
    log_odds: np.ndarray
    observed: np.ndarray
    spec: GridSpec
    frame_in_world: Pose2D | None


@dataclass(frozen=True, slots=True)
class MergedMap:
    """The fused map in the shared frame.

    Attributes
    ----------
    log_odds : (H, W) float32
    observed : (H, W) bool
    spec : GridSpec
    frames : dict of str to Pose2D
        For each merged robot, its map frame's pose in the shared frame.
    scores : dict of str to float
        Merger-specific confidence per robot (1.0 for known poses).
    """

    log_odds: np.ndarray
    observed: np.ndarray
    spec: GridSpec
    frames: dict[str, Pose2D] = field(default_factory=dict)
    scores: dict[str, float] = field(default_factory=dict)

    def occupancy(self) -> np.ndarray:
        """(H, W) int8 OccupancyGrid values of the merged map."""
        return occupancy_from_log_odds(self.log_odds, self.observed)


class MapMerger(Protocol):
    """Fuses robot maps into one map in the shared frame.

    ``uses_start_poses`` says whether the merger needs each map's frame (from the robots'
    known start poses) or estimates the frames itself from the maps.
    """

    name: str
    uses_start_poses: bool

    def merge(self, maps: Sequence[RobotMap]) -> MergedMap:
        """Return the merged map of all robots whose frame is known or estimated."""
        ...
