"""The free cells a fleet can observe from its starts: the denominator of the coverage metric."""

from __future__ import annotations

import logging

import numpy as np
from scipy import ndimage

from fleetd.core.grid import GridSpec
from fleetd.core.world.generators.common import components_touching, padded_edt_m

logger = logging.getLogger(__name__)


def reachable_free_mask(
    free: np.ndarray,
    spec: GridSpec,
    start_xy: list[tuple[float, float]],
    *,
    robot_radius_m: float,
    sensor_range_m: float,
) -> np.ndarray:
    """Free cells that robots starting at ``start_xy`` can drive near enough to observe.

    1. Traversable cells are free cells whose distance to the nearest non-free cell
       (``distance_transform_edt``, outside the grid counts as non-free) exceeds
       ``robot_radius_m``: where a robot centre fits.
    2. The robots can drive within the 8-connected traversable components that contain a
       start. A start whose own cell is not traversable (a robot placed snugly against a wall)
       uses the nearest traversable cell within ``robot_radius_m + resolution``; a start with
       none is stuck, contributes nothing and is logged as a warning.
    3. The result is every free cell of the 8-connected free components containing those
       driveable cells whose Euclidean distance to the driveable cells is at most
       ``sensor_range_m``.

    Occlusion is ignored: a free cell behind a thin wall but in the same free component counts
    once it is within sensor range of a driveable cell. The mask is thus the part of the map an
    ideal exploration could observe, which is what coverage is divided by.

    Parameters
    ----------
    free : (H, W) bool
        Ground-truth free cells.
    spec : GridSpec
        Geometry of ``free``.
    start_xy : list of (float, float)
        Robot start positions, m.
    robot_radius_m : float
        Robot radius, m.
    sensor_range_m : float
        Maximum sensing range, m.

    Returns
    -------
    (H, W) bool
        The observable free cells; a subset of ``free``.

    Raises
    ------
    ValueError
        On a shape mismatch, negative radius or range, or a start outside the grid.
    """
    free = np.asarray(free, dtype=bool)
    if free.shape != spec.shape:
        raise ValueError(f"free has shape {free.shape} but spec.shape is {spec.shape}")
    if robot_radius_m < 0.0 or sensor_range_m < 0.0:
        raise ValueError(
            f"robot_radius_m and sensor_range_m must be >= 0 m, got {robot_radius_m} and "
            f"{sensor_range_m}"
        )
    starts = np.asarray(start_xy, dtype=np.float64).reshape(-1, 2)
    rows, cols = spec.world_to_cell(starts[:, 0], starts[:, 1])
    outside = ~np.asarray(spec.contains(rows, cols))
    if outside.any():
        bad = starts[outside][0]
        x_min, x_max, y_min, y_max = spec.extent
        raise ValueError(
            f"start ({bad[0]:.3f}, {bad[1]:.3f}) m lies outside the map "
            f"[{x_min:.3f}, {x_max:.3f}] x [{y_min:.3f}, {y_max:.3f}] m"
        )

    traversable = padded_edt_m(free, spec.resolution) > robot_radius_m
    if not traversable.any():
        logger.warning("no cell is traversable for robot radius %.3f m", robot_radius_m)
        return np.zeros_like(free)
    snap_cells, nearest = ndimage.distance_transform_edt(~traversable, return_indices=True)
    seeds = np.zeros_like(free)
    snap_limit_cells = robot_radius_m / spec.resolution + 1.0
    for (x, y), row, col in zip(starts, rows, cols, strict=True):
        if snap_cells[row, col] > snap_limit_cells:
            logger.warning(
                "start (%.3f, %.3f) m has no traversable cell within %.3f m; it observes nothing",
                x,
                y,
                robot_radius_m + spec.resolution,
            )
            continue
        seeds[nearest[0, row, col], nearest[1, row, col]] = True
    if not seeds.any():
        return np.zeros_like(free)

    driveable = components_touching(traversable, seeds)
    connected_free = components_touching(free, driveable)
    distance_m = ndimage.distance_transform_edt(~driveable) * spec.resolution
    return connected_free & (distance_m <= sensor_range_m)
