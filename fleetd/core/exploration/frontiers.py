"""Frontier detection: free cells next to unknown space, clustered, each with a reachable goal."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fleetd.core.exploration.occupancy import known_free, known_occupied, unknown
from fleetd.core.grid import GridSpec
from fleetd.core.morphology import dilate_square, erode_square

_EIGHT_CONNECTED = np.ones((3, 3), dtype=bool)
# Unknown space thinner than this square is the unobserved inside of a wall or scan noise, not
# space a robot could reveal: an opening removes it before frontiers are looked for.
_OPENING_CELLS = 5
# A cluster with fewer than this fraction of its cells clear of walls is a gap in a wall's trace
_MIN_OPEN_FRACTION = 0.25


@dataclass(frozen=True, slots=True)
class Frontier:
    """One frontier cluster.

    Attributes
    ----------
    goal_rc : tuple of int
        ``(row, col)`` of the goal cell: known free, passable, on or next to the cluster.
    goal_xy : tuple of float
        World coordinates of the goal cell centre, m.
    size_cells : int
        Number of frontier cells in the cluster (its information gain).
    centroid_xy : tuple of float
        Mean position of the cluster's cells, m (may lie in a wall; never a goal).
    cells_xy : (size_cells, 2) float64
        World coordinates of the cluster's cells, m.
    """

    goal_rc: tuple[int, int]
    goal_xy: tuple[float, float]
    size_cells: int
    centroid_xy: tuple[float, float]
    cells_xy: np.ndarray

    def distance_to(self, x: float, y: float) -> float:
        """Distance (m) from a world point to the nearest cell of the cluster."""
        return float(np.hypot(self.cells_xy[:, 0] - x, self.cells_xy[:, 1] - y).min())


def frontier_mask(occupancy: np.ndarray) -> np.ndarray:
    """Cells that are known free and touch open unknown space (8-neighbourhood).

    Unknown pockets narrower than 5 cells (the unseen inside of walls) do not count; the space
    beyond the grid's edge counts as unknown. The opening that finds them also trims the ragged
    edge of a wide unknown region, where scattered free cells leave a fringe of unknown cells
    one or two cells deep; unknown cells within two cells of the opened region count as open,
    so the free cells beside that fringe stay its frontier.

    Parameters
    ----------
    occupancy : (H, W) int8
        OccupancyGrid values (-1 unknown, 0..100).

    Returns
    -------
    (H, W) bool
    """
    unknown_cells = unknown(occupancy)
    # beyond the grid's edge lies space nobody has seen: unknown, so free cells on the edge of
    # a map that has not grown yet are frontiers too
    open_unknown = dilate_square(
        erode_square(unknown_cells, _OPENING_CELLS, outside=True), _OPENING_CELLS, outside=True
    )
    open_unknown &= unknown_cells  # an opening never adds cells (the border trick would)
    # the fringe the opening trimmed: without it a corridor whose first unknown row is broken by
    # a few seen cells has no frontier across it, and exploration ends before it (25 m office,
    # seed 15, spread starts: complete at 97 % coverage, an 11 m corridor never entered)
    open_unknown = unknown_cells & dilate_square(open_unknown, _OPENING_CELLS, outside=True)
    near_unknown = dilate_square(open_unknown, 3, outside=True)
    return known_free(occupancy) & near_unknown


def cluster_frontiers(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """Label frontier cells into clusters; cells up to two cells apart join one cluster.

    At the LiDAR's range limit beams are further apart than a cell, so the edge of the seen
    area is jagged and its frontier breaks into short pieces; bridging one-cell gaps keeps one
    frontier one cluster (and its size above the minimum).

    Returns
    -------
    labels : (H, W) int32
        Cluster number of every frontier cell, 0 elsewhere.
    count : int
        Number of clusters.
    """
    bridged = dilate_square(mask, 3)
    labels, count = ndimage.label(bridged, structure=_EIGHT_CONNECTED)
    labels[~mask] = 0
    return labels, count


def drop_wall_traces(labels: np.ndarray, count: int, occupancy: np.ndarray) -> np.ndarray:
    """Clear the clusters that lie in the trace of a wall rather than in an opening.

    A wall seen at a grazing angle, or warped into another robot's frame, is traced with holes
    a cell or two wide; the free cells in a hole touch the unseen rock behind the wall, so they
    are frontier cells, but no robot can pass them or see through them, and standing in front
    of them does not close them. Such a cluster has nearly every cell next to an occupied cell.
    A cluster with fewer than a quarter of its cells clear of occupied cells (8-neighbourhood)
    is cleared; a doorway, a corridor's end or the edge of the LiDAR's range has walls at most
    at its ends.

    Parameters
    ----------
    labels : (H, W) int32
        Cluster numbers 1..count, 0 elsewhere (modified in place).
    count : int
        Number of clusters.
    occupancy : (H, W) int8
        The map the clusters were found on.

    Returns
    -------
    (H, W) int32
        The same array, wall-trace clusters set to 0 (the other clusters keep their numbers).
    """
    near_wall = dilate_square(known_occupied(occupancy), 3)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    clear = np.bincount(labels[~near_wall], minlength=count + 1)
    trace = clear < _MIN_OPEN_FRACTION * sizes
    trace[0] = False
    labels[trace[labels]] = 0
    return labels


def frontier_clusters(occupancy: np.ndarray) -> tuple[np.ndarray, int]:
    """Frontier clusters of a map: :func:`frontier_mask`, :func:`cluster_frontiers`, and
    :func:`drop_wall_traces`.

    Returns
    -------
    labels : (H, W) int32
        Cluster number of every frontier cell, 0 elsewhere; numbers of dropped clusters unused.
    count : int
        Highest cluster number.
    """
    labels, count = cluster_frontiers(frontier_mask(occupancy))
    return drop_wall_traces(labels, count, occupancy), count


def split_long_clusters(labels: np.ndarray, count: int, max_cells: int) -> tuple[np.ndarray, int]:
    """Cut every cluster of more than ``max_cells`` cells into equal runs along its long axis.

    A long frontier (the open side of a hall, a corridor's far end) is then several targets, so
    an exclusive allocator can send more than one robot to it and a robot's goal stays near the
    part it reveals. Each piece keeps at least ``max_cells / 2`` cells.

    Parameters
    ----------
    labels : (H, W) int32
        Cluster numbers 1..count, 0 elsewhere (modified in place).
    count : int
        Number of clusters.
    max_cells : int
        Largest cluster kept whole (>= 1).

    Returns
    -------
    labels : (H, W) int32
        The same array, long clusters relabelled ``count + 1 ...``.
    count : int
        The new number of clusters.
    """
    if max_cells < 1:
        raise ValueError(f"max_cells must be >= 1, got {max_cells}")
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    next_label = count + 1
    for label, bounds in enumerate(ndimage.find_objects(labels, max_label=count), start=1):
        if bounds is None or sizes[label] <= max_cells:
            continue
        window = labels[bounds]
        rows, cols = np.nonzero(window == label)
        points = np.column_stack((rows, cols)).astype(np.float64)
        points -= points.mean(axis=0)
        # the principal axis: eigenvector of the largest eigenvalue of the 2x2 scatter matrix
        axis = np.linalg.eigh(points.T @ points)[1][:, -1]
        order = np.argsort(points @ axis, kind="stable")
        pieces = -(-len(order) // max_cells)
        for piece, members in enumerate(np.array_split(order, pieces)):
            if piece:  # the first piece keeps the old label
                window[rows[members], cols[members]] = next_label
                next_label += 1
    return labels, next_label - 1


def detect_frontiers(
    occupancy: np.ndarray,
    spec: GridSpec,
    passable: np.ndarray,
    *,
    min_cells: int = 8,
    goal_search_radius_m: float = 0.5,
    max_length_m: float = math.inf,
) -> list[Frontier]:
    """Find frontier clusters and a reachable goal cell for each.

    Parameters
    ----------
    occupancy : (H, W) int8
        Map values.
    spec : GridSpec
        Geometry of ``occupancy``.
    passable : (H, W) bool
        Cells a robot centre may occupy (from the costmap).
    min_cells : int
        Clusters with fewer frontier cells are dropped.
    goal_search_radius_m : float
        How far from the cluster a goal cell may be when no cluster cell is passable, m.
    max_length_m : float
        Clusters with more cells than this length (m) of cells are split into pieces (see
        :func:`split_long_clusters`); ``inf`` keeps every cluster whole.

    Returns
    -------
    list of Frontier
        Largest clusters first. Gaps in a wall's trace (:func:`drop_wall_traces`) and clusters
        without any passable known-free cell nearby are dropped.
    """
    labels, count = frontier_clusters(occupancy)
    if count == 0:
        return []
    if math.isfinite(max_length_m):
        max_cells = max(2 * min_cells, 1, round(max_length_m / spec.resolution))
        labels, count = split_long_clusters(labels, count, max_cells)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    goal_cells = passable & known_free(occupancy)
    pad = max(1, int(np.ceil(goal_search_radius_m / spec.resolution)))
    frontiers: list[Frontier] = []
    for label, bounds in enumerate(ndimage.find_objects(labels), start=1):
        if bounds is None or sizes[label] < min_cells:
            continue
        row_slice = slice(
            max(0, bounds[0].start - pad), min(occupancy.shape[0], bounds[0].stop + pad)
        )
        col_slice = slice(
            max(0, bounds[1].start - pad), min(occupancy.shape[1], bounds[1].stop + pad)
        )
        member = labels[row_slice, col_slice] == label
        member_rows, member_cols = np.nonzero(member)
        centre_row, centre_col = member_rows.mean(), member_cols.mean()
        reach = ndimage.distance_transform_edt(~member) <= pad
        candidates = goal_cells[row_slice, col_slice] & reach
        # prefer cells on the frontier itself, then the ring around it
        on_frontier = candidates & member
        pick_from = on_frontier if on_frontier.any() else candidates
        cand_rows, cand_cols = np.nonzero(pick_from)
        if len(cand_rows) == 0:
            continue
        nearest = int(np.argmin((cand_rows - centre_row) ** 2 + (cand_cols - centre_col) ** 2))
        goal_row = int(cand_rows[nearest] + row_slice.start)
        goal_col = int(cand_cols[nearest] + col_slice.start)
        goal_x, goal_y = spec.cell_to_world(goal_row, goal_col)
        cx, cy = spec.cell_to_world(centre_row + row_slice.start, centre_col + col_slice.start)
        cells_x, cells_y = spec.cell_to_world(
            member_rows + row_slice.start, member_cols + col_slice.start
        )
        frontiers.append(
            Frontier(
                goal_rc=(goal_row, goal_col),
                goal_xy=(float(goal_x), float(goal_y)),
                size_cells=int(sizes[label]),
                centroid_xy=(float(cx), float(cy)),
                cells_xy=np.column_stack((cells_x, cells_y)),
            )
        )
    frontiers.sort(key=lambda frontier: -frontier.size_cells)
    return frontiers
