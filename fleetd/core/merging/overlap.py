"""Estimating the rigid transform between two robot maps from their overlap (report eqs. 7-10)."""

from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.merging.overlap_score import (
    GridMasks,
    Level,
    ScoringMaps,
    TransformScore,
    as_grid_masks,
    build_level,
    cell_centres,
    crop_to_known,
    value_grids,
    without_isolated_cells,
)
from fleetd.core.merging.overlap_search import Candidate, coarse_search, distinct, local_search

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from typing import Any

    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec

    MapLike = GridMasks | tuple[np.ndarray, np.ndarray, GridSpec]

logger = logging.getLogger(__name__)

_REFINE_OFFSETS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
"""Rotation offsets of one local-search stage, in units of the stage's rotation step."""


@dataclass(frozen=True, slots=True)
class OverlapOptions:
    """Tuning of the overlap search and of the acceptance test.

    Attributes
    ----------
    coarse_cells : int
        The global search runs on maps downsampled by the smallest power of two that brings
        the moving map's longer side to at most this many cells.
    coarse_step_deg : float
        Rotation step of the global search, degrees.
    fine_step_deg : float
        Rotation step of the last refinement stage, degrees.
    candidates : int
        Distinct global-search peaks refined at full resolution.
    peaks_per_rotation : int
        Translation peaks kept per coarse rotation.
    prior_cells : float
        Pseudo-count of occupied full-resolution cells that shrinks the coarse consistency of
        small overlaps towards zero (divided by the coarse factor at the coarse level).
    free_weight : float
        Weight of a free-free agreement relative to an occupied-occupied one (eq. 9 term) in
        the local search.
    penalty : float
        Weight of a disagreement (an occupied cell on sure free space of the other map)
        against an agreement, in the local search and in the normalised score.
    quality_power : float
        Exponent of the normalised score in a transform's evidence
        (:attr:`~fleetd.core.merging.overlap_score.TransformScore.evidence`).
    max_free_points : int
        Free cells sampled (evenly) per map for the local search; occupied cells are all used.
    min_score : float
        Lowest normalised score (:class:`~fleetd.core.merging.overlap_score.TransformScore`)
        accepted, in [0, 1]. With ``penalty`` 3, 0.8 means 95 % of the occupied cells agree.
    min_ratio : float
        The best transform's evidence must be at least this many times the best distinct
        rival's.
    min_overlap_cells : int
        Fewest known moving cells on known reference cells for a transform to count.
    min_occupied_cells : int
        Fewest occupied cells of both maps in the common known region.
    distinct_deg, distinct_cells : float
        Two transforms are distinct peaks when rotations differ by more than ``distinct_deg``
        or they place the moving map's centroid more than ``distinct_cells`` cells apart.
    refine_deg : float
        Rotation half-window of :func:`refine_transform`, degrees.
    refine_cells : int
        Translation half-window of :func:`refine_transform`, cells.
    """

    coarse_cells: int = 128
    coarse_step_deg: float = 3.0
    fine_step_deg: float = 0.25
    candidates: int = 6
    peaks_per_rotation: int = 2
    prior_cells: float = 80.0
    free_weight: float = 0.2
    penalty: float = 3.0
    quality_power: float = 4.0
    max_free_points: int = 3000
    min_score: float = 0.8
    min_ratio: float = 1.5
    min_overlap_cells: int = 2000
    min_occupied_cells: int = 1000
    distinct_deg: float = 5.0
    distinct_cells: float = 5.0
    refine_deg: float = 2.0
    refine_cells: int = 5

    def __post_init__(self) -> None:
        positive = (
            "coarse_step_deg",
            "fine_step_deg",
            "distinct_deg",
            "distinct_cells",
            "prior_cells",
            "quality_power",
        )
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"overlap option {name} must be > 0, got {getattr(self, name)}")
        counts = ("coarse_cells", "candidates", "peaks_per_rotation", "max_free_points")
        for name in counts:
            if int(getattr(self, name)) < 1:
                raise ValueError(f"overlap option {name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.min_score <= 1.0:
            raise ValueError(f"overlap option min_score must be in [0, 1], got {self.min_score}")
        if self.min_ratio < 1.0:
            raise ValueError(f"overlap option min_ratio must be >= 1, got {self.min_ratio}")
        if self.free_weight < 0.0 or self.penalty < 0.0:
            raise ValueError(
                f"overlap options free_weight and penalty must be >= 0, got "
                f"{self.free_weight} and {self.penalty}"
            )
        if self.refine_deg < 0.0 or self.refine_cells < 0:
            raise ValueError(
                f"overlap options refine_deg and refine_cells must be >= 0, got "
                f"{self.refine_deg} and {self.refine_cells}"
            )

    @classmethod
    def from_mapping(cls, options: Mapping[str, Any]) -> OverlapOptions:
        """Build from a plain mapping (plugin options); an unknown key raises ValueError."""
        fields = {field.name: field for field in dataclasses.fields(cls)}
        unknown = sorted(set(options) - set(fields))
        if unknown:
            raise ValueError(
                f"unknown overlap option {unknown[0]!r}; valid: {', '.join(sorted(fields))}"
            )
        return cls(**{key: type(fields[key].default)(value) for key, value in options.items()})


@dataclass(frozen=True, slots=True)
class MatchResult:
    """The outcome of matching a moving map against a reference map.

    Attributes
    ----------
    frame : Pose2D or None
        Best transform found: maps moving-map coordinates (m) into the reference frame. None
        when the maps had too little content to search at all (never the identity instead).
    score : float
        Normalised score of ``frame`` in [0, 1]: net agreeing share of the occupied cells in
        the common region (eq. 10 both ways, disagreements weighted by ``penalty``).
        ``details`` has its parts.
    second_score : float
        The best distinct rival on the scale of ``score``: ``score`` times the ratio of the
        rival's evidence to the best's, so ``score / second_score`` is the evidence ratio the
        acceptance test compares with ``min_ratio``. 0.0 when there was no rival or no global
        search (local refinement).
    overlap_cells : int
        Known moving cells on known reference cells under ``frame``.
    accepted : bool
        Whether ``frame`` passed the score, ratio and overlap tests.
    candidates_scored : int
        Transforms evaluated (every coarse rotation x translation, and each local step).
    details : TransformScore or None
        The parts of ``score``, when a frame was found.
    """

    frame: Pose2D | None
    score: float
    second_score: float
    overlap_cells: int
    accepted: bool
    candidates_scored: int
    details: TransformScore | None = None


def _coarse_factor(moving: GridMasks, coarse_cells: int) -> int:
    longest = max(moving.spec.shape)
    return 1 << max(0, math.ceil(math.log2(max(longest, 1) / coarse_cells)))


@dataclass(frozen=True, slots=True, eq=False)
class _Pyramid:
    """Both maps at each factor, the moving cell centres per level, and the full-res scorer."""

    reference: dict[int, Level]
    moving: dict[int, Level]
    moving_points: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]]
    """Per factor: occupied cell centres, their face directions, sure-free cell centres."""
    pivot_xy: np.ndarray
    scoring: ScoringMaps

    @classmethod
    def build(
        cls,
        reference: GridMasks,
        moving: GridMasks,
        factors: Sequence[int],
        max_free: int,
        fft_factor: int | None = None,
    ) -> _Pyramid:
        """Levels at ``factors``; the one at ``fft_factor`` only feeds the FFT search, which
        does not read wall faces, so it is built without them."""
        ref_levels = {f: build_level(reference, f, faces=f != fft_factor) for f in factors}
        mov_levels = {f: build_level(moving, f, faces=f != fft_factor) for f in factors}
        points = {
            f: (
                cell_centres(level.occupied, level.spec),
                level.face_angle[level.occupied],
                cell_centres(level.free_sure, level.spec, max_free),
            )
            for f, level in mov_levels.items()
        }
        pivot = cell_centres(moving.occupied | moving.free, moving.spec).mean(axis=0)
        return cls(
            ref_levels, mov_levels, points, pivot, ScoringMaps.prepare(ref_levels[1], mov_levels[1])
        )

    def score(self, frame: Pose2D, options: OverlapOptions) -> TransformScore:
        """The full-resolution score of ``frame``, zeroed when the overlap is too small."""
        return _usable(self.scoring.score(frame, options.penalty, options.quality_power), options)

    def refine(
        self,
        seeds: Sequence[Pose2D],
        stages: Sequence[tuple[int, float, int]],
        options: OverlapOptions,
        distinct_m: float,
    ) -> tuple[list[Pose2D], int]:
        """Run local-search stages ``(factor, rotation step deg, radius cells)`` on every seed.

        Seeds that converge onto one transform are merged after each stage (the better one
        stays), so duplicates of a peak are refined once.
        """
        frames, scored = list(seeds), 0
        # one set of value grids per level, padded for the widest stage on it
        pads: dict[int, int] = {}
        for factor, _, radius in stages:
            pads[factor] = max(pads.get(factor, 0), 2 * radius + 1)
        values = {
            factor: value_grids(self.reference[factor], options.free_weight, options.penalty, pad)
            for factor, pad in pads.items()
        }
        for factor, step_deg, radius in stages:
            occupied_xy, face_angle, free_xy = self.moving_points[factor]
            refined = []
            for frame in frames:
                best, count = local_search(
                    self.reference[factor],
                    occupied_xy,
                    face_angle,
                    free_xy,
                    frame,
                    self.pivot_xy,
                    rotations_rad=np.deg2rad(step_deg * _REFINE_OFFSETS),
                    radius_cells=radius,
                    free_weight=options.free_weight,
                    penalty=options.penalty,
                    values=values[factor],
                )
                refined.append(best)
                scored += count
            frames = [c.frame for c in _distinct_best(refined, self.pivot_xy, options, distinct_m)]
        return frames, scored


