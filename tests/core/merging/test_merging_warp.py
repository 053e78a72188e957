"""Warp plans: resampling robot grids onto the shared grid, and the in-place fused add."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.warp import plan_warp


@pytest.mark.parametrize("size", [37, 420])  # one part, and several parts run in threads
@pytest.mark.parametrize("theta", [0.0, 0.7, -2.5])
def test_add_into_equals_adding_the_sampled_window(size: int, theta: float) -> None:
    rng = np.random.default_rng(size)
    source_spec = GridSpec(0.05, -1.0, -2.0, size, size + 7)
    observed = rng.random(source_spec.shape) < 0.6
    log_odds = np.where(observed, rng.normal(size=source_spec.shape), 0.0).astype(np.float32)
    reach = (size + 7) * 0.05 * math.sqrt(2)
    target_spec = GridSpec(0.05, -reach - 1.0, -reach - 2.0, 3 * size, 3 * size + 9)
    plan = plan_warp(source_spec, Pose2D(0.3, -0.2, theta), target_spec)
    assert np.unique(plan.grid_flat).size == plan.grid_flat.size  # each target cell once

    start = rng.normal(size=target_spec.shape).astype(np.float32)
    seen = rng.random(target_spec.shape) < 0.1
    expected_log_odds, expected_seen = start.copy(), seen.copy()
    expected_log_odds[plan.window] += plan.apply(log_odds, 0.0)
    expected_seen[plan.window] |= plan.apply(observed, False)

    plan.add_into(start, seen, log_odds, observed)
    np.testing.assert_array_equal(start, expected_log_odds)
    np.testing.assert_array_equal(seen, expected_seen)
    assert seen.sum() > expected_seen[plan.window].size * 0.1  # the source really landed
