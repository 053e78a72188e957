"""Start poses for a fleet: spread out over the map, or clustered ("close" starts)."""

from __future__ import annotations

import logging
import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.world.errors import WorldError
from fleetd.core.world.generators.common import (
    ROBOT_RADIUS_M,
    largest_component,
    padded_edt_m,
)

logger = logging.getLogger(__name__)

START_MODES = ("spread", "close")
"""Placement strategies of :func:`choose_start_poses`."""
_SEPARATION_SLACK = 1e-9
_SPREAD_RESTARTS = 8


def _farthest_points(
    points_xy: np.ndarray, n: int, first: int, min_separation_m: float
) -> np.ndarray | None:
    """Greedy farthest-point sampling; ``None`` when the n-th point would be too close."""
    chosen = [first]
    nearest_m = np.hypot(*(points_xy - points_xy[first]).T)
    for _ in range(n - 1):
        candidate = int(np.argmax(nearest_m))
        if nearest_m[candidate] < min_separation_m - _SEPARATION_SLACK:
            return None
        chosen.append(candidate)
        nearest_m = np.minimum(nearest_m, np.hypot(*(points_xy - points_xy[candidate]).T))
    return np.array(chosen)


def _geodesic_distance_m(
    region: np.ndarray, seed_rc: tuple[int, int], resolution: float, limit_m: float
) -> np.ndarray:
    """Shortest 8-connected path length (m) from ``seed_rc`` through ``region``.

    Only a window of ``limit_m`` around the seed is searched; cells beyond the limit, outside
    ``region`` or outside the window get ``inf``.
    """
    reach = math.ceil(limit_m / resolution) + 1 if math.isfinite(limit_m) else max(region.shape)
    r_lo, c_lo = max(seed_rc[0] - reach, 0), max(seed_rc[1] - reach, 0)
    r_hi = min(seed_rc[0] + reach + 1, region.shape[0])
    c_hi = min(seed_rc[1] + reach + 1, region.shape[1])
    window = region[r_lo:r_hi, c_lo:c_hi]
    node = np.full(window.shape, -1, dtype=np.int64)
    node[window] = np.arange(int(window.sum()))
    diagonal = math.sqrt(2.0)
    neighbour_pairs = (  # (tail cells, head cells, step length in cells), each edge once
        (node[:, :-1], node[:, 1:], 1.0),
        (node[:-1, :], node[1:, :], 1.0),
        (node[:-1, :-1], node[1:, 1:], diagonal),
        (node[:-1, 1:], node[1:, :-1], diagonal),
    )
    tails, heads, lengths = [], [], []
    for tail, head, step in neighbour_pairs:
        both = (tail >= 0) & (head >= 0)
        tails.append(tail[both])
        heads.append(head[both])
        lengths.append(np.full(int(both.sum()), step * resolution))
    count = int(window.sum())
    graph = csr_matrix(
        (np.concatenate(lengths), (np.concatenate(tails), np.concatenate(heads))),
        shape=(count, count),
    )
    seed_node = int(node[seed_rc[0] - r_lo, seed_rc[1] - c_lo])
    path_m = dijkstra(graph, directed=False, indices=seed_node, limit=limit_m)
    distance_m = np.full(region.shape, np.inf)
    distance_m[r_lo:r_hi, c_lo:c_hi][window] = path_m
    return distance_m


def _close_points(
    candidates_rc: np.ndarray,
    region: np.ndarray,
    seed_rc: tuple[int, int],
    n: int,
    resolution: float,
    min_separation_m: float,
) -> np.ndarray | None:
    """Pick n well-separated candidates nearest (by path through ``region``) to ``seed_rc``.

    Greedy: take the remaining candidate with the shortest path from the seed, drop every
    candidate closer than ``min_separation_m`` to it, repeat. The search starts in a window a
    little larger than n packed robots need and falls back to the whole region.
    """
    points_xy = candidates_rc[:, ::-1] * resolution
    straight_m = np.hypot(*(points_xy - np.array(seed_rc[::-1]) * resolution).T)
    for limit_m in (min_separation_m * (math.sqrt(n) + 2.0), math.inf):
        path_m = _geodesic_distance_m(region, seed_rc, resolution, limit_m)
        # Path length first; straight-line distance only breaks ties.
        rank = path_m[tuple(candidates_rc.T)] + 1e-6 * straight_m
        chosen: list[int] = []
        while len(chosen) < n:
            best = int(np.argmin(rank))
            if not np.isfinite(rank[best]):
                break
            chosen.append(best)
            gaps_m = np.hypot(*(points_xy - points_xy[best]).T)
            rank[gaps_m < min_separation_m - _SEPARATION_SLACK] = np.inf
        if len(chosen) == n:
            return np.array(chosen)
    return None


