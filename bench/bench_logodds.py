"""Benchmark the vectorised log-odds scan update against a per-beam Python loop, and the costmap.

Run from the repository root: ``python bench/bench_logodds.py [--scans 200] [--seed 0]``.

Scans are ray cast exactly on a room-like ground-truth grid (3.5 m range, 360 beams,
0.05 m cells), so their ranges, no-returns and wall hits look like an indoor lidar's. The
baseline is the textbook implementation of the same inverse sensor model: a Python loop over
beams stepping an Amanatides-Woo traversal cell by cell, per-scan sets for dedupe, then a loop
over the touched cells. Both maps are compared cell by cell after the run.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.layered import LayeredCostmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.mapping import LogOddsMap, beam_cells, scan_rays

RES = 0.05
RANGE_MIN = 0.12
RANGE_MAX = 3.5
ANGLES = np.linspace(-math.pi, math.pi, 360, endpoint=False)
TARGET_MS = 2.0


def room_world(rng: np.random.Generator) -> tuple[np.ndarray, GridSpec]:
    """A 16 m x 16 m floor of 4 m rooms with doors and furniture; True = occupied."""
    spec = GridSpec(RES, -8.0, -8.0, 320, 320)
    occupied = np.zeros(spec.shape, dtype=bool)
    for line in range(0, 321, 80):
        occupied[max(line - 2, 0) : line + 2, :] = True
        occupied[:, max(line - 2, 0) : line + 2] = True
    for room_row in range(4):
        for room_col in range(4):
            r0, c0 = room_row * 80, room_col * 80
            door = rng.integers(15, 50)
            if room_col < 3:
                occupied[r0 + door : r0 + door + 20, c0 + 78 : c0 + 82] = False
            if room_row < 3:
                occupied[r0 + 78 : r0 + 82, c0 + door : c0 + door + 20] = False
            for _ in range(2):
                fr, fc = rng.integers(10, 60, size=2)
                height, width = rng.integers(4, 16, size=2)
                occupied[r0 + fr : r0 + fr + height, c0 + fc : c0 + fc + width] = True
    return occupied, spec


def cast_scan(occupied: np.ndarray, spec: GridSpec, pose: Pose2D) -> np.ndarray:
    """Exact grid ray cast: (360,) ranges (m) to the first occupied cell, inf without one."""
    theta = pose.theta + ANGLES
    dx, dy = np.cos(theta), np.sin(theta)
    u0, v0 = (pose.x - spec.origin_x) / RES, (pose.y - spec.origin_y) / RES
    k = np.arange(int(RANGE_MAX / RES) + 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        step_x, step_y = np.sign(dx), np.sign(dy)
        first_x = np.where(step_x > 0, math.floor(u0) + 1, math.floor(u0))
        first_y = np.where(step_y > 0, math.floor(v0) + 1, math.floor(v0))
        t_x = (first_x[:, None] + k * step_x[:, None] - u0) / dx[:, None]
        t_y = (first_y[:, None] + k * step_y[:, None] - v0) / dy[:, None]
    t = np.concatenate((t_x, t_y), axis=1)
    t[~np.isfinite(t)] = np.inf
    is_x = np.zeros(t.shape, dtype=bool)
    is_x[:, : k.size] = True
    order = np.argsort(t, axis=1, kind="stable")
    t = np.take_along_axis(t, order, axis=1)
    is_x = np.take_along_axis(is_x, order, axis=1)
    cols = math.floor(u0) + np.cumsum(is_x * step_x[:, None], axis=1).astype(int)
    rows = math.floor(v0) + np.cumsum(~is_x * step_y[:, None], axis=1).astype(int)
    blocked = occupied[np.clip(rows, 0, spec.height - 1), np.clip(cols, 0, spec.width - 1)]
    blocked &= t * RES < RANGE_MAX
    first = np.argmax(blocked, axis=1)
    ranges = t[np.arange(ANGLES.size), first] * RES
    return np.where(blocked.any(axis=1), ranges, np.inf)


def survey(occupied: np.ndarray, spec: GridSpec, n: int, rng: np.random.Generator) -> list:
    """``n`` (pose, ranges) pairs from random poses >= 0.3 m from obstacles."""
    clearance = ndimage.distance_transform_edt(~occupied) * RES
    rows, cols = np.nonzero(clearance > 0.3)
    pick = rng.choice(rows.size, size=n, replace=False)
    xs, ys = spec.cell_to_world(rows[pick], cols[pick])
    scans = []
    for x, y in zip(xs, ys, strict=True):
        pose = Pose2D(
            float(x + rng.uniform(-0.02, 0.02)),
            float(y + rng.uniform(-0.02, 0.02)),
            float(rng.uniform(-math.pi, math.pi)),
        )
        scans.append((pose, cast_scan(occupied, spec, pose)))
    return scans


class LoopLogOddsMap:
    """The same inverse sensor model, written beam by beam and cell by cell in Python."""

    def __init__(self, spec: GridSpec, l_occ=0.85, l_free=-0.4, l_min=-2.0, l_max=3.5) -> None:
        self.spec = spec
        self.l_occ, self.l_free, self.l_min, self.l_max = l_occ, l_free, l_min, l_max
        self.log_odds = np.zeros(spec.shape, dtype=np.float32)
        self.observed = np.zeros(spec.shape, dtype=bool)

    def _cells(self, u0: float, v0: float, u1: float, v1: float) -> list[tuple[int, int]]:
        col, row = math.floor(u0), math.floor(v0)
        end_col, end_row = math.floor(u1), math.floor(v1)
        du, dv = u1 - u0, v1 - v0
        step_c = 1 if du > 0 else -1
        step_r = 1 if dv > 0 else -1
        t_max_c = ((col + (step_c > 0)) - u0) / du if du != 0 else math.inf
        t_max_r = ((row + (step_r > 0)) - v0) / dv if dv != 0 else math.inf
        t_delta_c = abs(1.0 / du) if du != 0 else math.inf
        t_delta_r = abs(1.0 / dv) if dv != 0 else math.inf
        cells = [(row, col)]
        for _ in range(abs(end_col - col) + abs(end_row - row)):
            if t_max_c < t_max_r:
                col += step_c
                t_max_c += t_delta_c
            else:
                row += step_r
                t_max_r += t_delta_r
            cells.append((row, col))
        return cells

    def integrate_scan(self, pose: Pose2D, ranges: np.ndarray, angles: np.ndarray) -> None:
        spec = self.spec
        u0 = (pose.x - spec.origin_x) / spec.resolution
        v0 = (pose.y - spec.origin_y) / spec.resolution
        free: set[tuple[int, int]] = set()
        hits: set[tuple[int, int]] = set()
        for measured, angle in zip(ranges.tolist(), angles.tolist(), strict=True):
            no_return = math.isnan(measured) or measured >= RANGE_MAX
            if not no_return and measured < RANGE_MIN:
                continue
            length = RANGE_MAX if no_return else measured + 1e-4
            x = pose.x + length * math.cos(pose.theta + angle)
            y = pose.y + length * math.sin(pose.theta + angle)
            u1 = (x - spec.origin_x) / spec.resolution
            v1 = (y - spec.origin_y) / spec.resolution
            free.update(self._cells(u0, v0, u1, v1))
            if not no_return:
                hits.add((math.floor(v1), math.floor(u1)))
        for row, col in free - hits:
            self.log_odds[row, col] = max(self.log_odds[row, col] + self.l_free, self.l_min)
            self.observed[row, col] = True
        for row, col in hits:
            self.log_odds[row, col] = min(self.log_odds[row, col] + self.l_occ, self.l_max)
            self.observed[row, col] = True


def median_ms(samples: list[float]) -> float:
    return 1e3 * statistics.median(samples)


def bench_scans(scans: list, spec: GridSpec, repeats: int) -> None:
    fast = LogOddsMap(RES, initial_size_m=16.0)
    fast.ensure_contains(*spec.extent)  # steady state: growth is not part of a scan update
    loop = LoopLogOddsMap(fast.spec)
    fast_times, loop_times = [], []
    for _ in range(repeats):
        for pose, ranges in scans:
            start = time.perf_counter()
            fast.integrate_scan(pose, ranges, ANGLES, RANGE_MIN, RANGE_MAX)
            fast_times.append(time.perf_counter() - start)
    for pose, ranges in scans:
        start = time.perf_counter()
        loop.integrate_scan(pose, ranges, ANGLES)
        loop_times.append(time.perf_counter() - start)
    check = LogOddsMap(RES, initial_size_m=16.0)
    check.ensure_contains(*spec.extent)
    for pose, ranges in scans:
        check.integrate_scan(pose, ranges, ANGLES, RANGE_MIN, RANGE_MAX)
    agree = np.isclose(check.log_odds, loop.log_odds, atol=1e-5) & (check.observed == loop.observed)
    hits = sum(int(np.isfinite(r).sum()) for _, r in scans)
    fast_ms, loop_ms = median_ms(fast_times), median_ms(loop_times)
    print(f"scans: {len(scans)} x 360 beams, {hits / len(scans):.0f} returns/scan on average")
    p90_ms = 1e3 * float(np.percentile(fast_times, 90))
    print(f"  vectorised integrate_scan  median {fast_ms:7.3f} ms  (p90 {p90_ms:.3f} ms)")
    print(f"  per-beam Python loop       median {loop_ms:7.3f} ms")
    print(f"  speed-up                   {loop_ms / fast_ms:7.1f}x")
    verdict = "meets" if fast_ms <= TARGET_MS else "MISSES"
    print(f"  target {TARGET_MS:.1f} ms/scan: {verdict} it ({fast_ms:.3f} ms)")
    # Cells can differ only where a beam passes exactly through a cell corner: the stepping
    # loop then visits one of the two touched cells, the vectorised traversal neither.
    print(f"  maps agree on {agree.mean() * 100:.4f}% of cells ({(~agree).sum()} differ)")


def bench_dedupe(scans: list, spec: GridSpec) -> None:
    pose, ranges = scans[0]
    rays = scan_rays(pose, ranges, ANGLES, RANGE_MIN, RANGE_MAX)
    ends = rays.points(np.where(rays.hit, rays.return_lengths_m, RANGE_MAX))
    timings = {}
    for method in ("mask", "unique"):
        samples = []
        for _ in range(200):
            start = time.perf_counter()
            beam_cells(spec, rays.origin_xy, ends, rays.hit, dedupe=method)
            samples.append(time.perf_counter() - start)
        timings[method] = median_ms(samples)
    print(
        f"dedupe on a {spec.width}x{spec.height} grid: boolean mask {timings['mask']:.3f} ms, "
        f"np.unique {timings['unique']:.3f} ms ({timings['unique'] / timings['mask']:.1f}x)"
    )


def bench_costmap(rng: np.random.Generator, scans: list) -> None:
    size = 400
    spec = GridSpec(RES, -10.0, -10.0, size, size)
    occupancy = np.full(spec.shape, -1, dtype=np.int8)
    occupancy[30:370, 30:370] = 0
    occupancy[rng.random(spec.shape) < 0.01] = 100
    occupancy[::40, 30:370] = 100
    occupancy[30:370, ::50] = 100
    layered = LayeredCostmap(spec)
    pose, ranges = scans[0]
    full, from_map, from_scan = [], [], []
    for _ in range(50):
        start = time.perf_counter()
        layered.update_from_map(occupancy, spec)
        layered.update_from_scan(pose, ranges, ANGLES, RANGE_MIN, RANGE_MAX)
        layered.costmap()
        full.append(time.perf_counter() - start)
        start = time.perf_counter()
        layered.update_from_map(occupancy, spec)
        layered.costmap()
        from_map.append(time.perf_counter() - start)
        start = time.perf_counter()
        layered.update_from_scan(pose, ranges, ANGLES, RANGE_MIN, RANGE_MAX)
        from_scan.append(time.perf_counter() - start)
    master = layered.master()
    inflation = {}
    for method in ("bounded", "edt"):
        layer = InflationLayer(method=method)
        samples = []
        for _ in range(20):
            start = time.perf_counter()
            layer.inflate(master, RES)
            samples.append(time.perf_counter() - start)
        inflation[method] = median_ms(samples)
    print(f"LayeredCostmap {size}x{size}:")
    print(f"  full update (map + scan + costmap)  median {median_ms(full):.3f} ms")
    print(f"  map + costmap                       median {median_ms(from_map):.3f} ms")
    print(f"  obstacle layer scan update          median {median_ms(from_scan):.3f} ms")
    print(
        f"  inflation alone: bounded separable EDT {inflation['bounded']:.3f} ms, "
        f"scipy distance_transform_edt {inflation['edt']:.3f} ms "
        f"({inflation['edt'] / inflation['bounded']:.1f}x)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=200, help="distinct scans to time")
    parser.add_argument("--repeats", type=int, default=3, help="passes of the fast map")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    occupied, spec = room_world(rng)
    scans = survey(occupied, spec, args.scans, rng)
    bench_scans(scans, spec, args.repeats)
    bench_dedupe(scans, spec)
    bench_costmap(rng, scans)


if __name__ == "__main__":
    main()
