"""The PyBullet simulation: driving, odometry, LiDAR, contacts, determinism (real, DIRECT)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.sim.lidar import LidarSpec
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings
from fleetd.core.world.occupancy_map import OccupancyMap

RESOLUTION = 0.05


def box_room(size_m: float = 6.0) -> OccupancyMap:
    """A square room with 0.2 m walls, centred on the origin."""
    cells = round(size_m / RESOLUTION)
    solid = np.zeros((cells, cells), dtype=bool)
    solid[:4, :] = solid[-4:, :] = solid[:, :4] = solid[:, -4:] = True
    spec = GridSpec(RESOLUTION, -size_m / 2, -size_m / 2, cells, cells)
    return OccupancyMap.from_solid(solid, spec)


@pytest.fixture
def room_sim():
    sim = PyBulletSim(box_room(), SimSettings(lidar=LidarSpec(noise_std_m=0.0)))
    yield sim
    sim.close()


def test_walls_are_few_boxes(room_sim):
    assert 1 <= room_sim.wall_body_count <= 8


def test_forward_drive_matches_command_and_odometry(room_sim):
    room_sim.add_robot("bot0", Pose2D(-1.5, 0.0, 0.0))
    room_sim.step(1.0)  # settle on the wheels
    start = room_sim.true_pose("bot0")
    room_sim.command_velocity("bot0", 0.2, 0.0)
    room_sim.step(5.0)
    end = room_sim.true_pose("bot0")
    travelled = start.distance_to(end)
    assert travelled == pytest.approx(1.0, rel=0.05)
    assert abs(end.y - start.y) < 0.03
    odom = room_sim.odometry("bot0")
    # odometry starts at the spawn pose; it must agree with ground truth without slip
    assert odom.pose.x == pytest.approx(end.x + 1.5, abs=0.03)
    assert odom.linear == pytest.approx(0.2, abs=0.01)


def test_turning_in_place_is_counter_clockwise_for_positive_angular(room_sim):
    room_sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
    room_sim.command_velocity("bot0", 0.0, 1.0)
    room_sim.step(1.0)
    pose = room_sim.true_pose("bot0")
    assert 0.8 < pose.theta < 1.1
    assert math.hypot(pose.x, pose.y) < 0.03


def test_speed_commands_are_clipped_to_the_limits(room_sim):
    room_sim.add_robot("bot0", Pose2D(-2.0, 0.0, 0.0))
    room_sim.command_velocity("bot0", 5.0, 0.0)
    room_sim.step(3.0)
    assert room_sim.odometry("bot0").linear == pytest.approx(0.22, abs=0.01)


def test_lidar_measures_the_distance_to_the_walls(room_sim):
    room_sim.add_robot("bot0", Pose2D(1.0, 0.5, 0.0))
    room_sim.step(0.5)
    scan = room_sim.latest_scan("bot0")
    assert scan is not None and len(scan.ranges) == 360
    inner = 3.0 - 0.2  # inner face of the walls
    front, left = scan.ranges[0], scan.ranges[90]
    assert front == pytest.approx(inner - 1.0, abs=0.03)
    assert left == pytest.approx(inner - 0.5, abs=0.03)
    back = scan.ranges[180]  # 3.8 m away: beyond the 3.5 m range
    assert math.isinf(back)


def test_lidar_sees_other_robots(room_sim):
    room_sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
    room_sim.add_robot("bot1", Pose2D(1.0, 0.0, 0.0))
    room_sim.step(0.5)
    scan = room_sim.latest_scan("bot0")
    assert scan.ranges[0] == pytest.approx(1.0 - 0.1, abs=0.03)


def test_lidar_sees_from_its_range_min_and_never_itself(room_sim):
    # a wall 0.13 m ahead: between the 0.12 m range_min and anything the body could return
    room_sim.add_robot("bot0", Pose2D(2.8 - 0.13, 0.0, 0.0))
    room_sim.step(0.5)
    ranges = room_sim.latest_scan("bot0").ranges
    assert ranges[0] == pytest.approx(0.13, abs=0.005)
    assert np.all(ranges[np.isfinite(ranges)] >= 0.12)  # no beam ends on its own body


def test_driving_into_a_wall_counts_one_collision(room_sim):
    room_sim.add_robot("bot0", Pose2D(2.0, 0.0, 0.0))
    room_sim.step(0.5)
    assert room_sim.collision_count() == 0
    room_sim.command_velocity("bot0", 0.22, 0.0)
    room_sim.step(6.0)
    assert room_sim.collision_count() == 1
    assert room_sim.true_pose("bot0").x < 2.8 - 0.09  # the wall stopped it


def test_noise_is_seeded_and_runs_repeat_exactly():
    def run(seed: int) -> tuple[np.ndarray, Pose2D]:
        with PyBulletSim(box_room(), SimSettings(seed=seed)) as sim:
            sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.3))
            sim.command_velocity("bot0", 0.15, 0.4)
            sim.step(3.0)
            return sim.latest_scan("bot0").ranges.copy(), sim.true_pose("bot0")

    ranges_a, pose_a = run(7)
    ranges_b, pose_b = run(7)
    ranges_c, _ = run(8)
    np.testing.assert_array_equal(ranges_a, ranges_b)
    assert pose_a == pose_b
    assert not np.array_equal(ranges_a, ranges_c)


def test_rejects_non_finite_commands_and_duplicate_names(room_sim):
    room_sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="finite"):
        room_sim.command_velocity("bot0", math.nan, 0.0)
    with pytest.raises(ValueError, match="bot0"):
        room_sim.add_robot("bot0", Pose2D(1.0, 0.0, 0.0))


def test_the_lidar_reads_the_same_on_one_ray_thread_as_on_all():
    def sweep(threads: int) -> np.ndarray:
        settings = SimSettings(seed=3, ray_threads=threads)
        with PyBulletSim(box_room(), settings) as sim:
            sim.add_robot("bot0", Pose2D(0.4, -0.3, 0.2))
            sim.add_robot("bot1", Pose2D(1.2, 0.1, 0.0))
            sim.step(0.5)
            return np.concatenate([sim.latest_scan(name).ranges for name in ("bot0", "bot1")])

    np.testing.assert_array_equal(sweep(1), sweep(0))