def choose_start_poses(
    free: np.ndarray,
    spec: GridSpec,
    n: int,
    *,
    mode: str = "spread",
    clearance_m: float = 0.35,
    rng: np.random.Generator,
    near: tuple[float, float] | None = None,
    robot_radius_m: float = ROBOT_RADIUS_M,
) -> list[Pose2D]:
    """Choose start poses for ``n`` robots.

    Every pose is on the centre of a free cell whose distance to the nearest non-free cell
    (``scipy.ndimage.distance_transform_edt``; outside the grid counts as non-free) is at least
    ``clearance_m``; all lie in the largest 8-connected component of the traversable cells
    (distance > ``robot_radius_m``), so every robot can drive to every other; and they are
    pairwise at least ``2 * clearance_m`` apart.

    Parameters
    ----------
    free : (H, W) bool
        Free cells.
    spec : GridSpec
        Geometry of ``free``.
    n : int
        Number of robots, >= 1.
    mode : {"spread", "close"}
        ``spread``: farthest-point sampling, starting from the cell farthest from a random one
        (restarted a few times before giving up), so the robots cover the map.
        ``close`` (Explore-Bench "close" starts): greedily the admissible cell with the shortest
        path from a seed point, then the next one at least the separation away, and so on, so
        the fleet starts in a tight cluster. When the seed's neighbourhood is too cramped for
        that greedy packing, the ``spread`` placement is used instead (logged at INFO).
    clearance_m : float
        Required distance (m) from the pose to the nearest non-free cell.
    rng : numpy.random.Generator
        Picks the first cell (``spread``), the seed point (``close`` without ``near``) and the
        headings, uniform in [-pi, pi).
    near : (float, float) or None
        Seed point (m) for ``close``; the admissible cell nearest to it is used. Ignored by
        ``spread``.
    robot_radius_m : float
        Radius (m) defining the traversable cells for the connectivity requirement.

    Returns
    -------
    list of Pose2D
        ``n`` poses (m, rad).

    Raises
    ------
    ValueError
        Bad arguments, or no room for ``n`` robots with this clearance and separation.
    """
    free = np.asarray(free, dtype=bool)
    if free.shape != spec.shape:
        raise ValueError(f"free has shape {free.shape} but spec.shape is {spec.shape}")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be a positive number of robots, got {n!r}")
    if mode not in START_MODES:
        raise ValueError(f"mode must be one of {', '.join(START_MODES)}, got {mode!r}")
    if not clearance_m > 0.0:
        raise ValueError(f"clearance_m must be > 0 m, got {clearance_m}")

    clearance_field_m = padded_edt_m(free, spec.resolution)
    region = largest_component(clearance_field_m > robot_radius_m)
    candidates_rc = np.argwhere(region & (clearance_field_m >= clearance_m))
    min_separation_m = 2.0 * clearance_m
    room = (
        f"no room for {n} robots: {candidates_rc.shape[0]} cells of the largest traversable "
        f"region have {clearance_m} m clearance, and the robots must be {min_separation_m} m "
        "apart"
    )
    if candidates_rc.shape[0] < n:
        raise WorldError(room)

    points_xy = candidates_rc[:, ::-1] * spec.resolution
    picked = None
    if mode == "close":
        if near is None:
            seed_index = int(rng.integers(candidates_rc.shape[0]))
        else:
            cx, cy = spec.cell_to_world(candidates_rc[:, 0], candidates_rc[:, 1])
            seed_index = int(np.argmin(np.hypot(cx - near[0], cy - near[1])))
        seed_rc = (int(candidates_rc[seed_index, 0]), int(candidates_rc[seed_index, 1]))
        picked = _close_points(candidates_rc, region, seed_rc, n, spec.resolution, min_separation_m)
        if picked is None:
            logger.info("no room for %d robots close together; spreading them instead", n)
    if picked is None:
        for _restart in range(_SPREAD_RESTARTS):
            # Start on the rim: the candidate farthest from a random one.
            anchor = points_xy[int(rng.integers(candidates_rc.shape[0]))]
            first = int(np.argmax(np.hypot(*(points_xy - anchor).T)))
            picked = _farthest_points(points_xy, n, first, min_separation_m)
            if picked is not None:
                break
    if picked is None:
        raise WorldError(room)

    xs, ys = spec.cell_to_world(candidates_rc[picked, 0], candidates_rc[picked, 1])
    headings = rng.uniform(-math.pi, math.pi, size=n)
    return [
        Pose2D(float(x), float(y), float(theta))
        for x, y, theta in zip(xs, ys, headings, strict=True)
    ]
