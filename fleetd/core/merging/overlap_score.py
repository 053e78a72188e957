"""Agreement of two occupancy grids under a rigid transform (report eqs. 9-10), per level."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from fleetd.core.grid import GridSpec

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D

_NEIGHBOURS = np.ones((3, 3), dtype=bool)

UNKNOWN, FREE_SURE, FREE_NEAR, OCCUPIED = 0, 1, 2, 3
"""Cell labels of :attr:`Level.labels`."""

FACE_BINS = 8
"""Directions a wall face can look in, 45 deg apart (bin 0 looks along +x)."""
ANY_FACE = FACE_BINS
"""Channel of :attr:`Level.near_face` for an occupied cell whose face direction is unclear."""
_FACE_WINDOW = np.arange(-2, 3, dtype=np.float32)
"""Offsets (cells) of the window a face's direction is measured over."""
_MIN_FACE_PULL = 4.0
"""Least length of the summed offsets to free cells (cells) that gives a face a direction: a
straight face with free space beside it has 15, a one-cell wall seen from both sides 0."""


@dataclass(frozen=True, slots=True, eq=False)
class GridMasks:
    """A map reduced to what matching needs: which cells are occupied and which are free.

    Attributes
    ----------
    occupied : (H, W) bool
        Cells known to be occupied.
    free : (H, W) bool
        Cells known to be free; a cell marked both is taken as occupied.
    spec : GridSpec
        Geometry in the map's own frame.
    """

    occupied: np.ndarray
    free: np.ndarray
    spec: GridSpec

    def __post_init__(self) -> None:
        occupied = np.asarray(self.occupied, dtype=bool)
        free = np.asarray(self.free, dtype=bool)
        if occupied.shape != self.spec.shape or free.shape != self.spec.shape:
            raise ValueError(
                f"occupied {occupied.shape} and free {free.shape} masks must both have the "
                f"spec's shape {self.spec.shape} (height, width)"
            )
        object.__setattr__(self, "occupied", occupied)
        object.__setattr__(self, "free", free & ~occupied)

    @classmethod
    def from_log_odds(
        cls,
        log_odds: np.ndarray,
        observed: np.ndarray,
        spec: GridSpec,
        *,
        occupied_log_odds: float = 0.4,
        free_log_odds: float = -0.7,
    ) -> GridMasks:
        """Threshold a log-odds grid.

        Parameters
        ----------
        log_odds : (H, W) float32
            Log-odds of occupancy.
        observed : (H, W) bool
            Cells touched by any beam.
        spec : GridSpec
            Geometry of both grids.
        occupied_log_odds, free_log_odds : float
            Observed cells with log-odds ``>= occupied_log_odds`` are occupied, ``<=
            free_log_odds`` free; cells in between are as unknown as unobserved ones. The
            defaults take one hit as occupied but want two passes (-0.4 each with the default
            mapper) for free: a beam grazing a wall corner clears it once, and counting such
            cells as free made true matches of lidar maps look 3-5 % inconsistent.
        """
        observed = np.asarray(observed, dtype=bool)
        return cls(
            observed & (log_odds >= occupied_log_odds),
            observed & (log_odds <= free_log_odds),
            spec,
        )

    @property
    def known_cells(self) -> int:
        """Number of cells known to be occupied or free."""
        return int(self.occupied.sum() + self.free.sum())


def without_isolated_cells(masks: GridMasks) -> GridMasks:
    """Drop occupied cells with no occupied 8-neighbour (they become unknown).

    Walls and furniture are runs of cells; a lone occupied cell in free space is most often a
    spurious return or map noise, and would count as a disagreement under every transform.
    """
    neighbours = ndimage.convolve(
        masks.occupied.astype(np.uint8), _NEIGHBOURS.astype(np.uint8), mode="constant"
    )
    return GridMasks(masks.occupied & (neighbours >= 2), masks.free, masks.spec)


