"""Pose2D: composition and closeness."""

from __future__ import annotations

import math

from fleetd.core.geometry import Pose2D


def test_a_pose_composed_with_its_inverse_is_the_identity():
    pose = Pose2D(1.5, -2.0, 2.5)
    identity = pose.compose(pose.inverse())
    assert identity.within(Pose2D(0.0, 0.0, 0.0), 1e-12, 1e-12)


def test_within_bounds_distance_and_turn_across_the_pi_seam():
    pose = Pose2D(1.0, 1.0, math.pi - 0.02)
    assert pose.within(Pose2D(1.3, 1.4, -math.pi + 0.02), 0.5, 0.05)  # 0.04 rad apart
    assert not pose.within(Pose2D(1.3, 1.41, math.pi - 0.02), 0.5, 0.05)  # 0.505 m away
    assert not pose.within(Pose2D(1.0, 1.0, -math.pi + 0.1), 0.5, 0.05)  # 0.12 rad apart
