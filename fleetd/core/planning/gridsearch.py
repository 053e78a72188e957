"""Compiled grid-search kernels: A*, multi-source Dijkstra distance fields and field descent.

Cost model
----------
Every kernel here, and the reference the tests build with ``scipy.sparse.csgraph``, uses one model.

* Input is a ``(H, W)`` uint8 planning-cost array, as returned by
  :meth:`fleetd.core.costmap.values.Costmap.planning_cost` (unknown space already resolved).
  A cell is *passable* when its cost is below ``INSCRIBED_INFLATED_OBSTACLE`` (253).
* Moves are 8-connected. A diagonal move is allowed only when both orthogonal neighbours it
  passes between are passable (no corner cutting).
* Moving from cell ``u`` to a passable neighbour ``v`` costs
  ``step * resolution * (1 + cost_weight * cost[v] / 252)`` with ``step`` 1 (orthogonal) or
  ``sqrt(2)`` (diagonal). With ``cost_weight = 0`` costs are metres.
* The cell a search starts from (the A* start, every Dijkstra source) is never *entered*, so its
  own cost is not checked: a robot whose centre sits in inflated or inscribed cost can plan out.
* The A* heuristic is the octile distance times ``resolution``. Every move costs at least its
  length (the factor is >= 1), so the heuristic is admissible and consistent, and A* returns an
  optimal path for this model.

The kernels are compiled with numba (``cache=True``: the first call in a fresh environment pays
a compile of a few seconds, later processes load the cached machine code; ``nogil=True``: they
run in threads in parallel). :func:`warm_up` compiles or loads them up front and reports the
time. The Python wrappers validate inputs, allocate state and, for A*, run the search in
chunks of expansions so a wall-time limit can be checked between chunks.
"""

from __future__ import annotations

import logging
import math
import time
from enum import IntEnum
from typing import NamedTuple

import numba
import numpy as np

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE, MAX_NON_OBSTACLE

logger = logging.getLogger(__name__)

SQRT2 = math.sqrt(2.0)
DEFAULT_CHUNK_EXPANSIONS = 1 << 16
"""Expansions per compiled A* call between wall-clock checks (a few ms on a desktop CPU)."""

_IMPASSABLE = INSCRIBED_INFLATED_OBSTACLE
_UNSEEN, _OPEN, _CLOSED = 0, 1, 2
_KERNEL_FOUND, _KERNEL_NO_PATH, _KERNEL_BUDGET = 0, 1, 2
_MAX_CELLS = np.iinfo(np.int32).max


class SearchStatus(IntEnum):
    """How an A* search ended."""

    FOUND = 0
    NO_PATH = 1
    EXPANSION_LIMIT = 2
    TIMEOUT = 3


class GridSearchResult(NamedTuple):
    """What :func:`astar` returns; unpacks as ``path_rc, total_cost, expansions, status``.

    Attributes
    ----------
    path_rc : (N, 2) int32
        ``(row, col)`` cells from start to goal; ``(0, 2)`` unless ``status`` is ``FOUND``.
    total_cost : float
        Path cost in the module's cost model (``inf`` when no path was found).
    expansions : int
        Nodes taken off the open list.
    status : SearchStatus
        How the search ended.
    """

    path_rc: np.ndarray
    total_cost: float
    expansions: int
    status: SearchStatus


# --------------------------------------------------------------------------- heap
# A binary min-heap over parallel arrays with an index (pos) per cell for decrease-key, so the
# heap never holds more than H*W entries. Order: smaller key first; on equal keys larger tie.


@numba.njit(cache=True, nogil=True)
def _sift_up(heap_key, heap_tie, heap_node, pos, i):
    key, tie, node = heap_key[i], heap_tie[i], heap_node[i]
    while i > 0:
        up = (i - 1) >> 1
        up_key = heap_key[up]
        if key < up_key or (key == up_key and tie > heap_tie[up]):
            heap_key[i] = up_key
            heap_tie[i] = heap_tie[up]
            moved = heap_node[up]
            heap_node[i] = moved
            pos[moved] = i
            i = up
        else:
            break
    heap_key[i], heap_tie[i], heap_node[i] = key, tie, node
    pos[node] = i


