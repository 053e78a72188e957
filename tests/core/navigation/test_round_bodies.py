"""Round bodies standing free in a sweep: robots are found, flat faces and walls are not."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.round_bodies import (
    RoundBodySettings,
    body_centres,
    round_body_returns,
)
from fleetd.core.sim.pybullet_sim import PyBulletSim
from fleetd.core.world.occupancy_map import OccupancyMap

ANGLES = np.linspace(-math.pi, math.pi, 360, endpoint=False)
DIRECTIONS = np.column_stack((np.cos(ANGLES), np.sin(ANGLES)))
RANGE_MIN, RANGE_MAX = 0.12, 3.5
BACKDROP_M = 3.0


def disc_sweep(centre: tuple[float, float], radius: float) -> np.ndarray:
    """Exact ranges to a disc in front of a far circular backdrop."""
    along = DIRECTIONS @ np.asarray(centre)
    inside = along**2 - (centre[0] ** 2 + centre[1] ** 2 - radius**2)
    near = along - np.sqrt(np.maximum(inside, 0.0))
    return np.where((inside >= 0.0) & (near > 0.0), near, BACKDROP_M)


def face_sweep(centre: tuple[float, float], width: float, heading: float) -> np.ndarray:
    """Exact ranges to a flat face (a wall's end seen head-on) in front of the backdrop."""
    start = np.asarray(centre) - 0.5 * width * np.array([math.cos(heading), math.sin(heading)])
    span = width * np.array([math.cos(heading), math.sin(heading)])
    det = DIRECTIONS[:, 1] * span[0] - DIRECTIONS[:, 0] * span[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = (start[1] * span[0] - start[0] * span[1]) / det
        fraction = (DIRECTIONS[:, 0] * start[1] - DIRECTIONS[:, 1] * start[0]) / det
    on_face = (distance > 0.0) & (fraction >= 0.0) & (fraction <= 1.0)
    return np.where(on_face, distance, BACKDROP_M)


def on_disc(ranges: np.ndarray, centre: tuple[float, float], radius: float) -> np.ndarray:
    points = ranges[:, None] * DIRECTIONS
    return np.abs(np.hypot(*(points - np.asarray(centre)).T) - radius) < 1e-6


@pytest.mark.parametrize("bearing", [0.3, 2.0, math.pi - 0.01, -1.2])
@pytest.mark.parametrize("distance", [0.3, 0.5, 0.8])
def test_a_robot_standing_free_is_found_on_exactly_its_beams(bearing, distance) -> None:
    centre = (distance * math.cos(bearing), distance * math.sin(bearing))
    ranges = disc_sweep(centre, 0.1)
    found = round_body_returns(ranges, ANGLES, RANGE_MIN, RANGE_MAX)
    # some beams at the disc's rim are cut off at the depth step; the rest are found
    on_body = on_disc(ranges, centre, 0.1)
    assert found.sum() >= 0.7 * on_body.sum() >= 3
    assert not (found & ~on_body).any()


def test_noisy_sweeps_find_robots_and_not_flat_faces() -> None:
    rng = np.random.default_rng(7)
    robots_found, faces_taken = [], []
    for _ in range(200):
        distance, bearing = rng.uniform(0.3, 0.8), rng.uniform(-math.pi, math.pi)
        centre = (distance * math.cos(bearing), distance * math.sin(bearing))
        noisy = disc_sweep(centre, 0.1) + rng.normal(0.0, 0.01, len(ANGLES))
        robots_found.append(round_body_returns(noisy, ANGLES, RANGE_MIN, RANGE_MAX).any())
        heading = bearing + math.pi / 2 + rng.uniform(-0.8, 0.8)
        face = face_sweep(centre, rng.uniform(0.05, 0.3), heading)
        face += rng.normal(0.0, 0.01, len(ANGLES))
        faces_taken.append(round_body_returns(face, ANGLES, RANGE_MIN, RANGE_MAX).any())
    assert np.mean(robots_found) >= 0.9
    assert np.mean(faces_taken) <= 0.02


def test_far_bumps_missing_or_large_bodies_are_not_taken() -> None:
    # beyond max_range_m
    assert not round_body_returns(disc_sweep((1.2, 0.0), 0.1), ANGLES, RANGE_MIN, RANGE_MAX).any()
    # a round bump on a wall has no depth step beside it: it is part of the wall
    bump = np.minimum(disc_sweep((0.7, 0.0), 0.1), face_sweep((0.7, 0.0), 3.0, math.pi / 2))
    assert not round_body_returns(bump, ANGLES, RANGE_MIN, RANGE_MAX).any()
    # a sweep that returned nothing, and one too short to hold an arc
    assert not round_body_returns(np.full(360, np.inf), ANGLES, RANGE_MIN, RANGE_MAX).any()
    assert not round_body_returns(np.full(3, 0.5), ANGLES[:3], RANGE_MIN, RANGE_MAX).any()
    # a disc larger than any robot
    big = RoundBodySettings(radius_max_m=0.2)
    assert not round_body_returns(disc_sweep((0.9, 0.0), 0.35), ANGLES, 0.12, 3.5, big).any()


def test_a_robot_in_pybullet_is_found_and_the_room_walls_are_not() -> None:
    cells = 120
    solid = np.zeros((cells, cells), dtype=bool)
    solid[:4, :] = solid[-4:, :] = solid[:, :4] = solid[:, -4:] = True
    solid[30:56, 44:47] = True  # a wall 0.15 m thick, its end face 0.35 m from bot0
    room = OccupancyMap.from_solid(solid, GridSpec(0.05, -3.0, -3.0, cells, cells))
    with PyBulletSim(room) as sim:
        sim.add_robot("bot0", Pose2D(-1.0, 0.0, 0.0))
        sim.add_robot("bot1", Pose2D(-0.4, 0.3, 2.0))
        sim.step(0.5)
        scan = sim.latest_scan("bot0")
        found = round_body_returns(scan.ranges, scan.angles, scan.range_min, scan.range_max)
    points = scan.ranges[found, None] * np.column_stack(
        (np.cos(scan.angles[found]), np.sin(scan.angles[found]))
    ) + np.array([-1.0, 0.0])
    assert len(points) >= 5
    # every beam found ends on bot1's body (radius 0.1 m), none on the walls
    np.testing.assert_array_less(np.hypot(*(points - np.array([-0.4, 0.3])).T), 0.13)


def test_each_run_of_body_returns_gives_one_centre_just_beyond_the_true_one():
    radius = 0.105
    sensor = np.array([0.5, -0.2])
    true_centres = np.array([[1.5, -0.2], [0.5, 0.9]])
    arcs = []
    for centre in true_centres:
        towards = math.atan2(*(sensor - centre)[::-1])
        angles = towards + np.linspace(-1.3, 1.3, 9)  # the arc facing the sensor
        arcs.append(centre + radius * np.column_stack((np.cos(angles), np.sin(angles))))
    wall = np.column_stack((np.linspace(-1.0, 0.0, 5), np.full(5, -1.0)))
    points = np.vstack([arcs[0], wall, arcs[1]])
    on_body = np.r_[np.ones(9, bool), np.zeros(5, bool), np.ones(9, bool)]
    centres = body_centres(points, on_body, tuple(sensor), radius)
    assert centres.shape == (2, 2)
    for estimate, truth in zip(centres, true_centres, strict=True):
        beyond = np.hypot(*(estimate - sensor)) - np.hypot(*(truth - sensor))
        assert 0.0 <= beyond < radius / 3
        assert np.hypot(*(estimate - truth)) < radius / 3
    assert body_centres(points, np.zeros(len(points), bool), tuple(sensor), radius).shape == (0, 2)
