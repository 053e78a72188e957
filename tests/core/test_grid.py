"""Tests for the world/cell conversions of GridSpec."""

from __future__ import annotations

import math

import numpy as np

from fleetd.core.grid import GridSpec

SPEC = GridSpec(resolution=0.05, origin_x=-2.0, origin_y=-1.5, width=80, height=60)


def test_a_scalar_point_gets_the_cell_its_array_form_gets() -> None:
    rng = np.random.default_rng(0)
    # random points, points on cell boundaries, and points outside the grid
    xs = np.concatenate([rng.uniform(-3.0, 3.0, 200), -2.0 + 0.05 * np.arange(-5, 90)])
    ys = np.concatenate([rng.uniform(-2.5, 2.5, 200), -1.5 + 0.05 * np.arange(-5, 90)])
    rows, cols = SPEC.world_to_cell(xs, ys)
    for x, y, row, col in zip(xs, ys, rows, cols, strict=True):
        for point in ((float(x), float(y)), (np.float64(x), np.float64(y))):
            got = SPEC.world_to_cell(*point)
            assert got == (row, col)
            assert all(isinstance(index, np.int64) for index in got)
            assert SPEC.contains(*got) == SPEC.contains(np.array([row]), np.array([col]))[0]
    assert SPEC.world_to_cell(1, -1) == SPEC.world_to_cell(np.array([1.0]), np.array([-1.0]))
    single = SPEC.world_to_cell(np.float32(0.3), np.float32(0.2))
    assert single == SPEC.world_to_cell(np.float32([0.3]), np.float32([0.2]))


def test_contains_says_which_cells_are_in_the_grid() -> None:
    assert SPEC.contains(0, 0) and SPEC.contains(59, 79)
    assert not SPEC.contains(60, 0) and not SPEC.contains(0, -1)
    assert not SPEC.contains_point(-2.01, 0.0) and SPEC.contains_point(1.99, 1.49)
    np.testing.assert_array_equal(SPEC.contains(np.array([-1, 0, 60]), 5), [False, True, False])


def test_a_point_that_is_not_finite_is_outside_the_grid_without_an_error() -> None:
    # the scalar shortcut would raise on floor(nan); such points take the array path
    with np.errstate(invalid="ignore"):
        for x, y in ((math.nan, 0.0), (0.0, math.inf), (-math.inf, math.nan)):
            assert not SPEC.contains(*SPEC.world_to_cell(x, y))
