"""The `overlap` merger: unknown start poses, frames estimated from map overlap (eqs. 7-10)."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.logodds_fusion import fuse_log_odds
from fleetd.core.merging.maps import MergedMap, RobotMap
from fleetd.core.merging.overlap import (
    MatchResult,
    OverlapOptions,
    estimate_transform,
    refine_transform,
)
from fleetd.core.merging.overlap_score import GridMasks
from fleetd.core.merging.warp import fuse_warped, plan_warp, transformed_bounds
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options

logger = logging.getLogger(__name__)

IDENTITY = Pose2D(0.0, 0.0, 0.0)

_MERGER_OPTIONS: dict[str, Any] = {
    "l_min": -2.0,
    "l_max": 3.5,
    "occupied_log_odds": 0.4,
    "free_log_odds": -0.7,
    "retry_growth": 0.2,
    "retry_every": 10,
    "refine_growth": 0.05,
    "drop_ratio": 0.7,
    "replace_after": 2,
    "anchor_fallback": True,
}
"""Merger options and their defaults; every OverlapOptions field is an option too."""


@dataclass(slots=True)
class _RobotState:
    """What the merger remembers about one robot between merges."""

    frame: Pose2D | None = None
    accepted_score: float = 0.0
    score: float = 0.0
    searched_known: int = 0
    calls_since_search: int = 0
    refined_known: int = 0
    refined_epoch: int = 0
    collapses: int = 0
    contradicted: bool = False


class OverlapMerger:
    """Places robots whose start poses are unknown by matching their maps to the merged map.

    The first robot by name anchors the shared frame (identity). Each other robot is matched
    globally (:func:`~fleetd.core.merging.overlap.estimate_transform`) against the fusion of
    the robots placed so far, and placed only once a match is accepted; until then it is left
    out of ``frames``. A placed robot's transform is refined locally against the fusion of the
    *other* placed robots as its map grows, and kept when the refined score collapses. When it
    collapses ``replace_after`` times in a row, the maps contradict the placement (a repetitive
    building can fool a match, e.g. a warehouse's aisles): the robot is searched for globally
    again against the others, and re-placed only if that search accepts a new transform. The
    ``frame_in_world`` of the maps it is given is ignored: estimating it is the point.

    Placement errors add up: a robot placed a degree off puts its walls a degree off in the
    fusion, the next robot placed against that part inherits the error, and a later robot
    whose map spans both parts fits neither (a maze, 8 robots: one robot's map covered the
    whole maze and still never matched). So an unplaced robot the fusion rejects is also
    matched against the anchor's map alone, whose frame is exact (``anchor_fallback``), and
    every placed robot is refined again whenever another robot is placed or re-placed, not
    only when its own map grows: the fusion it was placed against has changed.

    Parameters
    ----------
    options : mapping, optional
        ``l_min``, ``l_max`` (fusion clamp), ``occupied_log_odds``, ``free_log_odds`` (cell
        classes used for matching), ``retry_growth`` (global search again once a robot's known
        cells grew by this fraction), ``retry_every`` (or after this many merges),
        ``refine_growth`` (refine a placed robot once its map grew by this fraction),
        ``drop_ratio`` (keep the old transform when a refined score falls below this fraction
        of the accepted score), ``replace_after`` (search globally again after this many such
        collapses in a row; 0: never), ``anchor_fallback`` (match an unplaced robot the fusion
        rejects against the anchor's map alone too), and any
        :class:`~fleetd.core.merging.overlap.OverlapOptions` field.

    Attributes
    ----------
    global_searches : int
        Global searches run so far (each costs up to about a second on 400 x 400 maps).
    replacements : int
        Placed robots moved to a new transform by a later global search.
    """

    name = "overlap"
    uses_start_poses = False
    """The mission builds the robots' maps without their start poses for this merger."""

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        match_fields = {field.name for field in dataclasses.fields(OverlapOptions)}
        options = checked_options("overlap", options, set(_MERGER_OPTIONS) | match_fields)
        settings = {**_MERGER_OPTIONS, **{k: v for k, v in options.items() if k in _MERGER_OPTIONS}}
        self.l_min = float(settings["l_min"])
        self.l_max = float(settings["l_max"])
        self.occupied_log_odds = float(settings["occupied_log_odds"])
        self.free_log_odds = float(settings["free_log_odds"])
        self.retry_growth = float(settings["retry_growth"])
        self.retry_every = int(settings["retry_every"])
        self.refine_growth = float(settings["refine_growth"])
        self.drop_ratio = float(settings["drop_ratio"])
        self.replace_after = int(settings["replace_after"])
        self.anchor_fallback = settings["anchor_fallback"]
        if not isinstance(self.anchor_fallback, bool):
            raise ValueError(
                f"overlap: anchor_fallback must be true or false, got {self.anchor_fallback!r}"
            )
        if not self.free_log_odds < 0.0 < self.occupied_log_odds:
            raise ValueError(
                "overlap: need free_log_odds < 0 < occupied_log_odds, got "
                f"{self.free_log_odds} and {self.occupied_log_odds}"
            )
        if self.retry_every < 1 or self.retry_growth < 0.0 or self.refine_growth < 0.0:
            raise ValueError(
                "overlap: retry_every must be >= 1 and retry_growth, refine_growth >= 0, got "
                f"{self.retry_every}, {self.retry_growth}, {self.refine_growth}"
            )
        if self.replace_after < 0:
            raise ValueError(f"overlap: replace_after must be >= 0, got {self.replace_after}")
        if not 0.0 <= self.drop_ratio <= 1.0:
            raise ValueError(f"overlap: drop_ratio must be in [0, 1], got {self.drop_ratio}")
        self.match_options = OverlapOptions.from_mapping(
            {key: value for key, value in options.items() if key in match_fields}
        )
        self._robots: dict[str, _RobotState] = {}
        self.global_searches = 0
        self.replacements = 0
        self._placements = 0
        """Placements and re-placements so far: the fusion's version, for refinement."""

    def merge(self, maps: Sequence[RobotMap]) -> MergedMap:
        """Fuse the anchor and every robot placed so far; try to place the others.

        Raises
        ------
        ValueError
            With no maps, duplicate robot names or mixed resolutions.
        """
        if not maps:
            raise ValueError("overlap: no robot maps to merge")
        ordered = sorted(maps, key=lambda robot_map: robot_map.name)
        names = [robot_map.name for robot_map in ordered]
        if len(set(names)) != len(names):
            raise ValueError(f"overlap: duplicate robot names in {names}")
        for robot_map in ordered:
            self._robots.setdefault(robot_map.name, _RobotState())
        anchor = self._robots[names[0]]
        anchor.frame, anchor.accepted_score, anchor.score = IDENTITY, 1.0, 1.0
        merged = self._fuse(ordered)
        changed = False
        for robot_map in ordered[1:]:
            state = self._robots[robot_map.name]
            if state.frame is not None:
                changed |= self._refine(robot_map, state, state.frame, ordered, merged)
        placed = sum(self._robots[robot_map.name].frame is not None for robot_map in ordered)
        for robot_map in ordered[1:]:
            state = self._robots[robot_map.name]
            if state.frame is None:
                anchor_map = ordered[0] if self.anchor_fallback and placed > 1 else None
                changed |= self._search(robot_map, state, merged, anchor_map)
        if changed:
            merged = self._fuse(ordered)
        scores = {name: self._robots[name].score for name in names}
        return dataclasses.replace(merged, scores=scores)

    # -- steps ----------------------------------------------------------------------------------

    def _fuse(self, ordered: list[RobotMap]) -> MergedMap:
        placed = [
            dataclasses.replace(robot_map, frame_in_world=self._robots[robot_map.name].frame)
            for robot_map in ordered
            if self._robots[robot_map.name].frame is not None
        ]
        return fuse_log_odds(placed, l_min=self.l_min, l_max=self.l_max)

    def _masks(self, grid: RobotMap | MergedMap) -> GridMasks:
        """Matching masks of a robot's map or of a fusion."""
        return GridMasks.from_log_odds(
            grid.log_odds,
            grid.observed,
            grid.spec,
            occupied_log_odds=self.occupied_log_odds,
            free_log_odds=self.free_log_odds,
        )

    def _search(
        self,
        robot_map: RobotMap,
        state: _RobotState,
        merged: MergedMap,
        anchor_map: RobotMap | None = None,
    ) -> bool:
        """Global search for an unplaced robot when its map grew enough or it waited enough:
        against the fusion, then (when given) against the anchor's map alone."""
        known = int(robot_map.observed.sum())
        state.calls_since_search += 1
        due = (
            state.searched_known == 0
            or known >= (1.0 + self.retry_growth) * state.searched_known
            or state.calls_since_search >= self.retry_every
        )
        if not due:
            return False
        state.searched_known, state.calls_since_search = max(known, 1), 0
        result = self._global_match(robot_map, merged)
        if not result.accepted and anchor_map is not None:
            alone = self._global_match(robot_map, anchor_map)
            if alone.accepted:
                logger.info(
                    "overlap: %s fits the anchor %s (score %.3f) but not the fusion (score "
                    "%.3f): the other placements disagree with it",
                    robot_map.name,
                    anchor_map.name,
                    alone.score,
                    result.score,
                )
                result = alone
        state.score = result.score
        if not result.accepted or result.frame is None:
            logger.debug(
                "overlap: %s not placed yet (score %.3f, rival %.3f, overlap %d cells)",
                robot_map.name,
                result.score,
                result.second_score,
                result.overlap_cells,
            )
            return False
        state.frame, state.accepted_score = result.frame, result.score
        self._placements += 1
        state.refined_known, state.refined_epoch = known, self._placements
        logger.info(
            "overlap: placed %s at (%.3f m, %.3f m, %.2f deg), score %.3f, rival %.3f",
            robot_map.name,
            result.frame.x,
            result.frame.y,
            math.degrees(result.frame.theta),
            result.score,
            result.second_score,
        )
        return True

    def _refine(
        self,
        robot_map: RobotMap,
        state: _RobotState,
        frame: Pose2D,
        ordered: list[RobotMap],
        merged: MergedMap,
    ) -> bool:
        """Local search around a placed robot's ``frame``, against the other placed robots, when
        its map grew enough or another robot was placed since its last refinement."""
        known = int(robot_map.observed.sum())
        grown = known >= (1.0 + self.refine_growth) * state.refined_known
        if not grown and state.refined_epoch == self._placements:
            return False
        state.refined_known, state.refined_epoch = known, self._placements
        others = [
            (other, placed)
            for other in ordered
            if other.name != robot_map.name
            and (placed := self._robots[other.name].frame) is not None
        ]
        reference = self._others_masks(others, merged.spec, robot_map, frame)
        if reference is None:
            return False
        result = refine_transform(
            reference, self._masks(robot_map), frame, options=self.match_options
        )
        if result.frame is None or result.score < self.drop_ratio * state.accepted_score:
            state.collapses += 1
            # said once until the placement fits again, not at every refinement
            log = logger.debug if state.contradicted else logger.warning
            state.contradicted = True
            log(
                "overlap: refining %s scored %.3f, far below its accepted %.3f; keeping the "
                "accepted transform",
                robot_map.name,
                result.score,
                state.accepted_score,
            )
            if self.replace_after and state.collapses >= self.replace_after:
                return self._replace(robot_map, state, ordered, result.score)
            return False
        state.collapses, state.contradicted = 0, False
        state.score = result.score
        if result.frame == state.frame:
            return False
        state.frame = result.frame
        return True

    def _replace(
        self, robot_map: RobotMap, state: _RobotState, ordered: list[RobotMap], score: float
    ) -> bool:
        """Search globally again for a placed robot whose refinements keep collapsing, against
        the other placed robots only; move it if the search accepts a transform."""
        others = [other for other in ordered if other.name != robot_map.name]
        result = self._global_match(robot_map, self._fuse(others))
        state.collapses = 0
        if not result.accepted or result.frame is None or result.score <= score:
            logger.debug(
                "overlap: %s kept where it was: a new search scored %.3f (rival %.3f)",
                robot_map.name,
                result.score,
                result.second_score,
            )
            return False
        old = state.frame
        assert old is not None
        state.accepted_score = state.score = result.score
        same_m = self.match_options.distinct_cells * robot_map.spec.resolution
        same_rad = math.radians(self.match_options.distinct_deg)
        if old.within(result.frame, same_m, same_rad):
            return False  # found again where it was: the placement stands
        state.frame, state.contradicted = result.frame, False
        self.replacements += 1
        self._placements += 1
        state.refined_epoch = self._placements
        logger.warning(
            "overlap: re-placed %s from (%.3f m, %.3f m, %.2f deg) to (%.3f m, %.3f m, %.2f deg), "
            "score %.3f, rival %.3f: the maps no longer fitted the old placement (score %.3f)",
            robot_map.name,
            old.x,
            old.y,
            math.degrees(old.theta),
            result.frame.x,
            result.frame.y,
            math.degrees(result.frame.theta),
            result.score,
            result.second_score,
            score,
        )
        return True

    def _global_match(self, robot_map: RobotMap, reference_map: MergedMap) -> MatchResult:
        """Global search for ``robot_map`` in ``reference_map``."""
        self.global_searches += 1
        return estimate_transform(
            self._masks(reference_map), self._masks(robot_map), options=self.match_options
        )

    def _others_masks(
        self,
        others: list[tuple[RobotMap, Pose2D]],
        spec: GridSpec,
        robot_map: RobotMap,
        frame: Pose2D,
    ) -> GridMasks | None:
        """Masks of the fusion of ``others`` (maps with their frames) on the part of ``spec``
        near the robot's map placed at ``frame``."""
        window = _window(spec, transformed_bounds(robot_map.spec, frame), margin_m=1.0)
        if window is None or not others:
            return None
        rows, cols = window
        sub_spec = GridSpec(
            spec.resolution,
            spec.origin_x + cols.start * spec.resolution,
            spec.origin_y + rows.start * spec.resolution,
            cols.stop - cols.start,
            rows.stop - rows.start,
        )
        log_odds, observed = fuse_warped(
            [plan_warp(other.spec, placed, sub_spec) for other, placed in others],
            [(other.log_odds, other.observed) for other, _ in others],
            sub_spec.shape,
            self.l_min,
            self.l_max,
        )
        return GridMasks.from_log_odds(
            log_odds,
            observed,
            sub_spec,
            occupied_log_odds=self.occupied_log_odds,
            free_log_odds=self.free_log_odds,
        )


def _window(
    spec: GridSpec, bounds: tuple[float, float, float, float], margin_m: float
) -> tuple[slice, slice] | None:
    """Rows and columns of ``spec`` covering ``bounds`` (m) grown by ``margin_m``."""
    res = spec.resolution
    x_min, x_max, y_min, y_max = bounds
    col0 = max(0, math.floor((x_min - margin_m - spec.origin_x) / res))
    col1 = min(spec.width, math.ceil((x_max + margin_m - spec.origin_x) / res))
    row0 = max(0, math.floor((y_min - margin_m - spec.origin_y) / res))
    row1 = min(spec.height, math.ceil((y_max + margin_m - spec.origin_y) / res))
    if row1 <= row0 or col1 <= col0:
        return None
    return slice(row0, row1), slice(col0, col1)


@hookimpl
def fleetd_register_mergers(register):
    """Register the `overlap` merger."""
    register("overlap", OverlapMerger)