def _distinct_best(
    candidates: Sequence[Candidate],
    pivot_xy: np.ndarray,
    options: OverlapOptions,
    distinct_m: float,
) -> list[Candidate]:
    """The candidates, best first, without any that is not distinct from a better one."""
    kept: list[Candidate] = []
    for candidate in sorted(candidates, key=lambda c: -c.raw_score):
        if all(
            distinct(candidate.frame, other.frame, pivot_xy, options.distinct_deg, distinct_m)
            for other in kept
        ):
            kept.append(candidate)
    return kept


def _global_stages(coarse_factor: int, options: OverlapOptions) -> list[tuple[int, float, int]]:
    """Local stages after the global search: halve the factor and the rotation step in turn."""
    stages, factor, step = [], coarse_factor, options.coarse_step_deg
    while factor > 1 or step > options.fine_step_deg:
        # A coarse peak is within one coarse cell: 2 cells one level down, plus a margin.
        # Below that, each stage starts within half a cell of the previous stage's best.
        radius = 3 if not stages else (2 if factor > 1 else 1)
        factor = max(1, factor // 2)
        step = max(options.fine_step_deg, step / 2.0)
        stages.append((factor, step, radius))
    return stages


def _usable(details: TransformScore, options: OverlapOptions) -> TransformScore:
    """``details``, or the same with no score when the overlap is too small to count."""
    if (
        details.overlap_cells >= options.min_overlap_cells
        and details.occupied_cells >= options.min_occupied_cells
    ):
        return details
    return dataclasses.replace(details, score=0.0, evidence=0.0)


def _too_small(reference: GridMasks, moving: GridMasks, options: OverlapOptions) -> bool:
    return (
        min(reference.known_cells, moving.known_cells) < options.min_overlap_cells
        or not moving.occupied.any()
        or not reference.occupied.any()
    )


def _prepare(reference: MapLike, moving: MapLike) -> tuple[GridMasks, GridMasks]:
    """Coerce, check resolutions, drop isolated occupied cells and unknown margins."""
    reference, moving = as_grid_masks(reference), as_grid_masks(moving)
    _check_resolutions(reference, moving)
    return (
        crop_to_known(without_isolated_cells(reference)),
        crop_to_known(without_isolated_cells(moving)),
    )


def _check_resolutions(reference: GridMasks, moving: GridMasks) -> None:
    if not math.isclose(reference.spec.resolution, moving.spec.resolution, rel_tol=1e-9):
        raise ValueError(
            f"maps have different resolutions (reference {reference.spec.resolution} m/cell, "
            f"moving {moving.spec.resolution} m/cell); resample one of them first"
        )


def estimate_transform(
    reference: MapLike, moving: MapLike, *, options: OverlapOptions | None = None
) -> MatchResult:
    """Find the rigid transform that best overlays ``moving`` on ``reference``, globally.

    Coarse to fine: every ``coarse_step_deg`` rotation with every translation (FFT correlation)
    on downsampled maps, then the best distinct peaks refined through the pyramid down to full
    resolution and ``fine_step_deg``, then scored with the normalised eq. 9-10 score.

    Parameters
    ----------
    reference, moving : GridMasks or (occupied (H, W) bool, free (H, W) bool, GridSpec)
        The two maps, each in its own frame, at the same resolution.
    options : OverlapOptions, optional

    Returns
    -------
    MatchResult
        ``frame`` maps moving-map coordinates into the reference frame; ``accepted`` only when
        the score beats ``min_score``, beats the best distinct rival by ``min_ratio`` and the
        overlap is large enough.

    Raises
    ------
    ValueError
        When the resolutions differ.
    """
    options = options or OverlapOptions()
    reference, moving = _prepare(reference, moving)
    if _too_small(reference, moving, options):
        return MatchResult(None, 0.0, 0.0, 0, False, 0)
    coarse = _coarse_factor(moving, options.coarse_cells)
    factors = sorted({coarse >> k for k in range(coarse.bit_length())})
    # below the coarse level, the local stages start at half its factor
    fft_factor = coarse if coarse > 1 else None
    pyramid = _Pyramid.build(reference, moving, factors, options.max_free_points, fft_factor)
    distinct_m = options.distinct_cells * reference.spec.resolution
    peaks, scored = coarse_search(
        pyramid.reference[coarse],
        pyramid.moving[coarse],
        step_deg=options.coarse_step_deg,
        prior_cells=options.prior_cells / coarse,
        peaks_per_rotation=options.peaks_per_rotation,
        suppress_cells=max(1, math.ceil(options.distinct_cells / coarse)),
    )
    seeds = _distinct_best(peaks, pyramid.pivot_xy, options, distinct_m)[: options.candidates]
    frames, count = pyramid.refine(
        [seed.frame for seed in seeds], _global_stages(coarse, options), options, distinct_m
    )
    finals = [(pyramid.score(frame, options), frame) for frame in frames]
    return _decide(finals, pyramid.pivot_xy, distinct_m, scored + count, options)


def _decide(
    finals: list[tuple[TransformScore, Pose2D]],
    pivot_xy: np.ndarray,
    distinct_m: float,
    scored: int,
    options: OverlapOptions,
) -> MatchResult:
    """Pick the transform with the most evidence; accept it if good and unambiguous."""
    if not finals:
        return MatchResult(None, 0.0, 0.0, 0, False, scored)
    finals.sort(key=lambda item: -item[0].evidence)
    best, frame = finals[0]
    rival = max(
        (
            details.evidence
            for details, other in finals[1:]
            if distinct(frame, other, pivot_xy, options.distinct_deg, distinct_m)
        ),
        default=0.0,
    )
    rival = max(rival, 0.0)
    second = best.score * rival / best.evidence if best.evidence > 0.0 else 0.0
    accepted = (
        best.score > 0.0
        and best.score >= options.min_score
        and best.evidence >= options.min_ratio * rival
    )
    logger.debug(
        "overlap match: score %.3f (consistency %.3f, agreement %.3f, evidence %.0f), rival "
        "evidence %.0f, overlap %d cells, accepted %s",
        best.score,
        best.consistency,
        best.agreement,
        best.evidence,
        rival,
        best.overlap_cells,
        accepted,
    )
    return MatchResult(frame, best.score, second, best.overlap_cells, accepted, scored, best)


def score_transform(
    reference: MapLike, moving: MapLike, frame: Pose2D, *, options: OverlapOptions | None = None
) -> TransformScore:
    """The normalised score of one given transform (0 when the overlap is too small)."""
    options = options or OverlapOptions()
    reference, moving = _prepare(reference, moving)
    scoring = ScoringMaps.prepare(build_level(reference, 1), build_level(moving, 1))
    return _usable(scoring.score(frame, options.penalty, options.quality_power), options)


def refine_transform(
    reference: MapLike,
    moving: MapLike,
    initial: Pose2D,
    *,
    options: OverlapOptions | None = None,
) -> MatchResult:
    """Search only near ``initial``: +-``refine_deg`` and +-``refine_cells``, coarse to fine.

    Returns
    -------
    MatchResult
        ``second_score`` is 0.0 (no rivals are searched); ``accepted`` when the score beats
        ``min_score`` and the overlap is large enough.
    """
    options = options or OverlapOptions()
    reference, moving = _prepare(reference, moving)
    if _too_small(reference, moving, options):
        return MatchResult(None, 0.0, 0.0, 0, False, 0)
    factor = 2 if options.refine_cells >= 4 and min(moving.spec.shape) >= 64 else 1
    factors = sorted({1, factor})
    pyramid = _Pyramid.build(reference, moving, factors, options.max_free_points)
    step = max(options.refine_deg / 2.0, options.fine_step_deg)
    stages = [(factor, step, math.ceil(options.refine_cells / factor))]
    while step > options.fine_step_deg:
        step = max(options.fine_step_deg, step / 2.0)
        stages.append((1, step, 2))
    distinct_m = options.distinct_cells * reference.spec.resolution
    (frame,), scored = pyramid.refine([initial], stages, options, distinct_m)
    details = pyramid.score(frame, options)
    # the stages climb the raw agreement, the coarse level first; they can end on a frame the
    # full-resolution score ranks below the one they started from, and then the start stays
    start = pyramid.score(initial, options)
    if start.score > details.score:
        frame, details = initial, start
    accepted = details.score > 0.0 and details.score >= options.min_score
    return MatchResult(frame, details.score, 0.0, details.overlap_cells, accepted, scored, details)
