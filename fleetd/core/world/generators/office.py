"""Office worlds: rooms of varied size off a grid of corridors, with doors and furniture."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fleetd.core.world.generators.common import CellScale

MIN_SIZE_M = 8.0
"""Smallest office side (m): two 2.5 m room bands and a corridor must fit."""
_OUTER_WALL_M = 0.2
_INNER_WALL_M = 0.15
_CORRIDOR_M = (1.4, 2.0)
_DOOR_M = (0.9, 1.1)
_ROOM_M = (2.5, 5.5)
_SPLIT_DEPTH_M = 7.5
_FURNITURE_CLEARANCE_M = 1.0


@dataclass(frozen=True, slots=True)
class _Rect:
    """A half-open cell rectangle ``rows [r0, r1) x cols [c0, c1)``."""

    r0: int
    c0: int
    r1: int
    c1: int


def _partition(
    length: int, part_range: tuple[int, int], gap: int, rng: np.random.Generator
) -> list[tuple[int, int]]:
    """Split ``length`` cells into parts within ``part_range`` separated by ``gap`` cells.

    Returns ``(start, stop)`` offsets. The part count is drawn among those that fit the range;
    sizes are random above the minimum and capped at the maximum. When no count fits (a length
    shorter than the minimum), the parts share the length evenly.
    """
    lo, hi = part_range
    fewest = max(1, -(-(length + gap) // (hi + gap)))
    most = max(1, (length + gap) // (lo + gap))
    count = int(rng.integers(min(fewest, most), max(fewest, most) + 1))
    spare = length - count * lo - (count - 1) * gap
    if spare < 0:
        sizes = np.full(count, (length - (count - 1) * gap) // count)
    else:
        sizes = np.minimum(lo + np.floor(rng.dirichlet(np.ones(count)) * spare).astype(int), hi)
    for index in range(count):  # hand out what flooring and the cap left over
        leftover = length - (count - 1) * gap - int(sizes.sum())
        sizes[index] += leftover if index == count - 1 else min(leftover, max(hi - sizes[index], 0))
    bounds, start = [], 0
    for size in sizes:
        bounds.append((start, start + int(size)))
        start += int(size) + gap
    return bounds


def _door_span(
    lo: int, hi: int, width: int, margin: int, rng: np.random.Generator
) -> tuple[int, int]:
    """Random ``(start, stop)`` of a ``width``-cell door within ``[lo + margin, hi - margin)``."""
    first, last = lo + margin, hi - margin - width
    if last < first:
        first, last = lo, max(lo, hi - width)
    start = int(rng.integers(first, last + 1))
    return start, start + width


def _corridors(
    interior: tuple[int, int],
    count: int,
    widths: list[int],
    wall: int,
    min_band: int,
    rng: np.random.Generator,
) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """Place ``count`` corridors across ``interior`` so every band between them fits a room.

    Returns the corridors' ``(start, stop)`` cells and the ``count + 1`` bands' ``(start, stop)``
    cells; bands stop one inner wall short of each corridor.
    """
    lo, hi = interior
    fixed = sum(widths) + 2 * wall * count
    spare = max(hi - lo - fixed - (count + 1) * min_band, 0)
    depths = min_band + np.floor(rng.dirichlet(np.full(count + 1, 4.0)) * spare).astype(int)
    depths[-1] = hi - lo - fixed - int(depths[:-1].sum())
    corridors, bands, cursor = [], [], lo
    for index, width in enumerate(widths):
        bands.append((cursor, cursor + int(depths[index])))
        start = cursor + int(depths[index]) + wall
        corridors.append((start, start + width))
        cursor = start + width + wall
    bands.append((cursor, hi))
    return corridors, bands


def build_office(size_cells: int, scale: CellScale, rng: np.random.Generator) -> np.ndarray:
    """Rasterise an office floor.

    Horizontal corridors (one per ~20 m, at least one) and vertical corridors (one per ~20 m
    from 12 m up) run wall to wall; the blocks between them are cut along x into rooms 2.5-5.5 m
    wide. A block deeper than 7.5 m holds two rooms, one above the other; each room opens onto
    its adjacent corridor, or into its neighbour when it has none (a back room against the
    outer wall). Some side-by-side rooms also share a door; no room has more than two. Doors
    are 0.9-1.1 m, corridors 1.4-2.0 m, and large rooms get a table with 1 m of clearance all
    round.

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
    size_m = n * scale.resolution
    outer = scale.at_least(_OUTER_WALL_M)
    wall = scale.at_least(_INNER_WALL_M)
    margin = scale.at_least(0.2)
    room_range = (scale.at_least(_ROOM_M[0]), scale.nearest(_ROOM_M[1]))
    interior = (outer, n - outer)
    solid = np.ones((n, n), dtype=bool)

    def corridor_widths(count: int) -> list[int]:
        return [scale.at_least(rng.uniform(*_CORRIDOR_M)) for _ in range(count)]

    def door_width() -> int:
        return scale.at_least(rng.uniform(*_DOOR_M))

    h_count = max(1, round(size_m / 20.0))
    v_count = round(size_m / 20.0) if size_m >= 12.0 else 0
    h_corridors, bands = _corridors(
        interior, h_count, corridor_widths(h_count), wall, room_range[0], rng
    )
    v_corridors, columns = _corridors(
        interior, v_count, corridor_widths(v_count), wall, room_range[0], rng
    )
    for r0, r1 in h_corridors:
        solid[r0:r1, outer : n - outer] = False
    for c0, c1 in v_corridors:
        solid[outer : n - outer, c0:c1] = False

    rooms: list[_Rect] = []
    door_counts: list[int] = []
    for band_r0, band_r1 in bands:
        # Door rows through the inner wall to the corridor below / above, if there is one.
        below = (band_r0 - wall, band_r0) if band_r0 > outer else None
        above = (band_r1, band_r1 + wall) if band_r1 < n - outer else None
        depth = band_r1 - band_r0
        for col_lo, col_hi in columns:
            for s0, s1 in _partition(col_hi - col_lo, room_range, wall, rng):
                c0, c1 = col_lo + s0, col_lo + s1

                def open_door(rows: tuple[int, int], c0: int = c0, c1: int = c1) -> None:
                    span = _door_span(c0, c1, door_width(), margin, rng)
                    solid[rows[0] : rows[1], span[0] : span[1]] = False

                if depth * scale.resolution <= _SPLIT_DEPTH_M:
                    sides = [side for side in (below, above) if side is not None]
                    open_door(sides[int(rng.integers(len(sides)))])
                    rooms.append(_Rect(band_r0, c0, band_r1, c1))
                    door_counts.append(1)
                    continue
                split = band_r0 + int(depth * rng.uniform(0.4, 0.6))
                lower, upper = _Rect(band_r0, c0, split, c1), _Rect(split + wall, c0, band_r1, c1)
                for side in (below, above):
                    if side is not None:
                        open_door(side)
                if below is None or above is None:  # a back room opens into its front room
                    open_door((split, split + wall))
                rooms += [lower, upper]
                door_counts += [2 if above is None else 1, 2 if below is None else 1]
    for room in rooms:
        solid[room.r0 : room.r1, room.c0 : room.c1] = False

    _add_side_doors(solid, rooms, door_counts, wall, margin, door_width, rng)
    _add_furniture(solid, rooms, scale, rng)
    return solid