def crop_to_known(masks: GridMasks) -> GridMasks:
    """The smallest sub-grid holding every known cell (the same cells, a smaller spec).

    Robot maps grow in chunks and carry wide unknown margins; matching cost grows with the
    grid, so it pays to cut them off first. A map with no known cell is returned as is.
    """
    known = masks.occupied | masks.free
    rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    if rows.size == 0:
        return masks
    row0, row1, col0, col1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    spec = masks.spec
    cropped = GridSpec(
        spec.resolution,
        spec.origin_x + col0 * spec.resolution,
        spec.origin_y + row0 * spec.resolution,
        int(col1 - col0),
        int(row1 - row0),
    )
    window = (slice(row0, row1), slice(col0, col1))
    return GridMasks(masks.occupied[window], masks.free[window], cropped)


def as_grid_masks(value: GridMasks | tuple[np.ndarray, np.ndarray, GridSpec]) -> GridMasks:
    """Accept a :class:`GridMasks` or an ``(occupied, free, spec)`` tuple."""
    if isinstance(value, GridMasks):
        return value
    occupied, free, spec = value
    return GridMasks(occupied, free, spec)


@dataclass(frozen=True, slots=True, eq=False)
class Level:
    """One pyramid level of a map: cells merged ``factor`` x ``factor``, with tolerance bands.

    Attributes
    ----------
    factor : int
        Full-resolution cells per level cell along each axis.
    spec : GridSpec
        Geometry of the level (resolution ``factor`` times the map's, same origin).
    occupied, free : (h, w) bool
        A level cell is occupied when at least ``max(1, factor // 2)`` of its cells are (so
        isolated noise cells do not become walls), free when at least half are free and it is
        not occupied.
    occupied_near : (h, w) bool
        Known cells within one cell (8-neighbourhood) of an occupied cell: where an occupied
        cell of the other map may land and still agree (nearest-neighbour resampling tolerance).
    free_sure : (h, w) bool
        Free cells more than one cell from any occupied cell: where the other map's occupied
        cells disagree.
    labels : (h, w) uint8
        The same classes in one grid: :data:`UNKNOWN`, :data:`FREE_SURE`, :data:`FREE_NEAR`
        (free, within one cell of occupied) or :data:`OCCUPIED`.
    face_angle : (h, w) float64
        Direction (rad, in the map frame) in which each occupied cell faces the free space
        beside it; NaN where it is unclear (free on both sides, no free nearby) and off walls.
    near_face : (FACE_BINS + 1, h, w) bool
        Per face bin ``k``: the cells of ``occupied_near`` within one cell of an occupied cell
        whose face looks within one bin of ``k`` (or has no clear direction). The last channel,
        :data:`ANY_FACE`, is ``occupied_near`` itself.
    """

    factor: int
    spec: GridSpec
    occupied: np.ndarray
    free: np.ndarray
    occupied_near: np.ndarray
    free_sure: np.ndarray
    labels: np.ndarray
    face_angle: np.ndarray
    near_face: np.ndarray

    @property
    def known(self) -> np.ndarray:
        """(h, w) bool, cells known occupied or free."""
        return self.occupied | self.free


