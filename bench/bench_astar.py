"""Benchmark fleetd's numba A* and Dijkstra field against pyastar2d (C++) on one large costmap.

Run from the repository root: ``python bench/bench_astar.py [--size 1000] [--pairs 8]``.

pyastar2d prices a move into cell v at ``weights[v]`` whatever its direction and lets diagonals
cut corners. Its weights are set to ``1 + cost_weight * cost / 252`` (``inf`` at >= 253), the
closest it gets to our model (which multiplies diagonals by sqrt(2) and forbids corner cutting),
so it solves a slightly easier problem; both paths are priced under our model for reference.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pyastar2d
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.core.planning import gridsearch

RESOLUTION = 0.05
INSCRIBED_RADIUS_M = 0.105
INFLATION_RADIUS_M = 0.55
COST_SCALING = 3.0


def blob_costmap(size: int, rng: np.random.Generator) -> np.ndarray:
    """A (size, size) uint8 Nav2-style costmap: random disc and bar obstacles, inflated."""
    # Discs: each cell takes the radius of its nearest seed (one distance transform, no loop).
    seeds = np.ones((size, size), dtype=bool)
    seed_rows, seed_cols = rng.integers(size, size=(2, size * size // 2500))
    seeds[seed_rows, seed_cols] = False
    radius = np.zeros((size, size))
    radius[seed_rows, seed_cols] = rng.uniform(2, 14, size=len(seed_rows))
    to_seed, (near_rows, near_cols) = ndimage.distance_transform_edt(seeds, return_indices=True)
    occupied = to_seed <= radius[near_rows, near_cols]
    for _ in range(size // 25):  # bars, like walls and shelves
        r, c = rng.integers(size, size=2)
        length, thickness = rng.integers(size // 20, size // 5), rng.integers(1, 4)
        if rng.random() < 0.5:
            occupied[r : r + thickness, c : c + length] = True
        else:
            occupied[r : r + length, c : c + thickness] = True
    distance_m = ndimage.distance_transform_edt(~occupied) * RESOLUTION
    decay = 252.0 * np.exp(-COST_SCALING * (distance_m - INSCRIBED_RADIUS_M))
    cost = np.where(distance_m <= INFLATION_RADIUS_M, decay, 0.0).astype(np.uint8)
    cost[distance_m <= INSCRIBED_RADIUS_M] = 253
    cost[occupied] = 254
    return cost


def endpoint_pairs(
    cost: np.ndarray, count: int, rng: np.random.Generator
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Start/goal cells in the same free component, in opposite regions of the map."""
    size = cost.shape[0]
    free = np.argwhere(cost == 0)
    centre = free[np.argmin(np.abs(free - size // 2).sum(axis=1))]
    reachable = np.isfinite(gridsearch.dijkstra_field(cost, centre[None], RESOLUTION, 0.0))
    band = size // 6
    regions = [  # (start rows, start cols) -> opposite region
        ((0, band), (0, band)),
        ((0, band), (size - band, size)),
        ((0, size), (0, band)),
        ((0, band), (0, size)),
    ]
    pairs = []
    for index in range(count):
        (r0, r1), (c0, c1) = regions[index % len(regions)]
        ends = []
        for flip in (False, True):
            rows = (size - r1, size - r0) if flip else (r0, r1)
            cols = (size - c1, size - c0) if flip else (c0, c1)
            box = np.zeros_like(reachable)
            box[rows[0] : rows[1], cols[0] : cols[1]] = True
            candidates = np.argwhere(reachable & box & (cost == 0))
            ends.append(tuple(int(v) for v in candidates[rng.integers(len(candidates))]))
        pairs.append((ends[0], ends[1]))
    return pairs


def timed(function, *args, **kwargs):
    t0 = time.perf_counter()
    result = function(*args, **kwargs)
    return time.perf_counter() - t0, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=1000, help="map edge, cells")
    parser.add_argument("--pairs", type=int, default=8, help="start/goal pairs")
    parser.add_argument("--repeats", type=int, default=3, help="runs per pair and planner")
    parser.add_argument("--cost-weight", type=float, default=3.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)

    first_call_s = gridsearch.warm_up()
    print(f"first kernel calls (numba compile, or cache load when cached): {first_call_s:.2f} s")

    cost = blob_costmap(args.size, rng)
    weights = (1.0 + args.cost_weight * cost.astype(np.float32) / 252.0).astype(np.float32)
    weights[cost >= 253] = np.inf
    pairs = endpoint_pairs(cost, args.pairs, rng)
    print(
        f"map {args.size}x{args.size} at {RESOLUTION} m/cell: "
        f"{np.mean(cost >= 253):.1%} impassable, {np.mean((cost > 0) & (cost < 253)):.1%} "
        f"inflated; cost_weight {args.cost_weight}; {len(pairs)} pairs x {args.repeats} runs"
    )
    print(
        f"{'start':>12} {'goal':>12} {'ours ms':>8} {'pyastar ms':>10} {'ratio':>6} "
        f"{'expanded':>9} {'our cost':>9} {'pya cost*':>9} {'pya cuts':>8}"
    )
    ours_all, theirs_all = [], []
    for start, goal in pairs:
        ours = [
            timed(gridsearch.astar, cost, start, goal, RESOLUTION, args.cost_weight)
            for _ in range(args.repeats)
        ]
        theirs = [
            timed(pyastar2d.astar_path, weights, start, goal, allow_diagonal=True)
            for _ in range(args.repeats)
        ]
        our_s = statistics.median(t for t, _ in ours)
        their_s = statistics.median(t for t, _ in theirs)
        ours_all.append(our_s)
        theirs_all.append(their_s)
        result, their_path = ours[0][1], theirs[0][1]
        strict = gridsearch.path_cost(cost, their_path, RESOLUTION, args.cost_weight)
        lenient = gridsearch.path_cost(
            cost, their_path, RESOLUTION, args.cost_weight, allow_corner_cutting=True
        )
        print(
            f"{start!s:>12} {goal!s:>12} {1e3 * our_s:8.1f} {1e3 * their_s:10.1f} "
            f"{our_s / their_s:6.2f} {result.expansions:9d} {result.total_cost:9.2f} "
            f"{lenient:9.2f} {'yes' if math.isinf(strict) else 'no':>8}"
        )
    our_median, their_median = statistics.median(ours_all), statistics.median(theirs_all)
    print(
        f"median A*: ours {1e3 * our_median:.1f} ms, pyastar2d {1e3 * their_median:.1f} ms, "
        f"ratio ours/pyastar2d {our_median / their_median:.2f} (target <= 2)"
    )
    print("(* pyastar2d's path priced under our model, corner cuts allowed)")

    one_source = np.array([pairs[0][0]])
    four_sources = np.array([start for start, _ in pairs[:4]])
    for label, sources in (("1 source", one_source), ("4 sources", four_sources)):
        runs = [
            timed(gridsearch.dijkstra_field, cost, sources, RESOLUTION, args.cost_weight)[0]
            for _ in range(args.repeats)
        ]
        print(f"dijkstra_field, whole map, {label}: median {1e3 * statistics.median(runs):.1f} ms")

    jobs = pairs[:4]
    serial_s, _ = timed(
        lambda: [gridsearch.astar(cost, s, g, RESOLUTION, args.cost_weight) for s, g in jobs]
    )
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded_s, _ = timed(
            lambda: list(
                pool.map(
                    lambda job: gridsearch.astar(cost, *job, RESOLUTION, args.cost_weight), jobs
                )
            )
        )
    print(
        f"{len(jobs)} A* serial {1e3 * serial_s:.0f} ms, on 2 threads {1e3 * threaded_s:.0f} ms "
        f"(speed-up {serial_s / threaded_s:.2f}x; needs a second idle core)"
    )
    kernel_s, longest_stall_s = gil_check(cost, one_source, args.cost_weight)
    print(
        f"GIL released: the main thread's longest stall was {1e3 * longest_stall_s:.1f} ms "
        f"while a {1e3 * kernel_s:.0f} ms dijkstra_field ran in another thread"
    )


def gil_check(cost: np.ndarray, sources: np.ndarray, cost_weight: float) -> tuple[float, float]:
    """Run a kernel in a thread; return its duration and the main thread's longest pause, s."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        t0 = time.perf_counter()
        future = pool.submit(gridsearch.dijkstra_field, cost, sources, RESOLUTION, cost_weight)
        last = time.perf_counter()
        longest = 0.0
        while not future.done():
            now = time.perf_counter()
            longest = max(longest, now - last)
            last = now
        return time.perf_counter() - t0, longest


if __name__ == "__main__":
    main()
