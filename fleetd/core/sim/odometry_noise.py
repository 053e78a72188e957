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

import math
from dataclasses import dataclass

import numba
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
        self._parameters = np.array(
            [
                noise.translation_scale_error,
                noise.rotation_scale_error,
                noise.translation_variance_per_m,
                noise.rotation_variance_per_rad,
                noise.rotation_variance_per_m,
                noise.slip_duration_s,
                noise.slip_fraction,
                wheel_separation_m,
            ],
            dtype=np.float64,
        )
        """The error parameters as :func:`_corrupt_kernel` takes them."""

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
        distance = np.ascontiguousarray(distance_m, dtype=np.float64)
        rotation = np.ascontiguousarray(rotation_rad, dtype=np.float64)
        rng = self._rng
        distance_normal = rng.standard_normal(distance.shape)
        rotation_normal = rng.standard_normal(rotation.shape)
        slips = noise.slip_rate_hz > 0.0 and noise.slip_fraction != 0.0
        if slips:
            # the draws of the slip events, in the order the model has always drawn them
            starting = (self._slip_left_s <= 0.0) & (
                rng.random(distance.shape) < noise.slip_rate_hz * dt_s
            )
            left_side = rng.random(int(starting.sum())) < 0.5
        else:
            starting = np.zeros(distance.shape, dtype=np.bool_)
            left_side = np.zeros(0, dtype=np.bool_)
        return _corrupt_kernel(
            distance,
            rotation,
            distance_normal,
            rotation_normal,
            self._parameters,
            float(dt_s),
            slips,
            starting,
            left_side,
            self._slip_left_s,
            self._slip_side,
        )


@numba.njit(cache=True, nogil=True)
def _corrupt_kernel(
    distance,
    rotation,
    distance_normal,
    rotation_normal,
    parameters,
    dt_s,
    slips,
    starting,
    left_side,
    slip_left_s,
    slip_side,
):  # pragma: no cover - compiled
    """:meth:`OdometryNoiseModel.corrupt`'s arithmetic on the draws it made, element-wise.

    ``parameters``: translation and rotation scale errors, the three variances, slip duration
    and fraction, wheel separation; ``dt_s`` the step. Starts, runs and ends the slip events in
    ``slip_left_s`` / ``slip_side`` (+1 left wheel, -1 right) when ``slips``.
    """
    (
        translation_scale, rotation_scale, translation_variance, rotation_variance_per_rad,
        rotation_variance_per_m, slip_duration_s, slip_fraction, separation,
    ) = parameters  # fmt: skip
    count = distance.shape[0]
    reported_distance = np.empty(count)
    reported_rotation = np.empty(count)
    started = 0
    for i in range(count):
        travel, turn = abs(distance[i]), abs(rotation[i])
        reported_distance[i] = (
            distance[i] * (1.0 + translation_scale)
            + math.sqrt(translation_variance * travel) * distance_normal[i]
        )
        reported_rotation[i] = (
            rotation[i] * (1.0 + rotation_scale)
            + math.sqrt(rotation_variance_per_rad * turn + rotation_variance_per_m * travel)
            * rotation_normal[i]
        )
        if not slips:
            continue
        if starting[i]:
            slip_left_s[i] = slip_duration_s
            slip_side[i] = 1.0 if left_side[started] else -1.0
            started += 1
        slipping = slip_left_s[i] > 0.0
        side = slip_side[i] if slipping else 0.0
        # the slipping wheel's travel: left = d - b/2 * dtheta, right = d + b/2 * dtheta
        wheel = distance[i] - side * (0.5 * separation) * rotation[i]
        extra_wheel = slip_fraction * wheel * abs(side)
        if slipping:
            slip_left_s[i] -= dt_s
        # extra travel of one wheel moves the centre by half of it and turns the body
        reported_distance[i] += 0.5 * extra_wheel
        reported_rotation[i] += -side * extra_wheel / separation
    return reported_distance, reported_rotation
