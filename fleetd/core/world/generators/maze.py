"""Maze worlds: a randomised-DFS perfect maze on a ~1.6 m lattice, with a few loops opened."""

from __future__ import annotations

import numpy as np

from fleetd.core.world.generators.common import CellScale

MIN_SIZE_M = 4.0
"""Smallest maze side (m): a 2 x 2 lattice must fit."""
_PITCH_M = 1.6
_WALL_M = 0.2
_MIN_CORRIDOR_M = 1.0
_LOOP_FRACTION = 0.08


def _perfect_maze(count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Carve a spanning tree of a ``count`` x ``count`` lattice by randomised depth-first search.

    Returns
    -------
    open_east : (count, count - 1) bool
        True where the wall between lattice cells ``(i, j)`` and ``(i, j + 1)`` is removed.
    open_north : (count - 1, count) bool
        True where the wall between ``(i, j)`` and ``(i + 1, j)`` is removed.
    """
    open_east = np.zeros((count, count - 1), dtype=bool)
    open_north = np.zeros((count - 1, count), dtype=bool)
    visited = np.zeros((count, count), dtype=bool)
    start = (int(rng.integers(count)), int(rng.integers(count)))
    visited[start] = True
    stack = [start]
    steps = ((0, 1), (0, -1), (1, 0), (-1, 0))
    while stack:
        i, j = stack[-1]
        options = [
            (i + di, j + dj)
            for di, dj in steps
            if 0 <= i + di < count and 0 <= j + dj < count and not visited[i + di, j + dj]
        ]
        if not options:
            stack.pop()
            continue
        ni, nj = options[int(rng.integers(len(options)))]
        if ni == i:
            open_east[i, min(j, nj)] = True
        else:
            open_north[min(i, ni), j] = True
        visited[ni, nj] = True
        stack.append((ni, nj))
    return open_east, open_north


def _open_loops(walls: np.ndarray, fraction: float, rng: np.random.Generator) -> None:
    """Open ``fraction`` of the still-closed walls in ``walls`` (bool, True = open), in place."""
    closed = np.flatnonzero(~walls)
    take = min(closed.size, max(1, round(fraction * walls.size)))
    walls.flat[rng.choice(closed, size=take, replace=False)] = True


def build_maze(size_cells: int, scale: CellScale, rng: np.random.Generator) -> np.ndarray:
    """Rasterise a maze.

    The interior is divided into ``k x k`` square lattice cells of about 1.6 m separated by
    0.2 m walls (corridors at least 1.0 m wide); a randomised DFS opens a spanning tree, then
    about 8 % of the remaining walls are removed to make loops. Leftover cells from rounding go
    to the outer wall.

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
    wall = scale.at_least(_WALL_M)
    interior = size_cells - 2 * wall
    count = max(2, (interior + wall) // scale.nearest(_PITCH_M))
    corridor = (interior - (count - 1) * wall) // count
    if corridor < scale.at_least(_MIN_CORRIDOR_M):
        count -= 1
        corridor = (interior - (count - 1) * wall) // count
    offset = wall + (interior - count * corridor - (count - 1) * wall) // 2
    pitch = corridor + wall

    open_east, open_north = _perfect_maze(count, rng)
    _open_loops(open_east, _LOOP_FRACTION, rng)
    _open_loops(open_north, _LOOP_FRACTION, rng)

    solid = np.ones((size_cells, size_cells), dtype=bool)
    span = offset + pitch * np.arange(count)  # first row/col of each lattice cell
    for i in range(count):
        r0 = span[i]
        for j in range(count):
            c0 = span[j]
            solid[r0 : r0 + corridor, c0 : c0 + corridor] = False
            if j < count - 1 and open_east[i, j]:
                solid[r0 : r0 + corridor, c0 + corridor : c0 + pitch] = False
            if i < count - 1 and open_north[i, j]:
                solid[r0 + corridor : r0 + pitch, c0 : c0 + corridor] = False
    return solid
