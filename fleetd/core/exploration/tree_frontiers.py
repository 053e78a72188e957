"""Frontier candidates on exploration-tree edges, and their clustering (rrt_exploration's detector).

A tree grown over free and unknown space reaches the edge of the known map with its edges; an
edge's first point on a frontier cell (free, next to open unknown space) is a candidate goal, as
in the global and local detectors of rrt_exploration (Umari and Mukhopadhyay 2017). Everything
here is vectorised over all edges of a tree at once and knows nothing of the planner that grew
them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage

if TYPE_CHECKING:
    from fleetd.core.grid import GridSpec


@dataclass(frozen=True, slots=True)
class CandidateClusters:
    """Frontier candidates grouped into places a robot could be sent to.

    Attributes
    ----------
    goals_xy : (C, 2) float64, m
        One member of each cluster: the candidate nearest the cluster's mean (a candidate
        itself, so a passable frontier cell, never a point in a wall).
    goals_rc : (C, 2) int64
        The cells of ``goals_xy``.
    sizes : (C,) int64
        Candidates per cluster.
    labels : (N,) int64
        Cluster (0..C-1) of every candidate.
    """

    goals_xy: np.ndarray
    goals_rc: np.ndarray
    sizes: np.ndarray
    labels: np.ndarray

    def __len__(self) -> int:
        """Number of clusters."""
        return len(self.goals_xy)


def edge_frontier_points(
    parents_xy: np.ndarray,
    children_xy: np.ndarray,
    frontier: np.ndarray,
    passable: np.ndarray,
    spec: GridSpec,
) -> np.ndarray:
    """The first frontier point along each tree edge that the edge reaches over passable cells.

    Edges are sampled every half cell from the parent (the end nearer the tree's root). A sample
    counts when its cell is a frontier cell and every sample before it lies on a passable cell of
    the current map: the tree was grown on older maps, and an edge that now runs through a wall
    reaches nothing beyond it.

    Parameters
    ----------
    parents_xy, children_xy : (E, 2) float64, m
        The two ends of each edge.
    frontier : (H, W) bool
        Frontier cells that are goals (known free, next to unknown space, passable).
    passable : (H, W) bool
        Cells a robot centre may occupy; cells off the grid count as passable (unknown space).
    spec : GridSpec
        Geometry of both grids.

    Returns
    -------
    (K, 2) float64, m
        Centres of the frontier cells found, at most one per edge, ``K <= E``.
    """
    parents = np.asarray(parents_xy, dtype=np.float64).reshape(-1, 2)
    children = np.asarray(children_xy, dtype=np.float64).reshape(-1, 2)
    if len(parents) == 0:
        return np.empty((0, 2))
    lengths = np.hypot(*(children - parents).T)
    samples = int(np.ceil(lengths.max() / (0.5 * spec.resolution))) + 1
    # (E, S) points along each edge; short edges repeat their end, which changes nothing
    fraction = np.minimum(
        np.arange(samples)[None, :] * (0.5 * spec.resolution) / np.maximum(lengths, 1e-9)[:, None],
        1.0,
    )
    points_x = parents[:, 0, None] + fraction * (children[:, 0] - parents[:, 0])[:, None]
    points_y = parents[:, 1, None] + fraction * (children[:, 1] - parents[:, 1])[:, None]
    rows, cols = spec.world_to_cell(points_x, points_y)
    inside = spec.contains(rows, cols)
    rows_in, cols_in = np.where(inside, rows, 0), np.where(inside, cols, 0)
    on_frontier = inside & frontier[rows_in, cols_in]
    blocked = inside & ~passable[rows_in, cols_in]
    # a sample is reached when nothing before it (or at it) is blocked
    reached = ~np.logical_or.accumulate(blocked, axis=1)
    hit = on_frontier & reached
    edges = np.flatnonzero(hit.any(axis=1))
    first = hit[edges].argmax(axis=1)
    x, y = spec.cell_to_world(rows[edges, first], cols[edges, first])
    return np.column_stack((x, y)).astype(np.float64)


def thin_points(points_xy: np.ndarray, spec: GridSpec, block_cells: int = 1) -> np.ndarray:
    """One point per ``block_cells x block_cells`` block of the grid, off-grid points dropped.

    Parameters
    ----------
    points_xy : (N, 2) float64, m
        Points, e.g. candidate cell centres.
    spec : GridSpec
        The grid whose blocks are counted.
    block_cells : int
        Block side, cells (1: one point per cell).

    Returns
    -------
    (M, 2) float64, m
        The first point of every occupied block (the points themselves, not block centres),
        in block order.
    """
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    rows, cols = spec.world_to_cell(points[:, 0], points[:, 1])
    keep = np.flatnonzero(spec.contains(rows, cols))
    block = max(1, int(block_cells))
    blocks_wide = -(-spec.width // block)
    index = (rows[keep] // block) * blocks_wide + cols[keep] // block
    _, first = np.unique(index, return_index=True)
    return points[keep[first]]


def cluster_candidates(
    points_xy: np.ndarray, spec: GridSpec, diameter_m: float
) -> CandidateClusters:
    """Group candidates into clusters no wider than ``diameter_m`` (complete linkage).

    Complete linkage bounds a cluster's extent, so a long frontier found by many edges becomes
    several goals (an exclusive allocator can then send more than one robot to it) rather than
    a chain of single-linkage neighbours spanning a hall.

    Parameters
    ----------
    points_xy : (N, 2) float64, m
        Candidate points (cell centres).
    spec : GridSpec
        Geometry of the map the goals' cells are taken in.
    diameter_m : float
        Largest distance between two members of a cluster, m (> 0).

    Returns
    -------
    CandidateClusters
        Largest clusters first.
    """
    points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if diameter_m <= 0.0:
        raise ValueError(f"diameter_m must be > 0 m, got {diameter_m}")
    if len(points) == 0:
        empty = np.empty((0, 2))
        return CandidateClusters(
            empty, empty.astype(np.int64), np.empty(0, np.int64), np.empty(0, np.int64)
        )
    if len(points) == 1:
        labels = np.zeros(1, dtype=np.int64)
    else:
        labels = fcluster(linkage(points, method="complete"), diameter_m, "distance") - 1
    count = int(labels.max()) + 1
    sizes = np.bincount(labels, minlength=count)
    means = (
        np.column_stack(
            [np.bincount(labels, weights=points[:, axis], minlength=count) for axis in (0, 1)]
        )
        / sizes[:, None]
    )
    gap = np.hypot(*(points - means[labels]).T)
    # the member nearest its cluster's mean: sort by (cluster, gap), take each cluster's first
    order = np.lexsort((gap, labels))
    firsts = order[np.searchsorted(labels[order], np.arange(count))]
    by_size = np.argsort(-sizes, kind="stable")
    renumber = np.empty(count, dtype=np.int64)
    renumber[by_size] = np.arange(count)
    goals = points[firsts[by_size]]
    rows, cols = spec.world_to_cell(goals[:, 0], goals[:, 1])
    return CandidateClusters(
        goals_xy=goals,
        goals_rc=np.column_stack((rows, cols)).astype(np.int64),
        sizes=sizes[by_size].astype(np.int64),
        labels=renumber[labels],
    )
