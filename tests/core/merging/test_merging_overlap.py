"""Overlap-based transform estimation between maps with unknown relative poses."""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.overlap import (
    OverlapOptions,
    estimate_transform,
    refine_transform,
    score_transform,
)
from fleetd.core.merging.overlap_score import (
    FREE_NEAR,
    FREE_SURE,
    OCCUPIED,
    UNKNOWN,
    GridMasks,
    build_level,
    crop_to_known,
    face_angles,
    label_counts,
    without_isolated_cells,
)
from fleetd.core.world import generate_world

RES = 0.05
CELLS = 200


@cache
def observable_world(kind: str, seed: int):
    """(occupied, free, spec) a lidar could see: free space and wall surfaces (2 cells deep)."""
    world = generate_world(kind, size_m=24.0, seed=seed, resolution=RES)
    free = world.free_mask()
    surface = ndimage.binary_dilation(free, structure=np.ones((3, 3), bool), iterations=2)
    return world.occupied_mask() & surface, free, world.spec


def cut(world, frame_in_world: Pose2D, noise: float = 0.0, seed: int = 0) -> GridMasks:
    """A CELLS x CELLS map in a frame at ``frame_in_world`` (frame origin at the map centre),
    nearest-neighbour resampled from the world, passed through log-odds like a real map."""
    occupied, free, world_spec = world
    half = CELLS * RES / 2.0
    spec = GridSpec(RES, -half, -half, CELLS, CELLS)
    rows, cols = np.indices(spec.shape)
    x, y = spec.cell_to_world(rows.ravel(), cols.ravel())
    xy = frame_in_world.transform_points(np.column_stack((x, y)))
    world_rows, world_cols = world_spec.world_to_cell(xy[:, 0], xy[:, 1])
    inside = world_spec.contains(world_rows, world_cols)
    map_occupied = np.zeros(xy.shape[0], bool)
    map_free = np.zeros(xy.shape[0], bool)
    map_occupied[inside] = occupied[world_rows[inside], world_cols[inside]]
    map_free[inside] = free[world_rows[inside], world_cols[inside]]
    if noise:
        known = np.flatnonzero(map_occupied | map_free)
        flip = np.random.default_rng(seed).choice(known, round(noise * known.size), replace=False)
        map_occupied[flip], map_free[flip] = ~map_occupied[flip], ~map_free[flip]
    observed = (map_occupied | map_free).reshape(spec.shape)
    log_odds = np.where(map_occupied, 2.0, -1.0).astype(np.float32).reshape(spec.shape)
    log_odds[~observed] = 0.0
    return GridMasks.from_log_odds(log_odds, observed, spec)


def errors(estimate: Pose2D, truth: Pose2D) -> tuple[float, float]:
    """Rotation error (deg) and the translation error (cells) at the moving map's centre."""
    rotation = abs(math.degrees(math.remainder(estimate.theta - truth.theta, 2 * math.pi)))
    return rotation, math.hypot(estimate.x - truth.x, estimate.y - truth.y) / RES


def overlap_fraction(truth: Pose2D) -> float:
    half = CELLS * RES / 2.0
    u = np.linspace(-half, half, 50)
    x, y = np.meshgrid(u, u)
    moved = truth.transform_points(np.column_stack((x.ravel(), y.ravel())))
    return float((np.abs(moved) < half).all(axis=1).mean())


REFERENCE_IN_WORLD = Pose2D(-2.0, -1.5, 0.3)
CASES = [
    ("office", 1, Pose2D(3.0, 1.5, math.radians(37.0))),
    ("maze", 2, Pose2D(-2.5, 2.5, math.radians(128.0))),
    ("warehouse", 3, Pose2D(1.0, -3.0, math.radians(215.0))),
    ("cave", 4, Pose2D(-3.0, -1.5, math.radians(301.0))),
]


def pair(kind, seed, truth, noise=0.0):
    world = observable_world(kind, seed)
    reference = cut(world, REFERENCE_IN_WORLD, noise, seed=1)
    moving = cut(world, REFERENCE_IN_WORLD.compose(truth), noise, seed=2)
    return reference, moving


