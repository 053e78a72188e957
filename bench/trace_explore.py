"""Trace one exploration run: every robot's true position and goal over sim time, JSON and PNG.

Run from the repository root::

    python bench/trace_explore.py [--seed 10] [--robots 4] [--allocator hungarian]
                                  [--world office] [--size 25] [--until-coverage 0.99]
                                  [--set plugins.frontier.gain_weight=0.4 ...] [--out trace]

The run is ``bench_explore.py``'s (the real pipeline, close starts, ``world.seed = sim.seed``).
Every ``--every`` sim seconds it records the coverage, each robot's true ``(x, y)`` and goal, and
the frontiers' goal points. It writes ``<out>.json`` (those samples) and ``<out>.png``: the
world's free space, each robot's track in its own colour, dim early and bright late, its start
as a square. It prints when coverage passed 25 .. 99 % and, per robot, the path length, the mean
speed, the share of samples driving slower than a third of the top speed and the share without a
goal: what the allocator did with the robots, which a T99 alone does not show.
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import zlib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_explore import RunSpec, run_sampled

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.plugins.manager import PluginManager

MILESTONES = (0.25, 0.5, 0.75, 0.9, 0.95, 0.99)
"""Coverage levels whose first sim time the trace reports."""
COLOURS = np.array(
    [
        (230, 40, 40),
        (30, 170, 30),
        (40, 80, 240),
        (230, 140, 0),
        (170, 0, 170),
        (0, 170, 170),
        (120, 80, 20),
        (240, 0, 120),
    ],
    dtype=np.float64,
)
"""Track colours, robot i takes ``COLOURS[i % 8]``."""


def parse_setting(text: str) -> tuple[str, Any]:
    """``"key=value"`` as a config override; the value is JSON when it parses, else a string."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"--set wants key=value, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def record(mission: Any) -> dict[str, Any]:
    """One sample: sim time, coverage, each robot's true position and goal, and the goal points
    of the frontiers the last shared decision saw (m, shared frame)."""
    robots = {}
    for agent in mission.agents:
        pose = mission.backend.true_pose(agent.name)
        goal = mission.goals[agent.name]
        robots[agent.name] = {
            "x": round(pose.x, 3),
            "y": round(pose.y, 3),
            "goal": None if goal is None else [round(goal.x, 3), round(goal.y, 3)],
        }
    return {
        "t": round(mission.backend.time_s, 3),
        "coverage": round(mission.coverage.latest, 5),
        "robots": robots,
        "frontiers": np.round(mission.frontier_points, 3).tolist(),
    }


def robot_stats(samples: list[dict[str, Any]], top_speed_mps: float) -> dict[str, dict]:
    """Per robot: path length (m), mean speed (m/s), share of slow samples, share idle.

    Speeds are between consecutive samples; "slow" is under a third of ``top_speed_mps``;
    "idle" is a sample without a goal.
    """
    stats: dict[str, dict] = {}
    if len(samples) < 2:
        return stats
    times = np.array([s["t"] for s in samples])
    for name in samples[0]["robots"]:
        xy = np.array([(s["robots"][name]["x"], s["robots"][name]["y"]) for s in samples])
        steps = np.hypot(*np.diff(xy, axis=0).T)
        speed = steps / np.diff(times)
        idle = np.array([s["robots"][name]["goal"] is None for s in samples[1:]])
        stats[name] = {
            "path_m": round(float(steps.sum()), 2),
            "mean_speed_mps": round(float(speed.mean()), 3),
            "slow_share": round(float(np.mean(speed < top_speed_mps / 3.0)), 3),
            "idle_share": round(float(idle.mean()), 3),
        }
    return stats


