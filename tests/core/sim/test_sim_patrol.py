"""Moving obstacles: seeded routes, back-and-forth motion, and what robots see of them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.sim.patrol import Patrol, patrol_routes
from fleetd.core.sim.pybullet_sim import PyBulletSim
from fleetd.core.world.occupancy_map import OccupancyMap


def _hall() -> OccupancyMap:
    """An 8 m x 6 m hall with a pillar block in the middle."""
    solid = np.zeros((120, 160), dtype=bool)
    solid[:3, :] = solid[-3:, :] = solid[:, :3] = solid[:, -3:] = True
    solid[50:70, 70:90] = True
    return OccupancyMap.from_solid(solid, GridSpec(0.05, 0.0, 0.0, 160, 120))


def test_patrol_goes_back_and_forth_and_waits_when_blocked():
    patrol = Patrol(np.array([[0.0, 0.0], [2.0, 0.0]]), speed_mps=0.5)
    positions = []
    for step in range(120):  # 12 s at 10 Hz
        positions.append(patrol.advance(0.1, blocked=30 <= step < 40).x)
    assert positions[19] == pytest.approx(1.0)  # 2 s
    assert max(positions) == pytest.approx(2.0)
    assert positions[29] == pytest.approx(positions[39])  # waited while blocked
    assert min(positions[45:]) < 0.5  # came back towards the start
    heading_out = Patrol(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.5).advance(0.1).theta
    assert heading_out == pytest.approx(0.0)
    patrol = Patrol(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.5)
    for _ in range(50):
        pose = patrol.advance(0.1)
    assert abs(abs(pose.theta) - math.pi) < 1e-9  # heading back


def test_routes_are_seeded_clear_of_walls_and_of_the_starts():
    world = _hall()
    starts = [(1.0, 1.0), (7.0, 5.0)]
    routes = patrol_routes(world, 3, 0.15, np.random.default_rng(4), keep_clear_xy=starts)
    again = patrol_routes(world, 3, 0.15, np.random.default_rng(4), keep_clear_xy=starts)
    assert len(routes) == 3
    assert all(np.array_equal(a, b) for a, b in zip(routes, again, strict=True))
    clearance = ndimage.distance_transform_edt(world.free_mask()) * world.spec.resolution
    for route in routes:
        rows, cols = world.spec.world_to_cell(route[:, 0], route[:, 1])
        assert clearance[rows, cols].min() > 0.15
        length = float(np.hypot(*np.diff(route, axis=0).T).sum())
        assert 3.0 <= length <= 12.5
        for end in (route[0], route[-1]):
            assert min(math.dist(end, start) for start in starts) > 1.0


def test_lidar_sees_an_obstacle_and_it_stops_short_of_a_robot():
    world = _hall()
    with PyBulletSim(world) as sim:
        sim.add_robot("bot0", Pose2D(6.0, 1.0, math.pi))
        sim.add_obstacle(np.array([[3.5, 1.0], [7.5, 1.0]]), radius_m=0.15, speed_mps=0.3)
        sim.step(0.5)
        scan = sim.latest_scan("bot0")
        obstacle = sim.obstacle_poses()[0]
        ahead = np.abs(scan.angles) < 0.05  # the robot faces -x, towards the obstacle
        distance = 6.0 - obstacle.x - 0.15
        assert np.nanmin(scan.ranges[ahead]) == pytest.approx(distance, abs=0.08)
        for _ in range(300):  # 30 s: it comes towards the robot, then waits
            sim.step(0.1)
        stopped = sim.obstacle_poses()[0]
        assert 5.0 < stopped.x < 6.0 - 0.105 - 0.15
        assert sim.collision_count() == 0
