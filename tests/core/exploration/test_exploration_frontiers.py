"""Frontier detection on hand-made grids."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.exploration.frontiers import detect_frontiers, frontier_mask, split_long_clusters
from fleetd.core.grid import GridSpec

SPEC = GridSpec(0.05, 0.0, 0.0, 40, 30)


def _room_with_open_side() -> np.ndarray:
    """A free room (rows 5..24, cols 5..24) walled on three sides, open to unknown at col 25+."""
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[5:25, 5:25] = 0
    occupancy[4, 4:26] = 100
    occupancy[25, 4:26] = 100
    occupancy[4:26, 4] = 100
    return occupancy


def test_frontier_cells_are_free_cells_next_to_unknown():
    occupancy = _room_with_open_side()
    mask = frontier_mask(occupancy)
    rows, cols = np.nonzero(mask)
    assert set(cols.tolist()) == {24}
    assert rows.min() == 5 and rows.max() == 24
    assert (occupancy[mask] == 0).all()


def test_unknown_slivers_inside_walls_are_not_frontiers():
    occupancy = np.zeros(SPEC.shape, dtype=np.int8)
    occupancy[[0, -1], :] = 100
    occupancy[:, [0, -1]] = 100
    occupancy[:, 10:13] = 100
    occupancy[5:20, 11] = -1  # the unseen core of a 3-cell wall
    assert not frontier_mask(occupancy).any()


def test_a_ragged_edge_of_wide_unknown_space_keeps_its_frontier():
    # a room (rows 0..14) over the unknown end of a corridor (rows 15+, cols 5..34) whose first
    # unknown row is broken by cells the LiDAR happened to see, one every fourth column
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[:, [4, 35]] = 100
    occupancy[0, 4:36] = 100
    occupancy[1:15, 5:35] = 0
    occupancy[15, 5:35:4] = 0
    mask = frontier_mask(occupancy)
    assert mask[14, 5:35].all()  # the room's last row faces the corridor's unknown
    frontiers = detect_frontiers(occupancy, SPEC, occupancy == 0, min_cells=8)
    assert len(frontiers) == 1 and frontiers[0].size_cells >= 30


def test_one_cluster_with_a_passable_goal_on_the_frontier():
    occupancy = _room_with_open_side()
    passable = occupancy == 0
    passable[:, 23:] = False  # the frontier column itself is too close to something
    frontiers = detect_frontiers(occupancy, SPEC, passable, min_cells=5)
    assert len(frontiers) == 1
    frontier = frontiers[0]
    assert frontier.size_cells == 20
    row, col = frontier.goal_rc
    assert passable[row, col] and occupancy[row, col] == 0
    # the goal is the passable cell nearest the cluster centroid, within the search radius
    assert col == 22 and abs(row - 14.5) <= 1
    x, y = SPEC.cell_to_world(row, col)
    assert frontier.goal_xy == (float(x), float(y))


def _room_with_holed_wall(door_rows: slice | None) -> np.ndarray:
    """The room of :func:`_room_with_open_side` closed by a wall at col 25 traced with one-cell
    holes every third row (unseen rock behind it), and optionally a doorway at ``door_rows``."""
    occupancy = _room_with_open_side()
    occupancy[4:26, 25] = 100
    occupancy[6:24:3, 25] = 0  # holes a grazing scan leaves in the wall's trace
    if door_rows is not None:
        occupancy[door_rows, 25:30] = 0
    return occupancy


def test_holes_in_a_wall_trace_are_not_frontiers():
    occupancy = _room_with_holed_wall(door_rows=None)
    assert frontier_mask(occupancy)[:, 25].sum() == 6  # every hole touches the unknown behind
    assert detect_frontiers(occupancy, SPEC, occupancy == 0, min_cells=1) == []


def test_a_doorway_in_a_holed_wall_is_still_a_frontier():
    occupancy = _room_with_holed_wall(door_rows=slice(12, 20))
    frontiers = detect_frontiers(occupancy, SPEC, occupancy == 0, min_cells=5)
    # one cluster: the doorway's far end and sides, the holes next to it bridged in
    assert len(frontiers) == 1
    row, col = frontiers[0].goal_rc
    assert col > 25 and 12 <= row < 20


def test_a_doorway_first_seen_at_a_slant_is_a_frontier_of_the_default_minimum():
    """Seen at a slant, a start room's 0.4 m doorway lights only a sliver beyond it: its frontier
    is shorter than explore_lite's 0.75 m (15 cells) minimum, which would end the exploration
    before it began; the default minimum (8 cells) keeps it."""
    occupancy = _room_with_open_side()
    occupancy[4:26, 25] = 100
    occupancy[12:20, 25:27] = 0  # the doorway and the two columns beyond it the scans lit
    passable = occupancy == 0
    (doorway,) = detect_frontiers(occupancy, SPEC, passable)
    assert 8 <= doorway.size_cells < 15
    assert detect_frontiers(occupancy, SPEC, passable, min_cells=15) == []


def test_small_clusters_are_dropped_and_clusters_sorted_by_size():
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[5:25, 2:12] = 0  # big free block: long frontier
    occupancy[14:17, 30:33] = 0  # tiny free island: 8 frontier cells
    passable = occupancy == 0
    frontiers = detect_frontiers(occupancy, SPEC, passable, min_cells=9)
    assert len(frontiers) == 1
    both = detect_frontiers(occupancy, SPEC, passable, min_cells=1)
    assert [f.size_cells for f in both] == sorted((f.size_cells for f in both), reverse=True)
    assert len(both) == 2


def test_cluster_without_any_reachable_goal_cell_is_dropped():
    occupancy = _room_with_open_side()
    passable = np.zeros(SPEC.shape, dtype=bool)
    assert detect_frontiers(occupancy, SPEC, passable, min_cells=1) == []


def test_no_frontier_in_a_closed_room():
    occupancy = np.full(SPEC.shape, 100, dtype=np.int8)
    occupancy[5:25, 5:25] = 0
    assert detect_frontiers(occupancy, SPEC, occupancy == 0) == []


def test_free_cells_on_the_edge_of_the_grid_are_frontiers():
    occupancy = np.zeros(SPEC.shape, dtype=np.int8)  # all known free, nothing unknown inside
    occupancy[:, 0] = 100
    occupancy[0, :] = 100
    occupancy[-1, :] = 100
    mask = frontier_mask(occupancy)
    # the east edge (last column) borders space the map does not cover yet
    assert mask[1:-1, -1].all()
    assert not mask[1:-1, 1:-1].any()


def test_a_jagged_frontier_at_the_range_limit_stays_one_cluster():
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[5:26, 2:20] = 0
    occupancy[4, 1:21] = occupancy[26, 1:21] = 100
    occupancy[4:27, 1] = 100  # walled but for the east edge
    occupancy[6:26:3, 19] = -1  # cells between the last beams, unseen, cut the frontier into pairs
    passable = occupancy == 0
    frontiers = detect_frontiers(occupancy, SPEC, passable, min_cells=8)
    assert len(frontiers) == 1
    assert frontiers[0].size_cells >= 12


def test_long_clusters_are_cut_into_runs_along_their_axis():
    labels = np.zeros((50, 120), dtype=np.int32)
    labels[10, 5:105] = 1  # a 100-cell straight frontier
    labels[30:33, 50:52] = 2  # a short one, left alone
    split, count = split_long_clusters(labels.copy(), 2, max_cells=40)
    assert count == 4  # 100 cells -> 3 runs of 33-34
    sizes = np.bincount(split.ravel())[1:]
    assert sizes.sum() == 106 and sizes[1] == 6
    runs = [np.flatnonzero(split[10] == label) for label in (1, 3, 4)]
    assert all(33 <= len(run) <= 34 for run in runs)
    assert all(np.all(np.diff(run) == 1) for run in runs)  # contiguous pieces of the line
    assert (split[30:33, 50:52] == 2).all()
    with pytest.raises(ValueError, match="max_cells"):
        split_long_clusters(labels, 2, max_cells=0)