def _add_side_doors(
    solid: np.ndarray,
    rooms: list[_Rect],
    door_counts: list[int],
    wall: int,
    margin: int,
    door_width: Callable[[], int],
    rng: np.random.Generator,
) -> None:
    """Join some side-by-side rooms by a door, never giving a room more than two doors."""
    by_corner = {(room.r0, room.r1, room.c0): index for index, room in enumerate(rooms)}
    for left_index, left in enumerate(rooms):
        right_index = by_corner.get((left.r0, left.r1, left.c1 + wall))
        if right_index is None or max(door_counts[left_index], door_counts[right_index]) >= 2:
            continue
        if rng.random() < 0.35:
            d0, d1 = _door_span(left.r0, left.r1, door_width(), margin, rng)
            solid[d0:d1, left.c1 : left.c1 + wall] = False
            door_counts[left_index] += 1
            door_counts[right_index] += 1


def _add_furniture(
    solid: np.ndarray, rooms: list[_Rect], scale: CellScale, rng: np.random.Generator
) -> None:
    """Place a table in large rooms, with clearance all round so nothing is cut off."""
    clear = scale.at_least(_FURNITURE_CLEARANCE_M)
    for room in rooms:
        free_h, free_w = room.r1 - room.r0 - 2 * clear, room.c1 - room.c0 - 2 * clear
        min_side = scale.at_least(0.6)
        if min(free_h, free_w) < min_side or rng.random() > 0.75:
            continue
        table_h = int(rng.integers(min_side, min(free_h, scale.nearest(1.6)) + 1))
        table_w = int(rng.integers(min_side, min(free_w, scale.nearest(1.6)) + 1))
        r0 = room.r0 + clear + int(rng.integers(0, free_h - table_h + 1))
        c0 = room.c0 + clear + int(rng.integers(0, free_w - table_w + 1))
        solid[r0 : r0 + table_h, c0 : c0 + table_w] = True
