"""OccupancyMap: validation, immutability and the free/occupied/unknown masks."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from fleetd.core.world import OccupancyMap


def _map(values: np.ndarray) -> OccupancyMap:
    height, width = values.shape
    return OccupancyMap(values.astype(np.int8), GridSpec(0.05, -1.0, -2.0, width, height))


def test_masks_follow_documented_thresholds() -> None:
    values = np.array([[-1, 0, 25, 26, 49], [50, 64, 65, 99, 100]])
    grid = _map(values)
    np.testing.assert_array_equal(grid.unknown_mask(), values < 0)
    np.testing.assert_array_equal(grid.free_mask(), (values >= 0) & (values <= 25))
    np.testing.assert_array_equal(grid.occupied_mask(), values >= 65)
    np.testing.assert_array_equal(grid.free_mask(49), (values >= 0) & (values <= 49))
    np.testing.assert_array_equal(grid.occupied_mask(50), values >= 50)


@pytest.mark.parametrize("free_thresh", [0, 10, 25, 49])
@pytest.mark.parametrize("occupied_thresh", [50, 65, 100])
def test_free_and_occupied_are_disjoint_for_every_accepted_threshold(
    free_thresh: int, occupied_thresh: int
) -> None:
    grid = _map(np.arange(-1, 101).reshape(6, 17))
    overlap = grid.free_mask(free_thresh) & grid.occupied_mask(occupied_thresh)
    assert not overlap.any()
    assert not (grid.unknown_mask() & (grid.free_mask(free_thresh))).any()


@pytest.mark.parametrize(("method", "value"), [("free_mask", 50), ("free_mask", -1)])
def test_free_threshold_out_of_range_is_rejected(method: str, value: int) -> None:
    with pytest.raises(ValueError, match="free_thresh"):
        getattr(_map(np.zeros((2, 2))), method)(value)


@pytest.mark.parametrize("value", [49, 101])
def test_occupied_threshold_out_of_range_is_rejected(value: int) -> None:
    with pytest.raises(ValueError, match="occupied_thresh"):
        _map(np.zeros((2, 2))).occupied_mask(value)


def test_validation_names_the_problem() -> None:
    spec = GridSpec(0.05, 0.0, 0.0, 3, 2)
    with pytest.raises(ValueError, match="int8"):
        OccupancyMap(np.zeros((2, 3), dtype=np.int16), spec)
    with pytest.raises(ValueError, match="shape"):
        OccupancyMap(np.zeros((3, 2), dtype=np.int8), spec)
    with pytest.raises(ValueError, match="-1"):
        OccupancyMap(np.full((2, 3), 101, dtype=np.int8), spec)
    with pytest.raises(ValueError, match="origin_yaw"):
        OccupancyMap(np.zeros((2, 3), dtype=np.int8), spec, float("nan"))


def test_occupancy_is_read_only_and_the_callers_array_is_untouched() -> None:
    source = np.zeros((2, 3), dtype=np.int8)
    grid = OccupancyMap(source, GridSpec(0.05, 0.0, 0.0, 3, 2))
    with pytest.raises(ValueError):
        grid.occupancy[0, 0] = 100
    source[0, 0] = 100  # the caller keeps a writeable array
    assert source.flags.writeable


def test_from_solid() -> None:
    solid = np.array([[True, False], [False, False]])
    grid = OccupancyMap.from_solid(solid, GridSpec(0.1, 0.0, 0.0, 2, 2), origin_yaw=0.5)
    np.testing.assert_array_equal(grid.occupancy, [[100, 0], [0, 0]])
    assert grid.occupancy.dtype == np.int8
    assert grid.origin_yaw == 0.5
    assert not grid.unknown_mask().any()