@numba.njit(cache=True, nogil=True)
def _push(heap_key, heap_tie, heap_node, pos, size, key, tie, node):
    heap_key[size], heap_tie[size], heap_node[size] = key, tie, node
    _sift_up(heap_key, heap_tie, heap_node, pos, size)
    return size + 1


@numba.njit(cache=True, nogil=True)
def _pop(heap_key, heap_tie, heap_node, pos, size):
    """Remove the top entry; return the new size. Read the top before calling."""
    size -= 1
    if size == 0:
        return 0
    # Floyd's variant: walk the hole down to a leaf along the smaller children (one comparison
    # per level), then sift the former last entry up from there; it seldom climbs far. About
    # 1.5x faster than the textbook sift-down here.
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        right = child + 1
        if right < size and (
            heap_key[right] < heap_key[child]
            or (heap_key[right] == heap_key[child] and heap_tie[right] > heap_tie[child])
        ):
            child = right
        heap_key[i] = heap_key[child]
        heap_tie[i] = heap_tie[child]
        moved = heap_node[child]
        heap_node[i] = moved
        pos[moved] = i
        i = child
    heap_key[i], heap_tie[i], heap_node[i] = heap_key[size], heap_tie[size], heap_node[size]
    _sift_up(heap_key, heap_tie, heap_node, pos, i)
    return size


# --------------------------------------------------------------------------- neighbourhood


@numba.njit(cache=True, nogil=True)
def _valid_moves(passable, node, row, col, height, width, ok):
    """Fill ``ok[k]`` with whether the move ``node -> node + offset[k]`` is allowed.

    Order of ``k``: N, S, E, W, NE, NW, SE, SW (N = row + 1). ``passable`` is indexed flat;
    ``node`` is ``row * width + col``.
    """
    north = row + 1 < height and passable[node + width]
    south = row > 0 and passable[node - width]
    east = col + 1 < width and passable[node + 1]
    west = col > 0 and passable[node - 1]
    ok[0] = north
    ok[1] = south
    ok[2] = east
    ok[3] = west
    ok[4] = north and east and passable[node + width + 1]
    ok[5] = north and west and passable[node + width - 1]
    ok[6] = south and east and passable[node - width + 1]
    ok[7] = south and west and passable[node - width - 1]


@numba.njit(cache=True, nogil=True)
def _offsets(width):
    return np.array(
        [width, -width, 1, -1, width + 1, width - 1, -width + 1, -width - 1], dtype=np.int64
    )


@numba.njit(cache=True, nogil=True)
def _step_lengths():
    s = math.sqrt(2.0)
    return np.array([1.0, 1.0, 1.0, 1.0, s, s, s, s])


# --------------------------------------------------------------------------- A*


@numba.njit(cache=True, nogil=True)
def _astar_chunk(
    cost, passable, width, goal, lut, resolution,
    g, parent, state, heap_key, heap_tie, heap_node, pos, counters, budget,
):  # fmt: skip
    """Run up to ``budget`` expansions; ``counters`` = [heap size, expansions so far]."""
    height = cost.size // width
    size = counters[0]
    expansions = counters[1]
    stop = expansions + budget
    goal_row = goal // width
    goal_col = goal - goal_row * width
    diag_extra = math.sqrt(2.0) - 1.0
    offsets = _offsets(width)
    d_rows = np.array([1, -1, 0, 0, 1, 1, -1, -1])
    d_cols = np.array([0, 0, 1, -1, 1, -1, 1, -1])
    steps = _step_lengths()
    ok = np.zeros(8, dtype=np.bool_)
    status = _KERNEL_NO_PATH
    while size > 0:
        if expansions >= stop:
            status = _KERNEL_BUDGET
            break
        node = heap_node[0]
        size = _pop(heap_key, heap_tie, heap_node, pos, size)
        state[node] = _CLOSED
        expansions += 1
        if node == goal:
            status = _KERNEL_FOUND
            break
        row = node // width
        col = node - row * width
        _valid_moves(passable, node, row, col, height, width, ok)
        g_node = g[node]
        for k in range(8):
            if not ok[k]:
                continue
            nb = node + offsets[k]
            seen = state[nb]
            if seen == _CLOSED:
                continue
            g_new = g_node + steps[k] * lut[cost[nb]]
            if seen == _OPEN and g_new >= g[nb]:
                continue
            # Octile distance; row and col from the move, since integer division is slow.
            d_row = abs(row + d_rows[k] - goal_row)
            d_col = abs(col + d_cols[k] - goal_col)
            if d_row > d_col:
                h = resolution * (d_row + diag_extra * d_col)
            else:
                h = resolution * (d_col + diag_extra * d_row)
            g[nb] = g_new
            parent[nb] = node
            if seen == _OPEN:
                p = pos[nb]
                heap_key[p] = g_new + h
                heap_tie[p] = g_new
                _sift_up(heap_key, heap_tie, heap_node, pos, p)
            else:
                state[nb] = _OPEN
                size = _push(heap_key, heap_tie, heap_node, pos, size, g_new + h, g_new, nb)
    counters[0] = size
    counters[1] = expansions
    return status