@pytest.mark.parametrize(("kind", "seed", "truth"), CASES, ids=[c[0] for c in CASES])
def test_recovers_a_known_rigid_transform_on_generated_worlds(kind, seed, truth):
    assert 0.3 < overlap_fraction(truth) < 0.7
    reference, moving = pair(kind, seed, truth)
    result = estimate_transform(reference, moving)
    assert result.accepted, result
    rotation, translation = errors(result.frame, truth)
    assert rotation < 2.0 and translation < 4.0, (rotation, translation)
    assert result.score >= OverlapOptions().min_score
    assert result.score >= OverlapOptions().min_ratio * result.second_score
    assert result.overlap_cells >= OverlapOptions().min_overlap_cells
    assert result.candidates_scored > 100_000


def test_the_frame_maps_moving_coordinates_into_the_reference_frame():
    kind, seed, truth = CASES[0]
    reference, moving = pair(kind, seed, truth)
    result = estimate_transform((reference.occupied, reference.free, reference.spec), moving)
    rows, cols = np.nonzero(moving.occupied)
    xy = np.column_stack(moving.spec.cell_to_world(rows, cols))
    ref_rows, ref_cols = reference.spec.world_to_cell(*result.frame.transform_points(xy).T)
    inside = reference.spec.contains(ref_rows, ref_cols)
    near = ndimage.binary_dilation(reference.occupied, structure=np.ones((3, 3), bool))
    known = reference.occupied | reference.free
    on_known = inside.copy()
    on_known[inside] = known[ref_rows[inside], ref_cols[inside]]
    landed = near[ref_rows[on_known], ref_cols[on_known]]
    assert on_known.sum() > 500
    assert landed.mean() > 0.97


def test_one_percent_cell_noise_still_recovers_the_transform():
    kind, seed, truth = CASES[1]
    reference, moving = pair(kind, seed, truth, noise=0.01)
    result = estimate_transform(reference, moving)
    assert result.accepted
    rotation, translation = errors(result.frame, truth)
    assert rotation < 2.0 and translation < 4.0


@pytest.mark.parametrize(
    ("first", "second"),
    [(("office", 1), ("cave", 5)), (("maze", 2), ("maze", 6)), (("warehouse", 3), ("office", 7))],
)
def test_maps_of_unrelated_worlds_are_not_accepted(first, second):
    reference = cut(observable_world(*first), REFERENCE_IN_WORLD)
    moving = cut(observable_world(*second), Pose2D(1.0, 2.0, 1.0))
    result = estimate_transform(reference, moving)
    assert not result.accepted, result


def test_maps_too_small_to_match_get_no_estimate_rather_than_the_identity():
    reference, moving = pair(*CASES[0])
    tiny = np.zeros(moving.spec.shape, bool)
    tiny_free = tiny.copy()
    tiny_free[100:110, 100:110] = True
    result = estimate_transform(reference, (tiny, tiny_free, moving.spec))
    assert result.frame is None and not result.accepted and result.score == 0.0


def test_refinement_converges_from_a_nearby_transform():
    kind, seed, truth = CASES[0]
    reference, moving = pair(kind, seed, truth)
    off = Pose2D(truth.x + 3 * RES, truth.y - 3 * RES, truth.theta + math.radians(1.5))
    result = refine_transform(reference, moving, off)
    assert result.accepted and result.second_score == 0.0
    rotation, translation = errors(result.frame, truth)
    assert rotation < 0.5 and translation < 1.5, (rotation, translation)


def _recorded_masks(data: np.lib.npyio.NpzFile, tag: str) -> GridMasks:
    resolution, origin_x, origin_y, width, height = data[f"{tag}_spec"]
    spec = GridSpec(float(resolution), float(origin_x), float(origin_y), int(width), int(height))
    count = spec.width * spec.height

    def mask(name: str) -> np.ndarray:
        return np.unpackbits(data[f"{tag}_{name}"], count=count).astype(bool).reshape(spec.shape)

    return GridMasks(mask("occupied"), mask("free"), spec)


