"""The collision monitor: twist scaling on laser returns, and two robots that cannot see each
other on any map driving head-on in PyBullet."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.collision_monitor import (
    CollisionMonitorSettings,
    limit_twist,
    points_in_body_frame,
    rollout,
)
from fleetd.core.sim.lidar import LidarSpec
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings
from fleetd.core.world.occupancy_map import OccupancyMap

SETTINGS = CollisionMonitorSettings(footprint_radius_m=0.105, margin_m=0.05)


def ahead(distance_m: float) -> np.ndarray:
    return np.array([[distance_m, 0.0]])


def test_free_way_keeps_the_twist() -> None:
    assert limit_twist(0.2, 0.3, np.zeros((0, 2)), SETTINGS) == (0.2, 0.3)
    # contact would be (0.5 - 0.155) / 0.2 = 1.7 s ahead: beyond the 1 s horizon
    assert limit_twist(0.2, 0.0, ahead(0.5), SETTINGS) == (0.2, 0.0)
    # rotating in place never moves a round body
    assert limit_twist(0.0, 1.5, ahead(0.12), SETTINGS) == (0.0, 1.5)


def test_approaching_a_return_slows_then_stops() -> None:
    # contact at x >= 0.3 - 0.155 = 0.145 m, i.e. from t = 0.725 s: first at the 0.8 s step
    linear, angular = limit_twist(0.2, 0.1, ahead(0.3), SETTINGS)
    assert linear == pytest.approx(0.2 * 0.7) and angular == pytest.approx(0.1 * 0.7)
    # the very next step is already too close: stop
    assert limit_twist(0.2, 0.0, ahead(0.17), SETTINGS) == (0.0, 0.0)
    # a return behind the robot stops a reverse, not a forward drive
    behind = np.array([[-0.16, 0.0]])
    assert limit_twist(-0.1, 0.0, behind, SETTINGS) == (0.0, 0.0)
    assert limit_twist(0.1, 0.0, behind, SETTINGS) == (0.1, 0.0)


def test_moving_away_from_a_close_return_is_allowed() -> None:
    # already inside the clearance (0.12 m < 0.155 m), but backing away
    assert limit_twist(-0.1, 0.0, ahead(0.12), SETTINGS) == (-0.1, 0.0)
    # sideways points do not stop a robot driving parallel to them at a safe distance
    wall = np.column_stack((np.linspace(-1.0, 1.0, 41), np.full(41, 0.2)))
    assert limit_twist(0.2, 0.0, wall, SETTINGS) == (0.2, 0.0)


def test_rollout_and_body_frame() -> None:
    times = np.array([0.5, 1.0])
    np.testing.assert_allclose(rollout(0.2, 0.0, times), [[0.1, 0.0], [0.2, 0.0]])
    quarter = rollout(0.1 * math.pi / 2, math.pi / 2, np.array([1.0]))  # quarter circle r=0.1
    np.testing.assert_allclose(quarter, [[0.1, 0.1]], atol=1e-12)
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    local = points_in_body_frame(np.array([[1.0, 3.0]]), pose)
    np.testing.assert_allclose(local, [[1.0, 0.0]], atol=1e-12)


def test_bad_settings_are_rejected() -> None:
    with pytest.raises(ValueError, match="footprint_radius_m"):
        CollisionMonitorSettings(footprint_radius_m=0.0)
    with pytest.raises(ValueError, match="time_step_s"):
        CollisionMonitorSettings(time_step_s=2.0, time_before_collision_s=1.0)


def open_room(size_m: float = 6.0) -> OccupancyMap:
    cells = round(size_m / 0.05)
    solid = np.zeros((cells, cells), dtype=bool)
    solid[:4, :] = solid[-4:, :] = solid[:, :4] = solid[:, -4:] = True
    return OccupancyMap.from_solid(solid, GridSpec(0.05, -size_m / 2, -size_m / 2, cells, cells))


def drive_head_on(monitor: CollisionMonitorSettings | None) -> tuple[int, float]:
    """Two robots 1.6 m apart drive straight at each other for 10 s; (contacts, final gap)."""
    with PyBulletSim(open_room(), SimSettings(lidar=LidarSpec(noise_std_m=0.0))) as sim:
        sim.add_robot("bot0", Pose2D(-0.8, 0.0, 0.0))
        sim.add_robot("bot1", Pose2D(0.8, 0.0, math.pi))
        sim.step(0.5)
        while sim.time_s < 10.0:
            for name in ("bot0", "bot1"):
                linear, angular = 0.2, 0.0
                scan = sim.latest_scan(name)
                if monitor is not None and scan is not None:
                    pose = sim.true_pose(name)
                    points = points_in_body_frame(scan.endpoints(pose), pose)
                    linear, angular = limit_twist(linear, angular, points, monitor)
                sim.command_velocity(name, linear, angular)
            sim.step(0.1)
        gap = sim.true_pose("bot0").distance_to(sim.true_pose("bot1"))
        return sim.collision_count(), gap


def test_robots_blind_to_each_other_on_their_maps_stop_short_of_contact() -> None:
    contacts, gap = drive_head_on(SETTINGS)
    assert contacts == 0
    assert 0.21 < gap < 0.5  # stopped close, not far away
    # the same drive without the monitor does collide
    contacts_unguarded, _ = drive_head_on(None)
    assert contacts_unguarded >= 1
