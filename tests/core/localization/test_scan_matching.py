"""The plicp pose source on a real PyBullet robot with drifting odometry; the point map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.localization.point_map import PointMap
from fleetd.core.localization.pose_source import OdometryPoseSource, make_pose_source
from fleetd.core.localization.scan_matching import PlicpPoseSource
from fleetd.core.mapping.logodds_map import LogOddsMap
from fleetd.core.sim.lidar import LidarSpec
from fleetd.core.sim.messages import LaserScan
from fleetd.core.sim.odometry_noise import OdometryNoise
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings
from tests.core.sim.test_sim_pybullet import box_room

DRIFTY = OdometryNoise(
    translation_scale_error=0.03,
    rotation_scale_error=0.05,
    translation_variance_per_m=1e-3,
    rotation_variance_per_m=2e-3,
)


def test_point_map_keeps_one_mean_point_per_voxel():
    points = PointMap(voxel_m=0.1)
    points.add(np.array([[0.01, 0.01], [0.03, 0.05], [0.51, 0.02]]))
    points.add(np.array([[0.05, 0.03], [-0.05, -0.05]]))
    held = {tuple(np.round(p, 4)) for p in points.points()}
    assert len(points) == 3
    assert held == {(0.03, 0.03), (0.51, 0.02), (-0.05, -0.05)}
    assert len(points.near(0.0, 0.0, 0.2)) == 2


def test_point_map_grows_past_its_initial_capacity():
    points = PointMap(voxel_m=0.01)
    grid = np.stack(np.meshgrid(np.arange(50), np.arange(50)), axis=-1).reshape(-1, 2) * 0.01
    points.add(grid + 0.005)
    assert len(points) == 2500
    np.testing.assert_allclose(np.sort(points.points()[:, 0]), np.sort(grid[:, 0] + 0.005))


def test_point_map_refuses_a_zero_voxel():
    with pytest.raises(ValueError, match="voxel_m"):
        PointMap(0.0)


def drive_and_map(source_name: str) -> tuple[float, float, PlicpPoseSource | None]:
    """Drive a figure of arcs for 60 s in the room; map with the named pose source.

    Returns the final position (m) and heading (deg) error against ground truth.
    """
    settings = SimSettings(lidar=LidarSpec(noise_std_m=0.01), odometry_noise=DRIFTY, seed=5)
    start = Pose2D(-1.0, -0.5, 0.0)
    mapper = LogOddsMap(0.05)
    source = make_pose_source(source_name, start, mapper)
    with PyBulletSim(box_room(), settings) as sim:
        sim.add_robot("bot0", start)
        last_stamp = -1.0
        for step in range(300):
            turn = 0.8 if (step // 50) % 2 == 0 else -0.8
            sim.command_velocity("bot0", 0.15, turn)
            sim.step(0.2)
            scan = sim.latest_scan("bot0")
            fresh = scan is not None and scan.stamp_s > last_stamp
            pose = source.estimate(sim, "bot0", scan if fresh else None)
            if fresh and scan is not None:
                last_stamp = scan.stamp_s
                mapper.integrate_scan(pose, scan.ranges, scan.angles, 0.12, 3.5)
                source.mapped(pose, scan.ranges, scan)
        truth = start.inverse().compose(sim.true_pose("bot0"))
    error_m = pose.distance_to(truth)
    error_deg = abs(math.degrees(wrap_angle(pose.theta - truth.theta)))
    return error_m, error_deg, source if isinstance(source, PlicpPoseSource) else None


def test_plicp_corrects_drifting_odometry():
    odometry_m, odometry_deg, _ = drive_and_map("odometry")
    plicp_m, plicp_deg, source = drive_and_map("plicp")
    assert odometry_deg > 10.0 or odometry_m > 0.5  # the odometry alone drifts clearly
    assert plicp_m < 0.1 and plicp_deg < 2.0
    assert plicp_m < 0.2 * odometry_m
    assert source is not None
    stats = source.stats
    assert stats.scans == 300 and stats.bootstrap == 1
    assert stats.accepted >= 290
    assert stats.accepted + stats.fallbacks + stats.bootstrap == stats.scans


def test_a_failed_match_falls_back_to_odometry_and_is_counted():
    # the map holds a wall the scan cannot match: the source keeps the odometry prediction
    mapper = LogOddsMap(0.05)
    source = PlicpPoseSource(mapper)
    wall = np.column_stack((np.linspace(-2, 2, 200), np.full(200, 1.0)))
    source.points.add(wall)
    angles = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    ranges = np.full(360, 2.0)  # a circle of returns: nothing like a straight wall
    scan = LaserScan(1.0, angles, ranges, 0.12, 3.5)
    predicted = Pose2D(0.3, -0.2, 0.1)
    assert source.correct(predicted, scan) == predicted
    assert source.stats.fallbacks == 1 and source.stats.searched == 1


def test_pose_source_names():
    mapper = LogOddsMap(0.05)
    assert isinstance(make_pose_source("odometry", Pose2D(0, 0, 0), mapper), OdometryPoseSource)
    assert make_pose_source("plicp", Pose2D(0, 0, 0), mapper).name == "plicp"
    with pytest.raises(ValueError, match="ground_truth, odometry, plicp"):
        make_pose_source("gps", Pose2D(0, 0, 0), mapper)
