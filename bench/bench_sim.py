"""Real-time factor for 1/4/8/16 robots: physics + LiDAR alone, and the full exploration pipeline.

Run by hand: ``python bench/bench_sim.py [--sim-seconds 60] [--repeats 3] [--robots 1 4 8 16]``.
Prints, per fleet size, the median real-time factor (sim seconds per wall second) of

* ``physics+lidar``: PyBullet stepping and one batched LiDAR sweep per 0.2 s, robots driving;
* ``pipeline``: the exploration mission (mapping, merging, costmaps, frontiers, planning,
  control) on the default office world, with the physics in its own process one control
  period ahead (``sim.execution = "process"``, the default),
* ``lockstep``: the same mission in one process without command latency (the baseline),

and the ratios pipeline/physics (the cost of everything above the simulator) and
pipeline/lockstep (what the second process buys) measured in the same run. For the pipeline it
also prints the CPU seconds each process spends per sim second (the fleet's process with all
its threads, and the simulation's) and the factor those costs allow at best on this machine's
cores (each process on one core at a time, both sharing the cores): a factor the bound already
rules out needs less work, not better scheduling. The first minute
of an exploration is its cheapest (small maps, few frontiers): ``--sim-seconds 600`` runs
each exploration to its end (it stops when the map is complete) and gives the whole-run
factor. Machines here are 2-core and noisy: read medians and ratios, not
single numbers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from dataclasses import dataclass

import numpy as np

from fleetd.assembly import build_exploration, load_world, sim_settings, start_poses
from fleetd.config import FleetConfig
from fleetd.core.sim.pybullet_sim import PyBulletSim
from fleetd.plugins.manager import PluginManager


def physics_rtf(config: FleetConfig, sim_seconds: float) -> float:
    world = load_world(config)
    with PyBulletSim(world, sim_settings(config)) as sim:
        for index, start in enumerate(start_poses(config, world)):
            sim.add_robot(f"bot{index}", start)
        rng = np.random.default_rng(0)
        started = time.perf_counter()
        while sim.time_s < sim_seconds:
            for name in sim.robot_names():
                sim.command_velocity(name, 0.15, float(rng.uniform(-1.0, 1.0)))
            sim.step(0.1)
        return sim.time_s / (time.perf_counter() - started)


@dataclass(frozen=True, slots=True)
class PipelineRun:
    """One exploration run: its real-time factor and the CPU each process spent per sim s."""

    rtf: float
    fleet_cpu: float
    """CPU s of the fleet's process (all its threads) per sim s."""
    sim_cpu: float
    """CPU s of the simulation's own process per sim s (0 when it runs in the fleet's)."""


def core_bound(fleet_cpu: float, sim_cpu: float, cores: int) -> float:
    """The real-time factor two processes' CPU costs (s per sim s) allow on ``cores`` cores at
    best: each process runs on one core at a time, and both share the machine."""
    return 1.0 / max(fleet_cpu, sim_cpu, (fleet_cpu + sim_cpu) / cores)


def pipeline_run(config: FleetConfig, plugins: PluginManager, sim_seconds: float) -> PipelineRun:
    setup = build_exploration(config.with_overrides({"run.max_sim_time_s": sim_seconds}), plugins)
    try:
        sim_cpu_start = getattr(setup.sim, "process_cpu_s", 0.0)
        sim_start, cpu_start = setup.sim.time_s, time.process_time()
        started = time.perf_counter()
        setup.mission.run()
        wall = time.perf_counter() - started
        fleet_cpu = time.process_time() - cpu_start
        sim_cpu = getattr(setup.sim, "process_cpu_s", 0.0) - sim_cpu_start
        simulated = setup.sim.time_s - sim_start
        return PipelineRun(simulated / wall, fleet_cpu / simulated, sim_cpu / simulated)
    finally:
        setup.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=60.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 4, 8, 16])
    args = parser.parse_args()
    plugins = PluginManager()
    plugins.load()
    cores = os.cpu_count() or 1
    print(
        f"{'robots':>6} {'physics+lidar':>14} {'pipeline':>10} {'lockstep':>10} "
        f"{'pipeline/physics':>17} {'pipeline/lockstep':>18} "
        f"{'fleet CPU/sim s':>16} {'sim CPU/sim s':>14} {f'{cores}-core bound':>13}"
    )
    for count in args.robots:
        config = FleetConfig().with_overrides({"robots.count": count})
        lockstep_config = config.with_overrides({"sim.execution": "lockstep"})
        physics: list[float] = []
        pipeline: list[PipelineRun] = []
        lockstep: list[float] = []
        for _ in range(args.repeats):  # interleaved, so that machine noise hits all three
            physics.append(physics_rtf(config, args.sim_seconds))
            pipeline.append(pipeline_run(config, plugins, args.sim_seconds))
            lockstep.append(pipeline_run(lockstep_config, plugins, args.sim_seconds).rtf)
        p, r = statistics.median(physics), statistics.median(lockstep)
        q = statistics.median(run.rtf for run in pipeline)
        fleet_cpu = statistics.median(run.fleet_cpu for run in pipeline)
        sim_cpu = statistics.median(run.sim_cpu for run in pipeline)
        bound = core_bound(fleet_cpu, sim_cpu, cores)
        print(
            f"{count:>6} {p:>13.1f}x {q:>9.1f}x {r:>9.1f}x {q / p:>17.2f} {q / r:>18.2f} "
            f"{fleet_cpu:>16.3f} {sim_cpu:>14.3f} {bound:>12.1f}x"
        )


if __name__ == "__main__":
    main()
