"""reachable_free_mask on hand-made grids, against a brute-force reference."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from fleetd.core.world import reachable_free_mask

RESOLUTION = 0.1
SPEC = GridSpec(RESOLUTION, 0.0, 0.0, 80, 50)


def rooms() -> np.ndarray:
    """Room A (start) | 2-cell wall with a 1-cell slit | room B; below A, a sealed room C."""
    free = np.zeros((50, 80), dtype=bool)
    free[5:34, 5:35] = True  # A: rows 5..33, cols 5..34
    free[5:34, 37:75] = True  # B
    free[20, 35:37] = True  # 0.1 m slit: free, but no robot centre fits
    free[36:46, 5:35] = True  # C, behind a 2-cell wall
    return free


def brute_force(free: np.ndarray, driveable: np.ndarray, sensor_range_m: float) -> np.ndarray:
    """Cells of the free component of ``driveable`` within range, by explicit distances."""
    cells = np.argwhere(free)
    drive = np.argwhere(driveable)
    gaps = np.sqrt(((cells[:, None, :] - drive[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    result = np.zeros_like(free)
    result[tuple(cells[gaps * RESOLUTION <= sensor_range_m + 1e-9].T)] = True
    return result


def test_one_start_sees_its_room_and_through_the_slit_but_not_the_sealed_room() -> None:
    free = rooms()
    mask = reachable_free_mask(free, SPEC, [(2.0, 2.0)], robot_radius_m=0.15, sensor_range_m=1.0)
    # Robot centres fit where the wall distance exceeds 0.15 m: 2+ cells inside A.
    driveable = np.zeros_like(free)
    driveable[6:33, 6:34] = True
    connected = free.copy()
    connected[36:46] = False  # C is another free component
    np.testing.assert_array_equal(mask, brute_force(connected, driveable, 1.0))
    assert mask[5:34, 5:35].all()  # all of A
    assert mask[20, 35:37].all()  # the slit
    assert mask[20, 37:44].all() and not mask[20, 44:].any()  # B, only within 1 m of A's robots
    assert mask[10, 37:40].all()  # B behind the wall counts too: occlusion is ignored
    assert not mask[36:46].any()  # sealed C, although within range through the wall


def test_a_second_start_adds_its_component() -> None:
    free = rooms()
    one = reachable_free_mask(free, SPEC, [(2.0, 2.0)], robot_radius_m=0.15, sensor_range_m=1.0)
    two = reachable_free_mask(
        free, SPEC, [(2.0, 2.0), (5.5, 2.0)], robot_radius_m=0.15, sensor_range_m=1.0
    )
    assert (two >= one).all()
    assert two[5:34, 37:75].all()
    assert not two[36:46].any()


def test_zero_range_gives_the_driveable_cells() -> None:
    free = rooms()
    mask = reachable_free_mask(free, SPEC, [(2.0, 2.0)], robot_radius_m=0.15, sensor_range_m=0.0)
    expected = np.zeros_like(free)
    expected[6:33, 6:34] = True
    np.testing.assert_array_equal(mask, expected)


def test_a_start_against_the_wall_snaps_to_the_nearest_driveable_cell() -> None:
    free = rooms()
    hugging = reachable_free_mask(
        free, SPEC, [(0.55, 2.0)], robot_radius_m=0.15, sensor_range_m=1.0
    )
    centred = reachable_free_mask(free, SPEC, [(2.0, 2.0)], robot_radius_m=0.15, sensor_range_m=1.0)
    np.testing.assert_array_equal(hugging, centred)


def test_a_stuck_start_observes_nothing_and_warns(caplog: pytest.LogCaptureFixture) -> None:
    free = np.zeros((50, 80), dtype=bool)
    free[5:34, 5:35] = True
    free[45, 40:75] = True  # a 0.1 m wide corridor no robot centre fits in
    with caplog.at_level(logging.WARNING, logger="fleetd.core.world.reachability"):
        mask = reachable_free_mask(
            free, SPEC, [(6.05, 4.55)], robot_radius_m=0.15, sensor_range_m=1.0
        )
    assert not mask.any()
    assert "no traversable cell" in caplog.text


def test_bad_inputs() -> None:
    free = rooms()
    with pytest.raises(ValueError, match="outside the map"):
        reachable_free_mask(free, SPEC, [(9.0, 1.0)], robot_radius_m=0.15, sensor_range_m=1.0)
    with pytest.raises(ValueError, match="shape"):
        reachable_free_mask(free.T, SPEC, [(1.0, 1.0)], robot_radius_m=0.15, sensor_range_m=1.0)
    with pytest.raises(ValueError, match="sensor_range_m"):
        reachable_free_mask(free, SPEC, [(1.0, 1.0)], robot_radius_m=0.15, sensor_range_m=-1.0)
