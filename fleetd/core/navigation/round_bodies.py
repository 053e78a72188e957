"""Laser returns on round bodies standing free: other robots and round obstacles.

A robot whose map is not merged yet does not know where the others are, so their bodies
enter its map like walls, and the collision monitor trusts mapped walls to the planner,
which may take the robot within a centimetre of them. Two robots that each plan around the
other as a wall, both moving, meet body to body. Robots are round, and in a sweep a round
body standing free is an arc with a depth step on both sides, which walls rarely are: the
monitor watches such arcs whatever the map says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True, slots=True)
class RoundBodySettings:
    """Which arcs of a sweep count as a round body.

    Attributes
    ----------
    radius_min_m, radius_max_m : float
        Radii a fitted circle may have, m.
    max_range_m : float
        Arcs farther than this are not examined, m: they have few beams to tell an arc by,
        and the monitor looks about 0.4 m ahead.
    min_beams : int
        Fewest consecutive returns in an arc.
    max_rms_m : float
        Largest RMS distance of the returns from the fitted circle, m. The defaults suit the
        simulated LiDAR's 0.01 m range noise; with much more noise an arc of a 0.1 m body
        is no longer told from a line, and the monitor is left with what the map does not
        explain.
    min_line_ratio : float
        The returns' RMS distance from their best straight line must be at least this many
        times their distance from the circle: a flat face (the end of a wall seen head-on)
        fits a wide circle about as well as a line, a round body fits the circle far better.
    min_two_line_ratio : float
        Their RMS distance from the best pair of lines, split at their corner, must be at
        least this fraction of their distance from the circle: a wall's corner is two
        straight faces that a circle fits only roughly.
    step_m : float
        Consecutive returns further apart in range than this belong to different surfaces, m.
    backdrop_m : float
        The beams beside an arc must reach at least this much farther (or return nothing):
        the body stands free, m.
    hold_s : float
        A body found in a sweep is still watched this long after, through sweeps that miss
        it, s.
    """

    radius_min_m: float = 0.05
    radius_max_m: float = 0.2
    max_range_m: float = 0.8
    min_beams: int = 6
    max_rms_m: float = 0.012
    min_line_ratio: float = 1.2
    min_two_line_ratio: float = 0.6
    step_m: float = 0.1
    backdrop_m: float = 0.15
    hold_s: float = 1.0


def round_body_returns(
    ranges: np.ndarray,
    angles: np.ndarray,
    range_min: float,
    range_max: float,
    settings: RoundBodySettings | None = None,
) -> np.ndarray:
    """(N,) bool: beams whose return lies on a round body standing free.

    The sweep is cut into runs of consecutive returns at depth steps; a run is a round body
    when it comes within ``max_range_m``, has ``min_beams`` or more returns, the beams at both
    of its ends reach past it by ``backdrop_m`` (or return nothing), and a circle fitted to it
    (Kasa's algebraic least squares) has a radius in range, its centre behind the arc, and
    the returns within ``max_rms_m`` of it, much nearer it than to their best straight line
    and not much farther from it than from two lines meeting at a corner (split at the
    return farthest from the chord between the run's ends, as split-and-merge line
    extraction does).

    Parameters
    ----------
    ranges : (N,) float
        Ranges of one sweep, m, in beam order around the full circle; values outside
        ``[range_min, range_max)`` or not finite are no return.
    angles : (N,) float
        Beam angles, rad, increasing.
    range_min, range_max : float
        Valid measurement interval, m.
    settings : RoundBodySettings, optional
        Acceptance thresholds (defaults: a turtlebot-sized robot up to 0.2 m radius).

    Returns
    -------
    (N,) bool
        True on the beams of accepted arcs.
    """
    settings = settings or RoundBodySettings()
    ranges = np.ascontiguousarray(ranges, dtype=np.float64)
    angles = np.ascontiguousarray(angles, dtype=np.float64)
    if len(ranges) != len(angles):
        raise ValueError(f"{len(ranges)} ranges but {len(angles)} angles")
    near = np.isfinite(ranges) & (ranges >= range_min) & (ranges <= settings.max_range_m)
    if len(ranges) < settings.min_beams or not near.any():
        return np.zeros(len(ranges), dtype=bool)  # the common case, without the kernel
    return _round_bodies_kernel(
        ranges,
        angles,
        float(range_min),
        float(range_max),
        settings.radius_min_m,
        settings.radius_max_m,
        settings.max_range_m,
        settings.min_beams,
        settings.max_rms_m,
        settings.min_line_ratio,
        settings.min_two_line_ratio,
        settings.step_m,
        settings.backdrop_m,
    )


@numba.njit(cache=True, nogil=True)
def _smaller_scatter(suu: float, svv: float, suv: float) -> float:
    """The smaller eigenvalue of the scatter matrix ``[[suu, suv], [suv, svv]]`` of centred
    points: their sum of squared distances from their best straight line."""
    smaller = 0.5 * (suu + svv) - np.sqrt((0.5 * (suu - svv)) ** 2 + suv * suv)
    return max(smaller, 0.0)


@numba.njit(cache=True, nogil=True)
def _line_sse(x: np.ndarray, y: np.ndarray, first: int, end: int) -> float:
    """Sum of squared distances of points ``[first, end)`` from their best straight line."""
    count = end - first
    mean_x = x[first:end].sum() / count
    mean_y = y[first:end].sum() / count
    suu = svv = suv = 0.0
    for k in range(first, end):
        u, v = x[k] - mean_x, y[k] - mean_y
        suu += u * u
        svv += v * v
        suv += u * v
    return _smaller_scatter(suu, svv, suv)


@numba.njit(cache=True, nogil=True)
def _arc_is_round(
    x: np.ndarray,
    y: np.ndarray,
    radius_min: float,
    radius_max: float,
    max_rms: float,
    min_line_ratio: float,
    min_two_line_ratio: float,
) -> bool:
    """Whether the points of one run lie on an acceptable circle (see round_body_returns).

    Kasa's fit with the points centred on their mean: ``u**2 + v**2 + D*u + E*v + F = 0`` in
    least squares, whose normal equations split into a 2 x 2 system for ``D, E`` and
    ``F = -mean(u**2 + v**2)``.
    """
    count = len(x)
    mean_x, mean_y = x.sum() / count, y.sum() / count
    suu = svv = suv = suw = svw = sw = 0.0
    for k in range(count):
        u, v = x[k] - mean_x, y[k] - mean_y
        w = u * u + v * v
        suu += u * u
        svv += v * v
        suv += u * v
        suw += u * w
        svw += v * w
        sw += w
    det = suu * svv - suv * suv
    if det <= 1e-18:
        return False
    centre_u = 0.5 * (svv * suw - suv * svw) / det
    centre_v = 0.5 * (suu * svw - suv * suw) / det
    radius = np.sqrt(centre_u * centre_u + centre_v * centre_v + sw / count)
    if radius < radius_min or radius > radius_max:
        return False
    if np.hypot(mean_x + centre_u, mean_y + centre_v) <= np.hypot(mean_x, mean_y):
        return False  # the centre must lie behind the arc, seen from the sensor
    sse = 0.0
    for k in range(count):
        gap = np.hypot(x[k] - mean_x - centre_u, y[k] - mean_y - centre_v) - radius
        sse += gap * gap
    if sse > max_rms * max_rms * count:
        return False
    if _smaller_scatter(suu, svv, suv) < min_line_ratio * min_line_ratio * sse:
        return False
    # the corner candidate: the point farthest from the chord; each side keeps 3 points
    chord_x, chord_y = x[-1] - x[0], y[-1] - y[0]
    length = max(np.hypot(chord_x, chord_y), 1e-12)
    corner, farthest = 0, -1.0
    for k in range(count):
        off = abs((x[k] - x[0]) * chord_y - (y[k] - y[0]) * chord_x) / length
        if off > farthest:
            corner, farthest = k, off
    corner = min(max(corner, 3), max(count - 3, 3))
    two_lines = _line_sse(x, y, 0, corner) + _line_sse(x, y, corner, count)
    return two_lines >= min_two_line_ratio * min_two_line_ratio * sse


@numba.njit(cache=True, nogil=True)
def _round_bodies_kernel(
    ranges: np.ndarray,
    angles: np.ndarray,
    range_min: float,
    range_max: float,
    radius_min: float,
    radius_max: float,
    max_range: float,
    min_beams: int,
    max_rms: float,
    min_line_ratio: float,
    min_two_line_ratio: float,
    step: float,
    backdrop: float,
) -> np.ndarray:
    """The beams of :func:`round_body_returns`, one pass over the sweep's runs."""
    count = len(ranges)
    on_body = np.zeros(count, dtype=np.bool_)
    depth = np.full(count, np.inf)
    for k in range(count):
        if np.isfinite(ranges[k]) and range_min <= ranges[k] < range_max:
            depth[k] = ranges[k]

    def breaks_after(k: int) -> bool:
        here, there = depth[k], depth[(k + 1) % count]
        return not (np.isfinite(here) and np.isfinite(there)) or abs(there - here) > step

    first_break = -1
    for k in range(count):
        if breaks_after(k):
            first_break = k
            break
    if first_break < 0:
        return on_body  # one surface all around
    x = np.empty(count)
    y = np.empty(count)
    # walk the runs from just after a break, so that none wraps around the sweep's end;
    # offset o stands for beam (first_break + o) % count
    run_offset = 1
    for offset in range(1, count + 1):
        last = (first_break + offset) % count
        if not breaks_after(last):
            continue
        beams = offset - run_offset + 1
        start = (first_break + run_offset) % count
        run_offset = offset + 1
        if beams < min_beams or not np.isfinite(depth[start]):
            continue
        if min(depth[start], depth[last]) > max_range:
            continue
        if depth[(start - 1) % count] - depth[start] < backdrop:
            continue
        if depth[(last + 1) % count] - depth[last] < backdrop:
            continue
        for k in range(beams):
            beam = (start + k) % count
            x[k] = depth[beam] * np.cos(angles[beam])
            y[k] = depth[beam] * np.sin(angles[beam])
        if _arc_is_round(
            x[:beams],
            y[:beams],
            radius_min,
            radius_max,
            max_rms,
            min_line_ratio,
            min_two_line_ratio,
        ):
            for k in range(beams):
                on_body[(start + k) % count] = True
    return on_body


def body_centres(
    points_xy: np.ndarray, on_body: np.ndarray, sensor_xy: tuple[float, float], radius_m: float
) -> np.ndarray:
    """Centres of the round bodies some returns of a sweep lie on.

    Parameters
    ----------
    points_xy : (N, 2) float
        The sweep's returns in beam order, m.
    on_body : (N,) bool
        Which of them lie on round bodies; each run of consecutive ones is one body.
    sensor_xy : (float, float)
        Where the sweep was taken from, in the frame of ``points_xy``.
    radius_m : float
        The bodies' radius, m.

    Returns
    -------
    (K, 2) float64
        One centre per run: ``radius_m`` beyond the run's mean, seen from the sensor. The mean
        of a visible arc lies less than a radius in front of the true centre, so the estimate
        lies a little beyond it, by under a third of the radius for an arc of +-80 deg.
    """
    marked = np.flatnonzero(on_body)
    if marked.size == 0:
        return np.zeros((0, 2))
    runs = np.split(marked, np.flatnonzero(np.diff(marked) > 1) + 1)
    means = np.array([points_xy[run].mean(axis=0) for run in runs])
    rays = means - np.asarray(sensor_xy, dtype=np.float64)
    rays /= np.maximum(np.hypot(rays[:, 0], rays[:, 1]), 1e-9)[:, None]
    return means + radius_m * rays
