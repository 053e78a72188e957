"""Warehouse worlds: rows of shelf blocks with aisles, cross aisles and an open loading area."""

from __future__ import annotations

import numpy as np

from fleetd.core.world.generators.common import CellScale

MIN_SIZE_M = 10.0
"""Smallest warehouse side (m): a loading area and two shelf rows must fit."""
_OUTER_WALL_M = 0.2
_LOADING_DEPTH_M = (3.5, 5.0)
_SHELF_DEPTH_M = (0.9, 1.2)
_AISLE_M = (1.4, 2.0)
_END_AISLE_M = (1.4, 2.0)
_CROSS_AISLE_M = (1.8, 2.6)
_CROSS_AISLE_EVERY_M = 11.0
_PALLET_M = (0.8, 1.2)
_PALLET_CLEARANCE_M = 1.3


def build_warehouse(size_cells: int, scale: CellScale, rng: np.random.Generator) -> np.ndarray:
    """Rasterise a warehouse floor.

    A loading area of 3.5-5 m runs along the bottom wall with a few pallets on it. Above it,
    shelf rows 0.9-1.2 m deep run along x, separated by aisles of 1.4-2.0 m, with end aisles
    along both side walls, one cross aisle per ~11 m of width and an aisle below the top wall.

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
    n = size_cells
    outer = scale.at_least(_OUTER_WALL_M)
    solid = np.zeros((n, n), dtype=bool)
    solid[:outer], solid[-outer:], solid[:, :outer], solid[:, -outer:] = True, True, True, True

    loading_top = outer + scale.at_least(rng.uniform(*_LOADING_DEPTH_M))
    left = outer + scale.at_least(rng.uniform(*_END_AISLE_M))
    right = n - outer - scale.at_least(rng.uniform(*_END_AISLE_M))
    top_limit = n - outer - scale.at_least(rng.uniform(*_AISLE_M))

    # Shelf segments along x: the span between the end aisles minus the cross aisles.
    crossings = max(1, round((right - left) * scale.resolution / _CROSS_AISLE_EVERY_M))
    cuts = np.linspace(left, right, crossings + 2)[1:-1]
    segments, start = [], left
    for centre in cuts:
        width = scale.at_least(rng.uniform(*_CROSS_AISLE_M))
        jitter = int(rng.integers(-width, width + 1))
        c0 = int(centre) - width // 2 + jitter
        segments.append((start, c0))
        start = c0 + width
    segments.append((start, right))

    row = loading_top + scale.at_least(rng.uniform(*_AISLE_M)) // 2
    while True:
        depth = scale.at_least(rng.uniform(*_SHELF_DEPTH_M))
        if row + depth > top_limit:
            break
        for c0, c1 in segments:
            if c1 > c0:
                solid[row : row + depth, c0:c1] = True
        row += depth + scale.at_least(rng.uniform(*_AISLE_M))

    _place_pallets(solid, outer, loading_top, outer, n - outer, scale, rng)
    return solid


def _place_pallets(
    solid: np.ndarray,
    r0: int,
    r1: int,
    c0: int,
    c1: int,
    scale: CellScale,
    rng: np.random.Generator,
) -> None:
    """Drop a few square pallets in rows ``[r0, r1)`` x cols ``[c0, c1)``, well apart."""
    clearance = scale.at_least(_PALLET_CLEARANCE_M)
    wanted = int(rng.integers(2, 6))
    for _attempt in range(40):
        if wanted == 0:
            break
        side = scale.at_least(rng.uniform(*_PALLET_M))
        lo_r, hi_r = r0 + clearance, r1 - clearance - side
        lo_c, hi_c = c0 + clearance, c1 - clearance - side
        if hi_r < lo_r or hi_c < lo_c:
            return
        pr, pc = int(rng.integers(lo_r, hi_r + 1)), int(rng.integers(lo_c, hi_c + 1))
        window = solid[
            pr - clearance : pr + side + clearance, pc - clearance : pc + side + clearance
        ]
        if window.any():
            continue
        solid[pr : pr + side, pc : pc + side] = True
        wanted -= 1
