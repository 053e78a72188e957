"""Tests for the inflation layer against Nav2's cost function and unknown-space rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from fleetd.assembly import build_inflation
from fleetd.config import FleetConfig
from fleetd.core.costmap.inflation_layer import (
    InflationLayer,
    bounded_squared_distance,
    stamp_inflation,
)
from fleetd.core.costmap.static_layer import CostmapError
from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)

RES = 0.05


def nav2_cost(distance_m: float, inscribed: float, radius: float, factor: float) -> int:
    """InflationLayer::computeCost, written out independently of the implementation."""
    if distance_m == 0.0:
        return 254
    if distance_m <= inscribed:
        return 253
    if distance_m <= radius + 1e-12:
        return int((253 - 1) * math.exp(-factor * (distance_m - inscribed)))
    return 0


@pytest.mark.parametrize("method", ["bounded", "edt"])
@pytest.mark.parametrize(
    ("inscribed", "radius", "factor"), [(0.105, 0.55, 3.0), (0.2, 0.6, 10.0), (0.0, 0.33, 1.5)]
)
def test_inflation_matches_nav2_formula_around_one_obstacle(
    method: str, inscribed: float, radius: float, factor: float
) -> None:
    master = np.zeros((41, 41), dtype=np.uint8)
    master[20, 20] = LETHAL_OBSTACLE
    layer = InflationLayer(inscribed, radius, factor, method=method)
    inflated = layer.inflate(master, RES)
    rows, cols = np.indices(master.shape)
    distance = np.hypot(rows - 20, cols - 20) * RES
    expected = np.vectorize(lambda d: nav2_cost(d, inscribed, radius, factor))(distance)
    np.testing.assert_array_equal(inflated, expected)


def test_inflation_values_at_chosen_distances() -> None:
    master = np.zeros((30, 30), dtype=np.uint8)
    master[10, 10] = LETHAL_OBSTACLE
    inflated = InflationLayer(0.105, 0.55, 3.0).inflate(master, RES)
    assert inflated[10, 10] == LETHAL_OBSTACLE
    assert inflated[10, 12] == INSCRIBED_INFLATED_OBSTACLE  # 0.10 m <= 0.105 m
    assert inflated[10, 13] == int(252 * math.exp(-3.0 * (0.15 - 0.105)))  # 0.15 m
    assert inflated[13, 14] == int(252 * math.exp(-3.0 * (0.25 - 0.105)))  # 3-4-5: 0.25 m
    assert inflated[10, 21] == int(252 * math.exp(-3.0 * (0.55 - 0.105)))  # exactly the radius
    assert inflated[10, 22] == FREE_SPACE  # 0.60 m, beyond it
    assert inflated[18, 18] == FREE_SPACE  # 0.566 m


def test_unknown_cells_keep_unknown_unless_inflation_is_inscribed() -> None:
    master = np.full((21, 21), NO_INFORMATION, dtype=np.uint8)
    master[10, 10] = LETHAL_OBSTACLE
    master[10, 11:] = FREE_SPACE
    inflated = InflationLayer(0.105, 0.55, 3.0).inflate(master, RES)
    assert inflated[10, 10] == LETHAL_OBSTACLE
    assert inflated[12, 10] == INSCRIBED_INFLATED_OBSTACLE  # unknown, 0.10 m: takes 253
    assert inflated[14, 10] == NO_INFORMATION  # unknown, 0.20 m: stays unknown
    assert inflated[10, 14] == int(252 * math.exp(-3.0 * (0.2 - 0.105)))  # known: inflated
    assert inflated[0, 0] == NO_INFORMATION

    with_unknown = InflationLayer(0.105, 0.55, 3.0, inflate_unknown=True).inflate(master, RES)
    assert with_unknown[14, 10] == int(252 * math.exp(-3.0 * (0.2 - 0.105)))
    assert with_unknown[0, 0] == NO_INFORMATION  # 0.71 m: no cost, stays unknown


def test_inflate_around_unknown_seeds_from_unknown_cells() -> None:
    master = np.zeros((21, 21), dtype=np.uint8)
    master[:, :5] = NO_INFORMATION
    plain = InflationLayer().inflate(master, RES)
    np.testing.assert_array_equal(plain, master)
    around = InflationLayer(inflate_around_unknown=True).inflate(master, RES)
    assert around[3, 5] == INSCRIBED_INFLATED_OBSTACLE
    # As in Nav2, an unknown seed is at distance 0 from itself: cost 254 replaces unknown.
    assert around[3, 2] == LETHAL_OBSTACLE
    assert around[3, 20] == 0


def test_known_costs_only_ever_rise() -> None:
    rng = np.random.default_rng(2)
    master = rng.integers(0, 100, size=(50, 60)).astype(np.uint8)
    master[rng.random(master.shape) < 0.02] = LETHAL_OBSTACLE
    inflated = InflationLayer().inflate(master, RES)
    assert (inflated >= master).all()
    assert (inflated[master == LETHAL_OBSTACLE] == LETHAL_OBSTACLE).all()


@pytest.mark.parametrize("shape", [(120, 90), (7, 200), (200, 3), (1, 1)])
@pytest.mark.parametrize("radius_cells", [1, 5, 11, 25])
def test_bounded_squared_distance_is_exact_inside_its_radius(
    shape: tuple[int, int], radius_cells: int
) -> None:
    rng = np.random.default_rng(radius_cells)
    seeds = rng.random(shape) < 0.01
    seeds.flat[rng.integers(seeds.size)] = True
    exact = np.rint(ndimage.distance_transform_edt(~seeds) ** 2)
    bounded = bounded_squared_distance(seeds, radius_cells)
    limit = (radius_cells + 1) ** 2
    near = exact < limit
    np.testing.assert_array_equal(bounded[near], exact[near])
    assert (bounded[~near] >= limit).all()


def test_bounded_and_edt_methods_agree_on_a_map() -> None:
    rng = np.random.default_rng(8)
    master = np.zeros((160, 140), dtype=np.uint8)
    master[rng.random(master.shape) < 0.01] = LETHAL_OBSTACLE
    master[:, :20] = NO_INFORMATION
    master[40:43, :] = LETHAL_OBSTACLE
    for kwargs in ({}, {"inflate_unknown": True}, {"inflate_around_unknown": True}):
        fast = InflationLayer(**kwargs).inflate(master, RES)
        reference = InflationLayer(method="edt", **kwargs).inflate(master, RES)
        np.testing.assert_array_equal(fast, reference)


@pytest.mark.parametrize("density", [0.0005, 0.005, 0.05, 0.5])
def test_stamping_edge_seeds_equals_the_distance_transform(density: float) -> None:
    rng = np.random.default_rng(int(density * 1e4))
    layer = InflationLayer(0.105, 0.55, 3.0)
    radius_cells, table = layer._radius_and_table(RES)
    for shape in ((1, 1), (5, 300), (90, 130)):
        seeds = rng.random(shape) < density
        seeds[shape[0] // 3 : shape[0] // 2, 2:-2] = True  # a thick wall: interior seeds
        seeds.flat[rng.integers(seeds.size)] = True  # the transform needs one seed at least
        exact = np.rint(ndimage.distance_transform_edt(~seeds) ** 2).astype(int)
        expected = table[np.minimum(exact, table.size - 1)]
        np.testing.assert_array_equal(stamp_inflation(seeds, radius_cells, table), expected)


def test_invalid_parameters_are_rejected() -> None:
    with pytest.raises(CostmapError, match="inscribed_radius_m <= inflation_radius_m"):
        InflationLayer(0.6, 0.5)
    with pytest.raises(CostmapError, match="cost_scaling_factor"):
        InflationLayer(cost_scaling_factor=-1.0)
    with pytest.raises(CostmapError, match="method"):
        InflationLayer(method="brushfire")


def test_the_default_inflation_keeps_the_robot_off_every_side_and_corner_of_a_wall_cell() -> None:
    # One lethal cell is a square of side RES; the LiDAR saw some point of it. A centre the
    # planners may use (cost below inscribed) must keep the robot's footprint off all of it,
    # its corners too: they lie half a diagonal (0.035 m) from the cell's centre, not half a side.
    config = FleetConfig()
    resolution = config.mapping.resolution
    master = np.zeros((21, 21), dtype=np.uint8)
    master[10, 10] = LETHAL_OBSTACLE
    cost = build_inflation(config).inflate(master, resolution)
    rows, cols = np.nonzero(cost < INSCRIBED_INFLATED_OBSTACLE)
    gap_x = np.maximum(np.abs(cols - 10) * resolution - resolution / 2, 0.0)
    gap_y = np.maximum(np.abs(rows - 10) * resolution - resolution / 2, 0.0)
    clearance = np.hypot(gap_x, gap_y)
    assert clearance.min() >= config.robots.radius_m + 0.005
