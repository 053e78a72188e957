"""Rigid-transform search between two occupancy grids: global FFT correlation, local grid search."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import fft

from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.merging.overlap_score import face_channels, value_grids

if TYPE_CHECKING:
    from fleetd.core.merging.overlap_score import Level

_ROTATIONS_PER_BATCH = 24
"""Rotations correlated per batched FFT: bounds the memory held at once (about 20 MB of spectra
for a 100 x 100 coarse map)."""


@dataclass(frozen=True, slots=True)
class Candidate:
    """A transform hypothesis and its raw (unnormalised) agreement score."""

    frame: Pose2D
    raw_score: float


def distinct(a: Pose2D, b: Pose2D, pivot_xy: np.ndarray, max_deg: float, max_m: float) -> bool:
    """True when two transforms differ by more than ``max_deg`` or move ``pivot_xy`` apart by
    more than ``max_m`` metres (the pivot being the centroid of the moving map's known cells)."""
    if abs(wrap_angle(a.theta - b.theta)) > math.radians(max_deg):
        return True
    moved = np.vstack((a.transform_points(pivot_xy[None]), b.transform_points(pivot_xy[None])))
    return float(np.hypot(*(moved[0] - moved[1]))) > max_m


def _splat_rotated(
    cells_rc: list[np.ndarray], centre_rc: np.ndarray, angles: np.ndarray, side: int
) -> np.ndarray:
    """Rotate cell sets about ``centre_rc`` onto a square canvas, bilinear splatting.

    Parameters
    ----------
    cells_rc : list of (N_c, 2) float64
        ``(row, col)`` indices of the cells of each channel.
    centre_rc : (2,) float64
        Rotation centre, index coordinates; it lands on the canvas centre.
    angles : (n,) float64
        Rotations, rad, CCW.
    side : int
        Canvas side, cells; must hold the rotated sets.

    Returns
    -------
    (n, C, side, side) float32
        Each cell's unit mass spread over the four canvas cells around its rotated position
        (the adjoint of bilinear interpolation), so sums and correlations are preserved.
        Splatting the cells takes about half the time of resampling the three images with
        ``scipy.ndimage.affine_transform`` (order 1).
    """
    channels = len(cells_rc)
    cos_t, sin_t = np.cos(angles)[:, None], np.sin(angles)[:, None]
    half = (side - 1) / 2.0
    first_plane = np.arange(angles.size)[:, None] * channels
    flat_parts, weight_parts = [], []
    for channel, cells in enumerate(cells_rc):
        rows, cols = cells[:, 0] - centre_rc[0], cells[:, 1] - centre_rc[1]
        # (col, row) is a right-handed (x, y) pair, so the rotation is the usual one.
        out_cols = cos_t * cols - sin_t * rows + half
        out_rows = sin_t * cols + cos_t * rows + half
        row0, col0 = np.floor(out_rows), np.floor(out_cols)
        frac_r, frac_c = out_rows - row0, out_cols - col0
        base = ((first_plane + channel) * side + row0.astype(np.int64)) * side
        base += col0.astype(np.int64)
        for d_row, d_col, weight in (
            (0, 0, (1 - frac_r) * (1 - frac_c)),
            (0, 1, (1 - frac_r) * frac_c),
            (1, 0, frac_r * (1 - frac_c)),
            (1, 1, frac_r * frac_c),
        ):
            flat_parts.append((base + d_row * side + d_col).ravel())
            weight_parts.append(weight.ravel())
    canvas = np.bincount(
        np.concatenate(flat_parts),
        weights=np.concatenate(weight_parts),
        minlength=angles.size * channels * side * side,
    )
    return canvas.astype(np.float32).reshape(angles.size, channels, side, side)


def _block_peaks(scores: np.ndarray, block: int, count: int) -> list[list[tuple[float, int, int]]]:
    """Up to ``count`` peaks per score map, at least ``block`` cells apart.

    Each ``block`` x ``block`` tile contributes its maximum; the best tiles are then thinned
    greedily so no two kept peaks lie within ``block`` cells of each other (two tiles can share
    one peak across their border).

    Parameters
    ----------
    scores : (n, H, W) float
    block : int
    count : int

    Returns
    -------
    list of list of (value, row, col)
        Per score map, best first.
    """
    n, height, width = scores.shape
    rows, cols = -(-height // block), -(-width // block)
    padded = np.full((n, rows * block, cols * block), -np.inf, dtype=scores.dtype)
    padded[:, :height, :width] = scores
    tiles = padded.reshape(n, rows, block, cols, block).transpose(0, 1, 3, 2, 4)
    tiles = tiles.reshape(n, rows, cols, block * block)
    inner = tiles.argmax(axis=-1)
    values = np.take_along_axis(tiles, inner[..., None], axis=-1)[..., 0].reshape(n, -1)
    shortlist = min(values.shape[1], 4 * count)
    order = np.argsort(-values, axis=1)[:, :shortlist]
    peaks = []
    for index in range(n):
        kept: list[tuple[float, int, int]] = []
        for tile in order[index]:
            tile_row, tile_col = divmod(int(tile), cols)
            offset_row, offset_col = divmod(int(inner[index].ravel()[tile]), block)
            row, col = tile_row * block + offset_row, tile_col * block + offset_col
            if all(max(abs(row - r), abs(col - c)) > block for _, r, c in kept):
                kept.append((float(values[index, tile]), row, col))
                if len(kept) == count:
                    break
        peaks.append(kept)
    return peaks


def _frame_from_shift(
    reference: Level, moving: Level, angle: float, shift_rc: tuple[int, int], side: int
) -> Pose2D:
    """The transform placing the canvas (rotated by ``angle``) at ``shift_rc`` reference cells."""
    res = reference.spec.resolution
    height, width = moving.occupied.shape
    cos_t, sin_t = math.cos(angle), math.sin(angle)
    rotation = np.array([[cos_t, -sin_t], [sin_t, cos_t]])
    origin_m = np.array([moving.spec.origin_x, moving.spec.origin_y])
    origin_r = np.array([reference.spec.origin_x, reference.spec.origin_y])
    centre_in_xy = np.array([(width - 1) / 2.0, (height - 1) / 2.0])
    centre_out_xy = np.full(2, (side - 1) / 2.0)
    shift_xy = np.array([shift_rc[1], shift_rc[0]], dtype=float)
    t = origin_r + res * (
        -rotation @ (origin_m / res + 0.5 + centre_in_xy) + centre_out_xy + shift_xy + 0.5
    )
    return Pose2D(float(t[0]), float(t[1]), wrap_angle(angle))


def coarse_search(
    reference: Level,
    moving: Level,
    *,
    step_deg: float,
    prior_cells: float,
    peaks_per_rotation: int,
    suppress_cells: int,
) -> tuple[list[Candidate], int]:
    """Score every rotation on a ``step_deg`` grid and every translation by FFT correlation.

    The score is eq. 10 taken both ways and shrunk towards zero for small overlaps::

        hits(t)     = sum occ_M * near_R(t) + sum near_M * occ_R(t)
        occupied(t) = sum occ_M * known_R(t) + sum known_M * occ_R(t)
        score(t)    = (hits + 1) / (occupied + prior_cells)

    i.e. of the occupied cells of either map that land on known cells of the other, the share
    landing next to an occupied cell there. A wall crossing the other map's free space counts
    against it, free-free agreement neither helps nor hurts. The raw (unnormalised) agreement
    grows with the overlap and so prefers large wrong overlaps to a small right one; the prior
    keeps a handful of lucky cells from winning instead. Each sum is a correlation of a rotated
    moving image with a fixed reference image; the four are added in the frequency domain, so
    each rotation costs three forward and two inverse FFTs. (``scipy.signal.fftconvolve`` would
    transform the three reference images again for every rotation and need four inverse
    transforms; ``scipy.fft`` with the reference spectra computed once does neither.)

    Parameters
    ----------
    reference, moving : Level
        Both maps at the same (coarse) pyramid level.
    step_deg : float
        Rotation grid step, degrees, over the full turn.
    prior_cells : float
        Pseudo-count of occupied cells (at this level) added to the denominator.
    peaks_per_rotation : int
        Translation peaks kept per rotation (periodic worlds have several).
    suppress_cells : int
        Non-maximum suppression radius for those peaks, level cells.

    Returns
    -------
    candidates : list of Candidate
        Peaks, best first; ``raw_score`` is the shrunk consistency above.
    scored : int
        Number of (rotation, translation) pairs scored.
    """
    reference_images = (reference.occupied_near, reference.occupied, reference.known)
    ref_height, ref_width = reference.occupied.shape
    height, width = moving.occupied.shape
    centre_rc = np.array([(height - 1) / 2.0, (width - 1) / 2.0])
    moving_cells = [
        np.argwhere(image).astype(np.float64)
        for image in (moving.occupied, moving.occupied_near, moving.known)
    ]
    side = math.ceil(math.hypot(height, width)) + 3
    out_shape = (ref_height + side - 1, ref_width + side - 1)
    fft_shape = tuple(fft.next_fast_len(n, real=True) for n in out_shape)
    near_r, occ_r, known_r = (
        fft.rfft2(image.astype(np.float32), s=fft_shape) for image in reference_images
    )
    angles = np.deg2rad(np.arange(0.0, 360.0, step_deg))
    peaks: list[tuple[float, float, int, int]] = []
    for start in range(0, angles.size, _ROTATIONS_PER_BATCH):
        batch = angles[start : start + _ROTATIONS_PER_BATCH]
        # Convolving with the flipped moving image is correlating with it.
        stack = _splat_rotated(moving_cells, centre_rc, batch, side)[:, :, ::-1, ::-1]
        occ_m, near_m, known_m = fft.rfft2(stack, s=fft_shape, axes=(-2, -1), workers=-1).swapaxes(
            0, 1
        )
        hits = fft.irfft2(occ_m * near_r + near_m * occ_r, s=fft_shape, workers=-1)
        occupied = fft.irfft2(occ_m * known_r + known_m * occ_r, s=fft_shape, workers=-1)
        # FFT round-off leaves tiny negative sums where nothing overlaps: clip, in place.
        scores = np.maximum(hits[:, : out_shape[0], : out_shape[1]], 0.0)
        scores += 1.0
        scores /= np.maximum(occupied[:, : out_shape[0], : out_shape[1]], 0.0) + prior_cells
        block = 2 * suppress_cells + 1
        for angle, angle_peaks in zip(
            batch, _block_peaks(scores, block, peaks_per_rotation), strict=True
        ):
            peaks.extend(
                (value, float(angle), row - side + 1, col - side + 1)
                for value, row, col in angle_peaks
            )
    peaks.sort(key=lambda peak: -peak[0])
    candidates = [
        Candidate(_frame_from_shift(reference, moving, angle, (row, col), side), value)
        for value, angle, row, col in peaks
    ]
    return candidates, int(angles.size * out_shape[0] * out_shape[1])


def local_search(
    reference: Level,
    moving_occupied_xy: np.ndarray,
    moving_face_angle: np.ndarray,
    moving_free_xy: np.ndarray,
    frame: Pose2D,
    pivot_xy: np.ndarray,
    *,
    rotations_rad: np.ndarray,
    radius_cells: int,
    free_weight: float,
    penalty: float,
    values: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[Candidate, int]:
    """Best transform on a local grid around ``frame``, by a raw agreement score.

    The score sums :func:`~fleetd.core.merging.overlap_score.value_grids` over the moving
    cells: an occupied cell gains 1 near a reference wall that faces its way and loses
    ``penalty`` on sure free space, a sure-free cell gains ``free_weight`` on free space and
    loses ``penalty`` on a wall. With the faces, a shift by a wall's thickness that lays one
    face of it on the other does not climb.
    Rotations turn about the pivot (its image under ``frame`` stays put); translations step
    whole reference-level cells, so one rounding per rotation serves every translation.

    Parameters
    ----------
    reference : Level
        The reference map at the level searched.
    moving_occupied_xy, moving_free_xy : (N, 2) float64, m
        Moving-map occupied and sure-free cell centres at that level, in the moving frame.
    moving_face_angle : (N_occupied,) float64, rad
        Direction each moving occupied cell faces, in the moving frame (NaN: unclear).
    frame : Pose2D
        The transform searched around.
    pivot_xy : (2,) float64, m
        Rotation centre in the moving frame (centroid of the moving map's known cells).
    rotations_rad : (R,) float64
        Rotation offsets tried, rad.
    radius_cells : int
        Translations tried: ``-radius_cells .. radius_cells`` level cells along each axis.
    values : (occupied_value, free_value), optional
        :func:`~fleetd.core.merging.overlap_score.value_grids` of ``reference`` with these
        weights and a pad of at least ``2 * radius_cells + 1``, to share them between
        searches (built here when omitted).

    Returns
    -------
    best : Candidate
    scored : int
        Transforms evaluated.
    """
    if values is None:
        values = value_grids(reference, free_weight, penalty, 2 * radius_cells + 1)
    occupied_value, free_value = values
    padded_height, padded_width = free_value.shape
    pad = (padded_height - reference.spec.height) // 2
    if pad < 2 * radius_cells + 1:
        raise ValueError(f"value grids padded by {pad} cells; radius {radius_cells} needs more")
    plane = padded_height * padded_width
    occupied_flat, free_flat = occupied_value.ravel(), free_value.ravel()
    steps = np.arange(-radius_cells, radius_cells + 1)
    step_rows, step_cols = (grid.ravel() for grid in np.meshgrid(steps, steps, indexing="ij"))
    step_flat = step_rows * padded_width + step_cols
    spec = reference.spec
    pivot_image = frame.transform_points(pivot_xy[None])[0]

    def flat_cells(points_xy: np.ndarray, rotation: np.ndarray, t: np.ndarray) -> np.ndarray:
        moved = points_xy @ rotation.T + t
        rows, cols = spec.world_to_cell(moved[:, 0], moved[:, 1])
        rows = np.clip(rows + pad, radius_cells, padded_height - 1 - radius_cells)
        cols = np.clip(cols + pad, radius_cells, padded_width - 1 - radius_cells)
        return rows * padded_width + cols

    best = (-np.inf, frame)
    for offset in rotations_rad:
        theta = frame.theta + float(offset)
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        rotation = np.array([[cos_t, -sin_t], [sin_t, cos_t]])
        t = pivot_image - rotation @ pivot_xy
        occupied_cells = flat_cells(moving_occupied_xy, rotation, t)
        occupied_cells += plane * face_channels(moving_face_angle + theta)
        scores = occupied_flat[occupied_cells[:, None] + step_flat].sum(axis=0, dtype=np.float64)
        scores += free_flat[flat_cells(moving_free_xy, rotation, t)[:, None] + step_flat].sum(
            axis=0, dtype=np.float64
        )
        top = int(np.argmax(scores))
        if scores[top] > best[0]:
            moved_t = t + spec.resolution * np.array([step_cols[top], step_rows[top]])
            best = (float(scores[top]), Pose2D(float(moved_t[0]), float(moved_t[1]), theta))
    score, best_frame = best
    wrapped = Pose2D(best_frame.x, best_frame.y, wrap_angle(best_frame.theta))
    return Candidate(wrapped, score), int(rotations_rad.size * step_flat.size)
