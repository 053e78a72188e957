"""How well a built map agrees with the ground truth: the share of its known cells it got right."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec

OCCUPIED_AT = 50
"""A known map cell at or above this occupancy (0..100) counts as occupied."""


class MapAgreementReference:
    """Ground truth to score maps against.

    Parameters
    ----------
    solid : (H, W) bool
        Ground-truth cells a robot cannot enter (walls, and unknown space of a map file).
    spec : GridSpec
        Geometry of ``solid``, in the world frame.
    """

    def __init__(self, solid: np.ndarray, spec: GridSpec) -> None:
        self._solid = np.asarray(solid, dtype=bool)
        self._spec = spec

    def agreement(
        self, occupancy: np.ndarray, spec: GridSpec, frame: Pose2D | None = None
    ) -> float:
        """Fraction of the map's known cells whose class (free / occupied) matches the truth.

        Parameters
        ----------
        occupancy : (h, w) int8
            nav_msgs/OccupancyGrid values (-1 unknown, 0..100).
        spec : GridSpec
            Geometry of ``occupancy``.
        frame : Pose2D, optional
            Pose of the map's frame in the world frame; identity if omitted.

        Returns
        -------
        float
            1.0 for a map whose every known cell is right; nan for a map with no known cell.
            Known cells outside the ground truth count as occupied there (the world ends).
        """
        rows, cols = np.nonzero(occupancy >= 0)
        if len(rows) == 0:
            return float("nan")
        x, y = spec.cell_to_world(rows, cols)
        points = np.column_stack((x, y))
        if frame is not None:
            points = frame.transform_points(points)
        truth_rows, truth_cols = self._spec.world_to_cell(points[:, 0], points[:, 1])
        inside = self._spec.contains(truth_rows, truth_cols)
        truth = np.ones(len(rows), dtype=bool)
        truth[inside] = self._solid[truth_rows[inside], truth_cols[inside]]
        mapped = occupancy[rows, cols] >= OCCUPIED_AT
        return float(np.mean(mapped == truth))
