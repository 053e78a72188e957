"""Resolve a world name from the configuration: a built-in kind or a map_server YAML path."""

from __future__ import annotations

import logging
from pathlib import Path

from fleetd.core.world.errors import WorldError
from fleetd.core.world.generators import generate_world, world_names
from fleetd.core.world.mapio import load_map
from fleetd.core.world.occupancy_map import OccupancyMap

logger = logging.getLogger(__name__)

DEFAULT_WORLD_SIZES_M = {"office": 20.0, "maze": 16.0, "warehouse": 24.0, "cave": 20.0}
"""Side (m) of each built-in world when no size is configured."""


def resolve_world(
    name_or_path: str, *, size_m: float | None, seed: int, resolution: float
) -> OccupancyMap:
    """Build or load the world a configuration names.

    Parameters
    ----------
    name_or_path : str
        A built-in kind (:func:`~fleetd.core.world.generators.world_names`) or the path of a
        map_server YAML file (ending ``.yaml`` or ``.yml``).
    size_m : float or None
        Side of a generated world, m; ``None`` or ``0`` selects the kind's default
        (:data:`DEFAULT_WORLD_SIZES_M`). Ignored for map files.
    seed : int
        Generator seed. Ignored for map files.
    resolution : float
        m/cell of a generated world. A map file keeps its own resolution.

    Returns
    -------
    OccupancyMap

    Raises
    ------
    ValueError
        Neither a built-in name nor a YAML path, or a negative ``size_m``.
    MapFormatError
        The YAML path does not load (a ``ValueError`` too).
    """
    if name_or_path in world_names():
        if size_m is not None and size_m < 0.0:
            raise WorldError(f"size_m must be > 0 m, or 0/None for the default, got {size_m}")
        size = DEFAULT_WORLD_SIZES_M[name_or_path] if not size_m else float(size_m)
        return generate_world(name_or_path, size_m=size, seed=seed, resolution=resolution)
    if Path(name_or_path).suffix.lower() in (".yaml", ".yml"):
        world = load_map(name_or_path)
        if world.spec.resolution != resolution:
            logger.info(
                "map %s keeps its own resolution %g m/cell (configured %g m/cell)",
                name_or_path,
                world.spec.resolution,
                resolution,
            )
        return world
    raise WorldError(
        f"unknown world {name_or_path!r}: use a built-in world ({', '.join(world_names())}) "
        "or the path of a map_server YAML file ending in .yaml or .yml"
    )
