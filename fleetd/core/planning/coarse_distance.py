"""Traversable distances from one robot to many goals on a coarsened costmap.

Exploration and allocation rank goals by traversable distance many times a minute; an exact
field at 0.05 m costs tens of milliseconds on a 25 m map. Max-pooling the planning cost over
``factor x factor`` blocks keeps every impassable cell impassable (the coarse map is never more
permissive than the fine one) and divides the work by ``factor**2``. Navigation still plans on
the full-resolution costmap.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE
from fleetd.core.parallel import parallel_map
from fleetd.core.planning.gridsearch import dijkstra_field

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap


_NEIGHBOURHOOD = np.array([(d_row, d_col) for d_row in (-1, 0, 1) for d_col in (-1, 0, 1)])


def max_pool(cost: np.ndarray, factor: int) -> np.ndarray:
    """Block maximum of a (H, W) cost grid; edge blocks are padded with the highest cost.

    Returns
    -------
    (ceil(H / factor), ceil(W / factor)) same dtype as ``cost``
    """
    if factor == 1:
        return cost
    height, width = cost.shape
    pad_h, pad_w = -height % factor, -width % factor
    padded = np.pad(cost, ((0, pad_h), (0, pad_w)), constant_values=np.iinfo(cost.dtype).max)
    # one strided maximum per offset in the block: 20x faster than a reduction over the
    # non-contiguous axes of a (H/f, f, W/f, f) view (0.17 vs 3.3 ms on 637 x 671, f = 3)
    pooled = padded[::factor, ::factor].copy()
    for d_row in range(factor):
        for d_col in range(factor):
            if d_row or d_col:
                np.maximum(pooled, padded[d_row::factor, d_col::factor], out=pooled)
    return pooled


def distances_to_goals(
    costmap: Costmap,
    source_xy: tuple[float, float],
    goals_rc: np.ndarray,
    *,
    factor: int = 2,
    coarse_cost: np.ndarray | None = None,
) -> np.ndarray:
    """Geodesic distance (m) from one point to many goal cells over passable space.

    Parameters
    ----------
    costmap : Costmap
        The full-resolution costmap.
    source_xy : (float, float)
        The robot's position, m.
    goals_rc : (G, 2) int
        Goal cells of ``costmap``.
    factor : int
        Coarsening factor (1 = exact at the costmap's resolution).
    coarse_cost : (ceil(H / factor), ceil(W / factor)) uint8, optional
        ``max_pool(costmap.planning_cost(), factor)`` if the caller already has it (one per
        map, shared by every robot's query).

    Returns
    -------
    (G,) float64
        Distance in metres, ``inf`` where a goal cannot be reached (or the source is off the
        map). A goal whose coarse block is impassable takes the best passable neighbouring
        block, plus one coarse step.
    """
    goals_rc = np.asarray(goals_rc, dtype=np.int64).reshape(-1, 2)
    distances = np.full(len(goals_rc), np.inf)
    spec = costmap.spec
    row, col = spec.world_to_cell(source_xy[0], source_xy[1])
    if len(goals_rc) == 0 or not spec.contains(row, col):
        return distances
    coarse = max_pool(costmap.planning_cost(), factor) if coarse_cost is None else coarse_cost
    step = spec.resolution * factor
    goal_blocks = goals_rc // factor
    # every goal block and its 8 neighbours (the fallback below) must be final
    neighbourhoods = (goal_blocks[:, None, :] + _NEIGHBOURHOOD[None, :, :]).reshape(-1, 2)
    field = dijkstra_field(
        coarse, np.array([[row // factor, col // factor]]), step, 0.0, targets_rc=neighbourhoods
    )
    padded = np.pad(field, 1, constant_values=np.inf)
    goal_rows, goal_cols = goal_blocks[:, 0] + 1, goal_blocks[:, 1] + 1
    direct = padded[goal_rows, goal_cols]
    ring = _NEIGHBOURHOOD[np.any(_NEIGHBOURHOOD != 0, axis=1)]  # the 8 blocks around
    around = padded[goal_rows[:, None] + ring[:, 0], goal_cols[:, None] + ring[:, 1]].min(axis=1)
    blocked = coarse[goal_rows - 1, goal_cols - 1] >= INSCRIBED_INFLATED_OBSTACLE
    distances[:] = np.where(blocked, around + step, direct)
    return distances


def distance_matrix(
    costmap: Costmap,
    sources_xy: list[tuple[float, float]],
    goals_rc: np.ndarray,
    *,
    factor: int = 2,
) -> np.ndarray:
    """Geodesic distance (m) from each of many points to many goal cells, fields in parallel.

    Each row is :func:`distances_to_goals` on one shared coarse cost grid; a source that reaches
    no goal on the coarse grid (a narrow gap the max-pooling closed) is computed again at full
    resolution, so coarsening never hides every goal from a robot.

    Parameters
    ----------
    costmap : Costmap
        The full-resolution costmap.
    sources_xy : list of (float, float)
        Start points, m.
    goals_rc : (G, 2) int
        Goal cells of ``costmap``.
    factor : int
        Coarsening factor (1 = exact).

    Returns
    -------
    (len(sources_xy), G) float64
        Distance in metres, ``inf`` where unreachable.
    """
    goals_rc = np.asarray(goals_rc, dtype=np.int64).reshape(-1, 2)
    planning = costmap.planning_cost()
    coarse = max_pool(planning, factor)

    def row(source_xy: tuple[float, float]) -> np.ndarray:
        distances = distances_to_goals(
            costmap, source_xy, goals_rc, factor=factor, coarse_cost=coarse
        )
        if factor > 1 and not np.isfinite(distances).any():
            distances = distances_to_goals(
                costmap, source_xy, goals_rc, factor=1, coarse_cost=planning
            )
        return distances

    rows = parallel_map(row, sources_xy)
    return np.array(rows, dtype=np.float64).reshape(len(sources_xy), len(goals_rc))
