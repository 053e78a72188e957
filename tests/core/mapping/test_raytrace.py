"""Tests for the vectorised grid traversal of laser beams."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.mapping.raytrace import (
    FREE_CODE,
    HIT_CODE,
    RETURN_NUDGE_M,
    CellWindow,
    ScanError,
    beam_cells,
    beam_codes,
    beam_masks,
    scan_rays,
    traverse,
)

SPEC = GridSpec(resolution=0.05, origin_x=-2.0, origin_y=-1.5, width=80, height=60)


def reference_cells(spec: GridSpec, start: np.ndarray, end: np.ndarray) -> list[tuple[int, int]]:
    """Textbook Amanatides-Woo traversal of one segment, stepping cell by cell."""
    res = spec.resolution
    u0, v0 = (start[0] - spec.origin_x) / res, (start[1] - spec.origin_y) / res
    u1, v1 = (end[0] - spec.origin_x) / res, (end[1] - spec.origin_y) / res
    col, row = math.floor(u0), math.floor(v0)
    end_col, end_row = math.floor(u1), math.floor(v1)
    du, dv = u1 - u0, v1 - v0
    step_c = 1 if du > 0 else -1
    step_r = 1 if dv > 0 else -1
    t_max_c = ((col + (step_c > 0)) - u0) / du if du != 0 else math.inf
    t_max_r = ((row + (step_r > 0)) - v0) / dv if dv != 0 else math.inf
    t_delta_c = abs(1.0 / du) if du != 0 else math.inf
    t_delta_r = abs(1.0 / dv) if dv != 0 else math.inf
    cells = [(row, col)]
    for _ in range(abs(end_col - math.floor(u0)) + abs(end_row - math.floor(v0))):
        if t_max_c < t_max_r:
            col += step_c
            t_max_c += t_delta_c
        else:
            row += step_r
            t_max_r += t_delta_r
        cells.append((row, col))
    return cells


def random_segments(rng: np.random.Generator, n: int, inside: bool = True) -> tuple:
    x_min, x_max, y_min, y_max = SPEC.extent
    margin = 0.01 if inside else -1.0
    low = [x_min + margin, y_min + margin]
    high = [x_max - margin, y_max - margin]
    return rng.uniform(low, high, size=(n, 2)), rng.uniform(low, high, size=(n, 2))


def test_traverse_matches_stepwise_amanatides_woo_per_beam() -> None:
    rng = np.random.default_rng(3)
    starts, ends = random_segments(rng, 200)
    for start, end in zip(starts, ends, strict=True):
        rows, cols = traverse(SPEC, start, end[None, :])
        expected = reference_cells(SPEC, start, end)
        assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == sorted(expected)
        # Exactly one visit per crossed grid line plus the start cell: no repeats.
        assert len(rows) == len(set(expected)) == len(expected)


def test_traverse_handles_axis_aligned_and_zero_length_segments() -> None:
    start = np.array([0.012, 0.013])
    ends = np.array([[0.512, 0.013], [0.012, -0.487], [0.012, 0.013], [-0.3, 0.013]])
    for end in ends:
        rows, cols = traverse(SPEC, start, end[None, :])
        assert sorted(zip(rows.tolist(), cols.tolist(), strict=True)) == sorted(
            reference_cells(SPEC, start, end)
        )


def test_traverse_clips_to_the_grid_and_keeps_the_inside_cells() -> None:
    rng = np.random.default_rng(4)
    starts, ends = random_segments(rng, 100, inside=False)
    big = GridSpec(SPEC.resolution, SPEC.origin_x - 2.0, SPEC.origin_y - 2.0, 160, 140)
    for start, end in zip(starts, ends, strict=True):
        rows, cols = traverse(SPEC, start, end[None, :])
        assert SPEC.contains(rows, cols).all()
        # The same segment on a grid that holds it entirely, shifted back to SPEC's cells.
        big_rows, big_cols = traverse(big, start, end[None, :])
        shifted_rows, shifted_cols = big_rows - 40, big_cols - 40
        keep = SPEC.contains(shifted_rows, shifted_cols)
        expected = set(zip(shifted_rows[keep].tolist(), shifted_cols[keep].tolist(), strict=True))
        assert set(zip(rows.tolist(), cols.tolist(), strict=True)) == expected


def test_beam_masks_never_clear_a_hit_cell_and_count_each_cell_once() -> None:
    origin = np.array([0.01, 0.02])
    # Beam 0 ends (returns) in a cell beam 1 passes through on its way further out.
    ends = np.array([[0.53, 0.02], [1.03, 0.02], [0.01, 0.80]])
    hit = np.array([True, False, True])
    masks = beam_masks(SPEC, origin, ends, hit)
    assert not (masks.free & masks.hit).any()
    hit_row, hit_col = SPEC.world_to_cell(0.53, 0.02)
    assert masks.hit[hit_row, hit_col]
    assert not masks.free[hit_row, hit_col]
    far_row, far_col = SPEC.world_to_cell(1.03, 0.02)
    assert masks.free[far_row, far_col], "a no-return beam clears its last cell too"
    assert masks.hit.sum() == 2


def test_beam_cells_dedupe_methods_agree() -> None:
    rng = np.random.default_rng(5)
    origin = np.array([0.1, -0.2])
    angles = rng.uniform(-math.pi, math.pi, 300)
    lengths = rng.uniform(0.2, 3.0, 300)
    ends = origin + lengths[:, None] * np.stack((np.cos(angles), np.sin(angles)), axis=1)
    hit = rng.random(300) < 0.7
    by_mask = beam_cells(SPEC, origin, ends, hit, dedupe="mask")
    by_unique = beam_cells(SPEC, origin, ends, hit, dedupe="unique")
    np.testing.assert_array_equal(by_mask.free_flat, by_unique.free_flat)
    np.testing.assert_array_equal(by_mask.hit_flat, by_unique.hit_flat)
    assert np.intersect1d(by_mask.free_flat, by_mask.hit_flat).size == 0
    with pytest.raises(ValueError, match="dedupe"):
        beam_cells(SPEC, origin, ends, hit, dedupe="sort")


def test_beam_masks_window_drops_hits_outside_and_matches_full_grid() -> None:
    origin = np.array([0.0, 0.0])
    ends = np.array([[0.6, 0.3], [-0.7, 0.2], [0.1, -0.9]])
    hit = np.ones(3, dtype=bool)
    full = beam_masks(SPEC, origin, ends, hit)
    window = CellWindow(row0=25, col0=35, height=12, width=16)
    part = beam_masks(SPEC, origin, ends, hit, window=window)
    np.testing.assert_array_equal(part.free, full.free[window.slices])
    np.testing.assert_array_equal(part.hit, full.hit[window.slices])


@pytest.mark.parametrize("origin", [(0.1, -0.2), (-1.9, 1.4)])
def test_beam_codes_in_a_window_are_the_full_grid_codes_there(origin: tuple[float, float]) -> None:
    # Beams leave the window on every side (and start outside it for the corner origin): the
    # clipped traversal marks the very cells the whole one marks inside the window.
    rng = np.random.default_rng(7)
    angles = rng.uniform(-math.pi, math.pi, 300)
    lengths = rng.uniform(0.1, 3.0, 300)
    ends = np.asarray(origin) + lengths[:, None] * np.stack((np.cos(angles), np.sin(angles)), 1)
    hit = rng.random(300) < 0.7
    full = beam_codes(SPEC, np.asarray(origin), ends, hit)
    window = CellWindow(row0=20, col0=30, height=17, width=23)
    part = beam_codes(SPEC, np.asarray(origin), ends, hit, window=window)
    np.testing.assert_array_equal(part, full[window.slices])
    assert set(np.unique(full).tolist()) == {0, FREE_CODE, HIT_CODE}
    masks = beam_masks(SPEC, np.asarray(origin), ends, hit)
    np.testing.assert_array_equal(masks.free, full == FREE_CODE)
    np.testing.assert_array_equal(masks.hit, full == HIT_CODE)


def test_per_beam_starts_skip_the_cells_before_them() -> None:
    directions = np.array([[1.0, 0.0]])
    starts = np.array([[0.31, 0.01]])
    masks = beam_masks(SPEC, starts, starts + 0.5 * directions, np.array([True]))
    cols = np.flatnonzero(masks.free.any(axis=0) | masks.hit.any(axis=0))
    start_col = SPEC.world_to_cell(0.31, 0.01)[1]
    assert cols.min() == start_col


def test_scan_rays_classifies_returns_and_drops_short_beams() -> None:
    ranges = np.array([1.0, np.inf, np.nan, 3.5, 4.0, 0.05, -np.inf, 3.49])
    angles = np.linspace(0.0, 1.0, ranges.size)
    rays = scan_rays(Pose2D(1.0, 2.0, math.pi / 2), ranges, angles, 0.1, 3.5)
    # 0.05 and -inf are below range_min; inf, nan, 3.5 and 4.0 are no-returns.
    np.testing.assert_array_equal(rays.hit, [True, False, False, False, False, True])
    np.testing.assert_array_equal(rays.ranges_m[rays.hit], [1.0, 3.49])
    assert np.isinf(rays.ranges_m[~rays.hit]).all()
    # Beam 0 points along the robot's heading (+y in the map frame).
    np.testing.assert_allclose(rays.points(np.array([1.0]), np.arange(6) == 0), [[1.0, 3.0]])
    np.testing.assert_allclose(rays.return_lengths_m[0], 1.0 + RETURN_NUDGE_M)


def test_scan_rays_rejects_a_non_finite_pose() -> None:
    with pytest.raises(ScanError, match="pose must be finite"):
        scan_rays(Pose2D(math.nan, 0.0), np.ones(3), np.ones(3), 0.1, 3.5)


@pytest.mark.parametrize(
    ("ranges", "angles", "range_min", "range_max", "message"),
    [
        (np.ones(3), np.ones(4), 0.1, 3.5, "equal length"),
        (np.ones((2, 2)), np.ones((2, 2)), 0.1, 3.5, "1-D"),
        (np.ones(3), np.ones(3), 0.5, 0.2, "range_min < range_max"),
        (np.ones(3), np.ones(3), 0.1, math.inf, "range_max < inf"),
        (np.ones(3), np.array([0.0, np.nan, 1.0]), 0.1, 3.5, "angles"),
    ],
)
def test_scan_rays_rejects_malformed_scans(
    ranges: np.ndarray, angles: np.ndarray, range_min: float, range_max: float, message: str
) -> None:
    with pytest.raises(ScanError, match=message):
        scan_rays(Pose2D(0.0, 0.0), ranges, angles, range_min, range_max)


def test_segments_through_cell_corners_visit_exactly_the_cells_they_touch() -> None:
    # With 1 m cells at the origin, world coordinates are exact cell coordinates, so starts,
    # ends and crossings land exactly on grid lines and corners (the float tie cases).
    spec = GridSpec(1.0, 0.0, 0.0, 64, 64)
    rng = np.random.default_rng(6)
    starts = rng.integers(20, 40, size=(300, 2)) + rng.choice([0.0, 0.5], size=(300, 2))
    steps = rng.integers(-4, 5, size=(300, 2)) * rng.integers(1, 5, size=(300, 1))
    ends = starts + steps + rng.choice([0.0, 0.25, 0.5], size=(300, 2))
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    for start, end in zip(starts, ends, strict=True):
        rows, cols = traverse(spec, start, end[None, :])
        visited = set(zip(rows.tolist(), cols.tolist(), strict=True))
        (r0, r1), (c0, c1) = spec.world_to_cell(
            np.array([start[0], end[0]]), np.array([start[1], end[1]])
        )
        assert rows.min() >= min(r0, r1) and rows.max() <= max(r0, r1)
        assert cols.min() >= min(c0, c1) and cols.max() <= max(c0, c1)
        assert len(rows) == 1 + abs(r1 - r0) + abs(c1 - c0)
        # Every cell whose interior the segment runs through is visited ...
        points = start + t * (end - start)
        # (A segment running along a grid line is in the cells on its floor() side.)
        moving = end != start
        off_lines = (np.abs(points - np.rint(points))[:, moving] > 1e-6).all(axis=1)
        crossed = set(
            zip(
                np.floor(points[off_lines, 1]).astype(int).tolist(),
                np.floor(points[off_lines, 0]).astype(int).tolist(),
                strict=True,
            )
        )
        assert crossed <= visited
        # ... and only the start cell, the end cell and such cells are.
        assert visited <= crossed | {(r0, c0), (r1, c1)}