def test_refinement_never_ends_below_the_transform_it_started_from():
    # recorded in `fleetd explore --world maze --robots 4 --merger overlap` at 190 s: bot2's
    # map and the fusion of the other three near it; its stages, coarse level first, walked
    # from the true transform (0.94) to one 1 deg off scoring 0.82
    with np.load(Path(__file__).parents[2] / "data" / "merging" / "maze_refine_pair.npz") as data:
        reference, moving = _recorded_masks(data, "reference"), _recorded_masks(data, "moving")
        truth = Pose2D(*(float(v) for v in data["true_frame"]))
    start = score_transform(reference, moving, truth)
    assert start.score > 0.9
    result = refine_transform(reference, moving, truth)
    assert result.score >= start.score
    rotation, translation = errors(result.frame, truth)
    assert rotation < 0.5 and translation < 2.0, (rotation, translation)


def test_the_score_prefers_the_true_transform_over_a_shifted_one():
    kind, seed, truth = CASES[3]
    reference, moving = pair(kind, seed, truth)
    right = score_transform(reference, moving, truth)
    shifted = score_transform(reference, moving, Pose2D(truth.x + 0.5, truth.y, truth.theta))
    assert right.score > 0.95 and right.consistency > 0.98
    assert shifted.score < 0.5 * right.score
    assert right.evidence > 3 * shifted.evidence
    assert 0.0 <= shifted.score <= 1.0


def test_maps_of_different_resolution_are_refused():
    reference, moving = pair(*CASES[0])
    coarse = GridSpec(0.1, 0.0, 0.0, CELLS, CELLS)
    with pytest.raises(ValueError, match="different resolutions"):
        estimate_transform(reference, (moving.occupied, moving.free, coarse))


def test_masks_must_match_their_spec():
    with pytest.raises(ValueError, match="spec's shape"):
        GridMasks(np.zeros((3, 4), bool), np.zeros((3, 4), bool), GridSpec(RES, 0, 0, 3, 4))


def test_options_are_validated_and_unknown_keys_named():
    with pytest.raises(ValueError, match="min_ratio"):
        OverlapOptions(min_ratio=0.5)
    with pytest.raises(ValueError, match="coarse_step_deg"):
        OverlapOptions(coarse_step_deg=0.0)
    with pytest.raises(ValueError, match="'min_scroe'"):
        OverlapOptions.from_mapping({"min_scroe": 0.5})
    assert OverlapOptions.from_mapping({"candidates": "4"}).candidates == 4


def test_levels_ignore_single_noise_cells_and_label_the_tolerance_bands():
    spec = GridSpec(RES, 0.0, 0.0, 8, 8)
    occupied = np.zeros((8, 8), bool)
    occupied[1, 1] = True  # one noisy cell in the first 4 x 4 block
    occupied[4:6, 6] = True  # a wall piece of two cells in the last block
    free = ~occupied
    level = build_level(GridMasks(occupied, free, spec), 4)
    assert level.spec == GridSpec(0.2, 0.0, 0.0, 2, 2)
    assert level.occupied.tolist() == [[False, False], [False, True]]
    assert level.labels[1, 1] == OCCUPIED
    assert level.labels[0, 0] == FREE_NEAR  # free, but next to the occupied block
    full = build_level(GridMasks(occupied, free, spec), 1)
    assert full.labels[7, 0] == FREE_SURE and full.labels[4, 6] == OCCUPIED
    points = np.array([[6.5 * RES, 4.5 * RES], [0.5 * RES, 7.5 * RES], [-1.0, 0.0]])
    counts, faced = label_counts(full, points)
    assert counts.tolist() == [1, 1, 0, 1] and faced == 0
    assert UNKNOWN == 0


