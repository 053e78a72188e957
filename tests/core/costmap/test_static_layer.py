"""Tests for the static layer's OccupancyGrid -> Nav2 cost interpretation."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.static_layer import CostmapError, StaticLayer
from fleetd.core.costmap.values import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION
from fleetd.core.grid import GridSpec

VALUES = np.array([[-1, 0, 10, 64], [65, 80, 100, -1]], dtype=np.int8)


def test_trinary_interpretation_with_unknown_tracking() -> None:
    cost = StaticLayer().interpret(VALUES)
    expected = [
        [NO_INFORMATION, FREE_SPACE, FREE_SPACE, FREE_SPACE],
        [LETHAL_OBSTACLE, LETHAL_OBSTACLE, LETHAL_OBSTACLE, NO_INFORMATION],
    ]
    np.testing.assert_array_equal(cost, expected)
    assert cost.dtype == np.uint8


def test_unknown_is_free_without_tracking_and_threshold_moves() -> None:
    cost = StaticLayer(lethal_threshold=90, track_unknown_space=False).interpret(VALUES)
    expected = [
        [FREE_SPACE, FREE_SPACE, FREE_SPACE, FREE_SPACE],
        [FREE_SPACE, FREE_SPACE, LETHAL_OBSTACLE, FREE_SPACE],
    ]
    np.testing.assert_array_equal(cost, expected)


def test_scaled_interpretation_follows_nav2() -> None:
    cost = StaticLayer(lethal_threshold=100, trinary=False).interpret(VALUES)
    # Nav2: int(value / lethal_threshold * LETHAL_OBSTACLE) below the threshold.
    expected = [
        [NO_INFORMATION, 0, int(0.10 * 254), int(0.64 * 254)],
        [int(0.65 * 254), int(0.80 * 254), LETHAL_OBSTACLE, NO_INFORMATION],
    ]
    np.testing.assert_array_equal(cost, expected)


def test_out_of_range_bytes_are_lethal_like_nav2() -> None:
    # Nav2 reads the int8 data as unsigned char: -2 is 254 >= threshold.
    cost = StaticLayer().interpret(np.array([[-2, 120]], dtype=np.int8))
    np.testing.assert_array_equal(cost, [[LETHAL_OBSTACLE, LETHAL_OBSTACLE]])


def test_set_map_checks_dtype_and_shape() -> None:
    layer = StaticLayer()
    spec = GridSpec(0.05, 0.0, 0.0, 4, 2)
    layer.set_map(VALUES, spec)
    assert layer.spec == spec and layer.cost is not None
    with pytest.raises(CostmapError, match=r"shape \(2, 4\) does not match .* \(4, 2\)"):
        layer.set_map(VALUES, GridSpec(0.05, 0.0, 0.0, 2, 4))
    with pytest.raises(CostmapError, match="int8"):
        layer.set_map(VALUES.astype(np.int16), spec)
    with pytest.raises(CostmapError, match="lethal_threshold"):
        StaticLayer(lethal_threshold=0)
