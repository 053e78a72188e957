"""Log-odds fusion of robot maps with known frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.logodds_fusion import fuse_log_odds
from fleetd.core.merging.maps import RobotMap, occupancy_from_log_odds

RES = 0.05
IDENTITY = Pose2D(0.0, 0.0, 0.0)


def robot_map(name, log_odds, origin=(0.0, 0.0), frame=IDENTITY):
    spec = GridSpec(RES, origin[0], origin[1], log_odds.shape[1], log_odds.shape[0])
    return RobotMap(name, log_odds.astype(np.float32), log_odds != 0, spec, frame)


def world_value(merged, x, y):
    row, col = merged.spec.world_to_cell(x, y)
    return float(merged.log_odds[row, col]), bool(merged.observed[row, col])


def test_overlapping_cells_sum_their_log_odds_and_clamp():
    a = np.zeros((20, 20))
    a[5, 5] = 1.0
    a[6, 6] = 3.0
    b = np.zeros((20, 20))
    b[5, 5] = 0.5
    b[6, 6] = 3.0
    merged = fuse_log_odds([robot_map("a", a), robot_map("b", b)], l_min=-2.0, l_max=3.5)
    x, y = 5.5 * RES, 5.5 * RES
    assert world_value(merged, x, y) == (pytest.approx(1.5), True)
    assert world_value(merged, 6.5 * RES, 6.5 * RES)[0] == pytest.approx(3.5)  # clamped
    # odds product (eq. 5) == log-odds sum
    p = 1.0 / (1.0 + math.exp(-1.5))
    assert merged.occupancy()[merged.spec.world_to_cell(x, y)] == round(100 * p)


def test_maps_of_different_size_and_origin_land_in_one_covering_grid():
    a = np.zeros((10, 10))
    a[0, 0] = 1.0
    b = np.zeros((30, 10))
    b[-1, -1] = -1.0
    merged = fuse_log_odds([robot_map("a", a), robot_map("b", b, origin=(2.0, 3.0))])
    x_min, x_max, y_min, y_max = merged.spec.extent
    assert x_min <= 0.0 and y_min <= 0.0
    assert x_max >= 2.5 - 1e-9 and y_max >= 4.5 - 1e-9
    assert world_value(merged, 0.025, 0.025) == (pytest.approx(1.0), True)
    assert world_value(merged, 2.0 + 9.5 * RES, 3.0 + 29.5 * RES) == (pytest.approx(-1.0), True)
    assert merged.observed.sum() == 2


def test_rotated_frame_places_cells_where_the_transform_says():
    local = np.zeros((40, 40))
    local[10, 30] = 2.0  # cell centre at (1.525, 0.525) in the robot frame
    frame = Pose2D(1.0, -2.0, math.pi / 2)
    merged = fuse_log_odds([robot_map("a", local, frame=frame)])
    x, y = frame.transform_points(np.array([[30.5 * RES, 10.5 * RES]]))[0]
    assert world_value(merged, x, y) == (pytest.approx(2.0), True)
    assert merged.observed.sum() == 1
    assert merged.frames["a"] == frame


def test_unknown_frames_are_skipped_and_mixed_resolutions_refused():
    a = np.ones((4, 4))
    unknown = RobotMap("u", a.astype(np.float32), a > 0, GridSpec(RES, 0, 0, 4, 4), None)
    merged = fuse_log_odds([robot_map("a", a), unknown])
    assert set(merged.frames) == {"a"}
    coarse = RobotMap("c", a.astype(np.float32), a > 0, GridSpec(0.1, 0, 0, 4, 4), Pose2D(0, 0))
    with pytest.raises(ValueError, match="resample"):
        fuse_log_odds([robot_map("a", a), coarse])
    with pytest.raises(ValueError, match="no robot map"):
        fuse_log_odds([unknown])


def test_occupancy_conversion_marks_unobserved_cells_unknown():
    log_odds = np.array([[0.0, 3.0], [-2.0, 0.0]], dtype=np.float32)
    observed = np.array([[False, True], [True, True]])
    assert occupancy_from_log_odds(log_odds, observed).tolist() == [[-1, 95], [12, 50]]