def build_level(masks: GridMasks, factor: int, *, faces: bool = True) -> Level:
    """Downsample ``masks`` by an integer ``factor`` (>= 1) into a :class:`Level`.

    ``faces=False`` skips the wall-face directions: every face is unclear (NaN), so
    :attr:`Level.near_face` is ``occupied_near`` in every channel (the unoriented score), for
    levels only the FFT search reads.
    """
    height, width = masks.spec.shape
    rows, cols = math.ceil(height / factor), math.ceil(width / factor)
    if factor == 1:
        occupied, free = masks.occupied, masks.free
    else:
        pad = ((0, rows * factor - height), (0, cols * factor - width))
        blocks = (rows, factor, cols, factor)
        occupied_count = np.pad(masks.occupied, pad).reshape(blocks).sum(axis=(1, 3))
        occupied = occupied_count >= max(1, factor // 2)
        free_count = np.pad(masks.free, pad).reshape(blocks).sum(axis=(1, 3), dtype=np.int32)
        free = ~occupied & (2 * free_count >= factor * factor)
    spec = GridSpec(
        masks.spec.resolution * factor, masks.spec.origin_x, masks.spec.origin_y, cols, rows
    )
    near = _dilated_3x3(occupied)
    free_sure = free & ~near
    labels = np.full(occupied.shape, UNKNOWN, dtype=np.uint8)
    labels[free_sure] = FREE_SURE
    labels[free & near] = FREE_NEAR
    labels[occupied] = OCCUPIED
    known = occupied | free
    if faces:
        face_angle = face_angles(occupied, free)
        near_face = faced_near(occupied, face_angle, near & known)
    else:
        face_angle = np.full(occupied.shape, np.nan)
        near_face = np.broadcast_to(near & known, (FACE_BINS + 1, *occupied.shape))
    return Level(
        factor, spec, occupied, free, near & known, free_sure, labels, face_angle, near_face
    )


def face_angles(occupied: np.ndarray, free: np.ndarray) -> np.ndarray:
    """Direction in which each occupied cell faces free space, from the free cells around it.

    A lidar sees a wall from one side: two robots on either side of a 3-cell wall map its two
    faces 3 cells apart, and a shift by the wall's thickness lays one face on the other with
    no free cell contradicting it (each robot's free space lands on the other's unknown). The
    direction of a face tells the two apart.

    Parameters
    ----------
    occupied, free : (H, W) bool

    Returns
    -------
    (H, W) float64
        ``atan2`` of the sum of the offsets to the free cells within 2 cells (rows are +y,
        columns +x), rad; NaN off occupied cells and where that sum is shorter than
        ``_MIN_FACE_PULL`` cells.
    """
    free_f = free.astype(np.float32)
    ones = np.ones(_FACE_WINDOW.size, dtype=np.float32)
    # the 5 x 5 offset windows are separable: a row of offsets times a column of ones
    pull_x = ndimage.correlate1d(
        ndimage.correlate1d(free_f, ones, axis=0, mode="constant"),
        _FACE_WINDOW,
        axis=1,
        mode="constant",
    )
    pull_y = ndimage.correlate1d(
        ndimage.correlate1d(free_f, ones, axis=1, mode="constant"),
        _FACE_WINDOW,
        axis=0,
        mode="constant",
    )
    clear = occupied & (np.hypot(pull_x, pull_y) >= _MIN_FACE_PULL)
    return np.where(clear, np.arctan2(pull_y, pull_x).astype(np.float64), np.nan)


def face_channels(angles: np.ndarray) -> np.ndarray:
    """:attr:`Level.near_face` channel of each face direction (rad): its bin; NaN: ANY_FACE."""
    bins = np.floor(np.nan_to_num(angles) * (FACE_BINS / (2.0 * math.pi)) + 0.5)
    return np.where(np.isnan(angles), ANY_FACE, bins.astype(np.int64) % FACE_BINS)


def faced_near(occupied: np.ndarray, face_angle: np.ndarray, near: np.ndarray) -> np.ndarray:
    """The ``(FACE_BINS + 1, H, W)`` :attr:`Level.near_face` stack for one level."""
    channels = face_channels(face_angle)
    facing = np.zeros((FACE_BINS, *occupied.shape), dtype=bool)
    rows, cols = np.nonzero(occupied & (channels != ANY_FACE))
    facing[channels[rows, cols], rows, cols] = True
    # a face counts for its own bin and the two next to it
    facing |= np.roll(facing, 1, axis=0) | np.roll(facing, -1, axis=0)
    facing |= occupied & (channels == ANY_FACE)
    stack = np.empty((FACE_BINS + 1, *occupied.shape), dtype=bool)
    stack[:FACE_BINS] = _dilated_3x3(facing) & near
    stack[ANY_FACE] = near
    return stack


def _dilated_3x3(masks: np.ndarray) -> np.ndarray:
    """Each (..., H, W) mask dilated by the 3 x 3 square (zero outside): shifted ORs, about
    twenty times faster than ``binary_dilation`` on a stack of maps."""
    padded = np.pad(masks, [(0, 0)] * (masks.ndim - 2) + [(1, 1), (1, 1)])
    rows = padded[..., :-2, :] | padded[..., 1:-1, :] | padded[..., 2:, :]
    return rows[..., :-2] | rows[..., 1:-1] | rows[..., 2:]


def label_counts(
    level: Level, points_xy: np.ndarray, face_angle: np.ndarray | None = None
) -> tuple[np.ndarray, int]:
    """How many of the world points (N, 2) m fall on each label of ``level``, and how many of
    them, as occupied cells, land near an occupied cell of ``level`` that faces their way.

    Parameters
    ----------
    level : Level
    points_xy : (N, 2) float64, m
    face_angle : (N,) float64, rad, optional
        Direction the points' faces look in, in ``level``'s frame (NaN: unclear, any face
        will do). Without it no point counts as a faced hit.

    Returns
    -------
    counts : (4,) int64
        Counts indexed by :data:`UNKNOWN` (including points outside the grid), :data:`FREE_SURE`,
        :data:`FREE_NEAR` and :data:`OCCUPIED`.
    faced_hits : int
        Points on :attr:`Level.near_face` of their face's channel.
    """
    rows, cols = level.spec.world_to_cell(points_xy[:, 0], points_xy[:, 1])
    inside = level.spec.contains(rows, cols)
    rows, cols = rows[inside], cols[inside]
    counts = np.bincount(level.labels[rows, cols], minlength=4)
    counts[UNKNOWN] += points_xy.shape[0] - rows.size
    if face_angle is None:
        return counts, 0
    channels = face_channels(face_angle[inside])
    return counts, int(level.near_face[channels, rows, cols].sum())


def cell_centres(mask: np.ndarray, spec: GridSpec, max_points: int | None = None) -> np.ndarray:
    """World coordinates (m) of the centres of the True cells, as an (N, 2) float64 array.

    With ``max_points``, every k-th cell (row-major) is kept so that at most that many remain:
    a deterministic, spatially even subsample.
    """
    rows, cols = np.nonzero(mask)
    if max_points is not None and rows.size > max_points:
        stride = math.ceil(rows.size / max_points)
        rows, cols = rows[::stride], cols[::stride]
    x, y = spec.cell_to_world(rows, cols)
    return np.column_stack((x, y))


def transform_xy(frame: Pose2D, points_xy: np.ndarray) -> np.ndarray:
    """Points (N, 2) m of the moving frame expressed in the reference frame under ``frame``.

    Same as :meth:`Pose2D.transform_points`, written per column: a (N, 2) @ (2, 2) product
    does not reach BLAS and is several times slower for the 10^5 points of a map.
    """
    cos_t, sin_t = math.cos(frame.theta), math.sin(frame.theta)
    x, y = points_xy[:, 0], points_xy[:, 1]
    return np.column_stack((cos_t * x - sin_t * y + frame.x, sin_t * x + cos_t * y + frame.y))


@dataclass(frozen=True, slots=True)
class TransformScore:
    """How well a moving map agrees with a reference map under one transform.

    Occupied cells of either map that land on known cells of the other are the evidence
    (eq. 10 taken both ways): a *hit* lands within one cell of an occupied cell there (the
    nearest-neighbour resampling tolerance) whose wall faces the same way (within one
    :data:`FACE_BINS` bin, :func:`face_angles`), a *miss* lands on sure free space there.

    Attributes
    ----------
    score : float
        Normalised score in [0, 1]: ``max(0, hits - penalty * misses) / occupied_cells``.
    evidence : float
        ``occupied_cells * score ** power``, cells: the overlap's size, discounted steeply for
        contradictions. Rivals are ranked and compared on it. Plain ``hits - penalty * misses``
        lets a large wrong overlap with a few percent of systematic contradictions (a shelf
        row shifted by one aisle) outweigh a smaller contradiction-free right one.
    consistency : float
        ``hits / occupied_cells``.
    agreement : float
        Eq. 9 normalised: of the moving map's known cells landing on known reference cells,
        the fraction whose class agrees (free on free, occupied within one cell of occupied).
    overlap_cells : int
        Moving-map known cells that land on known reference cells.
    occupied_cells : int
        Occupied cells of both maps inside the common known region.
    """

    score: float
    evidence: float
    consistency: float
    agreement: float
    overlap_cells: int
    occupied_cells: int


@dataclass(frozen=True, slots=True, eq=False)
class ScoringMaps:
    """Full-resolution cell centres and levels of two maps, prepared once for many transforms."""

    reference: Level
    moving: Level
    reference_occupied_xy: np.ndarray
    reference_face_angle: np.ndarray
    moving_occupied_xy: np.ndarray
    moving_face_angle: np.ndarray
    moving_free_xy: np.ndarray

    @classmethod
    def prepare(cls, reference: Level, moving: Level) -> ScoringMaps:
        """Collect the cell centres (and wall-face directions) the normalised score needs."""
        return cls(
            reference,
            moving,
            cell_centres(reference.occupied, reference.spec),
            reference.face_angle[reference.occupied],
            cell_centres(moving.occupied, moving.spec),
            moving.face_angle[moving.occupied],
            cell_centres(moving.free, moving.spec),
        )

    def score(self, frame: Pose2D, penalty: float, power: float) -> TransformScore:
        """Score ``frame`` (moving frame -> reference frame).

        ``penalty`` weighs a miss against a hit; ``power`` is the exponent of the score in
        the evidence.
        """
        occupied_on_ref, moving_hits = label_counts(
            self.reference,
            transform_xy(frame, self.moving_occupied_xy),
            self.moving_face_angle + frame.theta,
        )
        free_on_ref, _ = label_counts(self.reference, transform_xy(frame, self.moving_free_xy))
        ref_on_moving, reference_hits = label_counts(
            self.moving,
            transform_xy(frame.inverse(), self.reference_occupied_xy),
            self.reference_face_angle - frame.theta,
        )
        both = occupied_on_ref + ref_on_moving
        occupied_cells = int(both[FREE_SURE:].sum())
        hits, misses = moving_hits + reference_hits, int(both[FREE_SURE])
        overlap = int(occupied_on_ref[FREE_SURE:].sum() + free_on_ref[FREE_SURE:].sum())
        if overlap == 0 or occupied_cells == 0:
            return TransformScore(0.0, 0.0, 0.0, 0.0, overlap, occupied_cells)
        agreeing = moving_hits + int(free_on_ref[FREE_SURE:OCCUPIED].sum())
        score = max(0.0, hits - penalty * misses) / occupied_cells
        return TransformScore(
            score,
            occupied_cells * score**power,
            hits / occupied_cells,
            agreeing / overlap,
            overlap,
            occupied_cells,
        )


def value_grids(
    level: Level, free_weight: float, penalty: float, pad: int
) -> tuple[np.ndarray, np.ndarray]:
    """Per-cell rewards for a moving occupied cell and a moving sure-free cell landing there.

    Returns
    -------
    occupied_value : (FACE_BINS + 1, h + 2 pad, w + 2 pad) float32
        Per face channel ``k`` of the moving cell: ``near_face[k] - penalty * free_sure``.
    free_value : (h + 2 pad, w + 2 pad) float32
        ``free_weight * free - penalty * occupied``.

    Both are zero-padded by ``pad`` cells on every side (unknown cells are worth nothing).
    """
    occupied_value = level.near_face.astype(np.float32) - penalty * level.free_sure
    free_value = free_weight * level.free.astype(np.float32) - penalty * level.occupied
    return np.pad(occupied_value, ((0, 0), (pad, pad), (pad, pad))), np.pad(free_value, pad)
