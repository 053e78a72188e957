"""Tests for the obstacle layer: marking, clearing, expiry, reset and re-alignment."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.costmap.obstacle_layer import ObstacleLayer
from fleetd.core.costmap.static_layer import CostmapError
from fleetd.core.costmap.values import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.mapping import ScanError

SPEC = GridSpec(0.05, -5.0, -5.0, 200, 200)
POSE = Pose2D(0.012, 0.013, 0.0)


def cell(layer: ObstacleLayer, x: float, y: float) -> int:
    row, col = layer.spec.world_to_cell(x, y)
    return int(layer.cost[row, col])


def scan(layer: ObstacleLayer, ranges: list[float], angles: list[float], stamp: float = 0.0):
    layer.update(POSE, np.array(ranges), np.array(angles), 0.1, 3.5, stamp_s=stamp)


def test_marks_returns_within_obstacle_range_and_clears_in_front() -> None:
    layer = ObstacleLayer(SPEC)
    scan(layer, [2.0, 2.8], [0.0, math.pi / 2])
    x, y = POSE.x, POSE.y
    assert cell(layer, x + 2.0001, y) == LETHAL_OBSTACLE
    assert cell(layer, x + 1.0, y) == FREE_SPACE
    assert cell(layer, x + 0.1, y) == FREE_SPACE
    assert cell(layer, x + 2.2, y) == NO_INFORMATION, "nothing is known behind a return"
    # 2.8 m is beyond obstacle_max_range (2.5 m): cleared up to it, its cell left alone.
    assert cell(layer, x, y + 2.7) == FREE_SPACE
    assert cell(layer, x, y + 2.8001) == NO_INFORMATION
    assert (layer.cost == LETHAL_OBSTACLE).sum() == 1


def test_no_return_beams_clear_to_raytrace_range_only() -> None:
    layer = ObstacleLayer(SPEC)
    scan(layer, [math.inf, math.nan], [0.0, math.pi])
    for direction in (1.0, -1.0):
        assert cell(layer, POSE.x + direction * 2.95, POSE.y) == FREE_SPACE
        assert cell(layer, POSE.x + direction * 3.1, POSE.y) == NO_INFORMATION
    assert not (layer.cost == LETHAL_OBSTACLE).any()
    quiet = ObstacleLayer(SPEC, clear_on_no_return=False)
    scan(quiet, [math.inf], [0.0])
    assert (quiet.cost == NO_INFORMATION).all()


def test_clearing_removes_old_marks_but_never_this_scans_returns() -> None:
    layer = ObstacleLayer(SPEC)
    scan(layer, [1.5], [0.0])
    assert cell(layer, POSE.x + 1.5001, POSE.y) == LETHAL_OBSTACLE
    # The obstacle moved away: a longer return along the same bearing clears the old mark.
    scan(layer, [2.2], [0.0])
    assert cell(layer, POSE.x + 1.5001, POSE.y) == FREE_SPACE
    assert cell(layer, POSE.x + 2.2001, POSE.y) == LETHAL_OBSTACLE
    # In one scan, a beam passing through another beam's return cell does not clear it.
    scan(layer, [1.0, 2.0], [0.0, 0.0])
    assert cell(layer, POSE.x + 1.0001, POSE.y) == LETHAL_OBSTACLE


def test_marks_expire_after_their_ttl_unless_reobserved() -> None:
    layer = ObstacleLayer(SPEC, mark_ttl_s=1.0)
    scan(layer, [1.0, 1.2], [0.0, math.pi / 2], stamp=0.0)
    east = (POSE.x + 1.0001, POSE.y)
    north = (POSE.x, POSE.y + 1.2001)
    # At t = 0.8 only the east obstacle is seen again.
    scan(layer, [1.0], [0.0], stamp=0.8)
    scan(layer, [math.inf], [math.pi], stamp=1.5)
    assert cell(layer, *east) == LETHAL_OBSTACLE
    assert cell(layer, *north) == NO_INFORMATION
    layer.expire(1.9)
    assert cell(layer, *east) == NO_INFORMATION
    assert np.isnan(layer.marked_at_s).all()


def test_clear_resets_the_layer() -> None:
    layer = ObstacleLayer(SPEC)
    scan(layer, [1.0, 2.0, math.inf], [0.0, 1.0, 2.0])
    layer.clear()
    assert (layer.cost == NO_INFORMATION).all()
    untracked = ObstacleLayer(SPEC, track_unknown_space=False)
    scan(untracked, [1.0], [0.0])
    untracked.clear()
    assert (untracked.cost == FREE_SPACE).all()


def test_resize_keeps_contents_at_the_same_world_place() -> None:
    layer = ObstacleLayer(GridSpec(0.05, -2.0, -2.0, 80, 80), mark_ttl_s=5.0)
    scan(layer, [1.0, 1.5], [0.0, math.pi / 2], stamp=2.0)
    before = layer.cost.copy()
    marked = np.argwhere(before == LETHAL_OBSTACLE)
    world = [layer.spec.cell_to_world(r, c) for r, c in marked]
    grown = GridSpec(0.05, -4.0, -3.0, 160, 120)
    layer.resize_to(grown)
    assert layer.spec == grown and layer.cost.shape == (120, 160)
    for x, y in world:
        assert cell(layer, x, y) == LETHAL_OBSTACLE
        row, col = grown.world_to_cell(x, y)
        assert layer.marked_at_s[row, col] == 2.0
    assert (layer.cost != NO_INFORMATION).sum() == (before != NO_INFORMATION).sum()
    # Shrinking to a window that cuts part of the old grid keeps the overlap only.
    layer.resize_to(GridSpec(0.05, 0.5, -1.0, 40, 40))
    assert (layer.cost == LETHAL_OBSTACLE).sum() == 1


def test_resize_rejects_misaligned_or_rescaled_specs() -> None:
    layer = ObstacleLayer(SPEC)
    with pytest.raises(CostmapError, match="whole number of cells"):
        layer.resize_to(GridSpec(0.05, -5.02, -5.0, 200, 200))
    with pytest.raises(CostmapError, match="resolution"):
        layer.resize_to(GridSpec(0.1, -5.0, -5.0, 100, 100))


def test_scans_leaving_the_grid_are_clipped() -> None:
    layer = ObstacleLayer(GridSpec(0.05, -0.5, -0.5, 20, 20))
    scan(layer, [2.0, 0.3], [0.0, math.pi / 2])
    assert cell(layer, POSE.x + 0.4, POSE.y) == FREE_SPACE
    assert (layer.cost == LETHAL_OBSTACLE).sum() == 1


def test_invalid_parameters_and_scans_are_rejected() -> None:
    with pytest.raises(CostmapError, match="obstacle_min_range_m < obstacle_max_range_m"):
        ObstacleLayer(SPEC, obstacle_min_range_m=3.0)
    with pytest.raises(CostmapError, match="raytrace_min_range_m < raytrace_max_range_m"):
        ObstacleLayer(SPEC, raytrace_max_range_m=0.0)
    with pytest.raises(CostmapError, match="mark_ttl_s"):
        ObstacleLayer(SPEC, mark_ttl_s=0.0)
    with pytest.raises(ScanError):
        ObstacleLayer(SPEC).update(POSE, np.ones(3), np.ones(2), 0.1, 3.5)


def test_min_ranges_leave_the_near_field_alone() -> None:
    layer = ObstacleLayer(SPEC, raytrace_min_range_m=0.5, obstacle_min_range_m=0.3)
    scan(layer, [0.2, 2.0], [math.pi, 0.0])
    assert cell(layer, POSE.x + 0.3, POSE.y) == NO_INFORMATION
    assert cell(layer, POSE.x + 0.6, POSE.y) == FREE_SPACE
    assert cell(layer, POSE.x - 0.2001, POSE.y) == NO_INFORMATION  # too close to mark
