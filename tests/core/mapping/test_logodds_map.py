"""Tests for the log-odds occupancy map, including accuracy against a ground-truth world."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.mapping import LogOddsMap, ScanError

RES = 0.05
ANGLES = np.linspace(-math.pi, math.pi, 360, endpoint=False)


def ground_truth_world() -> tuple[np.ndarray, GridSpec]:
    """A 10 m x 8 m two-room flat with a corridor, doors and furniture; True = occupied."""
    spec = GridSpec(RES, -5.0, -4.0, 200, 160)
    occupied = np.zeros(spec.shape, dtype=bool)
    occupied[:3, :] = occupied[-3:, :] = True
    occupied[:, :3] = occupied[:, -3:] = True
    occupied[:, 98:101] = True  # wall between the west and east halves at x = -0.1..0.05 m
    occupied[70:90, 98:101] = False  # 1 m door
    occupied[100:103, 101:] = True  # east half: wall between a room (north) and a corridor
    occupied[100:103, 150:170] = False  # its door
    occupied[40:55, 30:60] = True  # a table in the west room
    occupied[125:140, 120:128] = True  # a shelf in the north-east room
    occupied[20:28, 160:185] = True  # a bench in the corridor
    return occupied, spec


def cast_scan(occupied: np.ndarray, spec: GridSpec, pose: Pose2D, range_max: float) -> np.ndarray:
    """Exact grid ray casting: distance (m) to the first occupied cell, inf without one.

    All grid-line crossings of all beams are computed at once, sorted by distance, and the
    first crossing that enters an occupied cell gives the range.
    """
    theta = pose.theta + ANGLES
    dx, dy = np.cos(theta), np.sin(theta)
    u0, v0 = (pose.x - spec.origin_x) / RES, (pose.y - spec.origin_y) / RES
    steps = int(range_max / RES) + 2
    k = np.arange(steps)
    with np.errstate(divide="ignore", invalid="ignore"):
        step_x, step_y = np.sign(dx), np.sign(dy)
        first_x = np.where(step_x > 0, math.floor(u0) + 1, math.floor(u0))
        first_y = np.where(step_y > 0, math.floor(v0) + 1, math.floor(v0))
        t_x = (first_x[:, None] + k * step_x[:, None] - u0) / dx[:, None]
        t_y = (first_y[:, None] + k * step_y[:, None] - v0) / dy[:, None]
    t_x[~np.isfinite(t_x)] = np.inf
    t_y[~np.isfinite(t_y)] = np.inf
    t = np.concatenate((t_x, t_y), axis=1)
    is_x = np.concatenate((np.ones_like(t_x, bool), np.zeros_like(t_y, bool)), axis=1)
    order = np.argsort(t, axis=1, kind="stable")
    t = np.take_along_axis(t, order, axis=1)
    is_x = np.take_along_axis(is_x, order, axis=1)
    cols = math.floor(u0) + np.cumsum(is_x * step_x[:, None], axis=1).astype(int)
    rows = math.floor(v0) + np.cumsum(~is_x * step_y[:, None], axis=1).astype(int)
    rows = np.clip(rows, 0, spec.height - 1)
    cols = np.clip(cols, 0, spec.width - 1)
    blocked = occupied[rows, cols] & (t * RES < range_max)
    first = np.argmax(blocked, axis=1)
    ranges = t[np.arange(ANGLES.size), first] * RES
    return np.where(blocked.any(axis=1), ranges, np.inf)


def survey_poses(occupied: np.ndarray, spec: GridSpec, n: int, seed: int) -> list[Pose2D]:
    """``n`` poses on free cells at least 0.3 m from any obstacle."""
    from scipy.ndimage import distance_transform_edt

    clearance = distance_transform_edt(~occupied) * RES
    rows, cols = np.nonzero(clearance > 0.3)
    rng = np.random.default_rng(seed)
    pick = rng.choice(rows.size, size=n, replace=False)
    xs, ys = spec.cell_to_world(rows[pick], cols[pick])
    jitter = rng.uniform(-0.02, 0.02, size=(n, 2))
    return [
        Pose2D(float(x + jx), float(y + jy), float(rng.uniform(-math.pi, math.pi)))
        for x, y, (jx, jy) in zip(xs, ys, jitter, strict=True)
    ]


def map_to_truth(mapped: LogOddsMap, spec: GridSpec) -> tuple[slice, slice]:
    """Slices of the (grown) map covering the ground-truth grid."""
    col0 = round((spec.origin_x - mapped.spec.origin_x) / RES)
    row0 = round((spec.origin_y - mapped.spec.origin_y) / RES)
    return slice(row0, row0 + spec.height), slice(col0, col0 + spec.width)


@pytest.mark.parametrize(
    ("seed", "noise_m", "min_accuracy"), [(7, 0.0, 0.97), (11, 0.0, 0.97), (19, 0.01, 0.95)]
)
def test_map_of_a_simulated_survey_matches_ground_truth(
    seed: int, noise_m: float, min_accuracy: float
) -> None:
    occupied, spec = ground_truth_world()
    rng = np.random.default_rng(seed)
    mapped = LogOddsMap(RES)
    hit_count = np.zeros(spec.shape, dtype=int)
    for stop in survey_poses(occupied, spec, 20, seed=seed):
        # Two scans per stop, as a 10 Hz lidar gives while the robot turns slightly: a single
        # pass-through (l_free = -0.4, p = 0.40) is not yet below the 0.35 free threshold.
        for turn in (0.0, 0.004):
            pose = Pose2D(stop.x, stop.y, stop.theta + turn)
            ranges = cast_scan(occupied, spec, pose, 3.5)
            hits = np.isfinite(ranges)
            end_x = pose.x + (ranges[hits] + 1e-4) * np.cos(pose.theta + ANGLES[hits])
            end_y = pose.y + (ranges[hits] + 1e-4) * np.sin(pose.theta + ANGLES[hits])
            np.add.at(hit_count, spec.world_to_cell(end_x, end_y), 1)
            ranges = ranges + rng.normal(0.0, noise_m, ranges.size) if noise_m else ranges
            mapped.integrate_scan(pose, ranges, ANGLES, 0.12, 3.5)

    window = map_to_truth(mapped, spec)
    p = mapped.probability()[window]
    observed = mapped.observed[window]
    assert observed.sum() > 0.8 * (~occupied).sum(), "the survey should see most of the flat"
    classified_free = p < 0.35
    classified_occupied = p > 0.65
    correct = (classified_free & ~occupied) | (classified_occupied & occupied)
    accuracy = correct[observed].mean()
    assert accuracy >= min_accuracy, f"only {accuracy:.4f} of observed cells classified correctly"
    assert (hit_count[~occupied] == 0).all(), "exact returns only ever end in occupied cells"
    assert (hit_count[occupied] > 0).sum() > 500
    if noise_m == 0.0:
        # Noise-free: no cell is classified the wrong way round, and every wall cell a beam
        # ended in is marked occupied.
        assert not (classified_free & occupied & observed).any()
        assert not (classified_occupied & ~occupied).any()
        assert (p[(hit_count > 0) & occupied] > 0.65).all()


def test_hit_cell_is_never_cleared_in_the_same_scan() -> None:
    mapped = LogOddsMap(RES, center=(0.0, 0.0))
    pose = Pose2D(0.012, 0.013, 0.0)
    # Beam 0 returns at 1 m; beams 1 and 2 pass through that cell on their way to 2 m/no return.
    ranges = np.array([1.0, 2.0, np.inf])
    angles = np.array([0.0, 0.0, 0.0])
    mapped.integrate_scan(pose, ranges, angles, 0.1, 3.0)
    row, col = mapped.spec.world_to_cell(pose.x + 1.0001, pose.y)
    assert mapped.log_odds[row, col] == pytest.approx(mapped.l_occ)
    far_row, far_col = mapped.spec.world_to_cell(pose.x + 2.0001, pose.y)
    assert mapped.log_odds[far_row, far_col] == pytest.approx(mapped.l_occ)
    # Cells passed by several beams still get l_free once per scan.
    mid_row, mid_col = mapped.spec.world_to_cell(pose.x + 0.5, pose.y)
    assert mapped.log_odds[mid_row, mid_col] == pytest.approx(mapped.l_free)


def test_no_return_beams_clear_up_to_range_max_and_mark_nothing() -> None:
    mapped = LogOddsMap(RES, initial_size_m=10.0)
    pose = Pose2D(0.013, 0.011, 0.0)
    mapped.integrate_scan(
        pose, np.array([np.inf, np.nan, 9.0]), np.array([0.0, 2.0, 4.0]), 0.1, 3.0
    )
    assert (mapped.log_odds <= 0.0).all(), "no-return beams never mark"
    for angle in (0.0, 2.0, 4.0):
        distances = np.array([0.2, 1.5, 2.95])
        rows, cols = mapped.spec.world_to_cell(
            pose.x + distances * math.cos(angle), pose.y + distances * math.sin(angle)
        )
        np.testing.assert_allclose(mapped.log_odds[rows, cols], mapped.l_free)
        beyond_row, beyond_col = mapped.spec.world_to_cell(
            pose.x + 3.1 * math.cos(angle), pose.y + 3.1 * math.sin(angle)
        )
        assert not mapped.observed[beyond_row, beyond_col]
        assert mapped.occupancy()[beyond_row, beyond_col] == -1


def test_growth_keeps_contents_and_moves_origin_by_whole_chunks() -> None:
    occupied, spec = ground_truth_world()
    mapped = LogOddsMap(RES, initial_size_m=4.0, grow_step_m=2.0, center=(-2.5, -1.0))
    first = Pose2D(-2.5, -1.0, 0.3)
    mapped.integrate_scan(first, cast_scan(occupied, spec, first, 1.5), ANGLES, 0.12, 1.5)
    before_spec = mapped.spec
    before = mapped.log_odds.copy()
    before_observed = mapped.observed.copy()
    assert before_spec.width == before_spec.height == 80

    # A scan far to the east, disjoint from the first, forces growth to the east and north.
    second = Pose2D(3.0, 2.0, 0.0)
    mapped.integrate_scan(second, cast_scan(occupied, spec, second, 1.5), ANGLES, 0.12, 1.5)
    after_spec = mapped.spec
    assert (after_spec.width - before_spec.width) % 40 == 0
    assert (after_spec.height - before_spec.height) % 40 == 0
    assert after_spec.width > before_spec.width and after_spec.height > before_spec.height
    col_shift = (before_spec.origin_x - after_spec.origin_x) / RES
    row_shift = (before_spec.origin_y - after_spec.origin_y) / RES
    assert col_shift == pytest.approx(round(col_shift), abs=1e-9)
    assert row_shift == pytest.approx(round(row_shift), abs=1e-9)
    old = (
        slice(round(row_shift), round(row_shift) + before_spec.height),
        slice(round(col_shift), round(col_shift) + before_spec.width),
    )
    np.testing.assert_array_equal(mapped.log_odds[old], before)
    np.testing.assert_array_equal(mapped.observed[old], before_observed)
    # The second scan landed in the new area, where the pose's own cell is free.
    row, col = after_spec.world_to_cell(second.x, second.y)
    assert mapped.probability()[row, col] < 0.5

    # Growth westwards and southwards moves the origin down by whole chunks too.
    mapped.ensure_contains(-9.0, -8.9, -7.0, -6.9)
    assert mapped.spec.origin_x <= -9.0 and mapped.spec.origin_y <= -7.0
    assert ((mapped.spec.origin_x - after_spec.origin_x) / RES) % 40 == pytest.approx(0.0)


def test_log_odds_stay_clamped() -> None:
    mapped = LogOddsMap(RES, l_min=-1.0, l_max=2.0)
    pose = Pose2D(0.011, 0.012, 0.0)
    ranges = np.full(ANGLES.size, 1.0)
    for _ in range(10):
        mapped.integrate_scan(pose, ranges, ANGLES, 0.1, 3.0)
    assert mapped.log_odds.max() == pytest.approx(2.0)
    assert mapped.log_odds.min() == pytest.approx(-1.0)
    occupancy = mapped.occupancy()
    assert occupancy.dtype == np.int8
    assert occupancy.max() == round(100 / (1 + math.exp(-2.0)))
    assert occupancy.min() == -1
    assert set(np.unique(occupancy[mapped.observed])) == {
        round(100 / (1 + math.exp(1.0))),
        round(100 / (1 + math.exp(-2.0))),
    }
    p = mapped.probability()
    assert p.dtype == np.float32
    assert (p[~mapped.observed] == 0.5).all()
    assert 0.0 < mapped.known_fraction() < 1.0


def test_constructor_and_scan_validation() -> None:
    with pytest.raises(ValueError, match="resolution"):
        LogOddsMap(0.0)
    with pytest.raises(ValueError, match="l_occ"):
        LogOddsMap(l_occ=-0.1)
    with pytest.raises(ValueError, match="l_min"):
        LogOddsMap(l_min=0.5)
    with pytest.raises(ScanError, match="equal length"):
        LogOddsMap().integrate_scan(Pose2D(0, 0), np.ones(3), np.ones(2), 0.1, 3.0)