def render(free: np.ndarray, spec: Any, samples: list[dict[str, Any]], scale: int) -> np.ndarray:
    """(H * scale, W * scale, 3) uint8 picture, +y up: free space light, tracks coloured.

    Parameters
    ----------
    free : (H, W) bool
        The world's free cells.
    spec : GridSpec
        Their grid.
    samples : list of dict
        :func:`record` samples, in time order.
    scale : int
        Pixels per cell side.
    """
    image = np.where(free, 232, 70).astype(np.uint8)[:, :, None].repeat(3, axis=2)
    if samples:
        times = np.array([s["t"] for s in samples])
        brightness = 0.35 + 0.65 * times / max(times[-1], 1e-9)
        for index, name in enumerate(samples[0]["robots"]):
            xs = np.array([s["robots"][name]["x"] for s in samples])
            ys = np.array([s["robots"][name]["y"] for s in samples])
            rows, cols = spec.world_to_cell(xs, ys)
            inside = np.asarray(spec.contains(rows, cols))
            base = COLOURS[index % len(COLOURS)]
            colour = np.clip(base * brightness[inside, None], 0, 255).astype(np.uint8)
            for d_row in (-1, 0, 1):
                for d_col in (-1, 0, 1):
                    r = np.clip(rows[inside] + d_row, 0, free.shape[0] - 1)
                    c = np.clip(cols[inside] + d_col, 0, free.shape[1] - 1)
                    image[r, c] = colour
            if inside[0]:
                r0, c0 = int(rows[0]), int(cols[0])
                image[max(r0 - 3, 0) : r0 + 4, max(c0 - 3, 0) : c0 + 4] = base.astype(np.uint8)
    picture = image[::-1]  # row 0 is the lowest y: north up
    return picture.repeat(scale, axis=0).repeat(scale, axis=1)


def png_bytes(rgb: np.ndarray) -> bytes:
    """Encode a (H, W, 3) uint8 image as an 8-bit RGB PNG (no filter, zlib level 6)."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    height, width, channels = rgb.shape
    if channels != 3:
        raise ValueError(f"png_bytes wants (H, W, 3) RGB, got shape {rgb.shape}")
    raw = np.concatenate([np.zeros((height, 1), np.uint8), rgb.reshape(height, -1)], axis=1)

    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
        + chunk(b"IEND", b"")
    )


def trace(
    config: FleetConfig, every_s: float
) -> tuple[Any, list[dict[str, Any]], dict[float, float | None]]:
    """Explore with the real pipeline, sampling every ``every_s``.

    Returns the world, the samples, and the first sim time coverage reached each of
    :data:`MILESTONES` (None: never), from the mission's own coverage log, as its summary's
    T90 and T99 are.
    """
    plugins = PluginManager()
    plugins.load()
    setup = build_exploration(config, plugins)
    mission = setup.mission
    try:
        samples = run_sampled(mission, every_s, record)
    finally:
        setup.close()
    reached = {level: mission.coverage.time_to(level) for level in MILESTONES}
    return setup.world, samples, reached


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=10)
    parser.add_argument("--robots", type=int, default=4)
    parser.add_argument("--allocator", default="hungarian")
    parser.add_argument("--world", default="office")
    parser.add_argument("--size", type=float, default=25.0, help="world side, m")
    parser.add_argument("--until-coverage", type=float, default=0.99)
    parser.add_argument("--max-sim-time", type=float, default=3000.0, help="sim s")
    parser.add_argument("--every", type=float, default=1.0, help="sample period, sim s")
    parser.add_argument("--scale", type=int, default=2, help="pixels per cell side")
    parser.add_argument(
        "--set", type=parse_setting, action="append", default=[], help="config key=value"
    )
    parser.add_argument("--out", type=Path, default=Path("trace"))
    args = parser.parse_args(argv)
    run = RunSpec(
        args.seed,
        args.robots,
        args.allocator,
        args.world,
        args.size,
        args.max_sim_time,
        args.until_coverage,
    )
    overrides = dict(args.set)
    config = run.config().with_overrides(overrides, source="trace_explore --set")
    world, samples, reached = trace(config, args.every)
    json_path = args.out.with_suffix(".json")
    png_path = args.out.with_suffix(".png")
    json_path.write_text(
        json.dumps(
            {
                "run": asdict(run),
                "overrides": overrides,
                "milestones": {str(level): t for level, t in reached.items()},
                "samples": samples,
            }
        )
    )
    png_path.write_bytes(png_bytes(render(world.free_mask(), world.spec, samples, args.scale)))
    print(
        f"seed {args.seed}, {args.robots} x {args.allocator}: sim {samples[-1]['t']:.0f} s, "
        f"coverage {samples[-1]['coverage']:.3f}"
    )
    print(
        "  "
        + "  ".join(f"T{round(k * 100)} {v if v is not None else '-'}" for k, v in reached.items())
    )
    for name, row in robot_stats(samples, config.robots.max_linear_speed).items():
        print(
            f"  {name}: path {row['path_m']:.0f} m, mean {row['mean_speed_mps']:.3f} m/s, "
            f"slow {row['slow_share']:.0%}, no goal {row['idle_share']:.0%}"
        )
    print(f"wrote {json_path} and {png_path}")


if __name__ == "__main__":
    main()
