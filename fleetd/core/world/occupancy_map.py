"""The OccupancyMap value object: a nav_msgs/OccupancyGrid-style ground-truth or loaded map."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fleetd.core.grid import GridSpec

UNKNOWN = -1
"""Occupancy value of an unknown cell."""
FREE = 0
"""Occupancy value of a certainly free cell."""
OCCUPIED = 100
"""Occupancy value of a certainly occupied cell."""

DEFAULT_FREE_THRESH = 25
"""Highest occupancy (percent) still counted as free; map_saver's default ``free_thresh`` 0.25."""
DEFAULT_OCCUPIED_THRESH = 65
"""Lowest occupancy (percent) counted as occupied; map_saver's default ``occupied_thresh`` 0.65."""


@dataclass(frozen=True, slots=True, eq=False)
class OccupancyMap:
    """An occupancy grid with its geometry.

    Attributes
    ----------
    occupancy : (H, W) int8
        nav_msgs/OccupancyGrid values: -1 unknown, 0..100 occupancy probability in percent.
        Row 0 is the lowest y. The stored array is a read-only view.
    spec : GridSpec
        Geometry of ``occupancy``; ``spec.shape == occupancy.shape``.
    origin_yaw : float
        Yaw (rad) of the map origin, kept from the third value of a map YAML's ``origin``.
        fleetd, like most of Nav2, places cells axis-aligned and only carries the value along.

    Notes
    -----
    Cell classes, for thresholds ``free_thresh`` < 50 <= ``occupied_thresh`` (percent):

    - free: ``0 <= v <= free_thresh``
    - occupied: ``v >= occupied_thresh``
    - unknown: ``v < 0``
    - anything else (``free_thresh < v < occupied_thresh``) is uncertain and in no mask.

    The defaults (25, 65) are the ones map_saver classifies with, so a map saved and loaded
    again has the same three masks. Because the two thresholds are confined to opposite sides
    of 50, the free and occupied masks are disjoint for every accepted pair.

    Instances compare by identity (``eq=False``): comparing arrays elementwise is the caller's
    decision, e.g. ``np.array_equal(a.occupancy, b.occupancy) and a.spec == b.spec``.
    """

    occupancy: np.ndarray
    spec: GridSpec
    origin_yaw: float = 0.0

    def __post_init__(self) -> None:
        occupancy = np.asarray(self.occupancy)
        if occupancy.dtype != np.int8:
            raise ValueError(f"OccupancyMap.occupancy must be int8, got {occupancy.dtype}")
        if occupancy.shape != self.spec.shape:
            raise ValueError(
                f"OccupancyMap.occupancy has shape {occupancy.shape} but spec.shape is "
                f"{self.spec.shape} (height, width)"
            )
        if occupancy.size and (occupancy.min() < UNKNOWN or occupancy.max() > OCCUPIED):
            raise ValueError(
                "OccupancyMap.occupancy values must be -1 (unknown) or 0..100, got range "
                f"[{int(occupancy.min())}, {int(occupancy.max())}]"
            )
        if not math.isfinite(self.origin_yaw):
            raise ValueError(f"OccupancyMap.origin_yaw must be finite, got {self.origin_yaw}")
        frozen_view = occupancy.view()
        frozen_view.flags.writeable = False
        object.__setattr__(self, "occupancy", frozen_view)

    def free_mask(self, free_thresh: int = DEFAULT_FREE_THRESH) -> np.ndarray:
        """Cells known to be free.

        Parameters
        ----------
        free_thresh : int, percent
            Highest occupancy value still counted as free, in ``[0, 49]``.

        Returns
        -------
        (H, W) bool
            ``0 <= occupancy <= free_thresh``.
        """
        if not 0 <= free_thresh < 50:
            raise ValueError(
                f"free_thresh must be an integer percent in [0, 49], got {free_thresh}"
            )
        return (self.occupancy >= 0) & (self.occupancy <= free_thresh)

    def occupied_mask(self, occupied_thresh: int = DEFAULT_OCCUPIED_THRESH) -> np.ndarray:
        """Cells known to be occupied.

        Parameters
        ----------
        occupied_thresh : int, percent
            Lowest occupancy value counted as occupied, in ``[50, 100]``.

        Returns
        -------
        (H, W) bool
            ``occupancy >= occupied_thresh``.
        """
        if not 50 <= occupied_thresh <= 100:
            raise ValueError(
                f"occupied_thresh must be an integer percent in [50, 100], got {occupied_thresh}"
            )
        return self.occupancy >= occupied_thresh

    def unknown_mask(self) -> np.ndarray:
        """Cells with no information: (H, W) bool, ``occupancy < 0``."""
        return self.occupancy < 0

    @classmethod
    def from_solid(cls, solid: np.ndarray, spec: GridSpec, origin_yaw: float = 0.0) -> OccupancyMap:
        """Build a fully known map from a solid mask.

        Parameters
        ----------
        solid : (H, W) bool
            True where the cell is occupied.
        spec : GridSpec
            Geometry of ``solid``.
        origin_yaw : float, rad
            See the class attribute.

        Returns
        -------
        OccupancyMap
            100 where ``solid``, 0 elsewhere, no unknown cells.
        """
        occupancy = np.where(np.asarray(solid, dtype=bool), OCCUPIED, FREE).astype(np.int8)
        return cls(occupancy, spec, origin_yaw)
