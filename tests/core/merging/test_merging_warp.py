"""Warp plans: resampling robot grids onto the shared grid, the in-place add and the fusion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.warp import fuse_warped, plan_warp


def _source(size: int, seed: int) -> tuple[GridSpec, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    spec = GridSpec(0.05, -1.0, -2.0, size, size + 7)
    observed = rng.random(spec.shape) < 0.6
    log_odds = np.where(observed, rng.normal(size=spec.shape), 0.0).astype(np.float32)
    return spec, log_odds, observed


def _target(size: int) -> GridSpec:
    reach = (size + 7) * 0.05 * math.sqrt(2)
    return GridSpec(0.05, -reach - 1.0, -reach - 2.0, 3 * size, 3 * size + 9)


@pytest.mark.parametrize("theta", [0.0, 0.7, -2.5, math.pi / 2])
def test_plan_samples_the_source_cell_under_each_target_cell_centre(theta: float) -> None:
    source_spec, log_odds, _ = _source(53, seed=1)
    target_spec = _target(53)
    frame = Pose2D(0.31, -0.17, theta)
    plan = plan_warp(source_spec, frame, target_spec)
    sampled = plan.apply(log_odds, np.nan)

    rows, cols = np.indices(plan.shape)
    x, y = target_spec.cell_to_world(rows + plan.window[0].start, cols + plan.window[1].start)
    local = frame.inverse().transform_points(np.stack([x.ravel(), y.ravel()], axis=1))
    u = (local[:, 0] - source_spec.origin_x) / source_spec.resolution
    v = (local[:, 1] - source_spec.origin_y) / source_spec.resolution
    source_rows, source_cols = np.floor(v).astype(int), np.floor(u).astype(int)
    inside = source_spec.contains(source_rows, source_cols)
    expected = np.full(u.size, np.nan, dtype=np.float32)
    expected[inside] = log_odds[source_rows[inside], source_cols[inside]]
    # a centre within 1e-6 cell of a source cell edge may round either way
    clear = (np.abs(u - np.rint(u)) > 1e-6) & (np.abs(v - np.rint(v)) > 1e-6)
    np.testing.assert_array_equal(sampled.ravel()[clear], expected[clear])
    assert np.isfinite(sampled).sum() == pytest.approx(log_odds.size, rel=0.02)


@pytest.mark.parametrize("size", [37, 420])
@pytest.mark.parametrize("theta", [0.0, 0.7, -2.5])
def test_add_into_equals_adding_the_sampled_window(size: int, theta: float) -> None:
    source_spec, log_odds, observed = _source(size, seed=size)
    target_spec = _target(size)
    plan = plan_warp(source_spec, Pose2D(0.3, -0.2, theta), target_spec)
    rng = np.random.default_rng(0)
    start = rng.normal(size=target_spec.shape).astype(np.float32)
    seen = rng.random(target_spec.shape) < 0.1
    expected_log_odds, expected_seen = start.copy(), seen.copy()
    expected_log_odds[plan.window] += plan.apply(log_odds, 0.0)
    expected_seen[plan.window] |= plan.apply(observed, False)

    plan.add_into(start, seen, log_odds, observed)
    np.testing.assert_array_equal(start, expected_log_odds)
    np.testing.assert_array_equal(seen, expected_seen)
    assert seen.sum() > expected_seen[plan.window].size * 0.1  # the source really landed


def test_fuse_warped_sums_every_map_and_clamps() -> None:
    # tall enough for several row bands on the kernel threads
    target_spec = _target(300)
    sources, plans = [], []
    for index, theta in enumerate([0.0, 1.1, -2.0]):
        source_spec, log_odds, observed = _source(300, seed=index)
        sources.append((log_odds * 3.0, observed))
        plans.append(plan_warp(source_spec, Pose2D(0.2 * index, -0.1, theta), target_spec))
    expected_log_odds = np.zeros(target_spec.shape, dtype=np.float32)
    expected_seen = np.zeros(target_spec.shape, dtype=bool)
    for plan, (log_odds, observed) in zip(plans, sources, strict=True):
        plan.add_into(expected_log_odds, expected_seen, log_odds, observed)
    np.clip(expected_log_odds, -2.0, 3.5, out=expected_log_odds)

    log_odds, seen = fuse_warped(plans, sources, target_spec.shape, -2.0, 3.5)
    np.testing.assert_array_equal(log_odds, expected_log_odds)
    np.testing.assert_array_equal(seen, expected_seen)
    assert log_odds.min() == -2.0 and log_odds.max() == 3.5


def test_fuse_warped_of_no_maps_is_unknown() -> None:
    log_odds, seen = fuse_warped([], [], (70, 40), -2.0, 3.5)
    assert not seen.any() and not log_odds.any()
