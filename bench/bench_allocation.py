"""Benchmark task allocation: cycle time against one A* per pair, and hungarian vs greedy.

Run from the repository root: ``python bench/bench_allocation.py [--repeats 5] [--sets 20]``.

1. Cycle time: 16 robots x 200 pending tasks on the 20 m office world (400 x 400 cells, fully
   mapped): the cost matrix from one distance field per robot plus the assignment, median of
   the repeats. The baseline prices pairs the way the design report does, one
   ComputePathToPose (A*) per (robot, task) pair; it is timed on a sample of pairs and scaled
   to the full matrix. Target: a cycle under 200 ms.
2. Quality: >= 20 random task sets (40 tasks, 8 robots starting close together) served to
   the end by repeated allocation cycles in an event simulation: a robot drives its task's
   traversable distance at 0.22 m/s, then is free again at the task's place, and every time a
   robot is free the pending tasks are allocated among the free robots. Reported per allocator:
   total distance and makespan (time the last task is reached), and hungarian's gap to greedy.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.layered import LayeredCostmap
from fleetd.core.geometry import Pose2D
from fleetd.core.tasks.allocation import TaskOffer, allocate_tasks
from fleetd.core.world.catalog import resolve_world
from plugins_builtin.astar import AStarPlanner
from plugins_builtin.greedy import GreedyAllocator
from plugins_builtin.hungarian import HungarianAllocator

TARGET_S = 0.2
SPEED_MPS = 0.22


def _office_costmap(seed: int):
    world = resolve_world("office", size_m=None, seed=seed, resolution=0.05)
    layered = LayeredCostmap(world.spec, inflation_layer=InflationLayer(0.14, 0.55, 3.0))
    layered.update_from_map(world.occupancy, world.spec)
    return layered.costmap()


def _free_points(costmap, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` random world points on cells with cost 0 (clear of every wall)."""
    rows, cols = np.nonzero(costmap.cost == 0)
    picks = rng.choice(len(rows), size=count, replace=False)
    x, y = costmap.spec.cell_to_world(rows[picks], cols[picks])
    return np.column_stack((x, y))


def _cycle_times(costmap, repeats: int, rng: np.random.Generator) -> tuple[list[float], float]:
    times, per_pair = [], []
    robots_xy = _free_points(costmap, 16, rng)
    robots = {f"bot{i}": Pose2D(*xy) for i, xy in enumerate(robots_xy)}
    tasks = [TaskOffer(i, *xy) for i, xy in enumerate(_free_points(costmap, 200, rng))]
    allocator = HungarianAllocator({})
    allocate_tasks(costmap, robots, tasks[:5], allocator)  # compile the kernels
    for _ in range(repeats):
        start = time.perf_counter()
        cycle = allocate_tasks(costmap, robots, tasks, allocator)
        times.append(time.perf_counter() - start)
    assert len(cycle.matches) == 16
    planner = AStarPlanner({"cost_weight": 0.0})
    for index in range(40):
        bot, task = robots[f"bot{index % 16}"], tasks[(index * 7) % 200]
        start = time.perf_counter()
        planner.plan(costmap, bot, Pose2D(task.x, task.y), timeout_s=10.0)
        per_pair.append(time.perf_counter() - start)
    return times, statistics.median(per_pair) * 16 * 200


def _serve(costmap, starts: np.ndarray, goals: np.ndarray, allocator) -> tuple[float, float]:
    """Event simulation of serving every task; returns (total distance m, makespan s)."""
    position = {f"bot{i}": Pose2D(*xy) for i, xy in enumerate(starts)}
    free_at = dict.fromkeys(position, 0.0)
    pending = [TaskOffer(i, *xy) for i, xy in enumerate(goals)]
    total, makespan, now = 0.0, 0.0, 0.0
    while pending:
        free = {bot: position[bot] for bot, t in free_at.items() if t <= now}
        cycle = allocate_tasks(costmap, free, pending, allocator)
        for match in cycle.matches:
            task = next(task for task in pending if task.task_id == match.task_id)
            pending.remove(task)
            free_at[match.bot] = now + match.distance_m / SPEED_MPS
            position[match.bot] = Pose2D(task.x, task.y)
            total += match.distance_m
            makespan = max(makespan, free_at[match.bot])
        later = [t for t in free_at.values() if t > now]
        if not later:
            break  # what is left, nobody can reach
        now = min(later)
    return total, makespan


def main(argv: list[str] | None = None) -> int:
    """Print the cycle time and the hungarian/greedy comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sets", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    costmap = _office_costmap(args.seed)
    height, width = costmap.cost.shape

    times, astar_s = _cycle_times(costmap, args.repeats, rng)
    cycle_s = statistics.median(times)
    print(f"allocation cycle, 16 robots x 200 tasks, {width}x{height} office costmap")
    print(f"  distance fields + hungarian: median {1000 * cycle_s:.1f} ms of {args.repeats}")
    print(f"  one A* per pair (scaled from 40 pairs): {astar_s:.2f} s, {astar_s / cycle_s:.0f}x")
    verdict = "MET" if cycle_s < TARGET_S else "MISSED"
    print(f"  target < {1000 * TARGET_S:.0f} ms: {verdict}")

    results = {"hungarian": [], "greedy": []}
    first_cycle = {"hungarian": [], "greedy": []}
    allocators = {"hungarian": HungarianAllocator({}), "greedy": GreedyAllocator({})}
    for _ in range(args.sets):
        corner = _free_points(costmap, 1, rng)[0]
        points = _free_points(costmap, 400, rng)
        near = points[np.argsort(np.hypot(*(points - corner).T))[:8]]
        goals = _free_points(costmap, 40, rng)
        robots = {f"bot{i}": Pose2D(*xy) for i, xy in enumerate(near)}
        offers = [TaskOffer(i, *xy) for i, xy in enumerate(goals)]
        for name, allocator in allocators.items():
            results[name].append(_serve(costmap, near, goals, allocator))
            cycle = allocate_tasks(costmap, robots, offers, allocator)
            first_cycle[name].append(sum(match.distance_m for match in cycle.matches))
    print(f"\nserving {args.sets} random sets of 40 tasks with 8 robots (close starts)")
    print(f"{'allocator':10s} {'distance m':>11s} {'makespan s':>11s}   (medians)")
    for name, values in results.items():
        distance = statistics.median(v[0] for v in values)
        makespan = statistics.median(v[1] for v in values)
        print(f"{name:10s} {distance:11.1f} {makespan:11.1f}")
    hungarian, greedy = np.array(results["hungarian"]), np.array(results["greedy"])
    distance_gap = greedy[:, 0] / hungarian[:, 0]
    makespan_gap = greedy[:, 1] / hungarian[:, 1]
    print(
        f"greedy / hungarian: distance median {np.median(distance_gap):.3f} "
        f"(range {distance_gap.min():.3f}-{distance_gap.max():.3f}), makespan median "
        f"{np.median(makespan_gap):.3f} (range {makespan_gap.min():.3f}-{makespan_gap.max():.3f})"
    )
    better = int((hungarian[:, 0] <= greedy[:, 0] + 1e-9).sum())
    print(f"hungarian total distance <= greedy's in {better} of {args.sets} served sets")
    one_h, one_g = np.array(first_cycle["hungarian"]), np.array(first_cycle["greedy"])
    print(
        f"one cycle (8 robots x 40 tasks): greedy / hungarian total distance median "
        f"{np.median(one_g / one_h):.3f}, hungarian <= greedy in "
        f"{int((one_h <= one_g + 1e-9).sum())} of {args.sets}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
