"""The `overlap` merger on lidar-built maps whose start poses it is not told."""

from __future__ import annotations

import itertools
import logging
import math
from functools import cache

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.geometry import Pose2D
from fleetd.core.mapping import LogOddsMap
from fleetd.core.merging.maps import RobotMap
from fleetd.core.world import generate_world
from plugins_builtin.overlap_merger import OverlapMerger, fleetd_register_mergers

RES = 0.05
RANGE_MIN, RANGE_MAX = 0.12, 3.5
ANGLES = np.linspace(-math.pi, math.pi, 360, endpoint=False)


@cache
def world(kind: str, seed: int):
    grid = generate_world(kind, size_m=16.0, seed=seed, resolution=RES)
    occupied = grid.occupied_mask()
    clearance = ndimage.distance_transform_edt(~occupied) * RES
    return occupied, grid.spec, clearance


def cast(occupied, spec, pose: Pose2D) -> np.ndarray:
    """(360,) ranges (m): every beam marched in quarter-cell steps to the first occupied cell."""
    steps = np.arange(1, int(RANGE_MAX / (RES / 4)) + 1) * (RES / 4)
    angles = pose.theta + ANGLES
    x = pose.x + np.cos(angles)[:, None] * steps
    y = pose.y + np.sin(angles)[:, None] * steps
    rows, cols = spec.world_to_cell(x, y)
    inside = spec.contains(rows, cols)
    blocked = np.ones(rows.shape, bool)
    blocked[inside] = occupied[rows[inside], cols[inside]]
    first = np.argmax(blocked, axis=1)
    return np.where(blocked.any(axis=1), steps[first], np.inf)


def drive(kind, seed, start: Pose2D, centre, radius_m, scans, rng) -> LogOddsMap:
    """A robot's map in its own frame (origin = start) from scans at poses around ``centre``."""
    occupied, spec, clearance = world(kind, seed)
    rows, cols = np.nonzero(clearance > 0.3)
    x, y = spec.cell_to_world(rows, cols)
    near = np.flatnonzero(np.hypot(x - centre[0], y - centre[1]) < radius_m)
    mapper = LogOddsMap(RES)
    to_map = start.inverse()
    for index in rng.choice(near, size=scans, replace=False):
        pose = Pose2D(float(x[index]), float(y[index]), float(rng.uniform(-math.pi, math.pi)))
        ranges = cast(occupied, spec, pose) + rng.normal(0.0, 0.01, ANGLES.size)
        mapper.integrate_scan(to_map.compose(pose), ranges, ANGLES, RANGE_MIN, RANGE_MAX)
    return mapper


def robot_map(name: str, mapper: LogOddsMap) -> RobotMap:
    return RobotMap(name, mapper.log_odds.copy(), mapper.observed.copy(), mapper.spec, None)


START0 = Pose2D(-3.0, -2.0, 0.4)
START1 = Pose2D(1.5, 1.0, 2.2)
TRUTH1 = START0.inverse().compose(START1)


@cache
def office_maps(scans: int) -> tuple[RobotMap, RobotMap]:
    """bot0 and bot1 exploring overlapping parts of one office, ``scans`` scans each."""
    bot0 = drive("office", 3, START0, (-2.0, -1.0), 4.0, scans, np.random.default_rng(10))
    bot1 = drive("office", 3, START1, (0.5, 0.5), 4.0, scans, np.random.default_rng(11))
    return robot_map("bot0", bot0), robot_map("bot1", bot1)


@cache
def stranger(scans: int = 60, radius_m: float = 5.0) -> RobotMap:
    """A robot in another building altogether."""
    rng = np.random.default_rng(12)
    mapper = drive("cave", 5, Pose2D(0, 0, 0), (0.0, 0.0), radius_m, scans, rng)
    return robot_map("bot2", mapper)


def errors(estimate: Pose2D, truth: Pose2D) -> tuple[float, float]:
    rotation = abs(math.degrees(math.remainder(estimate.theta - truth.theta, 2 * math.pi)))
    return rotation, math.hypot(estimate.x - truth.x, estimate.y - truth.y) / RES


