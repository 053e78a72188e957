"""Coarse traversable distances used to rank exploration goals and tasks."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.values import LETHAL_OBSTACLE, Costmap
from fleetd.core.grid import GridSpec
from fleetd.core.planning.coarse_distance import distance_matrix, distances_to_goals, max_pool
from fleetd.core.planning.gridsearch import dijkstra_field

SPEC = GridSpec(0.05, 0.0, 0.0, 120, 80)


def test_max_pool_keeps_every_obstacle():
    cost = np.zeros((5, 7), dtype=np.uint8)
    cost[4, 6] = LETHAL_OBSTACLE
    cost[0, 1] = 7
    pooled = max_pool(cost, 2)
    assert pooled.shape == (3, 4)
    assert pooled[0, 0] == 7 and pooled[2, 3] == 255  # padded edge block is impassable
    assert max_pool(cost, 1) is cost


@pytest.mark.parametrize("factor", [2, 3, 4])
def test_max_pool_is_the_block_maximum(factor: int) -> None:
    cost = np.random.default_rng(factor).integers(0, 200, (31, 46), dtype=np.uint8)
    pooled = max_pool(cost, factor)
    for row in range(pooled.shape[0]):
        for col in range(pooled.shape[1]):
            block = cost[row * factor : (row + 1) * factor, col * factor : (col + 1) * factor]
            full = block.shape == (factor, factor)
            assert pooled[row, col] == (block.max() if full else 255)


def test_distances_follow_the_exact_field_closely():
    rng = np.random.default_rng(5)
    for _ in range(10):
        cost = np.zeros(SPEC.shape, dtype=np.uint8)
        for _ in range(12):
            row, col = rng.integers(0, 70), rng.integers(0, 110)
            cost[row : row + 10, col : col + 4] = LETHAL_OBSTACLE
        free = np.argwhere(cost == 0)
        source = free[rng.integers(len(free))]
        goals = free[rng.choice(len(free), 40, replace=False)]
        costmap = Costmap(cost, SPEC)
        x, y = SPEC.cell_to_world(*source)
        coarse = distances_to_goals(costmap, (float(x), float(y)), goals, factor=2)
        exact = dijkstra_field(cost, source[None, :], SPEC.resolution, 0.0)[
            goals[:, 0], goals[:, 1]
        ]
        both = np.isfinite(coarse) & np.isfinite(exact)
        assert both.mean() > 0.8
        error = coarse[both] - exact[both]
        assert np.median(np.abs(error) / np.maximum(exact[both], 0.5)) <= 0.1
        assert error.min() >= -0.15  # never much shorter than the truth (goal-block slack only)
        # the coarse map is never more permissive: no goal unreachable in fact looks reachable
        assert not (np.isfinite(coarse) & ~np.isfinite(exact)).any()


def test_a_closed_wall_makes_goals_unreachable_and_off_map_sources_give_inf():
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:, 60:62] = LETHAL_OBSTACLE
    costmap = Costmap(cost, SPEC)
    goals = np.array([[40, 20], [40, 100]])
    distances = distances_to_goals(costmap, (1.0, 2.0), goals)
    assert distances[0] == pytest.approx(np.hypot(1.0 - 1.025, 2.0 - 2.025), abs=0.15)
    assert np.isinf(distances[1])
    assert np.isinf(distances_to_goals(costmap, (-5.0, 0.0), goals)).all()
    assert distances_to_goals(costmap, (1.0, 2.0), np.zeros((0, 2))).shape == (0,)


def test_distance_matrix_rows_match_single_queries_and_fall_back_to_full_resolution():
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:, 59:62] = LETHAL_OBSTACLE
    cost[40, 59:62] = 0  # a one-cell gap: exact at 0.05 m, closed by 3x3 max-pooling
    costmap = Costmap(cost, SPEC)
    goals = np.array([[10, 10], [70, 30], [40, 20]])  # all left of the wall
    sources = [(0.5, 0.5), (1.5, 3.0), (5.5, 2.0), (-1.0, 0.0)]
    matrix = distance_matrix(costmap, sources, goals, factor=3)
    assert matrix.shape == (4, 3)
    for source, row in zip(sources[:2], matrix[:2], strict=True):
        np.testing.assert_array_equal(row, distances_to_goals(costmap, source, goals, factor=3))
    # the robot behind the gap reaches nothing on the coarse grid, so its row is exact
    exact = distances_to_goals(costmap, sources[2], goals, factor=1)
    assert np.isinf(distances_to_goals(costmap, sources[2], goals, factor=3)).all()
    assert np.isfinite(exact).all()
    np.testing.assert_array_equal(matrix[2], exact)
    assert np.isinf(matrix[3]).all()  # off the map
    assert distance_matrix(costmap, [], goals).shape == (0, 3)
