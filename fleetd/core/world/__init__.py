"""Ground-truth worlds: map_server map files, procedural worlds, wall boxes and start poses."""

from __future__ import annotations

from fleetd.core.world.boxes import surface_cells, wall_boxes
from fleetd.core.world.catalog import DEFAULT_WORLD_SIZES_M, resolve_world
from fleetd.core.world.generators import ROBOT_RADIUS_M, generate_world, world_names
from fleetd.core.world.mapio import MapFormatError, MapMetadata, load_map, read_map_yaml, save_map
from fleetd.core.world.occupancy_map import OccupancyMap
from fleetd.core.world.reachability import reachable_free_mask
from fleetd.core.world.starts import START_MODES, choose_start_poses

__all__ = [
    "DEFAULT_WORLD_SIZES_M",
    "ROBOT_RADIUS_M",
    "START_MODES",
    "MapFormatError",
    "MapMetadata",
    "OccupancyMap",
    "choose_start_poses",
    "generate_world",
    "load_map",
    "reachable_free_mask",
    "read_map_yaml",
    "resolve_world",
    "save_map",
    "surface_cells",
    "wall_boxes",
    "world_names",
]