def test_the_first_robot_anchors_and_the_second_is_placed_where_it_started():
    bot0, bot1 = office_maps(60)
    merged = OverlapMerger().merge([bot1, bot0])
    assert merged.frames["bot0"] == Pose2D(0.0, 0.0, 0.0)
    rotation, translation = errors(merged.frames["bot1"], TRUTH1)
    assert rotation < 2.0 and translation < 4.0, (rotation, translation)
    assert merged.scores["bot0"] == 1.0 and merged.scores["bot1"] >= 0.5
    # The fused map holds both robots' cells: more observed than either alone.
    assert merged.observed.sum() > max(bot0.observed.sum(), bot1.observed.sum()) * 1.2


def test_an_unmatched_robot_is_never_placed_and_explores_alone():
    bot0, bot1 = office_maps(60)
    merger = OverlapMerger({"retry_every": 1})
    for _ in range(3):
        merged = merger.merge([bot0, bot1, stranger()])
        assert "bot2" not in merged.frames
        assert set(merged.frames) == {"bot0", "bot1"}
        assert "bot2" in merged.scores  # its latest (rejected) score is still reported
    # bot1 once, then bot2 on every call (retry_every=1), from the second call on (two robots
    # placed) against the anchor alone as well
    assert merger.global_searches == 1 + 3 + 2


def test_global_search_waits_for_growth_or_the_retry_period():
    bot0, _ = office_maps(60)
    merger = OverlapMerger({"retry_every": 3, "retry_growth": 0.2})
    for _ in range(7):
        merged = merger.merge([bot0, stranger()])
        assert set(merged.frames) == {"bot0"}
    assert merger.global_searches == 3  # calls 1, 4 and 7


def test_refinement_keeps_the_transform_stable_as_the_maps_grow():
    merger = OverlapMerger()
    frames = []
    for scans in (40, 60, 80):
        merged = merger.merge(list(office_maps(scans)))
        frames.append(merged.frames["bot1"])
    for frame in frames:
        rotation, translation = errors(frame, TRUTH1)
        assert rotation < 1.0 and translation < 2.5, (rotation, translation)
    for before, after in itertools.pairwise(frames):
        rotation, translation = errors(after, before)
        assert rotation < 0.75 and translation < 2.0


def test_an_accepted_transform_survives_a_refinement_that_collapses(caplog):
    bot0, bot1 = office_maps(60)
    merger = OverlapMerger()
    placed = merger.merge([bot0, bot1]).frames["bot1"]
    # bot1's map suddenly shows another building (and has grown, so a refinement runs).
    wrong = stranger(120)
    impostor = RobotMap("bot1", wrong.log_odds, wrong.observed, wrong.spec, None)
    assert impostor.observed.sum() > 1.05 * bot1.observed.sum()
    with caplog.at_level(logging.WARNING, logger="plugins_builtin.overlap_merger"):
        merged = merger.merge([bot0, impostor])
    assert merged.frames["bot1"] == placed
    assert "keeping the accepted transform" in caplog.text
    # collapsing again triggers a new global search, which finds nothing: it stays put
    wrong = stranger(160, 6.5)
    impostor = RobotMap("bot1", wrong.log_odds, wrong.observed, wrong.spec, None)
    searches = merger.global_searches
    assert merger.merge([bot0, impostor]).frames["bot1"] == placed
    assert merger.global_searches == searches + 1
    assert merger.replacements == 0


FOOLED_START = Pose2D(0.5, -1.5, -1.0)


def test_a_placement_the_growing_maps_contradict_is_searched_again_and_corrected(caplog):
    # bot1's first map looks like a piece of bot0's area (as a warehouse's aisles look alike),
    # so it is placed there; its real surroundings, seen later, do not fit that placement
    bot0, _ = office_maps(60)
    rng = np.random.default_rng(13)
    fooled = robot_map("bot1", drive("office", 3, FOOLED_START, (-2.0, -1.0), 3.0, 30, rng))
    merger = OverlapMerger()
    placed = merger.merge([bot0, fooled]).frames["bot1"]
    rotation, translation = errors(placed, START0.inverse().compose(FOOLED_START))
    assert rotation < 2.0 and translation < 4.0, (rotation, translation)
    with caplog.at_level(logging.WARNING, logger="plugins_builtin.overlap_merger"):
        for scans, radius_m in ((120, 4.0), (160, 5.0)):
            rng = np.random.default_rng(scans)
            real = drive("office", 3, START1, (0.5, 0.5), radius_m, scans, rng)
            merged = merger.merge([bot0, robot_map("bot1", real)])
    assert merger.replacements == 1
    assert "re-placed bot1" in caplog.text
    rotation, translation = errors(merged.frames["bot1"], TRUTH1)
    assert rotation < 2.0 and translation < 4.0, (rotation, translation)
    assert merged.scores["bot1"] >= 0.8


