"""Shared rasterisation and connectivity repair for the procedural world generators."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

ROBOT_RADIUS_M = 0.105
"""Radius (m) of the robot every generated world must admit everywhere (TurtleBot3 burger)."""
CLEARANCE_MARGIN_M = 0.05
"""Extra clearance (m) added to the robot radius when checking traversability."""
EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)
"""``scipy.ndimage.label`` structure for 8-connectivity."""
MIN_WALL_M = 0.15
"""Thinnest wall (m) a generator may produce."""


@dataclass(frozen=True, slots=True)
class CellScale:
    """Metre-to-cell conversion for layout lengths.

    Attributes
    ----------
    resolution : float
        m/cell.
    """

    resolution: float

    def at_least(self, metres: float) -> int:
        """Fewest whole cells spanning at least ``metres`` (widths with a guaranteed minimum)."""
        return max(1, math.ceil(metres / self.resolution - 1e-9))

    def nearest(self, metres: float) -> int:
        """Cell count closest to ``metres`` (for positions and sizes without a minimum)."""
        return round(metres / self.resolution)


def padded_edt_m(free: np.ndarray, resolution: float) -> np.ndarray:
    """Distance from every free cell centre to the nearest non-free cell centre.

    Cells outside the grid count as non-free.

    Parameters
    ----------
    free : (H, W) bool
        Free cells.
    resolution : float
        m/cell.

    Returns
    -------
    (H, W) float64, m
        0 on non-free cells.
    """
    padded = np.pad(free, 1, constant_values=False)
    return ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * resolution


def largest_component(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected component of ``mask`` ((H, W) bool); all False if it is empty."""
    labels, count = ndimage.label(mask, structure=EIGHT_CONNECTED)
    if count == 0:
        return np.zeros_like(mask, dtype=bool)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(np.argmax(sizes))


def components_touching(mask: np.ndarray, seeds: np.ndarray) -> np.ndarray:
    """The 8-connected components of ``mask`` that contain at least one ``seeds`` cell."""
    labels, _count = ndimage.label(mask, structure=EIGHT_CONNECTED)
    hit = np.unique(labels[seeds & mask])
    hit = hit[hit > 0]
    return np.isin(labels, hit)


def add_outer_wall(solid: np.ndarray, thickness_cells: int) -> None:
    """Make the ``thickness_cells`` outermost rows and columns of ``solid`` solid, in place."""
    solid[:thickness_cells, :] = True
    solid[-thickness_cells:, :] = True
    solid[:, :thickness_cells] = True
    solid[:, -thickness_cells:] = True


def carve_capsule(
    solid: np.ndarray, start_rc: tuple[int, int], end_rc: tuple[int, int], radius_cells: float
) -> None:
    """Clear, in place, every cell whose centre lies within ``radius_cells`` of a segment.

    Parameters
    ----------
    solid : (H, W) bool
        Modified in place.
    start_rc, end_rc : (int, int)
        Segment end points as ``(row, col)``.
    radius_cells : float
        Half-width of the cleared tunnel, in cells.
    """
    (r0, c0), (r1, c1) = start_rc, end_rc
    pad = math.ceil(radius_cells) + 1
    row_lo, row_hi = max(min(r0, r1) - pad, 0), min(max(r0, r1) + pad + 1, solid.shape[0])
    col_lo, col_hi = max(min(c0, c1) - pad, 0), min(max(c0, c1) + pad + 1, solid.shape[1])
    rows, cols = np.mgrid[row_lo:row_hi, col_lo:col_hi]
    direction = np.array([r1 - r0, c1 - c0], dtype=np.float64)
    length_sq = float(direction @ direction)
    rel_r, rel_c = rows - r0, cols - c0
    t = (
        np.zeros(rows.shape)
        if length_sq == 0.0
        else np.clip((rel_r * direction[0] + rel_c * direction[1]) / length_sq, 0.0, 1.0)
    )
    dist_sq = (rel_r - t * direction[0]) ** 2 + (rel_c - t * direction[1]) ** 2
    window = solid[row_lo:row_hi, col_lo:col_hi]
    window[dist_sq <= radius_cells**2] = False


def enforce_traversable(
    solid: np.ndarray,
    resolution: float,
    robot_radius_m: float = ROBOT_RADIUS_M,
    margin_m: float = CLEARANCE_MARGIN_M,
) -> np.ndarray:
    """Fill every free cell a robot cannot reach, so all free space is one reachable region.

    The robot centre may stand on a free cell whose distance to the nearest solid cell centre is
    more than ``r = robot_radius_m + margin_m`` (the traversable cells). Kept are the free cells
    within ``r * sqrt(2) + resolution`` of the largest 8-connected traversable component -- the
    slack keeps the corners of rectangular rooms -- and 8-connected to it; the rest is filled.
    Filling can shrink or split the traversable region, so this repeats until nothing changes.

    Parameters
    ----------
    solid : (H, W) bool
        Occupied cells; not modified.
    resolution : float
        m/cell.
    robot_radius_m, margin_m : float
        m.

    Returns
    -------
    (H, W) bool
        The repaired solid mask. Its free cells form one 8-connected component, its
        traversable cells form one 8-connected component, and every free cell lies within
        ``r * sqrt(2) + resolution`` of a traversable one.

    Raises
    ------
    ValueError
        When no cell at all is traversable.
    """
    clearance_m = robot_radius_m + margin_m
    reach_m = clearance_m * math.sqrt(2.0) + resolution
    solid = np.asarray(solid, dtype=bool).copy()
    while True:
        free = ~solid
        traversable = padded_edt_m(free, resolution) > clearance_m
        main = largest_component(traversable)
        if not main.any():
            raise ValueError(
                f"no cell of the world is traversable for a robot of radius {robot_radius_m} m "
                f"(+{margin_m} m margin): every free cell is within {clearance_m} m of a wall"
            )
        distance_to_main_m = ndimage.distance_transform_edt(~main) * resolution
        near_main = free & (distance_to_main_m <= reach_m) & ~(traversable & ~main)
        keep = components_touching(near_main, main)
        if np.array_equal(keep, free):
            return solid
        solid = ~keep
