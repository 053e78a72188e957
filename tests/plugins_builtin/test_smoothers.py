"""Smoother plugins: the contract every smoother keeps, and the bspline smoother's curve."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.costmap.values import Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.path import polyline_length
from fleetd.core.planning.smoothing import PathSmoother, blocked_samples
from fleetd.plugins.manager import PluginManager
from plugins_builtin.astar import AStarPlanner
from plugins_builtin.bspline import BSplineSmoother, _near

RESOLUTION = 0.05


def _costmap(occupied: np.ndarray, inflation_m: float = 0.55) -> Costmap:
    """Nav2-like costs around ``occupied``: lethal, inscribed within 0.14 m, decaying to 0.55 m
    (``inflation_m``; below 0.14 m there is no decay and shortest paths hug the walls)."""
    distance = ndimage.distance_transform_edt(~occupied) * RESOLUTION
    decay = 252.0 * np.exp(-3.0 * (distance - 0.14)) * (distance < inflation_m)
    cost = np.where(occupied, 254, np.where(distance < 0.14, 253, np.clip(decay, 0, 252)))
    return Costmap(cost.astype(np.uint8), GridSpec(RESOLUTION, 0.0, 0.0, *occupied.shape[::-1]))


def _l_corridor() -> Costmap:
    occupied = np.ones((200, 200), dtype=bool)
    occupied[10:50, 10:190] = False
    occupied[10:190, 150:190] = False
    return _costmap(occupied)


def _doorway() -> Costmap:
    """Two rooms joined by a 0.4 m door in a wall, no inflation gradient: shortest paths hug
    the door's jambs, and corner-cutting curves clip them."""
    occupied = np.zeros((120, 120), dtype=bool)
    occupied[[0, -1], :] = occupied[:, [0, -1]] = True
    occupied[:, 58:62] = True
    occupied[20:28, 58:62] = False
    return _costmap(occupied, inflation_m=0.0)


def _plan(costmap: Costmap, start: Pose2D, goal: Pose2D) -> np.ndarray:
    result = AStarPlanner({}).plan(costmap, start, goal)
    assert result.ok, result.message
    return result.path_xy


CASES = {
    "corridor": (_l_corridor, Pose2D(1.0, 1.5), Pose2D(8.5, 9.0)),
    "doorway": (_doorway, Pose2D(2.6, 4.0), Pose2D(3.4, 2.5)),
}


def _registered_smoothers() -> list[str]:
    manager = PluginManager()
    manager.load()
    return list(manager.smoothers.names())


@pytest.mark.parametrize("name", _registered_smoothers())
@pytest.mark.parametrize("case", sorted(CASES))
def test_contract_ends_kept_and_no_new_obstacle_contact(name, case):
    manager = PluginManager()
    manager.load()
    smoother = manager.smoothers.create(name, {})
    assert isinstance(smoother, PathSmoother)
    build, start, goal = CASES[case]
    costmap = build()
    raw = _plan(costmap, start, goal)
    result = smoother.smooth(raw, costmap)
    assert np.allclose(result.path_xy[0], raw[0]) and np.allclose(result.path_xy[-1], raw[-1])
    assert not blocked_samples(result.path_xy, costmap).any()
    assert 0.0 <= result.raw_fraction <= 1.0
    with pytest.raises(ValueError):
        result.path_xy[0, 0] = 0.0


def test_bspline_smooths_an_open_corner_within_the_curvature_bound():
    costmap = _l_corridor()
    raw = _plan(costmap, *CASES["corridor"][1:])
    result = BSplineSmoother({"max_curvature": 3.0}).smooth(raw, costmap)
    assert result.raw_fraction == 0.0
    assert result.max_curvature <= 3.0
    # the grid path's 45-degree kinks are gone: heading changes little between samples
    steps = np.diff(result.path_xy, axis=0)
    turn = np.abs(np.diff(np.unwrap(np.arctan2(steps[:, 1], steps[:, 0]))))
    raw_steps = np.diff(raw, axis=0)
    raw_turn = np.abs(np.diff(np.unwrap(np.arctan2(raw_steps[:, 1], raw_steps[:, 0]))))
    assert turn.max() < 0.2 < raw_turn.max()
    assert polyline_length(result.path_xy) <= polyline_length(raw)


def test_bspline_pulls_the_curve_back_where_it_would_clip_the_door():
    costmap = _doorway()
    raw = _plan(costmap, *CASES["doorway"][1:])
    smoother = BSplineSmoother({"control_spacing_m": 0.6})
    wide = smoother._evaluate(
        raw, np.array([0, len(raw) // 2, len(raw) - 1]), np.zeros(len(raw), bool), costmap
    )
    assert wide[2].any(), "a wide curve through this door must clip it"
    result = smoother.smooth(raw, costmap)
    assert 0.0 < result.raw_fraction < 1.0
    assert not blocked_samples(result.path_xy, costmap).any()


def test_bspline_keeps_short_paths_and_rejects_bad_options():
    costmap = _l_corridor()
    short = np.array([[1.0, 1.0], [1.05, 1.0]])
    assert np.array_equal(BSplineSmoother().smooth(short, costmap).path_xy, short)
    few_controls = np.column_stack((np.linspace(1.0, 1.3, 7), np.full(7, 1.0)))
    straight = BSplineSmoother().smooth(few_controls, costmap)
    assert np.allclose(straight.path_xy[:, 1], 1.0) and straight.max_curvature == 0.0
    with pytest.raises(ValueError, match="unknown option 'degree'"):
        BSplineSmoother({"degree": 5})
    with pytest.raises(ValueError, match="max_curvature must be a positive number"):
        BSplineSmoother({"max_curvature": 0})


def test_path_mask_dilation_keeps_the_path_length_for_wide_radii():
    # a short path whose dilation radius exceeds its length (this once broadcast-failed)
    mask = np.zeros(13, dtype=bool)
    mask[6] = True
    assert np.array_equal(_near(mask, 12), np.ones(13, dtype=bool))
    assert np.array_equal(np.flatnonzero(_near(mask, 2)), [4, 5, 6, 7, 8])
    assert np.array_equal(_near(mask, 0), mask)
