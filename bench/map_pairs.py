"""Cut pairs of robot-like maps with a known rigid transform and overlap out of generated worlds.

A map here is what a robot that drove around a square region would hold: every free cell of
the region and the wall cells within two cells of free space (the surfaces a lidar sees);
wall interiors and everything outside the region stay unknown. Each map lives in its own frame,
rotated at random, so both maps of a pair are nearest-neighbour resamplings of the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import ndimage

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.overlap_score import GridMasks
from fleetd.core.world import generate_world

SURFACE_CELLS = 2
"""Wall cells within this many steps of free space are observed."""


@dataclass(frozen=True, slots=True, eq=False)
class MapPair:
    """Two maps and the truth relating them.

    Attributes
    ----------
    reference, moving : GridMasks
        The maps, each in its own frame.
    truth : Pose2D
        Maps moving-frame coordinates into the reference frame.
    overlap : float
        Fraction of the moving map's square that lies inside the reference map's square.
    kind : str
        World kind the pair was cut from ("unrelated" pairs come from two different worlds).
    """

    reference: GridMasks
    moving: GridMasks
    truth: Pose2D
    overlap: float
    kind: str


@lru_cache(maxsize=32)
def world_masks(kind: str, seed: int, size_m: float, resolution: float):
    """Observable (occupied, free) masks of a generated world, and its spec."""
    world = generate_world(kind, size_m=size_m, seed=seed, resolution=resolution)
    free = world.free_mask()
    near_free = ndimage.binary_dilation(
        free, structure=np.ones((3, 3), dtype=bool), iterations=SURFACE_CELLS
    )
    return world.occupied_mask() & near_free, free, world.spec


def map_spec(cells: int, resolution: float) -> GridSpec:
    """A square grid of ``cells`` a side centred on its frame's origin (the robot's start)."""
    half = cells * resolution / 2.0
    return GridSpec(resolution, -half, -half, cells, cells)


def cut_map(world, frame_in_world: Pose2D, spec: GridSpec) -> GridMasks:
    """Sample the observable world into a map whose frame sits at ``frame_in_world``."""
    occupied, free, world_spec = world
    rows, cols = np.indices(spec.shape)
    x, y = spec.cell_to_world(rows.ravel(), cols.ravel())
    xy = frame_in_world.transform_points(np.column_stack((x, y)))
    world_rows, world_cols = world_spec.world_to_cell(xy[:, 0], xy[:, 1])
    inside = world_spec.contains(world_rows, world_cols)
    map_occupied = np.zeros(xy.shape[0], dtype=bool)
    map_free = np.zeros(xy.shape[0], dtype=bool)
    map_occupied[inside] = occupied[world_rows[inside], world_cols[inside]]
    map_free[inside] = free[world_rows[inside], world_cols[inside]]
    return GridMasks(map_occupied.reshape(spec.shape), map_free.reshape(spec.shape), spec)


def overlap_fraction(spec: GridSpec, truth: Pose2D, samples: int = 64) -> float:
    """Fraction of a square map of ``spec`` that lands inside the same square under ``truth``."""
    x_min, x_max, y_min, y_max = spec.extent
    u = (np.arange(samples) + 0.5) / samples
    x, y = np.meshgrid(x_min + u * (x_max - x_min), y_min + u * (y_max - y_min))
    moved = truth.transform_points(np.column_stack((x.ravel(), y.ravel())))
    inside = (
        (moved[:, 0] >= x_min)
        & (moved[:, 0] < x_max)
        & (moved[:, 1] >= y_min)
        & (moved[:, 1] < y_max)
    )
    return float(inside.mean())


def add_noise(masks: GridMasks, fraction: float, rng: np.random.Generator) -> GridMasks:
    """Flip ``fraction`` of the known cells between occupied and free."""
    known = np.flatnonzero(masks.occupied | masks.free)
    flip = rng.choice(known, size=round(fraction * known.size), replace=False)
    occupied, free = masks.occupied.copy().ravel(), masks.free.copy().ravel()
    occupied[flip], free[flip] = ~occupied[flip], ~free[flip]
    return GridMasks(occupied.reshape(masks.spec.shape), free.reshape(masks.spec.shape), masks.spec)


def _truth_for_overlap(
    spec: GridSpec, target: float, theta: float, direction: float
) -> Pose2D | None:
    """The relative pose with rotation ``theta`` along ``direction`` giving ``target`` overlap."""
    unit = np.array([math.cos(direction), math.sin(direction)])
    side_m = spec.width * spec.resolution
    distances = np.linspace(0.0, 1.5 * side_m, 301)
    overlaps = np.array(
        [overlap_fraction(spec, Pose2D(*(d * unit), theta), samples=40) for d in distances]
    )
    start = int(np.argmax(overlaps))
    if overlaps[start] < target:
        return None
    tail = overlaps[start:]
    index = start + int(np.argmin(np.abs(tail - target)))
    return Pose2D(float(distances[index] * unit[0]), float(distances[index] * unit[1]), theta)


def make_pair(
    kind: str,
    seed: int,
    overlap: float,
    rng: np.random.Generator,
    *,
    cells: int = 400,
    resolution: float = 0.05,
    world_m: float = 48.0,
    noise: float = 0.0,
    min_known: float = 0.5,
) -> MapPair:
    """A pair cut from one world with a random rotation (0-360 deg) and the given overlap.

    The reference frame is placed at random in the world (random heading too); the moving frame
    relative to it gets a uniform rotation and the translation, in a uniform direction, that
    gives ``overlap`` of the squares. Placements where either map would know less than
    ``min_known`` of its cells (too much outside the world) are drawn again.
    """
    world = world_masks(kind, seed, world_m, resolution)
    spec = map_spec(cells, resolution)
    half_world = world_m / 2.0
    while True:
        truth = _truth_for_overlap(
            spec, overlap, float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0, 2 * math.pi))
        )
        if truth is None:
            continue
        reference_in_world = Pose2D(
            float(rng.uniform(-0.6, 0.6) * half_world),
            float(rng.uniform(-0.6, 0.6) * half_world),
            float(rng.uniform(-math.pi, math.pi)),
        )
        moving_in_world = reference_in_world.compose(truth)
        if max(abs(moving_in_world.x), abs(moving_in_world.y)) > 0.75 * half_world:
            continue
        reference = cut_map(world, reference_in_world, spec)
        moving = cut_map(world, moving_in_world, spec)
        if min(reference.known_cells, moving.known_cells) < min_known * cells * cells:
            continue
        if noise > 0.0:
            reference, moving = add_noise(reference, noise, rng), add_noise(moving, noise, rng)
        return MapPair(reference, moving, truth, overlap_fraction(spec, truth), kind)


def make_unrelated_pair(
    kinds: tuple[str, str],
    seeds: tuple[int, int],
    rng: np.random.Generator,
    *,
    cells: int = 400,
    resolution: float = 0.05,
    world_m: float = 48.0,
    noise: float = 0.0,
) -> MapPair:
    """Two maps from two different worlds: no transform is right; ``truth`` is meaningless."""
    spec = map_spec(cells, resolution)
    maps = []
    for kind, seed in zip(kinds, seeds, strict=True):
        world = world_masks(kind, seed, world_m, resolution)
        pose = Pose2D(
            float(rng.uniform(-0.4, 0.4) * world_m / 2.0),
            float(rng.uniform(-0.4, 0.4) * world_m / 2.0),
            float(rng.uniform(-math.pi, math.pi)),
        )
        masks = cut_map(world, pose, spec)
        maps.append(add_noise(masks, noise, rng) if noise > 0.0 else masks)
    return MapPair(maps[0], maps[1], Pose2D(0.0, 0.0, 0.0), 0.0, "unrelated")


def transform_error(estimate: Pose2D, truth: Pose2D, spec: GridSpec) -> tuple[float, float]:
    """Rotation error (deg) and translation error (cells) of an estimate, the latter measured
    at the moving map's centre (where the frame origin sits)."""
    centre = np.array([[spec.origin_x + spec.width * spec.resolution / 2.0,
                        spec.origin_y + spec.height * spec.resolution / 2.0]])  # fmt: skip
    moved = estimate.transform_points(centre)[0] - truth.transform_points(centre)[0]
    rotation = abs(math.degrees(math.remainder(estimate.theta - truth.theta, 2 * math.pi)))
    return rotation, float(np.hypot(*moved)) / spec.resolution
