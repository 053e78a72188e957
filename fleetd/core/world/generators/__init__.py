"""Procedural ground-truth worlds: office, maze, warehouse and cave floors."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

from fleetd.core.grid import GridSpec
from fleetd.core.world.errors import WorldError
from fleetd.core.world.generators import cave, maze, office, warehouse
from fleetd.core.world.generators.common import (
    CLEARANCE_MARGIN_M,
    MIN_WALL_M,
    ROBOT_RADIUS_M,
    CellScale,
    add_outer_wall,
    enforce_traversable,
)
from fleetd.core.world.occupancy_map import OccupancyMap

logger = logging.getLogger(__name__)

_Builder = Callable[[int, CellScale, np.random.Generator], np.ndarray]
_BUILDERS: dict[str, tuple[_Builder, float]] = {
    "office": (office.build_office, office.MIN_SIZE_M),
    "maze": (maze.build_maze, maze.MIN_SIZE_M),
    "warehouse": (warehouse.build_warehouse, warehouse.MIN_SIZE_M),
    "cave": (cave.build_cave, cave.MIN_SIZE_M),
}

__all__ = [
    "CLEARANCE_MARGIN_M",
    "MIN_WALL_M",
    "ROBOT_RADIUS_M",
    "generate_world",
    "world_names",
]


def world_names() -> tuple[str, ...]:
    """The built-in world kinds, in a stable order."""
    return tuple(_BUILDERS)


def generate_world(
    kind: str, *, size_m: float, seed: int, resolution: float = 0.05
) -> OccupancyMap:
    """Generate a square ground-truth world.

    Parameters
    ----------
    kind : str
        One of :func:`world_names`.
    size_m : float
        Side of the square, m. The grid has ``round(size_m / resolution)`` cells a side and is
        centred on the world origin.
    seed : int
        Seed of the ``numpy.random.default_rng`` that is the only source of randomness; the
        result is a pure function of ``(kind, size_m, seed, resolution)``.
    resolution : float
        m/cell.

    Returns
    -------
    OccupancyMap
        Occupancy 0 (free) or 100 (occupied), no unknown cells. The outer rows and columns are
        wall at least 0.15 m thick, and the free cells form a single 8-connected region in which
        a robot of radius 0.105 m (+0.05 m margin) reaches everywhere: see
        :func:`fleetd.core.world.generators.common.enforce_traversable`.

    Raises
    ------
    WorldError
        Unknown ``kind`` (the message lists the kinds), a non-positive ``resolution`` or a
        ``size_m`` below the kind's minimum (named as the config keys ``world.*``).
    """
    if kind not in _BUILDERS:
        raise WorldError(f"unknown world kind {kind!r}; built-in kinds are {', '.join(_BUILDERS)}")
    builder, min_size_m = _BUILDERS[kind]
    if not (math.isfinite(resolution) and 0.0 < resolution <= 0.5):
        raise WorldError(f"world.resolution must be in (0, 0.5] m/cell, got {resolution}")
    if not (math.isfinite(size_m) and size_m >= min_size_m):
        raise WorldError(f"world.size_m for a {kind} world must be >= {min_size_m} m, got {size_m}")
    size_cells = round(size_m / resolution)
    scale = CellScale(resolution)
    rng = np.random.default_rng(seed)
    solid = builder(size_cells, scale, rng)
    add_outer_wall(solid, scale.at_least(MIN_WALL_M))
    solid = enforce_traversable(solid, resolution, ROBOT_RADIUS_M, CLEARANCE_MARGIN_M)
    half = size_cells * resolution / 2.0
    spec = GridSpec(resolution, -half, -half, size_cells, size_cells)
    logger.debug(
        "generated %s world %g m, seed %d: %d x %d cells, %.0f %% free",
        kind,
        size_m,
        seed,
        size_cells,
        size_cells,
        100.0 * float((~solid).mean()),
    )
    return OccupancyMap.from_solid(solid, spec)