@numba.njit(cache=True, nogil=True)
def _trace_back(parent, start, goal, width):
    count = 1
    node = goal
    while node != start:
        node = parent[node]
        count += 1
    path = np.empty((count, 2), dtype=np.int32)
    node = goal
    for i in range(count - 1, -1, -1):
        row = node // width
        path[i, 0] = row
        path[i, 1] = node - row * width
        node = parent[node]
    return path


def astar(
    cost: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    resolution: float,
    cost_weight: float,
    max_expansions: int | None = None,
    *,
    timeout_s: float | None = None,
    chunk_expansions: int = DEFAULT_CHUNK_EXPANSIONS,
) -> GridSearchResult:
    """Optimal 8-connected A* over a planning-cost grid (cost model in the module docstring).

    Parameters
    ----------
    cost : (H, W) uint8
        Planning cost, 0..252 passable, >= 253 impassable.
    start, goal : (int, int)
        ``(row, col)`` cells. The start cell's own cost is not checked; the goal must be passable.
    resolution : float
        Cell size, m/cell (> 0).
    cost_weight : float
        Weight of cell cost against distance (>= 0); 0 gives shortest metres.
    max_expansions : int, optional
        Give up with ``EXPANSION_LIMIT`` after this many expansions (default ``H * W``).
    timeout_s : float, optional
        Give up with ``TIMEOUT`` when this much wall time (s) has passed; checked every
        ``chunk_expansions`` expansions, so it can overrun by one chunk.
    chunk_expansions : int
        Expansions per compiled call between wall-clock checks.

    Returns
    -------
    GridSearchResult
        ``(path_rc (N, 2) int32, total_cost float, expansions int, status SearchStatus)``.

    Raises
    ------
    ValueError
        On a malformed grid, an endpoint outside the grid, or a non-positive parameter.
    """
    t0 = time.perf_counter()
    cost = _as_cost_grid(cost)
    height, width = cost.shape
    start_flat = _flat_cell(start, cost.shape, "start")
    goal_flat = _flat_cell(goal, cost.shape, "goal")
    lut = step_factor_lut(resolution, cost_weight)
    n_cells = height * width
    limit = n_cells if max_expansions is None else int(max_expansions)
    if limit < 1:
        raise ValueError(f"max_expansions must be >= 1, got {max_expansions}")
    if chunk_expansions < 1:
        raise ValueError(f"chunk_expansions must be >= 1, got {chunk_expansions}")
    if timeout_s is not None and not timeout_s > 0:
        raise ValueError(f"timeout_s must be > 0 (or None for no limit), got {timeout_s}")

    cost_flat = cost.ravel()
    empty = np.empty((0, 2), dtype=np.int32)
    if cost_flat[goal_flat] >= _IMPASSABLE:
        return GridSearchResult(empty, math.inf, 0, SearchStatus.NO_PATH)
    if start_flat == goal_flat:
        only_cell = np.array([divmod(goal_flat, width)], dtype=np.int32)
        return GridSearchResult(only_cell, 0.0, 0, SearchStatus.FOUND)

    passable = cost_flat < _IMPASSABLE
    # Only ``state`` needs initialising: g, parent and pos are read only for seen cells.
    state = np.zeros(n_cells, dtype=np.uint8)
    g = np.empty(n_cells, dtype=np.float64)
    parent = np.empty(n_cells, dtype=np.int32)
    pos = np.empty(n_cells, dtype=np.int32)
    heap_key = np.empty(n_cells, dtype=np.float64)
    heap_tie = np.empty(n_cells, dtype=np.float64)
    heap_node = np.empty(n_cells, dtype=np.int32)
    goal_row, goal_col = divmod(goal_flat, width)
    start_row, start_col = divmod(start_flat, width)
    d_row, d_col = abs(goal_row - start_row), abs(goal_col - start_col)
    heap_key[0] = resolution * (max(d_row, d_col) + (SQRT2 - 1.0) * min(d_row, d_col))
    heap_tie[0] = 0.0
    heap_node[0] = start_flat
    pos[start_flat] = 0
    state[start_flat] = _OPEN
    g[start_flat] = 0.0
    parent[start_flat] = start_flat
    counters = np.array([1, 0], dtype=np.int64)

    while True:
        budget = min(chunk_expansions, limit - int(counters[1]))
        outcome = _astar_chunk(
            cost_flat, passable, width, goal_flat, lut, float(resolution),
            g, parent, state, heap_key, heap_tie, heap_node, pos, counters, budget,
        )  # fmt: skip
        expansions = int(counters[1])
        if outcome == _KERNEL_FOUND:
            path = _trace_back(parent, start_flat, goal_flat, width)
            return GridSearchResult(path, float(g[goal_flat]), expansions, SearchStatus.FOUND)
        if outcome == _KERNEL_NO_PATH:
            return GridSearchResult(empty, math.inf, expansions, SearchStatus.NO_PATH)
        if expansions >= limit:
            return GridSearchResult(empty, math.inf, expansions, SearchStatus.EXPANSION_LIMIT)
        if timeout_s is not None and time.perf_counter() - t0 > timeout_s:
            return GridSearchResult(empty, math.inf, expansions, SearchStatus.TIMEOUT)


