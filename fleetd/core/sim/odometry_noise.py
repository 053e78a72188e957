"""Wheel-odometry errors: systematic scale errors, random drift and wheel slip.

Real wheel odometry drifts: wheel radii and the wheel base are never exactly what the driver
assumes (systematic errors, the UMBmark kind), the floor and the gearbox add random errors that
grow with the distance travelled, and a wheel that slips reports motion the robot did not make.
The model corrupts each physics step's true body increment (distance, rotation) before the
odometry integrates it, so the errors accumulate the way they do on a robot.

Random errors are zero-mean Gaussian with variances proportional to the motion of the step
(``sigma^2 = k * |motion|``), the usual odometry motion model: the variances add up along a
path, so the drift's variance after driving ``L`` metres is ``k * L`` whatever the step size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """Parameters of the odometry error model (all zero: perfect odometry).

    Attributes
    ----------
    translation_scale_error : float
        Systematic: odometry reports ``(1 + e)`` times the distance driven.
    rotation_scale_error : float
        Systematic: odometry reports ``(1 + e)`` times the angle turned.
    translation_variance_per_m : float
        Random: variance of the distance error per metre driven, m^2/m.
    rotation_variance_per_rad : float
        Random: variance of the heading error per radian turned, rad^2/rad.
    rotation_variance_per_m : float
        Random: variance of the heading error per metre driven, rad^2/m.
    slip_rate_hz : float
        Mean rate of wheel-slip events per robot, 1/s (Poisson).
    slip_duration_s : float
        How long one slip event lasts, s.
    slip_fraction : float
        During a slip, one wheel (left or right at random) reports this fraction more rotation
        than it rolled.
    """

    translation_scale_error: float = 0.0
    rotation_scale_error: float = 0.0
    translation_variance_per_m: float = 0.0
    rotation_variance_per_rad: float = 0.0
    rotation_variance_per_m: float = 0.0
    slip_rate_hz: float = 0.0
    slip_duration_s: float = 0.3
    slip_fraction: float = 0.2

    @property
    def enabled(self) -> bool:
        """True when any error term is non-zero."""
        return any(
            (
                self.translation_scale_error,
                self.rotation_scale_error,
                self.translation_variance_per_m,
                self.rotation_variance_per_rad,
                self.rotation_variance_per_m,
                self.slip_rate_hz and self.slip_fraction,
            )
        )


class OdometryNoiseModel:
    """Corrupts the body increments of a set of robots, one physics step at a time.

    Parameters
    ----------
    noise : OdometryNoise
        Error parameters.
    count : int
        Number of robots (or independent trials) corrupted together.
    wheel_separation_m : float
        Distance between the wheels, m (a slipping wheel turns the reported heading).
    rng : numpy.random.Generator
        The only source of randomness (seeded by the caller).
    """

    def __init__(
        self, noise: OdometryNoise, count: int, wheel_separation_m: float, rng: np.random.Generator
    ) -> None:
        self.noise = noise
        self._separation = wheel_separation_m
        self._rng = rng
        self.count = count
        self._slip_left_s = np.zeros(count)
        self._slip_side = np.zeros(count)
        """+1: the left wheel slips, -1: the right one, 0: none."""

    def corrupt(
        self, distance_m: np.ndarray, rotation_rad: np.ndarray, dt_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the increments odometry reports for one step of true motion.

        Parameters
        ----------
        distance_m : (N,) float
            True distance each robot's centre moved along its heading this step, m.
        rotation_rad : (N,) float
            True heading change this step, rad (CCW positive).
        dt_s : float
            Step duration, s (for the slip events).

        Returns
        -------
        distance_m, rotation_rad : (N,) float64
            The reported increments.
        """
        noise = self.noise
        distance = np.asarray(distance_m, dtype=np.float64)
        rotation = np.asarray(rotation_rad, dtype=np.float64)
        travel = np.abs(distance)
        turn = np.abs(rotation)
        rng = self._rng
        reported_distance = distance * (1.0 + noise.translation_scale_error)
        reported_rotation = rotation * (1.0 + noise.rotation_scale_error)
        distance_sigma = np.sqrt(noise.translation_variance_per_m * travel)
        rotation_sigma = np.sqrt(
            noise.rotation_variance_per_rad * turn + noise.rotation_variance_per_m * travel
        )
        reported_distance = reported_distance + distance_sigma * rng.standard_normal(travel.shape)
        reported_rotation = reported_rotation + rotation_sigma * rng.standard_normal(turn.shape)
        if noise.slip_rate_hz > 0.0 and noise.slip_fraction != 0.0:
            extra_distance, extra_rotation = self._slip(distance, rotation, dt_s)
            reported_distance += extra_distance
            reported_rotation += extra_rotation
        return reported_distance, reported_rotation

    def _slip(
        self, distance: np.ndarray, rotation: np.ndarray, dt_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Extra motion reported by slipping wheels; starts and ends slip events."""
        noise = self.noise
        rng = self._rng
        starting = (self._slip_left_s <= 0.0) & (
            rng.random(distance.shape) < noise.slip_rate_hz * dt_s
        )
        self._slip_left_s[starting] = noise.slip_duration_s
        self._slip_side[starting] = np.where(rng.random(int(starting.sum())) < 0.5, 1.0, -1.0)
        slipping = self._slip_left_s > 0.0
        side = np.where(slipping, self._slip_side, 0.0)
        half_base = 0.5 * self._separation
        # the slipping wheel's travel: left = d - b/2 * dtheta, right = d + b/2 * dtheta
        wheel = distance - side * half_base * rotation
        extra_wheel = noise.slip_fraction * wheel * np.abs(side)
        self._slip_left_s[slipping] -= dt_s
        # extra travel of one wheel moves the centre by half of it and turns the body
        return 0.5 * extra_wheel, -side * extra_wheel / self._separation