def test_isolated_occupied_cells_are_dropped_and_unknown_margins_cut():
    spec = GridSpec(RES, 1.0, 2.0, 10, 10)
    occupied = np.zeros((10, 10), bool)
    free = np.zeros((10, 10), bool)
    free[2:6, 3:8] = True
    occupied[4, 4] = True  # lone speckle
    occupied[2, 6:8] = True  # a wall of two cells
    cleaned = without_isolated_cells(GridMasks(occupied, free, spec))
    assert not cleaned.occupied[4, 4] and cleaned.occupied[2, 6:8].all()
    cropped = crop_to_known(cleaned)
    assert cropped.spec == GridSpec(RES, 1.0 + 3 * RES, 2.0 + 2 * RES, 5, 4)
    assert cropped.known_cells == cleaned.known_cells


def _wall_seen_from(side: int) -> GridMasks:
    """A 3-cell thick wall along y (columns 20-22) seen from the left (side -1) or the right
    (+1): its near face occupied, the free space on that side, the rest unknown."""
    spec = GridSpec(RES, 0.0, 0.0, 43, 40)
    occupied = np.zeros(spec.shape, bool)
    free = np.zeros(spec.shape, bool)
    if side < 0:
        occupied[:, 20], free[:, :20] = True, True
    else:
        occupied[:, 22], free[:, 23:] = True, True
    return GridMasks(occupied, free, spec)


def test_wall_faces_look_towards_the_free_space_beside_them():
    left, right = _wall_seen_from(-1), _wall_seen_from(+1)
    assert np.allclose(face_angles(left.occupied, left.free)[5:-5, 20], math.pi)
    assert np.allclose(face_angles(right.occupied, right.free)[5:-5, 22], 0.0)
    # a one-cell wall with free space on both sides has no clear face
    both = GridMasks(left.occupied, ~left.occupied, left.spec)
    assert np.isnan(face_angles(both.occupied, both.free)[5:-5, 20]).all()


def test_the_two_faces_of_one_wall_do_not_agree():
    # Two robots on either side of a wall map its two faces 2 cells apart. Shifted by the
    # wall's thickness one face lies on the other and no free cell contradicts it (each map's
    # free space lands on the other's unknown); only the faces' directions tell them apart.
    left, right = _wall_seen_from(-1), _wall_seen_from(+1)
    shifted = Pose2D(2 * RES, 0.0, 0.0)
    # the walls are too small for the overlap thresholds: score with none
    options = OverlapOptions(min_overlap_cells=1, min_occupied_cells=1)
    alias = score_transform(right, left, shifted, options=options)
    assert alias.consistency == 0.0 and alias.score == 0.0
    # the same face seen by both maps still agrees
    same = score_transform(left, left, Pose2D(0.0, 0.0, 0.0), options=options)
    assert same.consistency == 1.0
    # and so does a face turned with its map: the left map turned by 180 deg about the wall
    turned = Pose2D(42 * RES + RES, 40 * RES, math.pi)
    flipped = score_transform(right, left, turned, options=options)
    assert flipped.consistency > 0.9, flipped


def test_a_shift_by_a_wall_thickness_is_not_taken_for_a_match():
    # recorded in `fleetd explore --robots 8 --merger overlap --seed 9` at 109.5 s: bot7's map
    # and the fusion of the robots placed before it. bot7 saw the other faces of walls the
    # fusion holds; the search accepted a transform 0.16 m off (score 0.88, every "hit" a
    # face laid on the opposite face), and bot7 ended 0.48 m off after the robots placed next
    # to it. The true transform has too little common wall to be accepted yet.
    path = Path(__file__).parents[2] / "data" / "merging" / "office_faces_pair.npz"
    with np.load(path) as data:
        reference, moving = _recorded_masks(data, "reference"), _recorded_masks(data, "moving")
        truth = Pose2D(*(float(v) for v in data["true_frame"]))
        aliased = Pose2D(*(float(v) for v in data["accepted_frame"]))
    assert score_transform(reference, moving, aliased).consistency < 0.3
    result = estimate_transform(reference, moving)
    if result.accepted:
        rotation, translation = errors(result.frame, truth)
        assert rotation < 0.5 and translation < 2.0, (rotation, translation)