# --------------------------------------------------------------------------- Dijkstra field


@numba.njit(cache=True, nogil=True)
def _target_marks(targets, n_cells):
    """A mask of the target cells (empty without targets) and how many distinct ones."""
    is_target = np.zeros(n_cells if len(targets) else 0, dtype=np.bool_)
    pending = 0
    for target in targets:
        if not is_target[target]:
            is_target[target] = True
            pending += 1
    return is_target, pending


@numba.njit(cache=True, nogil=True)
def _dijkstra_kernel(cost, passable, width, sources, lut, max_cost, targets, dist):
    n_cells = cost.size
    height = n_cells // width
    state = np.zeros(n_cells, dtype=np.uint8)
    pos = np.empty(n_cells, dtype=np.int32)
    heap_key = np.empty(n_cells, dtype=np.float64)
    heap_tie = np.zeros(n_cells, dtype=np.float64)
    heap_node = np.empty(n_cells, dtype=np.int32)
    offsets = _offsets(width)
    steps = _step_lengths()
    ok = np.zeros(8, dtype=np.bool_)
    # with targets given, stop once every one of them is final
    is_target, pending = _target_marks(targets, n_cells)
    size = 0
    for source in sources:
        if state[source] == _UNSEEN:
            state[source] = _OPEN
            dist[source] = 0.0
            size = _push(heap_key, heap_tie, heap_node, pos, size, 0.0, 0.0, source)
    while size > 0:
        d_node = heap_key[0]
        if d_node > max_cost:
            break
        node = heap_node[0]
        size = _pop(heap_key, heap_tie, heap_node, pos, size)
        state[node] = _CLOSED
        if pending and is_target[node]:
            pending -= 1
            if pending == 0:
                break
        row = node // width
        _valid_moves(passable, node, row, node - row * width, height, width, ok)
        for k in range(8):
            if not ok[k]:
                continue
            nb = node + offsets[k]
            seen = state[nb]
            if seen == _CLOSED:
                continue
            d_new = d_node + steps[k] * lut[cost[nb]]
            if seen == _OPEN:
                if d_new < dist[nb]:
                    dist[nb] = d_new
                    p = pos[nb]
                    heap_key[p] = d_new
                    _sift_up(heap_key, heap_tie, heap_node, pos, p)
            else:
                state[nb] = _OPEN
                dist[nb] = d_new
                size = _push(heap_key, heap_tie, heap_node, pos, size, d_new, 0.0, nb)
    # Cells still open lie beyond max_cost (or past the last target): report them unreachable,
    # not half-finished.
    for i in range(size):
        dist[heap_node[i]] = np.inf


