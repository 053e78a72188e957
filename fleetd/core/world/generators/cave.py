"""Cave worlds: cellular-automaton caverns, smoothed, with narrow passages removed and joined."""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from fleetd.core.world.generators.common import (
    EIGHT_CONNECTED,
    MIN_WALL_M,
    CellScale,
    add_outer_wall,
    carve_capsule,
)

MIN_SIZE_M = 6.0
"""Smallest cave side (m)."""
_OUTER_WALL_M = 0.2
_COARSE_CELL_M = 0.4
_INITIAL_ROCK = 0.46
_AUTOMATON_STEPS = 5
_SMOOTHING_SIGMA_M = 0.2
_MIN_PASSAGE_M = 1.0
_TUNNEL_M = 1.2
_MIN_CENTRE_PATCH_M2 = 0.25
_MIN_OPEN_FRACTION = 0.3
_MAX_DRAWS = 8


def _automaton(shape: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """Run the 4-5 rule on random rock: a cell is rock when 5 or more of its 3 x 3 block are."""
    rock = rng.random(shape) < _INITIAL_ROCK
    for _step in range(_AUTOMATON_STEPS):
        padded = np.pad(rock, 1, constant_values=True)
        neighbours = ndimage.convolve(padded.astype(np.int16), np.ones((3, 3), np.int16))
        rock = neighbours[1:-1, 1:-1] >= 5
    return rock


def _wide_space(solid: np.ndarray, scale: CellScale) -> np.ndarray:
    """Keep only free space a 1.0 m disc can sweep from the largest chamber; return the solid.

    The disc centre may stand where the free space's distance field exceeds the disc radius.
    Each 8-connected set of such centres sweeps one chamber; every chamber with room for a
    0.25 m² patch of centres is joined to the largest by a straight 1.2 m tunnel between the
    nearest centres, whose middle is centre space too. The result is the swept area of the
    joined centres plus the tunnels, so no passage anywhere is narrower than the disc.
    """
    radius = _MIN_PASSAGE_M / 2.0 / scale.resolution
    tunnel_radius = scale.at_least(_TUNNEL_M) / 2.0
    centres = ndimage.distance_transform_edt(np.pad(~solid, 1))[1:-1, 1:-1] > radius
    labels, count = ndimage.label(centres, structure=EIGHT_CONNECTED)
    if count == 0:
        return np.ones_like(solid)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    min_cells = _MIN_CENTRE_PATCH_M2 / scale.resolution**2
    order = [int(label) for label in np.argsort(sizes)[::-1] if sizes[label] >= min_cells]
    if not order:
        order = [int(np.argmax(sizes))]
    joined = labels == order[0]
    rock_left = np.ones_like(solid)  # False along the tunnels
    for label in order[1:]:
        chamber = labels == label
        if (joined & chamber).any():
            continue
        distance, nearest = ndimage.distance_transform_edt(~joined, return_indices=True)
        flat = int(np.argmin(np.where(chamber, distance, np.inf)))
        row, col = np.unravel_index(flat, solid.shape)
        start = (int(row), int(col))
        end = (int(nearest[0, row, col]), int(nearest[1, row, col]))
        carve_capsule(rock_left, start, end, tunnel_radius)
        centre_line = np.ones_like(solid)
        carve_capsule(centre_line, start, end, max(tunnel_radius - radius, 1.0))
        joined |= chamber | ~centre_line
    swept = ndimage.distance_transform_edt(~joined) <= radius
    return ~(swept | ~rock_left)


def _one_cave(size_cells: int, scale: CellScale, rng: np.random.Generator) -> np.ndarray:
    """One cave draw; see :func:`build_cave`."""
    coarse = max(4, math.ceil(size_cells * scale.resolution / _COARSE_CELL_M))
    rock = _automaton((coarse, coarse), rng).astype(np.float64)
    # Bilinear upsampling, aligning the lattice cell centres with the fine cells they cover.
    lattice_coord = (np.arange(size_cells) + 0.5) * (coarse / size_cells) - 0.5
    rows, cols = np.meshgrid(lattice_coord, lattice_coord, indexing="ij")
    field = ndimage.map_coordinates(rock, [rows, cols], order=1, mode="nearest")
    field = ndimage.gaussian_filter(field, _SMOOTHING_SIGMA_M / scale.resolution, mode="nearest")
    solid = field >= 0.5
    outer = scale.at_least(_OUTER_WALL_M)
    thin_rock = np.ones((scale.at_least(MIN_WALL_M),) * 2, dtype=bool)
    add_outer_wall(solid, outer)
    solid = ndimage.binary_opening(solid, structure=thin_rock)
    add_outer_wall(solid, outer)
    solid = _wide_space(solid, scale)
    solid = ndimage.binary_opening(solid, structure=thin_rock)
    add_outer_wall(solid, outer)
    return solid


def build_cave(size_cells: int, scale: CellScale, rng: np.random.Generator) -> np.ndarray:
    """Rasterise a cave.

    A 4-5 cellular automaton on a 0.4 m lattice gives the caverns; the lattice is upsampled
    bilinearly and Gaussian-smoothed into round walls. Rock thinner than 0.15 m is removed,
    and only the space a 1.0 m disc can sweep from the largest chamber is kept, the other
    chambers being joined to it by 1.2 m tunnels (see :func:`_wide_space`). A draw with less
    than 30 % free space is redrawn from the same generator (up to 8 draws; the most open is
    kept), which matters for small caves only.

    Parameters
    ----------
    size_cells : int
        Side of the square world, cells.
    scale : CellScale
        Metre-to-cell conversion.
    rng : numpy.random.Generator
        The only source of randomness.

    Returns
    -------
    (size_cells, size_cells) bool
        True where solid.
    """
    best = _one_cave(size_cells, scale, rng)
    for _draw in range(_MAX_DRAWS - 1):
        if 1.0 - float(best.mean()) >= _MIN_OPEN_FRACTION:
            break
        solid = _one_cave(size_cells, scale, rng)
        if solid.sum() < best.sum():
            best = solid
    return best
