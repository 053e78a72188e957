"""Benchmark the OMPL planners against astar on the built-in worlds, measured in the same run.

Run from the repository root: ``python bench/bench_planners.py [--pairs 2] [--seed 0]``.

For each built-in world (its default size, 0.05 m cells, Nav2-style inflation of the true map)
and a few far-apart start/goal pairs in its largest free region, every OMPL ``planner_id`` plans
with budgets of 0.5, 1 and 2 s (solved in the plugin's solver process, as in the daemon).
The reference is the A* optimum: ``astar`` with ``cost_weight = 0``, the shortest 8-connected
path, on the same costmap. The table gives, per planner and budget, how many plans succeeded,
the median and worst path length relative to that optimum (OMPL's any-angle paths can be
shorter than 1), and the median planning time, also relative to astar's.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.values import LETHAL_OBSTACLE, Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.world.catalog import resolve_world
from fleetd.core.world.generators import world_names
from plugins_builtin.astar import AStarPlanner
from plugins_builtin.ompl_planner import PLANNER_IDS, OmplPlanner, worker

RESOLUTION = 0.05
BUDGETS_S = (0.5, 1.0, 2.0)


def world_costmap(name: str, seed: int) -> Costmap:
    """The inflated costmap of a built-in world's ground truth (unknown counts as lethal)."""
    world = resolve_world(name, size_m=None, seed=seed, resolution=RESOLUTION)
    free = world.free_mask()
    master = np.where(free, 0, LETHAL_OBSTACLE).astype(np.uint8)
    cost = InflationLayer().inflate(master, RESOLUTION)
    return Costmap(cost, world.spec, unknown_traversable=False)


def endpoint_pairs(costmap: Costmap, count: int, rng: np.random.Generator) -> list[tuple]:
    """Start/goal poses in the largest passable region, at least 40 % of the map apart."""
    labels, _ = ndimage.label(costmap.cost == 0)
    largest = np.argmax(np.bincount(labels.ravel())[1:]) + 1
    cells = np.argwhere(labels == largest)
    spec = costmap.spec
    diagonal_m = np.hypot(spec.width, spec.height) * spec.resolution
    pairs = []
    while len(pairs) < count:
        (r0, c0), (r1, c1) = cells[rng.integers(len(cells), size=2)]
        (x0, x1), (y0, y1) = spec.cell_to_world(np.array([r0, r1]), np.array([c0, c1]))
        if np.hypot(x1 - x0, y1 - y0) >= 0.4 * diagonal_m:
            pairs.append((Pose2D(float(x0), float(y0)), Pose2D(float(x1), float(y1))))
    return pairs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=2, help="start/goal pairs per world")
    parser.add_argument("--seed", type=int, default=0, help="world and endpoint seed")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    optimum = AStarPlanner({"cost_weight": 0.0})
    rows: dict[tuple[str, float], list[tuple[bool, float, float, float]]] = {}
    astar_times = []
    OmplPlanner({"planner_id": "RRTConnect"}).plan(  # start the solver process untimed
        world_costmap("office", args.seed), *endpoint_pairs(world_costmap("office", 0), 1, rng)[0]
    )
    for name in world_names():
        costmap = world_costmap(name, args.seed)
        for start, goal in endpoint_pairs(costmap, args.pairs, rng):
            reference = optimum.plan(costmap, start, goal, timeout_s=30.0)
            if not reference.ok:
                print(f"{name}: astar failed ({reference.message}); pair skipped", flush=True)
                continue
            astar_times.append(reference.planning_time_s)
            for planner_id in PLANNER_IDS:
                for budget in BUDGETS_S:
                    planner = OmplPlanner(
                        {"planner_id": planner_id, "time_budget_s": budget, "seed": args.seed}
                    )
                    t0 = time.perf_counter()
                    result = planner.plan(costmap, start, goal, timeout_s=budget + 5.0)
                    wall = time.perf_counter() - t0
                    ratio = result.length_m / reference.length_m if result.ok else float("nan")
                    rows.setdefault((planner_id, budget), []).append(
                        (result.ok, ratio, wall, reference.planning_time_s)
                    )
            print(f"{name}: {reference.length_m:.1f} m pair done", flush=True)
    worker.shutdown()
    astar_median = statistics.median(astar_times)
    print(f"\nastar (cost_weight=0, the reference): median {1e3 * astar_median:.1f} ms per plan, "
          f"{len(astar_times)} pairs on {', '.join(world_names())}\n")  # fmt: skip
    header = (
        f"{'planner':<16}{'budget s':>9}{'ok':>7}{'len/A* med':>12}{'len/A* max':>12}"
        f"{'time ms':>10}{'time/A*':>9}"
    )
    print(header)
    print("-" * len(header))
    for (planner_id, budget), samples in rows.items():
        ratios = [ratio for ok, ratio, _, _ in samples if ok]
        times = [wall for _, _, wall, _ in samples]
        speed = statistics.median(wall / ref for _, _, wall, ref in samples)
        print(
            f"{planner_id:<16}{budget:>9.1f}{sum(ok for ok, *_ in samples):>4}/{len(samples):<2}"
            f"{statistics.median(ratios) if ratios else float('nan'):>12.3f}"
            f"{max(ratios) if ratios else float('nan'):>12.3f}"
            f"{1e3 * statistics.median(times):>10.0f}{speed:>9.1f}"
        )


if __name__ == "__main__":
    main()