@numba.njit(cache=True, nogil=True)
def _make_room(nodes, dists, heads, tails):
    """Room at the end of both FIFO queues (rows of ``nodes``/``dists``): slide or grow."""
    live = max(tails[0] - heads[0], tails[1] - heads[1])
    capacity = nodes.shape[1] if 2 * live <= nodes.shape[1] else 2 * nodes.shape[1]
    moved_nodes = np.empty((2, capacity), dtype=nodes.dtype)
    moved_dists = np.empty((2, capacity), dtype=dists.dtype)
    for q in range(2):
        count = tails[q] - heads[q]
        moved_nodes[q, :count] = nodes[q, heads[q] : tails[q]]
        moved_dists[q, :count] = dists[q, heads[q] : tails[q]]
        heads[q], tails[q] = 0, count
    return moved_nodes, moved_dists


@numba.njit(cache=True, nogil=True)
def _geodesic_kernel(passable, width, sources, resolution, max_cost, targets, dist):
    """Dijkstra for ``cost_weight = 0``, where a move costs ``resolution`` or ``sqrt(2)`` times it.

    With two step lengths, two FIFO queues replace the heap: cells leave the search in
    non-decreasing distance, so the entries each queue receives (distance + its step) arrive
    in non-decreasing order, and the smaller of the two queue heads is always the global
    minimum. Superseded entries are skipped when popped.
    """
    n_cells = passable.size
    height = n_cells // width
    closed = np.zeros(n_cells, dtype=np.bool_)
    capacity = max(64, n_cells // 4, 2 * len(sources))
    nodes = np.empty((2, capacity), dtype=np.int32)  # row 0 straight moves, row 1 diagonal
    dists = np.empty((2, capacity), dtype=np.float64)
    heads = np.zeros(2, dtype=np.int64)
    tails = np.zeros(2, dtype=np.int64)
    offsets = _offsets(width)
    steps = _step_lengths() * resolution
    ok = np.zeros(8, dtype=np.bool_)
    is_target, pending = _target_marks(targets, n_cells)
    for source in sources:
        if dist[source] > 0.0:
            dist[source] = 0.0
            nodes[0, tails[0]] = source
            dists[0, tails[0]] = 0.0
            tails[0] += 1
    while heads[0] < tails[0] or heads[1] < tails[1]:
        q = 0
        if heads[0] == tails[0] or (
            heads[1] < tails[1] and dists[1, heads[1]] < dists[0, heads[0]]
        ):
            q = 1
        node = nodes[q, heads[q]]
        d_node = dists[q, heads[q]]
        heads[q] += 1
        if closed[node] or d_node > dist[node]:
            continue
        if d_node > max_cost:
            break
        closed[node] = True
        if pending and is_target[node]:
            pending -= 1
            if pending == 0:
                break
        row = node // width
        _valid_moves(passable, node, row, node - row * width, height, width, ok)
        for k in range(8):
            if not ok[k]:
                continue
            nb = node + offsets[k]
            d_new = d_node + steps[k]
            if closed[nb] or d_new >= dist[nb]:
                continue
            dist[nb] = d_new
            q = 0 if k < 4 else 1
            if tails[q] == nodes.shape[1]:
                nodes, dists = _make_room(nodes, dists, heads, tails)
            nodes[q, tails[q]] = nb
            dists[q, tails[q]] = d_new
            tails[q] += 1
    # cells not final lie beyond max_cost or the last target: unreachable, not half-finished
    for i in range(n_cells):
        if not closed[i]:
            dist[i] = np.inf


def dijkstra_field(
    cost: np.ndarray,
    sources_rc: np.ndarray,
    resolution: float,
    cost_weight: float,
    max_cost: float = math.inf,
    targets_rc: np.ndarray | None = None,
) -> np.ndarray:
    """Multi-source traversal cost from the nearest source to every cell.

    Parameters
    ----------
    cost : (H, W) uint8
        Planning cost, 0..252 passable, >= 253 impassable.
    sources_rc : (K, 2) int
        ``(row, col)`` source cells (K >= 1). Their own cost is not checked.
    resolution : float
        Cell size, m/cell (> 0).
    cost_weight : float
        Weight of cell cost (>= 0); with 0 the field is geodesic metres over passable cells.
    max_cost : float
        Stop once every cell within this cost is final; farther cells are ``inf``.
    targets_rc : (T, 2) int, optional
        ``(row, col)`` cells the caller needs: the search stops as soon as all of them are
        final, and cells costlier than the last of them are ``inf``. Cells outside the grid
        are ignored.

    Returns
    -------
    (H, W) float64
        Cost (model units) of the cheapest path from any source; 0 at sources, ``inf`` where
        unreachable, beyond ``max_cost`` or beyond the farthest target.
    """
    cost = _as_cost_grid(cost)
    sources = np.asarray(sources_rc)
    if sources.ndim != 2 or sources.shape[1] != 2 or len(sources) == 0:
        raise ValueError(f"sources_rc must have shape (K, 2) with K >= 1, got {sources.shape}")
    if not np.issubdtype(sources.dtype, np.integer):
        raise ValueError(f"sources_rc must hold integer (row, col) cells, got {sources.dtype}")
    inside = (
        (sources[:, 0] >= 0)
        & (sources[:, 0] < cost.shape[0])
        & (sources[:, 1] >= 0)
        & (sources[:, 1] < cost.shape[1])
    )
    if not inside.all():
        bad = sources[~inside][0]
        raise ValueError(
            f"source cell ({bad[0]}, {bad[1]}) is outside the {cost.shape[0]}x{cost.shape[1]} grid"
        )
    if math.isnan(max_cost):
        raise ValueError("max_cost must be a number (use inf for no limit), got nan")
    lut = step_factor_lut(resolution, cost_weight)
    flat_sources = (sources[:, 0].astype(np.int64) * cost.shape[1] + sources[:, 1]).astype(np.int32)
    cost_flat = cost.ravel()
    dist = np.full(cost.size, np.inf)
    targets = _flat_cells_inside(targets_rc, cost.shape)
    passable = cost_flat < _IMPASSABLE
    if cost_weight == 0.0:
        _geodesic_kernel(
            passable, cost.shape[1], flat_sources, float(resolution), float(max_cost), targets,
            dist,
        )  # fmt: skip
    else:
        _dijkstra_kernel(
            cost_flat, passable, cost.shape[1], flat_sources, lut, float(max_cost), targets, dist
        )
    return dist.reshape(cost.shape)


def _flat_cells_inside(cells_rc: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray:
    """``(K,) int32`` flat indices of the ``(row, col)`` cells that lie inside ``shape``."""
    if cells_rc is None:
        return np.zeros(0, dtype=np.int32)
    cells = np.asarray(cells_rc, dtype=np.int64).reshape(-1, 2)
    rows, cols = cells[:, 0], cells[:, 1]
    inside = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
    return (rows[inside] * shape[1] + cols[inside]).astype(np.int32)


# --------------------------------------------------------------------------- descent


@numba.njit(cache=True, nogil=True)
def _descend_step(field, passable, height, width, node, offsets, steps, ok):
    """The neighbour the cheapest path to ``node`` came from, or -1 at a source."""
    # Moves *into* node: the neighbour itself need not be passable (it may be a source the
    # robot sits on), but a diagonal still needs both cells it passes between.
    row = node // width
    col = node - row * width
    north_in, south_in = row + 1 < height, row > 0
    east_in, west_in = col + 1 < width, col > 0
    north = north_in and passable[node + width]
    south = south_in and passable[node - width]
    east = east_in and passable[node + 1]
    west = west_in and passable[node - 1]
    ok[0], ok[1], ok[2], ok[3] = north_in, south_in, east_in, west_in
    ok[4], ok[5], ok[6], ok[7] = north and east, north and west, south and east, south and west
    here = field[node]
    best = -1
    best_slope = 0.0
    for k in range(8):
        if not ok[k]:
            continue
        there = field[node + offsets[k]]
        if there < here:
            slope = (here - there) / steps[k]
            if slope > best_slope:
                best_slope = slope
                best = node + offsets[k]
    return best


@numba.njit(cache=True, nogil=True)
def _descend_kernel(field, passable, width, goal):
    height = field.size // width
    offsets = _offsets(width)
    steps = _step_lengths()
    ok = np.zeros(8, dtype=np.bool_)
    count = 1
    node = _descend_step(field, passable, height, width, goal, offsets, steps, ok)
    while node >= 0:
        count += 1
        node = _descend_step(field, passable, height, width, node, offsets, steps, ok)
    path = np.empty((count, 2), dtype=np.int32)
    node = goal
    for i in range(count - 1, -1, -1):
        row = node // width
        path[i, 0] = row
        path[i, 1] = node - row * width
        node = _descend_step(field, passable, height, width, node, offsets, steps, ok)
    return path


def descend_field(
    field: np.ndarray, goal_rc: tuple[int, int], cost: np.ndarray | None = None
) -> np.ndarray:
    """Follow a distance field downhill from ``goal_rc`` to its source (no lower neighbour).

    At each cell the predecessor is the neighbour with the steepest descent
    ``(field[v] - field[u]) / step``: in this cost model the price of entering ``v`` does not
    depend on where it is entered from, so the steepest neighbour is the one the cheapest path
    came through, and the path's cost equals ``field[goal]``.

    Parameters
    ----------
    field : (H, W) float64
        A field from :func:`dijkstra_field`.
    goal_rc : (int, int)
        ``(row, col)`` cell to trace back from.
    cost : (H, W) uint8, optional
        The planning cost the field was computed on. It decides which diagonal moves cut
        corners. Without it, cells with a finite field count as passable, which is the same
        unless ``max_cost`` truncated the field or a source sits on an impassable cell.

    Returns
    -------
    (N, 2) int32
        ``(row, col)`` cells from the source to ``goal_rc``; ``(0, 2)`` when the field is not
        finite at the goal.
    """
    field = _kernel_array(np.asarray(field, dtype=np.float64))
    if field.ndim != 2:
        raise ValueError(f"field must be a 2-D (H, W) array, got shape {field.shape}")
    goal_flat = _flat_cell(goal_rc, field.shape, "goal_rc")
    if not math.isfinite(field.ravel()[goal_flat]):
        return np.empty((0, 2), dtype=np.int32)
    if cost is None:
        passable = np.isfinite(field).ravel()
    else:
        cost = _as_cost_grid(cost)
        if cost.shape != field.shape:
            raise ValueError(f"cost shape {cost.shape} does not match field shape {field.shape}")
        passable = cost.ravel() < _IMPASSABLE
    return _descend_kernel(field.ravel(), passable, field.shape[1], goal_flat)


# --------------------------------------------------------------------------- helpers


def step_factor_lut(resolution: float, cost_weight: float) -> np.ndarray:
    """Per-cost price of entering a cell with an orthogonal step.

    Parameters
    ----------
    resolution : float
        Cell size, m/cell (> 0).
    cost_weight : float
        Weight of cell cost (>= 0).

    Returns
    -------
    (256,) float64
        ``resolution * (1 + cost_weight * c / 252)`` for ``c`` in 0..252, ``inf`` for 253..255.
    """
    if not (math.isfinite(resolution) and resolution > 0):
        raise ValueError(f"resolution must be a positive number of m/cell, got {resolution}")
    if not (math.isfinite(cost_weight) and cost_weight >= 0):
        raise ValueError(f"cost_weight must be a finite number >= 0, got {cost_weight}")
    levels = np.arange(256, dtype=np.float64)
    lut = resolution * (1.0 + cost_weight * levels / MAX_NON_OBSTACLE)
    lut[_IMPASSABLE:] = np.inf
    return lut


def path_cost(
    cost: np.ndarray,
    path_rc: np.ndarray,
    resolution: float,
    cost_weight: float,
    *,
    allow_corner_cutting: bool = False,
) -> float:
    """Cost of a cell path in this module's model; ``inf`` if any step is not an allowed move.

    Parameters
    ----------
    cost : (H, W) uint8
        Planning cost.
    path_rc : (N, 2) int
        ``(row, col)`` cells in order. The first cell's cost is not charged or checked.
    resolution : float
        Cell size, m/cell.
    cost_weight : float
        Weight of cell cost.
    allow_corner_cutting : bool
        Accept diagonal steps past impassable orthogonal neighbours (to price paths from
        planners that allow them).

    Returns
    -------
    float
        Sum of step costs (0 for a single cell), or ``inf``.
    """
    cost = _as_cost_grid(cost)
    path = np.asarray(path_rc, dtype=np.int64)
    if path.ndim != 2 or path.shape[1] != 2 or len(path) == 0:
        raise ValueError(f"path_rc must have shape (N, 2) with N >= 1, got {path.shape}")
    if not np.all((path >= 0) & (path < np.array(cost.shape))):
        return math.inf
    delta = np.diff(path, axis=0)
    if np.any(np.abs(delta) > 1) or np.any(np.all(delta == 0, axis=1)):
        return math.inf
    entered = cost[path[1:, 0], path[1:, 1]]
    if np.any(entered >= _IMPASSABLE):
        return math.inf
    diagonal = np.all(delta != 0, axis=1)
    if not allow_corner_cutting and diagonal.any():
        before = path[:-1][diagonal]
        step = delta[diagonal]
        passed_row = cost[before[:, 0] + step[:, 0], before[:, 1]]
        passed_col = cost[before[:, 0], before[:, 1] + step[:, 1]]
        if np.any(passed_row >= _IMPASSABLE) or np.any(passed_col >= _IMPASSABLE):
            return math.inf
    lut = step_factor_lut(resolution, cost_weight)
    return float(np.sum(np.where(diagonal, SQRT2, 1.0) * lut[entered]))


def warm_up() -> float:
    """Compile (or load from numba's cache) every kernel on a tiny grid.

    Returns
    -------
    float
        Wall time taken, s: seconds on a first run, milliseconds once cached.
    """
    t0 = time.perf_counter()
    cost = np.zeros((4, 4), dtype=np.uint8)
    cost[1, 1:3] = INSCRIBED_INFLATED_OBSTACLE
    astar(cost, (0, 0), (3, 3), 0.05, 1.0)
    field = dijkstra_field(cost, np.array([[0, 0]]), 0.05, 1.0)
    dijkstra_field(cost, np.array([[0, 0]]), 0.05, 0.0)
    descend_field(field, (3, 3), cost)
    elapsed = time.perf_counter() - t0
    logger.info("grid-search kernels ready in %.3f s (numba compile or cache load)", elapsed)
    return elapsed


def _as_cost_grid(cost: np.ndarray) -> np.ndarray:
    cost = np.asarray(cost)
    if cost.ndim != 2 or cost.dtype != np.uint8:
        raise ValueError(
            f"cost must be a (H, W) uint8 planning-cost grid, got {cost.dtype} "
            f"array of shape {cost.shape}"
        )
    if cost.size == 0 or cost.size > _MAX_CELLS:
        raise ValueError(f"cost grid must have 1..{_MAX_CELLS} cells, got shape {cost.shape}")
    return _kernel_array(cost)


def _kernel_array(array: np.ndarray) -> np.ndarray:
    """``array`` as C-contiguous and writable, copying only if needed.

    numba compiles a separate specialisation (seconds) for read-only or strided arrays; giving
    the kernels one layout keeps them to the one compiled by :func:`warm_up`.
    """
    return np.require(array, requirements=("C", "W"))


def _flat_cell(cell: tuple[int, int], shape: tuple[int, ...], what: str) -> int:
    row, col = (int(v) for v in cell)
    if not (0 <= row < shape[0] and 0 <= col < shape[1]):
        raise ValueError(
            f"{what} cell ({row}, {col}) is outside the {shape[0]}x{shape[1]} grid "
            f"(rows 0..{shape[0] - 1}, cols 0..{shape[1] - 1})"
        )
    return row * shape[1] + col