START2 = Pose2D(-0.5, -0.5, -2.0)


def test_a_robot_the_fusion_rejects_is_placed_against_the_anchor_alone(caplog):
    bot0, bot1 = office_maps(60)
    bot2 = robot_map("bot2", drive("office", 3, START2, (-0.5, -0.2), 3.5, 60, rng(14)))
    # bot1 is placed, then its map goes bad where bot2 will look: walls every 0.5 m across
    # free space (as the walls of a robot placed a few degrees off cross the others' rooms)
    strict = OverlapMerger({"anchor_fallback": False})
    merger = OverlapMerger()
    for each in (strict, merger):
        assert "bot1" in each.merge([bot0, bot1]).frames
    log_odds = bot1.log_odds.copy()
    phantom = (np.indices(log_odds.shape)[1] % 10 == 0) & bot1.observed & (log_odds < 0.0)
    log_odds[phantom] = 3.5
    bad = RobotMap("bot1", log_odds, bot1.observed, bot1.spec, None)
    assert "bot2" not in strict.merge([bot0, bad, bot2]).frames
    with caplog.at_level(logging.INFO, logger="plugins_builtin.overlap_merger"):
        merged = merger.merge([bot0, bad, bot2])
    assert "fits the anchor bot0" in caplog.text
    rotation, translation = errors(merged.frames["bot2"], START0.inverse().compose(START2))
    assert rotation < 2.0 and translation < 4.0, (rotation, translation)


def test_every_placed_robot_is_refined_again_when_another_is_placed():
    bot0, bot1 = office_maps(60)
    bot2 = robot_map("bot2", drive("office", 3, START2, (-0.5, -0.2), 3.5, 60, rng(14)))
    merger = OverlapMerger()
    merger.merge([bot0, bot1])
    state = merger._robots["bot1"]
    merger.merge([bot0, bot1])  # nothing grew, nobody new: no refinement
    assert state.refined_epoch == merger._placements
    merger.merge([bot0, bot1, bot2])  # bot2 is placed
    assert "bot2" in merger.merge([bot0, bot1, bot2]).frames  # and bot1 refined against it
    assert state.refined_epoch == merger._placements == 2


def rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def test_options_are_checked_and_unknown_ones_named():
    with pytest.raises(ValueError, match="'retry_evry'"):
        OverlapMerger({"retry_evry": 3})
    with pytest.raises(ValueError, match="min_ratio"):
        OverlapMerger({"min_ratio": 0.1})
    with pytest.raises(ValueError, match="drop_ratio"):
        OverlapMerger({"drop_ratio": 2.0})
    with pytest.raises(ValueError, match="replace_after"):
        OverlapMerger({"replace_after": -1})
    with pytest.raises(ValueError, match="anchor_fallback must be true or false, got 'no'"):
        OverlapMerger({"anchor_fallback": "no"})
    assert OverlapMerger({"candidates": 4, "l_max": 3.0}).match_options.candidates == 4


def test_merge_refuses_no_maps_and_duplicate_names():
    bot0, _ = office_maps(60)
    with pytest.raises(ValueError, match="no robot maps"):
        OverlapMerger().merge([])
    with pytest.raises(ValueError, match="duplicate"):
        OverlapMerger().merge([bot0, bot0])


def test_registers_under_its_name():
    registered = {}
    fleetd_register_mergers(lambda name, factory: registered.setdefault(name, factory))
    assert registered == {"overlap": OverlapMerger}
    assert OverlapMerger().name == "overlap"
