"""The odometry error model: its drift statistics follow its parameters; the sim drifts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.sim.lidar import LidarSpec
from fleetd.core.sim.odometry_noise import OdometryNoise, OdometryNoiseModel
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings
from tests.core.sim.test_sim_pybullet import box_room

TRIALS = 4000
STEPS = 500
SEPARATION = 0.16


def drive(noise: OdometryNoise, distance_m: float, rotation_rad: float, seed: int = 0):
    """Reported total distance and rotation of TRIALS robots making the same motion."""
    model = OdometryNoiseModel(noise, TRIALS, SEPARATION, np.random.default_rng(seed))
    step_distance = np.full(TRIALS, distance_m / STEPS)
    step_rotation = np.full(TRIALS, rotation_rad / STEPS)
    distance = np.zeros(TRIALS)
    rotation = np.zeros(TRIALS)
    for _ in range(STEPS):
        d, r = model.corrupt(step_distance, step_rotation, 0.1)
        distance += d
        rotation += r
    return distance, rotation


def assert_variance(samples: np.ndarray, expected: float) -> None:
    # the sample variance of TRIALS normal draws is within ~3 * sqrt(2 / TRIALS) of the truth
    assert np.var(samples) == pytest.approx(expected, rel=3 * math.sqrt(2 / TRIALS))


def test_perfect_odometry_reports_the_true_motion():
    noise = OdometryNoise()
    assert not noise.enabled
    distance, rotation = drive(noise, 10.0, 1.0)
    np.testing.assert_allclose(distance, 10.0)
    np.testing.assert_allclose(rotation, 1.0)


def test_straight_drive_drift_matches_scale_error_and_variances():
    noise = OdometryNoise(
        translation_scale_error=0.01, translation_variance_per_m=2e-4, rotation_variance_per_m=3e-4
    )
    distance, rotation = drive(noise, 10.0, 0.0)
    assert np.mean(distance - 10.0) == pytest.approx(0.1, abs=4 * math.sqrt(2e-3 / TRIALS))
    assert_variance(distance, 2e-4 * 10.0)
    assert abs(np.mean(rotation)) < 4 * math.sqrt(3e-3 / TRIALS)
    assert_variance(rotation, 3e-4 * 10.0)


def test_turning_in_place_drift_matches_rotation_parameters():
    noise = OdometryNoise(rotation_scale_error=0.02, rotation_variance_per_rad=5e-4)
    distance, rotation = drive(noise, 0.0, 2 * math.pi)
    np.testing.assert_allclose(distance, 0.0)
    assert np.mean(rotation - 2 * math.pi) == pytest.approx(0.02 * 2 * math.pi, abs=0.002)
    assert_variance(rotation, 5e-4 * 2 * math.pi)


def test_slip_adds_the_expected_share_of_phantom_motion():
    # 50 s of straight driving at 0.2 m/s in 0.1 s steps; slips of 0.3 s at 0.1 /s
    rate, duration, fraction = 0.1, 0.3, 0.3
    noise = OdometryNoise(slip_rate_hz=rate, slip_duration_s=duration, slip_fraction=fraction)
    distance, rotation = drive(noise, 10.0, 0.0)
    slipping_share = rate * duration / (1 + rate * duration)
    # a slipping wheel reports `fraction` more; the centre moves half of that
    expected = 10.0 * slipping_share * fraction / 2
    assert np.mean(distance - 10.0) == pytest.approx(expected, rel=0.1)
    # left and right slips are equally likely: the heading error is symmetric but real
    assert abs(np.mean(rotation)) < 0.1 * np.std(rotation)
    assert np.std(rotation) > 0.05


def test_the_model_is_deterministic_for_a_seed():
    noise = OdometryNoise(translation_variance_per_m=1e-3, slip_rate_hz=0.5)
    first = drive(noise, 5.0, 1.0, seed=3)
    again = drive(noise, 5.0, 1.0, seed=3)
    other = drive(noise, 5.0, 1.0, seed=4)
    np.testing.assert_array_equal(first[0], again[0])
    assert not np.array_equal(first[0], other[0])


def test_simulated_odometry_carries_the_model_errors_and_physics_is_unchanged():
    """Same physics with and without the model: the odometry differs by exactly its errors.

    (PyBullet's wheels skid a little in turns, so even clean odometry under-reports turning;
    the model's errors come on top of that.)
    """
    runs = []
    for noise in (OdometryNoise(), OdometryNoise(rotation_scale_error=0.05)):
        settings = SimSettings(lidar=LidarSpec(noise_std_m=0.0), odometry_noise=noise)
        with PyBulletSim(box_room(), settings) as sim:
            sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
            sim.command_velocity("bot0", 0.15, 0.6)  # circles of 0.25 m radius
            headings, truths = [], []
            for _ in range(40):
                sim.step(0.25)
                headings.append(sim.odometry("bot0").pose.theta)
                truths.append(sim.true_pose("bot0"))
            runs.append((np.unwrap(headings)[-1], truths))
    (clean_turn, clean_truth), (noisy_turn, noisy_truth) = runs
    assert clean_truth == noisy_truth
    assert clean_turn > 4.0
    assert noisy_turn == pytest.approx(1.05 * clean_turn, rel=1e-6)
