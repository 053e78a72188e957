"""Start poses: clearance, separation, connectivity, spread and close placement."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.world import choose_start_poses, generate_world


def edt_m(free: np.ndarray, resolution: float) -> np.ndarray:
    return ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * resolution


def pairwise_m(poses: list[Pose2D]) -> np.ndarray:
    xy = np.array([(pose.x, pose.y) for pose in poses])
    gaps = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(gaps, np.inf)
    return gaps


def check_poses(poses: list[Pose2D], free: np.ndarray, spec: GridSpec, clearance_m: float):
    rows, cols = spec.world_to_cell(np.array([p.x for p in poses]), np.array([p.y for p in poses]))
    assert free[rows, cols].all()
    assert (edt_m(free, spec.resolution)[rows, cols] >= clearance_m).all()
    if len(poses) > 1:
        assert pairwise_m(poses).min() >= 2 * clearance_m - 1e-9
    labels, _count = ndimage.label(
        edt_m(free, spec.resolution) > 0.105, structure=np.ones((3, 3), bool)
    )
    assert len(set(labels[rows, cols].tolist())) == 1 and labels[rows[0], cols[0]] > 0
    assert all(-math.pi <= p.theta < math.pi for p in poses)
    # Poses sit on cell centres.
    x_centre, y_centre = spec.cell_to_world(rows, cols)
    np.testing.assert_allclose([p.x for p in poses], x_centre)
    np.testing.assert_allclose([p.y for p in poses], y_centre)


@pytest.fixture(scope="module")
def office() -> tuple[np.ndarray, GridSpec]:
    world = generate_world("office", size_m=20.0, seed=0)
    return world.free_mask(), world.spec


@pytest.mark.parametrize("n", [1, 4, 12])
@pytest.mark.parametrize("mode", ["spread", "close"])
def test_poses_satisfy_clearance_separation_and_connectivity(office, n: int, mode: str) -> None:
    free, spec = office
    poses = choose_start_poses(free, spec, n, mode=mode, rng=np.random.default_rng(n))
    assert len(poses) == n
    check_poses(poses, free, spec, 0.35)


def test_spread_covers_the_map_and_close_stays_together(office) -> None:
    free, spec = office
    spread = choose_start_poses(free, spec, 6, mode="spread", rng=np.random.default_rng(1))
    close = choose_start_poses(free, spec, 6, mode="close", rng=np.random.default_rng(1))
    spread_gaps, close_gaps = pairwise_m(spread), pairwise_m(close)
    assert spread_gaps.min() > 4.0
    np.fill_diagonal(close_gaps, 0.0)
    assert close_gaps.max() < 3.5


def test_close_starts_near_the_requested_point(office) -> None:
    free, spec = office
    poses = choose_start_poses(
        free, spec, 5, mode="close", rng=np.random.default_rng(0), near=(-3.0, 4.0)
    )
    distances = [math.hypot(p.x + 3.0, p.y - 4.0) for p in poses]
    assert min(distances) < 0.6
    assert max(distances) < 3.0
    check_poses(poses, free, spec, 0.35)


def test_same_rng_seed_same_poses(office) -> None:
    free, spec = office
    first = choose_start_poses(free, spec, 5, rng=np.random.default_rng(9))
    again = choose_start_poses(free, spec, 5, rng=np.random.default_rng(9))
    other = choose_start_poses(free, spec, 5, rng=np.random.default_rng(10))
    assert first == again
    assert first != other


def hand_made_rooms() -> tuple[np.ndarray, GridSpec]:
    """A 6 x 4 m room and a sealed 1.2 x 1.2 m closet, at 0.1 m/cell."""
    free = np.zeros((50, 90), dtype=bool)
    free[5:45, 5:65] = True  # big room
    free[10:22, 72:84] = True  # closet, no door
    return free, GridSpec(0.1, 10.0, -5.0, 90, 50)


def test_poses_land_in_the_largest_component_only() -> None:
    free, spec = hand_made_rooms()
    poses = choose_start_poses(free, spec, 16, rng=np.random.default_rng(0), clearance_m=0.3)
    _rows, cols = spec.world_to_cell(np.array([p.x for p in poses]), np.array([p.y for p in poses]))
    assert (cols < 65).all()
    check_poses(poses, free, spec, 0.3)


def test_clearance_is_measured_to_the_walls() -> None:
    free, spec = hand_made_rooms()
    poses = choose_start_poses(free, spec, 1, rng=np.random.default_rng(0), clearance_m=1.9)
    row, _col = spec.world_to_cell(poses[0].x, poses[0].y)
    assert 23 <= row <= 26  # only the middle band of the room is 1.9 m from every wall
    with pytest.raises(ValueError, match="no room for 1 robots"):
        choose_start_poses(free, spec, 1, rng=np.random.default_rng(0), clearance_m=2.2)


@pytest.mark.parametrize("mode", ["spread", "close"])
def test_too_many_robots_is_a_clear_error(mode: str) -> None:
    free = np.zeros((20, 20), dtype=bool)
    free[2:18, 2:18] = True  # 1.6 m square at 0.1 m/cell
    spec = GridSpec(0.1, 0.0, 0.0, 20, 20)
    poses = choose_start_poses(free, spec, 4, mode=mode, rng=np.random.default_rng(0))
    check_poses(poses, free, spec, 0.35)
    with pytest.raises(ValueError, match="no room for 9 robots"):
        choose_start_poses(free, spec, 9, mode=mode, rng=np.random.default_rng(0))


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"n": 0}, "positive"),
        ({"n": 2.5}, "positive"),
        ({"mode": "scattered"}, "spread, close"),
        ({"clearance_m": 0.0}, "clearance_m"),
    ],
)
def test_bad_arguments(office, kwargs: dict, fragment: str) -> None:
    free, spec = office
    arguments = {"n": 2, "mode": "spread", "clearance_m": 0.35, **kwargs}
    with pytest.raises(ValueError, match=fragment):
        choose_start_poses(free, spec, rng=np.random.default_rng(0), **arguments)


def test_shape_mismatch(office) -> None:
    free, spec = office
    with pytest.raises(ValueError, match="shape"):
        choose_start_poses(free[:-1], spec, 2, rng=np.random.default_rng(0))
