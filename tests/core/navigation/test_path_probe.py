"""Tests for the path follower's path lookups."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION, Costmap
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.path import cumulative_length
from fleetd.core.navigation.path_probe import first_beyond, nearest_point, path_blocked

SPEC = GridSpec(0.1, 0.0, 0.0, 50, 20)
# a straight path along y = 1.05 m, from x = 0.05 to 4.95 m, a point every 0.1 m
PATH = np.column_stack((0.05 + 0.1 * np.arange(50), np.full(50, 1.05)))
ARC = cumulative_length(PATH)


def test_nearest_point_searches_only_its_window_and_takes_the_first_of_equals() -> None:
    assert nearest_point(PATH, 0, 60, 2.04, 1.3) == 20
    assert nearest_point(PATH, 0, 10, 2.04, 1.3) == 9, "the window ends at point 9"
    assert nearest_point(PATH, 30, 10, 2.04, 1.3) == 30, "nothing behind the window"
    repeated = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    assert nearest_point(repeated, 0, 4, 1.0, 0.5) == 1, "the first of two equal points"


def test_first_beyond_is_the_first_point_far_enough_or_the_last() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        start = int(rng.integers(0, 50))
        x, y, distance = rng.uniform(0.0, 5.0), rng.uniform(0.0, 2.0), rng.uniform(0.0, 3.0)
        distances = np.hypot(PATH[start:, 0] - x, PATH[start:, 1] - y)
        far = np.flatnonzero(distances >= distance)
        expected = start + int(far[0]) if far.size else 49
        assert first_beyond(PATH, start, x, y, distance) == expected


@pytest.mark.parametrize("unknown_traversable", [True, False])
def test_path_blocked_looks_at_the_stretch_asked_for(unknown_traversable: bool) -> None:
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[10, 30] = INSCRIBED_INFLATED_OBSTACLE  # under path point 30 (arc 3.0 m)
    cost[10, 10] = NO_INFORMATION  # under path point 10 (arc 1.0 m)
    costmap = Costmap(cost, SPEC, unknown_traversable)
    assert path_blocked(costmap, PATH, ARC, 2.5, 3.5)
    assert not path_blocked(costmap, PATH, ARC, 3.05, 4.0), "the obstacle is behind the stretch"
    assert path_blocked(costmap, PATH, ARC, 0.5, 1.5) is not unknown_traversable
    off_grid = PATH + np.array([0.0, 5.0])
    assert not path_blocked(costmap, off_grid, ARC, 0.0, 5.0), "points off the grid are skipped"
