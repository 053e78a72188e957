"""DistanceField: world-frame queries and paths over gridsearch's Dijkstra field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.costmap.values import Costmap
from fleetd.core.grid import GridSpec
from fleetd.core.planning.distance_field import DistanceField
from fleetd.core.planning.gridsearch import dijkstra_field, path_cost

SPEC = GridSpec(resolution=0.1, origin_x=0.0, origin_y=0.0, width=30, height=20)


@pytest.fixture
def walled() -> Costmap:
    """A wall at x 1.5 m (col 15) for y < 1.6 m: paths go over its top end."""
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:16, 15] = 254
    cost[:16, 14] = 120
    cost[0, 0] = 255  # unknown, traversable at unknown_cost
    return Costmap(cost=cost, spec=SPEC)


def test_field_matches_the_kernel_on_the_planning_cost(walled: Costmap) -> None:
    field = DistanceField.compute(walled, [(0.05, 0.05), (2.95, 0.05)], cost_weight=2.0)
    expected = dijkstra_field(walled.planning_cost(), np.array([[0, 0], [0, 29]]), 0.1, 2.0)
    np.testing.assert_array_equal(field.distance, expected)
    assert field.cost_weight == 2.0 and field.spec is SPEC
    for array in (field.distance, field.cost, field.sources_xy):
        assert not array.flags.writeable


def test_at_reads_cells_and_is_inf_off_the_map(walled: Costmap) -> None:
    field = DistanceField.compute(walled, np.array([[0.05, 0.05]]))
    values = field.at(np.array([[0.05, 0.05], [0.55, 0.05], [-1.0, 0.5], [np.nan, 0.5]]))
    assert values[0] == 0.0 and values[1] == pytest.approx(0.5)
    assert np.isinf(values[2:]).all()


def test_path_to_goes_round_the_wall_with_exact_ends(walled: Costmap) -> None:
    field = DistanceField.compute(walled, [(0.12, 0.13)], cost_weight=1.0)
    path = field.path_to(2.51, 0.27)
    assert path[0].tolist() == [0.12, 0.13] and path[-1].tolist() == [2.51, 0.27]
    rows, cols = SPEC.world_to_cell(path[:, 0], path[:, 1])
    cells = np.column_stack([rows, cols])
    assert rows.max() >= 16  # over the wall's end
    priced = path_cost(field.cost, cells, 0.1, 1.0)
    assert priced == pytest.approx(field.at([(2.51, 0.27)])[0], rel=1e-12)


def test_path_to_unreachable_or_off_map_is_empty() -> None:
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:, 15] = 254
    field = DistanceField.compute(Costmap(cost=cost, spec=SPEC), [(0.05, 0.05)])
    assert field.path_to(2.5, 0.5).shape == (0, 2)
    assert field.path_to(-3.0, 0.5).shape == (0, 2)
    assert field.path_to(math.nan, 0.5).shape == (0, 2)
    same_cell = field.path_to(0.07, 0.02)
    assert same_cell.tolist() == [[0.05, 0.05], [0.07, 0.02]]


def test_max_cost_and_geodesic_metres() -> None:
    free = Costmap(cost=np.zeros(SPEC.shape, dtype=np.uint8), spec=SPEC)
    field = DistanceField.compute(free, [(0.05, 0.05)], max_cost=1.0)
    assert field.at([(1.05, 0.05)])[0] == pytest.approx(1.0)
    assert math.isinf(field.at([(1.15, 0.05)])[0])


def test_sources_must_be_on_the_map() -> None:
    free = Costmap(cost=np.zeros(SPEC.shape, dtype=np.uint8), spec=SPEC)
    with pytest.raises(ValueError, match=r"source 1 at \(x=5.000, y=0.500\) is outside the map"):
        DistanceField.compute(free, [(0.5, 0.5), (5.0, 0.5)])
    with pytest.raises(ValueError, match="at least one"):
        DistanceField.compute(free, np.empty((0, 2)))
