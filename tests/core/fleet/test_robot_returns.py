"""Tests for dropping the returns that land on the other robots' bodies."""

from __future__ import annotations

import math

import numpy as np

from fleetd.core.fleet.agent import mask_robot_returns
from fleetd.core.geometry import Pose2D
from fleetd.core.sim.messages import LaserScan


def scan_of(ranges: list[float]) -> LaserScan:
    angles = np.linspace(0.0, 2.0 * math.pi, len(ranges), endpoint=False)
    return LaserScan(0.0, angles, np.array(ranges, dtype=np.float64), 0.12, 3.5)


def test_returns_on_another_robot_are_ignored_and_the_rest_kept() -> None:
    # robot at (1, 2) facing +y: beam 0 looks along +y, beam 1 along -x, beam 2 along -y ...
    scan = scan_of([1.0, 0.9, 2.0, math.inf])
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    # another robot 1.1 m ahead (+y), one 3 m away along -y (beam 2 ends 1 m short of it)
    ranges = mask_robot_returns(scan, pose, [(1.0, 3.1), (1.0, -1.0)], 0.16)
    assert ranges[0] < scan.range_min, "the return 0.1 m from a robot's centre is that robot"
    np.testing.assert_array_equal(ranges[1:], scan.ranges[1:])
    assert ranges is not scan.ranges and scan.ranges[0] == 1.0, "the scan itself is not changed"


def test_without_other_robots_every_return_is_kept() -> None:
    scan = scan_of([1.0, 2.0])
    np.testing.assert_array_equal(mask_robot_returns(scan, Pose2D(0.0, 0.0), [], 0.16), [1.0, 2.0])


def test_the_radius_decides_what_counts_as_a_robot() -> None:
    scan = scan_of([1.0])  # the return lands at (1, 0)
    pose = Pose2D(0.0, 0.0, 0.0)
    assert mask_robot_returns(scan, pose, [(1.15, 0.0)], 0.16)[0] < scan.range_min
    assert mask_robot_returns(scan, pose, [(1.2, 0.0)], 0.16)[0] == 1.0
