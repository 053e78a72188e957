"""PLICP recovers known rigid transforms between synthetic scans; the correlative search
rescues poor guesses; bad matches are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.grid import GridSpec
from fleetd.core.localization.correlative import LikelihoodField, SearchWindow, correlative_search
from fleetd.core.localization.plicp import IcpSettings, ReferenceCloud, plicp

# a 8 m x 6 m room with a pillar, a nook and a diagonal wall: enough structure in x, y and theta
WALLS = np.array(
    [
        [-4.0, -3.0, 4.0, -3.0],
        [4.0, -3.0, 4.0, 3.0],
        [4.0, 3.0, -4.0, 3.0],
        [-4.0, 3.0, -4.0, -3.0],
        [1.0, 0.5, 1.6, 0.5],
        [1.6, 0.5, 1.6, 1.1],
        [1.6, 1.1, 1.0, 1.1],
        [1.0, 1.1, 1.0, 0.5],
        [-4.0, 1.0, -2.5, 1.0],
        [-2.5, 1.0, -2.5, 3.0],
        [2.0, -3.0, 4.0, -1.5],
    ]
)
BEAMS = 360
RANGE_MAX = 3.5


def cast(pose: Pose2D, noise_m: float = 0.0, seed: int = 0) -> np.ndarray:
    """Ranges of a 360-beam scan from ``pose`` (inf where nothing is within range)."""
    angles = pose.theta + np.linspace(-math.pi, math.pi, BEAMS, endpoint=False)
    direction = np.column_stack((np.cos(angles), np.sin(angles)))
    start, end = WALLS[:, :2], WALLS[:, 2:]
    edge = end - start
    to_start = start - (pose.x, pose.y)
    cross = direction[:, None, 0] * edge[None, :, 1] - direction[:, None, 1] * edge[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        along = to_start[None, :, 0] * edge[None, :, 1] - to_start[None, :, 1] * edge[None, :, 0]
        along = along / cross
        on_edge = (
            to_start[None, :, 0] * direction[:, None, 1]
            - to_start[None, :, 1] * direction[:, None, 0]
        ) / cross
    hits = np.where((along > 0) & (on_edge >= 0) & (on_edge <= 1), along, np.inf)
    ranges = hits.min(axis=1)
    ranges = ranges + np.random.default_rng(seed).normal(0.0, noise_m, BEAMS)
    return np.where(ranges < RANGE_MAX, ranges, np.inf)


def scan_points(ranges: np.ndarray) -> np.ndarray:
    """Scan-frame points of the finite ranges."""
    angles = np.linspace(-math.pi, math.pi, BEAMS, endpoint=False)
    hit = np.isfinite(ranges)
    return np.column_stack((ranges[hit] * np.cos(angles[hit]), ranges[hit] * np.sin(angles[hit])))


def errors(estimate: Pose2D, truth: Pose2D) -> tuple[float, float]:
    """Translation (m) and rotation (deg) error."""
    return estimate.distance_to(truth), abs(math.degrees(wrap_angle(estimate.theta - truth.theta)))


REFERENCE_POSE = Pose2D(-0.5, -0.5, 0.3)


@pytest.fixture(scope="module")
def reference() -> ReferenceCloud:
    """The first scan, in its own frame, as the reference."""
    return ReferenceCloud.from_points(scan_points(cast(REFERENCE_POSE, noise_m=0.01, seed=1)))


@pytest.mark.parametrize(
    ("motion", "guess_error"),
    [
        (Pose2D(0.3, 0.1, 0.05), Pose2D(0.05, -0.05, 0.03)),
        (Pose2D(-0.2, 0.4, -0.2), Pose2D(-0.1, 0.08, -0.06)),
        (Pose2D(0.6, -0.3, 0.5), Pose2D(0.12, 0.1, 0.08)),
        (Pose2D(1.0, 0.5, 1.2), Pose2D(-0.1, -0.12, -0.08)),
    ],
)
def test_plicp_recovers_a_known_transform_with_noise_and_partial_overlap(
    reference, motion, guess_error
):
    # the second scan is taken `motion` away (in the first scan's frame): different walls are
    # in range, some seen only by one scan (partial overlap), with 1 cm range noise
    truth = motion
    second_pose = REFERENCE_POSE.compose(motion)
    points = scan_points(cast(second_pose, noise_m=0.01, seed=2))
    guess = truth.compose(guess_error)
    result = plicp(points, reference, guess)
    translation, rotation = errors(result.pose, truth)
    assert result.accepted, result.reason
    assert translation < 0.01
    assert rotation < 0.5
    assert result.iterations < 30


def test_plicp_converges_in_few_iterations_from_a_close_guess(reference):
    truth = Pose2D(0.1, 0.0, 0.02)
    points = scan_points(cast(REFERENCE_POSE.compose(truth), noise_m=0.01, seed=3))
    result = plicp(points, reference, truth.compose(Pose2D(0.02, 0.02, 0.01)))
    assert result.converged and result.iterations <= 12
    assert result.rmse_m < 0.02


def test_a_scan_of_another_place_is_refused(reference):
    # a scan from the far corner of the room matched as if it were taken at the reference
    points = scan_points(cast(Pose2D(3.0, 2.0, -2.0), noise_m=0.01))
    result = plicp(points, reference, Pose2D(0.0, 0.0, 0.0))
    assert not result.accepted
    assert result.reason


def test_too_few_points_are_refused(reference):
    result = plicp(scan_points(cast(REFERENCE_POSE))[:10], reference, Pose2D(0, 0, 0))
    assert not result.accepted and "correspondences" in result.reason


def test_reference_normals_are_perpendicular_to_the_walls():
    x = np.linspace(0.0, 2.0, 41)
    cloud = ReferenceCloud.from_points(np.column_stack((x, np.full_like(x, 1.0))))
    np.testing.assert_allclose(np.abs(cloud.normals[:, 1]), 1.0, atol=1e-9)


def test_correlative_search_brings_a_poor_guess_into_plicps_basin():
    # rasterise the reference scan into a grid, as the map would hold it
    spec = GridSpec(0.05, -5.0, -5.0, 200, 200)
    reference_points = scan_points(cast(REFERENCE_POSE, noise_m=0.01, seed=1))
    occupied = np.zeros(spec.shape, dtype=bool)
    rows, cols = spec.world_to_cell(reference_points[:, 0], reference_points[:, 1])
    occupied[rows, cols] = True
    truth = Pose2D(0.2, -0.1, 0.1)
    points = scan_points(cast(REFERENCE_POSE.compose(truth), noise_m=0.01, seed=4))
    poor = truth.compose(Pose2D(0.3, -0.25, 0.25))  # 0.39 m and 14 degrees off
    cloud = ReferenceCloud.from_points(reference_points)
    field = LikelihoodField.from_occupied(occupied, spec)
    guess, score = correlative_search(points, field, poor, SearchWindow(0.45, 0.35, 0.0175))
    assert errors(guess, truth)[0] < 0.1 and errors(guess, truth)[1] < 2.0
    assert score > 0.5
    result = plicp(points, cloud, guess, IcpSettings())
    assert result.accepted
    translation, rotation = errors(result.pose, truth)
    assert translation < 0.01 and rotation < 0.5
