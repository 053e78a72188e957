"""Correlative scan matching: a brute-force search that gives PLICP a good initial guess.

PLICP converges only from a guess within its basin (roughly a correspondence gate and a few
degrees). When odometry is worse than that, this search scores every pose of a window on a
likelihood field (Olson 2009: each scan point scores ``exp(-d^2 / 2 sigma^2)``, ``d`` its
distance to the nearest occupied cell) and hands the best one to PLICP. It is evaluated for
all rotations and translations of the window at once with array indexing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.grid import GridSpec


@dataclass(frozen=True, slots=True)
class LikelihoodField:
    """Per-cell score of a scan point landing there.

    Attributes
    ----------
    score : (H, W) float32
        ``exp(-d^2 / (2 sigma^2))``, ``d`` the distance to the nearest occupied cell.
    spec : GridSpec
        Geometry of ``score``.
    """

    score: np.ndarray
    spec: GridSpec

    @classmethod
    def from_occupied(
        cls, occupied: np.ndarray, spec: GridSpec, sigma_m: float = 0.05
    ) -> LikelihoodField:
        """Build the field of a boolean occupied mask."""
        if not occupied.any():
            return cls(np.zeros(occupied.shape, dtype=np.float32), spec)
        distance_m = ndimage.distance_transform_edt(~occupied) * spec.resolution
        score = np.exp(-0.5 * (distance_m / sigma_m) ** 2).astype(np.float32)
        return cls(score, spec)


@dataclass(frozen=True, slots=True)
class SearchWindow:
    """The poses a correlative search tries around a guess.

    Attributes
    ----------
    half_width_m : float
        Translations within +- this of the guess, in x and y, m.
    half_angle_rad : float
        Rotations within +- this of the guess, rad.
    angle_step_rad : float
        Rotation step, rad (translations step by one cell).
    """

    half_width_m: float = 0.4
    half_angle_rad: float = 0.35
    angle_step_rad: float = 0.0175


def correlative_search(
    scan_points: np.ndarray, field: LikelihoodField, guess: Pose2D, window: SearchWindow
) -> tuple[Pose2D, float]:
    """The pose of ``window`` around ``guess`` whose scan points score highest.

    Parameters
    ----------
    scan_points : (N, 2) float
        Returns in the scan's frame, m.
    field : LikelihoodField
        The map to match against.
    guess : Pose2D
        Centre of the search window.
    window : SearchWindow
        Extent and steps.

    Returns
    -------
    pose : Pose2D
        The best pose (to the window's resolution).
    score : float
        Its mean point score, 0..1.
    """
    points = np.asarray(scan_points, dtype=np.float64).reshape(-1, 2)
    spec = field.spec
    steps = round(window.half_width_m / spec.resolution)
    offsets = np.arange(-steps, steps + 1)
    shift_rows, shift_cols = (a.ravel() for a in np.meshgrid(offsets, offsets, indexing="ij"))
    turns = np.arange(
        -window.half_angle_rad,
        window.half_angle_rad + 0.5 * window.angle_step_rad,
        window.angle_step_rad,
    )
    best_score, best_pose = -1.0, guess
    height, width = field.score.shape
    for turn in turns:
        theta = guess.theta + turn
        cos_t, sin_t = np.cos(theta), np.sin(theta)
        x = guess.x + cos_t * points[:, 0] - sin_t * points[:, 1]
        y = guess.y + sin_t * points[:, 0] + cos_t * points[:, 1]
        rows, cols = spec.world_to_cell(x, y)
        all_rows = rows[None, :] + shift_rows[:, None]
        all_cols = cols[None, :] + shift_cols[:, None]
        inside = (all_rows >= 0) & (all_rows < height) & (all_cols >= 0) & (all_cols < width)
        values = np.where(
            inside,
            field.score[np.clip(all_rows, 0, height - 1), np.clip(all_cols, 0, width - 1)],
            0.0,
        )
        totals = values.mean(axis=1)
        best = int(np.argmax(totals))
        if totals[best] > best_score:
            best_score = float(totals[best])
            best_pose = Pose2D(
                guess.x + shift_cols[best] * spec.resolution,
                guess.y + shift_rows[best] * spec.resolution,
                wrap_angle(theta),
            )
    return best_pose, best_score
