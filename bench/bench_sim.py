"""Real-time factor for 1/4/8/16 robots: physics + LiDAR alone, and the full exploration pipeline.

Run by hand: ``python bench/bench_sim.py [--sim-seconds 60] [--repeats 3] [--robots 1 4 8 16]``.
Prints, per fleet size, the median real-time factor (sim seconds per wall second) of

* ``physics+lidar``: PyBullet stepping and one batched LiDAR sweep per 0.2 s, robots driving;
* ``pipeline``: the exploration mission (mapping, merging, costmaps, frontiers, planning,
  control) on the default office world, with the physics in its own process one control
  period ahead (``sim.execution = "process"``, the default),
* ``lockstep``: the same mission in one process without command latency (the baseline),

and the ratios pipeline/physics (the cost of everything above the simulator) and
pipeline/lockstep (what the second process buys) measured in the same run. The first minute
of an exploration is its cheapest (small maps, few frontiers): ``--sim-seconds 600`` runs
each exploration to its end (it stops when the map is complete) and gives the whole-run
factor. Machines here are 2-core and noisy: read medians and ratios, not
single numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time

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


def pipeline_rtf(config: FleetConfig, plugins: PluginManager, sim_seconds: float) -> float:
    setup = build_exploration(config.with_overrides({"run.max_sim_time_s": sim_seconds}), plugins)
    try:
        started = time.perf_counter()
        setup.mission.run()
        return setup.sim.time_s / (time.perf_counter() - started)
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
    print(
        f"{'robots':>6} {'physics+lidar':>14} {'pipeline':>10} {'lockstep':>10} "
        f"{'pipeline/physics':>17} {'pipeline/lockstep':>18}"
    )
    for count in args.robots:
        config = FleetConfig().with_overrides({"robots.count": count})
        lockstep_config = config.with_overrides({"sim.execution": "lockstep"})
        physics, pipeline, lockstep = [], [], []
        for _ in range(args.repeats):  # interleaved, so that machine noise hits all three
            physics.append(physics_rtf(config, args.sim_seconds))
            pipeline.append(pipeline_rtf(config, plugins, args.sim_seconds))
            lockstep.append(pipeline_rtf(lockstep_config, plugins, args.sim_seconds))
        p, q, r = (statistics.median(values) for values in (physics, pipeline, lockstep))
        print(f"{count:>6} {p:>13.1f}x {q:>9.1f}x {r:>9.1f}x {q / p:>17.2f} {q / r:>18.2f}")


if __name__ == "__main__":
    main()
