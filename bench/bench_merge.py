"""Benchmark map merging: overlap-based transform estimation vs ORB + RANSAC, and log-odds fusion.

Run from the repository root: ``python bench/bench_merge.py [--trials 40] [--seed 0]``.
Needs ``opencv-python-headless`` for the baseline (the ``bench`` extra).

Pairs of 400 x 400 cell maps (0.05 m/cell) are cut from generated office, maze, warehouse and
cave worlds (three seeds each) with a random relative rotation (0-360 deg) and the translation
that gives 20/35/50/70 % overlap, clean and with 1 % of the known cells flipped; pairs from two
unrelated worlds measure false accepts alone. A pair is correct when the estimate is accepted
with rotation error < 2 deg and translation error < 4 cells (at the moving map's centre).

The baseline is the approach of ROS multirobot_map_merge: ORB features on the occupancy image,
brute-force Hamming matching with cross-check, a RANSAC similarity fit
(``cv2.estimateAffinePartial2D``), accepted with at least ``--orb-inliers`` inliers. The default,
12, is the lowest count that made no false accept in a sweep of 6-30 on pairs like these (lower
counts accept wrong fits, higher ones only reject more).

Second, ``fuse_log_odds`` of four 1000 x 1000 maps with known frames, from scratch every call
(what a 1 Hz merge loop does), against the same fusion with one
``scipy.ndimage.affine_transform`` per map.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from map_pairs import MapPair, make_pair, make_unrelated_pair, transform_error

from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.merging.logodds_fusion import fuse_log_odds
from fleetd.core.merging.maps import RobotMap
from fleetd.core.merging.overlap import OverlapOptions, estimate_transform
from fleetd.core.merging.overlap_score import GridMasks
from fleetd.core.merging.warp import covering_spec, transformed_bounds

KINDS = ("office", "maze", "warehouse", "cave")
SEEDS = (0, 1, 2)
OVERLAPS = (0.20, 0.35, 0.50, 0.70)
NOISES = (0.0, 0.01)
ROTATION_TOL_DEG = 2.0
TRANSLATION_TOL_CELLS = 4.0
TARGETS = {0.35: 0.95, 0.50: 0.99}
TARGET_FALSE_ACCEPT = 0.02
TARGET_PAIR_S = 1.0
TARGET_FUSE_MS = 10.0


@dataclass(frozen=True, slots=True)
class Outcome:
    """One method on one pair: wall time and the process CPU time (all threads) it took."""

    accepted: bool
    correct: bool
    seconds: float
    cpu_seconds: float


def occupancy_image(masks: GridMasks) -> np.ndarray:
    """The map as map_merge sees it: the int8 OccupancyGrid bytes read as uint8
    (free 0, occupied 100, unknown 255), row 0 = lowest y (no flip: both maps alike)."""
    image = np.full(masks.spec.shape, 255, dtype=np.uint8)
    image[masks.free] = 0
    image[masks.occupied] = 100
    return image


class OrbRansac:
    """ORB features + Hamming matching + RANSAC similarity, as in multirobot_map_merge."""

    def __init__(self, min_inliers: int, features: int = 1500) -> None:
        import cv2

        self.cv2 = cv2
        self.orb = cv2.ORB_create(nfeatures=features)
        self.matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
        self.min_inliers = min_inliers

    def estimate(self, reference: GridMasks, moving: GridMasks) -> tuple[Pose2D | None, bool]:
        cv2 = self.cv2
        kp_ref, des_ref = self.orb.detectAndCompute(occupancy_image(reference), None)
        kp_mov, des_mov = self.orb.detectAndCompute(occupancy_image(moving), None)
        if des_ref is None or des_mov is None or len(kp_ref) < 3 or len(kp_mov) < 3:
            return None, False
        matches = self.matcher.match(des_mov, des_ref)
        if len(matches) < 3:
            return None, False
        src = np.float32([kp_mov[m.queryIdx].pt for m in matches])
        dst = np.float32([kp_ref[m.trainIdx].pt for m in matches])
        affine, inliers = cv2.estimateAffinePartial2D(
            src, dst, method=cv2.RANSAC, ransacReprojThreshold=3.0, maxIters=2000, confidence=0.99
        )
        if affine is None or inliers is None:
            return None, False
        # Pixel (x, y) = (col, row) with row 0 at the lowest y is a right-handed frame, so the
        # fitted similarity maps cell-index coordinates directly; convert it to metres.
        res = reference.spec.resolution
        linear, shift = affine[:, :2].astype(float), affine[:, 2].astype(float)
        theta = math.atan2(linear[1, 0], linear[0, 0])
        origin_m = np.array([moving.spec.origin_x, moving.spec.origin_y])
        origin_r = np.array([reference.spec.origin_x, reference.spec.origin_y])
        t = origin_r + res * (-linear @ (origin_m / res + 0.5) + shift + 0.5)
        return Pose2D(float(t[0]), float(t[1]), theta), int(inliers.sum()) >= self.min_inliers


def judge(
    frame: Pose2D | None, accepted: bool, pair: MapPair, seconds: float, cpu_seconds: float
) -> Outcome:
    correct = False
    if accepted and frame is not None and pair.kind != "unrelated":
        rotation, translation = transform_error(frame, pair.truth, pair.moving.spec)
        correct = rotation < ROTATION_TOL_DEG and translation < TRANSLATION_TOL_CELLS
    return Outcome(accepted, correct, seconds, cpu_seconds)


def run_pair(pair: MapPair, orb: OrbRansac, options: OverlapOptions) -> tuple[Outcome, Outcome]:
    start, start_cpu = time.perf_counter(), time.process_time()
    ours = estimate_transform(pair.reference, pair.moving, options=options)
    ours_s, ours_cpu = time.perf_counter() - start, time.process_time() - start_cpu
    start, start_cpu = time.perf_counter(), time.process_time()
    orb_frame, orb_accepted = orb.estimate(pair.reference, pair.moving)
    orb_s, orb_cpu = time.perf_counter() - start, time.process_time() - start_cpu
    return (
        judge(ours.frame, ours.accepted, pair, ours_s, ours_cpu),
        judge(orb_frame, orb_accepted, pair, orb_s, orb_cpu),
    )


def rates(outcomes: list[Outcome]) -> tuple[float, float, float, float, float]:
    """Correct, false-accept and reject rates, median wall ms and median CPU ms."""
    n = len(outcomes)
    correct = sum(o.correct for o in outcomes) / n
    false_accept = sum(o.accepted and not o.correct for o in outcomes) / n
    reject = sum(not o.accepted for o in outcomes) / n
    wall_ms = 1e3 * statistics.median(o.seconds for o in outcomes)
    cpu_ms = 1e3 * statistics.median(o.cpu_seconds for o in outcomes)
    return correct, false_accept, reject, wall_ms, cpu_ms


def bench_estimation(args: argparse.Namespace) -> None:
    rng = np.random.default_rng(args.seed)
    orb = OrbRansac(args.orb_inliers)
    options = OverlapOptions()
    results: dict[str, dict[str, list[Outcome]]] = defaultdict(lambda: defaultdict(list))
    by_kind: dict[str, dict[str, list[Outcome]]] = defaultdict(lambda: defaultdict(list))
    settings = [(overlap, noise) for noise in NOISES for overlap in OVERLAPS]
    started = time.perf_counter()
    for overlap, noise in settings:
        label = f"{overlap * 100:.0f}% overlap, {'1% noise' if noise else 'clean'}"
        for trial in range(args.trials):
            kind = KINDS[trial % len(KINDS)]
            seed = SEEDS[(trial // len(KINDS)) % len(SEEDS)]
            pair = make_pair(kind, seed, overlap, rng, noise=noise)
            ours, theirs = run_pair(pair, orb, options)
            results[label]["ours"].append(ours)
            results[label]["orb"].append(theirs)
            by_kind[kind][f"{overlap:.2f}"].append(ours)
        print(f"  ... {label}: {time.perf_counter() - started:.0f} s", file=sys.stderr)
    for noise in NOISES:
        label = f"unrelated worlds, {'1% noise' if noise else 'clean'}"
        for trial in range(args.trials):
            kinds = (KINDS[trial % 4], KINDS[(trial + 1 + trial // 4) % 4])
            seeds = (SEEDS[trial % 3], SEEDS[(trial + 1) % 3] + 10)
            pair = make_unrelated_pair(kinds, seeds, rng, noise=noise)
            ours, theirs = run_pair(pair, orb, options)
            results[label]["ours"].append(ours)
            results[label]["orb"].append(theirs)
    print_table(results, args)
    print_kinds(by_kind)
    check_targets(results)


def print_table(results, args) -> None:
    print(
        f"\nTransform estimation, 400 x 400 cells at 0.05 m, {args.trials} pairs per row "
        f"(correct: rotation < {ROTATION_TOL_DEG:g} deg and translation < "
        f"{TRANSLATION_TOL_CELLS:g} cells)"
    )
    columns = "correct  false-acc  reject   wall ms    cpu ms"
    baseline = f"ORB+RANSAC (>= {args.orb_inliers} inliers)"
    head = f"{'setting':<27}| ours: {columns} | {baseline}: {columns}"
    print(head)
    print("-" * len(head))
    for label, methods in results.items():
        cells = []
        for method in ("ours", "orb"):
            correct, false_accept, reject, wall_ms, cpu_ms = rates(methods[method])
            cells.append(
                f"{correct * 100:6.1f}%    {false_accept * 100:6.1f}%  {reject * 100:6.1f}%  "
                f"{wall_ms:8.1f}  {cpu_ms:8.1f}"
            )
        print(f"{label:<27}|  {cells[0]} | {'':>27}{cells[1]}")
    print(
        "(median per pair; cpu ms is the process CPU time, all threads, which waiting on a "
        "busy machine does not inflate)"
    )


def print_kinds(by_kind) -> None:
    print("\nOurs, correct rate by world kind and overlap (clean and noisy together):")
    overlaps = [f"{o:.2f}" for o in OVERLAPS]
    print(f"{'kind':<12}" + "".join(f"{float(o) * 100:>8.0f}%" for o in overlaps))
    for kind, rows in by_kind.items():
        values = [sum(x.correct for x in rows[o]) / max(1, len(rows[o])) for o in overlaps]
        print(f"{kind:<12}" + "".join(f"{v * 100:>8.1f}%" for v in values))


def check_targets(results) -> None:
    print("\nTargets for ours:")
    all_ours = [o for methods in results.values() for o in methods["ours"]]
    for overlap, target in TARGETS.items():
        outcomes = [
            o
            for label, methods in results.items()
            if label.startswith(f"{overlap * 100:.0f}%")
            for o in methods["ours"]
        ]
        rate = rates(outcomes)[0]
        verdict = "meets" if rate >= target else "MISSES"
        print(f"  >= {target * 100:.0f}% correct at {overlap * 100:.0f}% overlap: {verdict} it "
              f"({rate * 100:.1f}%)")  # fmt: skip
    false_accept = rates(all_ours)[1]
    worst = max(rates(methods["ours"])[1] for methods in results.values())
    verdict = "meets" if worst <= TARGET_FALSE_ACCEPT else "MISSES"
    print(f"  false accepts <= {TARGET_FALSE_ACCEPT * 100:.0f}% in every row: {verdict} it "
          f"(worst row {worst * 100:.1f}%, all rows {false_accept * 100:.2f}%)")  # fmt: skip
    slowest = max(rates(methods["ours"])[3] for methods in results.values())
    slowest_cpu = max(rates(methods["ours"])[4] for methods in results.values())
    verdict = "meets" if slowest < TARGET_PAIR_S * 1e3 else "MISSES"
    print(f"  < {TARGET_PAIR_S:g} s per pair (median wall time, slowest row): {verdict} it "
          f"({slowest:.0f} ms wall, {slowest_cpu:.0f} ms CPU)")  # fmt: skip


def affine_baseline(maps: list[RobotMap], l_min: float, l_max: float) -> np.ndarray:
    """The same fusion with ``scipy.ndimage.affine_transform`` (nearest) per map and grid."""
    res = maps[0].spec.resolution
    frames = [m.frame_in_world for m in maps]
    spec = covering_spec(
        [transformed_bounds(m.spec, f) for m, f in zip(maps, frames, strict=True)], res
    )
    log_odds = np.zeros(spec.shape, dtype=np.float32)
    observed = np.zeros(spec.shape, dtype=bool)
    for robot_map, frame in zip(maps, frames, strict=True):
        assert frame is not None
        # Target cell (row, col) -> source cell: through world coordinates of cell centres.
        cos_t, sin_t = math.cos(frame.theta), math.sin(frame.theta)
        source = robot_map.spec
        # source (row, col) = M @ target (row, col) + offset, in (y, x) order.
        matrix = np.array([[cos_t, -sin_t], [sin_t, cos_t]])
        target_origin = np.array([spec.origin_y, spec.origin_x]) + 0.5 * res
        shift = np.array([frame.y, frame.x])
        source_origin = np.array([source.origin_y, source.origin_x]) + 0.5 * res
        offset = (matrix @ (target_origin - shift) - source_origin) / res
        log_odds += ndimage.affine_transform(
            robot_map.log_odds, matrix, offset, output_shape=spec.shape, order=0, cval=0.0
        )
        observed |= ndimage.affine_transform(
            robot_map.observed.view(np.uint8), matrix, offset, output_shape=spec.shape, order=0
        ).astype(bool)
    np.clip(log_odds, l_min, l_max, out=log_odds)
    return log_odds


def bench_fusion(args: argparse.Namespace) -> None:
    rng = np.random.default_rng(args.seed)
    size = 1000
    res = 0.05
    maps = []
    for index in range(4):
        spec = GridSpec(res, -size * res / 2, -size * res / 2, size, size)
        log_odds = np.zeros(spec.shape, dtype=np.float32)
        observed = rng.random(spec.shape) < 0.6
        log_odds[observed] = rng.choice(np.float32([-2.0, -0.4, 0.85, 3.5]), observed.sum())
        frame = (
            Pose2D(0.0, 0.0, 0.0)
            if index == 0
            else Pose2D(
                float(rng.uniform(-10, 10)),
                float(rng.uniform(-10, 10)),
                float(rng.uniform(-math.pi, math.pi)),
            )
        )
        maps.append(RobotMap(f"bot{index}", log_odds, observed, spec, frame))
    start = time.perf_counter()
    merged = fuse_log_odds(maps)
    cold_ms = 1e3 * (time.perf_counter() - start)
    warm = []
    for _ in range(args.fuse_repeats):
        start = time.perf_counter()
        merged = fuse_log_odds(maps)
        warm.append(time.perf_counter() - start)
    baseline = []
    for _ in range(max(3, args.fuse_repeats // 5)):
        start = time.perf_counter()
        reference = affine_baseline(maps, -2.0, 3.5)
        baseline.append(time.perf_counter() - start)
    warm_ms, base_ms = 1e3 * statistics.median(warm), 1e3 * statistics.median(baseline)
    same = np.isclose(merged.log_odds, reference, atol=1e-5).mean()
    print(f"\nfuse_log_odds, 4 maps of {size} x {size} -> {merged.spec.width} x "
          f"{merged.spec.height} cells:")  # fmt: skip
    print(f"  fuse_log_odds                        median {warm_ms:8.2f} ms")
    print(f"  first call (loads the compiled kernels)     {cold_ms:8.2f} ms")
    print(f"  scipy.ndimage.affine_transform/map   median {base_ms:8.2f} ms")
    print(f"  speed-up (vs affine_transform)              {base_ms / warm_ms:8.1f}x")
    verdict = "meets" if warm_ms <= TARGET_FUSE_MS else "MISSES"
    print(f"  target {TARGET_FUSE_MS:g} ms: {verdict} it ({warm_ms:.2f} ms)")
    print(f"  log-odds agree with the baseline on {same * 100:.3f}% of cells")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40, help="pairs per setting")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--orb-inliers", type=int, default=12, help="baseline acceptance")
    parser.add_argument("--fuse-repeats", type=int, default=30)
    parser.add_argument("--skip-estimation", action="store_true", help="only time the fusion")
    args = parser.parse_args()
    if not args.skip_estimation:
        bench_estimation(args)
    bench_fusion(args)


if __name__ == "__main__":
    main()
