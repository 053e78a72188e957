"""Multi-robot exploration benchmark: T99 against fleet size and allocator, and a lower bound.

Run from the repository root::

    python bench/bench_explore.py [--seeds 5] [--robots 1 2 4] [--size 25] [--jobs 1]
                                  [--out results.json]

For every seed (``world.seed = sim.seed = seed``) the real pipeline (``build_exploration``,
``mission.run()``) explores an office-like world of ``--size`` metres from close starts, once per
fleet size with the ``hungarian`` allocator and once more at ``--compare-at`` robots (default:
the largest fleet) with ``nearest``. Measured, per run: T99 (sim seconds to 99 % coverage), the
rest of :func:`fleetd.core.metrics.summary.summarize` (coverage, collisions, sim and wall time,
real-time factor, path lengths, overlap_rate, coverage_std) and the lower bound
``max(sweep, travel)`` of ``bench/lower_bound.py`` for that world and those starts. A 1-robot
run also records its route, and ``bench/route_split.py`` divides it, in hindsight, among each
larger fleet of the benchmark: the reference ``split(N)``, s.

Reported at the end, per seed and as the median over seeds (of the per-seed ratios):

* speed-up ``T99(1) / T99(N)`` for each fleet size (targets: >= 1.7x at 2, >= 2.7x at 4);
* ``T99(nearest) / T99(hungarian)`` at ``--compare-at`` robots (target >= 1.25), and the same
  on T90 and by halves, on T50 and on ``T99 - T50``: from close starts the first half is often
  one passage out of the start room, where every assignment gives the same routes;
* ``T99 / bound`` for every configuration, and ``T99 / split(N)`` for every fleet (``T99/RS``):
  near 1, the fleet shares the work as well as dividing the single robot's route would.

Without 1 in ``--robots`` there are no speed-ups: ``--robots 4`` compares the allocators alone
(two runs per seed instead of four, and not the longest ones), for many seeds at little cost.

Runs are printed as they finish and all rows are written to ``--out`` (JSON) after each run, so
an interrupted benchmark keeps what it measured. ``--jobs 2`` runs two simulations in parallel
processes (spawn); wall time and RTF then include the contention, so read them with care.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import multiprocessing
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from lower_bound import exploration_lower_bound
from route_split import route_split

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.metrics.summary import summarize
from fleetd.core.world.reachability import reachable_free_mask
from fleetd.plugins.manager import PluginManager

TARGET_SPEEDUP = {2: 1.7, 4: 2.7}
"""Required median T99(1) / T99(N) per fleet size (the multi-robot issue's Done means)."""
TARGET_ALLOCATOR_RATIO = 1.25
"""Required median T99(baseline allocator) / T99(allocator) at ``--compare-at`` robots."""
TRACK_PERIOD_S = 1.0
"""Sim seconds between the samples of a 1-robot run's route."""

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One exploration run of the benchmark."""

    seed: int
    robots: int
    allocator: str
    world: str
    size_m: float
    max_sim_time_s: float
    until_coverage: float
    split_robots: tuple[int, ...] = ()
    """Fleet sizes a 1-robot run divides its route among (:mod:`route_split`)."""

    @property
    def key(self) -> str:
        """``"<robots>x<allocator>"``, the configuration the run belongs to."""
        return f"{self.robots}x{self.allocator}"

    def config(self) -> FleetConfig:
        """The fleetd configuration of this run."""
        return FleetConfig().with_overrides(
            {
                "world.name": self.world,
                "world.size_m": self.size_m,
                "world.seed": self.seed,
                "sim.seed": self.seed,
                "robots.count": self.robots,
                "robots.start_mode": "close",
                "allocation.allocator": self.allocator,
                "run.max_sim_time_s": self.max_sim_time_s,
                "exploration.until_coverage": self.until_coverage,
                # the runs are the pool's jobs already (daemonic processes cannot have
                # children); "inline" has the default's command latency: identical runs
                "sim.execution": "inline",
            },
            source="bench_explore",
        )


def run_one(spec: RunSpec) -> dict[str, Any]:
    """Explore once with the real pipeline; the summary, lower bound and timings as a row."""
    config = spec.config()
    plugins = PluginManager()
    plugins.load()
    setup_started = time.perf_counter()
    setup = build_exploration(config, plugins)
    try:
        world = setup.world
        starts_xy = [(start.x, start.y) for start in setup.starts]
        free = world.free_mask()
        # the same cells the mission's CoverageReference divides by
        reference = reachable_free_mask(
            free,
            world.spec,
            starts_xy,
            robot_radius_m=config.robots.radius_m,
            sensor_range_m=config.sim.lidar_range_max,
        )
        assert setup.mission.reference is not None
        if int(reference.sum()) != setup.mission.reference.cell_count:
            raise RuntimeError(
                f"lower-bound reference has {int(reference.sum())} cells but the mission's "
                f"coverage reference has {setup.mission.reference.cell_count}"
            )
        bound = exploration_lower_bound(
            free,
            reference,
            world.spec,
            starts_xy,
            sensor_range_m=config.sim.lidar_range_max,
            speed_mps=config.robots.max_linear_speed,
        )
        setup_wall_s = time.perf_counter() - setup_started
        started = time.perf_counter()
        track: list[tuple[float, float, float]] = []
        if spec.robots == 1:
            track = _run_recording_route(setup.mission)
        else:
            setup.mission.run()
        summary = summarize(setup.mission, time.perf_counter() - started)
    finally:
        setup.close()
    t99 = summary.t99_s
    split = None
    if track and t99 is not None and spec.split_robots:
        route = np.array([(x, y) for t, x, y in track if t <= t99])
        found = route_split(route, t99, free, world.spec, list(spec.split_robots))
        split = {
            "length_m": round(found.length_m, 3),
            "speed_mps": round(found.speed_mps, 4),
            "makespan_s": {str(n): round(s, 2) for n, s in found.makespan_s.items()},
        }
    return {
        "seed": spec.seed,
        "robots": spec.robots,
        "allocator": spec.allocator,
        "key": spec.key,
        "world": spec.world,
        "size_m": spec.size_m,
        "max_sim_time_s": spec.max_sim_time_s,
        "starts": [[round(s.x, 3), round(s.y, 3), round(s.theta, 4)] for s in setup.starts],
        "setup_wall_s": round(setup_wall_s, 3),
        **asdict(summary),
        "t50_s": setup.mission.coverage.time_to(0.5),
        "path_length_total_m": round(sum(summary.path_length_m), 3),
        "bound": {**asdict(bound), "bound_s": bound.bound_s},
        "t99_over_bound": None if t99 is None else round(t99 / bound.bound_s, 4),
        "route_split": split,
    }


def run_sampled(mission: Any, every_s: float, sample: Callable[[Any], T]) -> list[T]:
    """Run a mission to its end, taking ``sample(mission)`` at its start, every ``every_s`` sim
    seconds, and in the state it ended in."""
    samples = []
    next_s = sampled_s = mission.backend.time_s
    while True:
        if mission.backend.time_s >= next_s:
            samples.append(sample(mission))
            sampled_s = mission.backend.time_s
            next_s += every_s
        if mission.done:
            break
        mission.step()
    if mission.backend.time_s > sampled_s:
        samples.append(sample(mission))
    return samples


def _run_recording_route(mission: Any) -> list[tuple[float, float, float]]:
    """Run the 1-robot mission to its end; its true ``(t, x, y)`` every TRACK_PERIOD_S."""
    (agent,) = mission.agents

    def position(mission: Any) -> tuple[float, float, float]:
        pose = mission.backend.true_pose(agent.name)
        return (mission.backend.time_s, pose.x, pose.y)

    return run_sampled(mission, TRACK_PERIOD_S, position)


# -- reporting ----------------------------------------------------------------------------------

_ROW_HEADER = (
    f"{'seed':>4} {'N':>2} {'alloc':>9} {'phase':>9} {'cov':>6} {'T90':>7} {'T99':>7} "
    f"{'bound':>6} {'T99/LB':>6} {'sim s':>7} {'wall s':>7} {'RTF':>5} {'coll':>4} "
    f"{'path m':>7} {'overlap':>7} {'cov_std':>7} {'fail':>4}"
)


def _fmt(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def format_row(row: dict[str, Any]) -> str:
    """One run as a line under :data:`_ROW_HEADER`."""
    return (
        f"{row['seed']:>4} {row['robots']:>2} {row['allocator']:>9} {row['phase']:>9} "
        f"{row['coverage']:>6.3f} {_fmt(row['t90_s'], '7.0f'):>7} {_fmt(row['t99_s'], '7.0f'):>7} "
        f"{row['bound']['bound_s']:>6.0f} {_fmt(row['t99_over_bound'], '6.2f'):>6} "
        f"{row['sim_time_s']:>7.0f} {row['wall_time_s']:>7.0f} {row['real_time_factor']:>5.1f} "
        f"{row['collisions']:>4} {row['path_length_total_m']:>7.0f} {row['overlap_rate']:>7.3f} "
        f"{row['coverage_std']:>7.3f} {row['goals_failed']:>4}"
    )


def _median(values: list[float | None]) -> float | None:
    known = [value for value in values if value is not None]
    return statistics.median(known) if known else None


def _time_to(row: dict[str, Any], level: str) -> float:
    """T90 or T99 of a run, s; ``inf`` when the run never got there (ended early or timed out)."""
    value = row[f"{level}_s"]
    return math.inf if value is None else float(value)


def _ratio(numerator: float | None, denominator: float | None) -> float | None:
    """``numerator / denominator`` where ``inf`` is a time never reached; None when undefined."""
    if numerator is None or denominator is None:
        return None
    if math.isinf(numerator) and math.isinf(denominator):
        return None
    if math.isinf(denominator):
        return 0.0
    return numerator / denominator


def _span(start: float | None, end: float | None) -> float | None:
    """``end - start`` of two times, s; ``inf`` when only the end was never reached, None when
    the start was not (or a time is missing)."""
    if start is None or end is None or math.isinf(start):
        return None
    return end - start


def _speedup_sizes(robots: list[int]) -> list[int]:
    """The fleet sizes whose speed-up over one robot is measured: none without a 1-robot run."""
    return [count for count in robots if count > 1] if 1 in robots else []


def summarize_runs(
    rows: list[dict[str, Any]], robots: list[int], allocator: str, baseline: str, compare_at: int
) -> dict[str, Any]:
    """Per-configuration medians, per-seed speed-ups and allocator ratios, and their medians.

    A run that never reached 99 % coverage counts as infinitely slow (``T99 = inf``): its
    speed-up is 0 and a ratio over it is ``inf``, so a missed target can never raise a median.
    ``T99 / split(N)`` divides by the route split of the seed's 1-robot run (None without one).
    """
    by_key: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        by_key.setdefault(row["key"], []).append(row)
    splits: dict[int, dict[str, float]] = {
        row["seed"]: row["route_split"]["makespan_s"]
        for row in rows
        if row["key"] == f"1x{allocator}" and row.get("route_split")
    }

    def split_of(seed: int, count: int) -> float | None:
        return splits.get(seed, {}).get(str(count))

    def over_split(run: dict[str, Any]) -> float | None:
        return _ratio(_time_to(run, "t99"), split_of(run["seed"], run["robots"]))

    configurations = {}
    for key, runs in by_key.items():
        configurations[key] = {
            "runs": len(runs),
            "reached_t99": sum(run["t99_s"] is not None for run in runs),
            "timed_out": sum(run["phase"] == "timed_out" for run in runs),
            "ended_below_t99": sum(
                run["phase"] == "complete" and run["t99_s"] is None for run in runs
            ),
            "collisions": sum(run["collisions"] for run in runs),
            "median_t90_s": _median([_time_to(run, "t90") for run in runs]),
            "median_t99_s": _median([_time_to(run, "t99") for run in runs]),
            "median_bound_s": _median([run["bound"]["bound_s"] for run in runs]),
            "median_sweep_s": _median([run["bound"]["sweep_s"] for run in runs]),
            "median_travel_s": _median([run["bound"]["travel_s"] for run in runs]),
            "median_t99_over_bound": _median(
                [_time_to(run, "t99") / run["bound"]["bound_s"] for run in runs]
            ),
            "median_t99_over_split": _median([over_split(run) for run in runs]),
            "median_coverage": _median([run["coverage"] for run in runs]),
            "median_sim_time_s": _median([run["sim_time_s"] for run in runs]),
            "median_wall_time_s": _median([run["wall_time_s"] for run in runs]),
            "median_rtf": _median([run["real_time_factor"] for run in runs]),
            "median_path_length_total_m": _median([run["path_length_total_m"] for run in runs]),
            "median_overlap_rate": _median([run["overlap_rate"] for run in runs]),
            "median_coverage_std": _median([run["coverage_std"] for run in runs]),
        }
    times = {
        (row["seed"], row["key"], level): _time_to(row, level)
        for row in rows
        for level in ("t50", "t90", "t99")
        if f"{level}_s" in row
    }
    seeds = sorted({row["seed"] for row in rows})
    single = f"1x{allocator}"
    multi = _speedup_sizes(robots)
    per_seed = []
    for seed in seeds:
        entry: dict[str, Any] = {"seed": seed}
        for level in ("t90", "t99"):
            suffix = "" if level == "t99" else "_t90"
            for count in robots:
                here = times.get((seed, f"{count}x{allocator}", level))
                entry[f"{level}_{count}"] = here
                if count in multi:
                    entry[f"speedup_{count}{suffix}"] = _ratio(
                        times.get((seed, single, level)), here
                    )
            if compare_at > 1:
                other = times.get((seed, f"{compare_at}x{baseline}", level))
                entry[f"{level}_{compare_at}_{baseline}"] = other
                entry[f"allocator_ratio{suffix}"] = _ratio(
                    other, times.get((seed, f"{compare_at}x{allocator}", level))
                )
        if compare_at > 1:
            pair = (allocator, baseline)
            half = {name: times.get((seed, f"{compare_at}x{name}", "t50")) for name in pair}
            whole = {name: times.get((seed, f"{compare_at}x{name}", "t99")) for name in pair}
            # the first half of the map against the rest, where the allocators have a choice
            entry["allocator_ratio_t50"] = _ratio(half[baseline], half[allocator])
            entry["allocator_ratio_second_half"] = _ratio(
                _span(half[baseline], whole[baseline]), _span(half[allocator], whole[allocator])
            )
            reference = split_of(seed, compare_at)
            entry[f"split_{compare_at}"] = reference
            # how far below the reference the allocator target asks the allocator to be
            entry["target_over_split"] = _ratio(
                _ratio(entry[f"t99_{compare_at}_{baseline}"], TARGET_ALLOCATOR_RATIO), reference
            )
        per_seed.append(entry)
    medians: dict[str, Any] = {}
    for suffix in ("", "_t90"):
        for count in multi:
            medians[f"speedup_{count}{suffix}"] = _median(
                [e[f"speedup_{count}{suffix}"] for e in per_seed]
            )
        if compare_at > 1:
            medians[f"allocator_ratio{suffix}"] = _median(
                [e[f"allocator_ratio{suffix}"] for e in per_seed]
            )
    if compare_at > 1:
        for name in ("target_over_split", "allocator_ratio_t50", "allocator_ratio_second_half"):
            medians[name] = _median([e[name] for e in per_seed])
    for count in multi:
        # the ratio of medians, for comparison with the median of ratios
        medians[f"speedup_{count}_of_medians"] = _ratio(
            configurations.get(single, {}).get("median_t99_s"),
            configurations.get(f"{count}x{allocator}", {}).get("median_t99_s"),
        )
    if compare_at > 1:
        medians["allocator_ratio_of_medians"] = _ratio(
            configurations.get(f"{compare_at}x{baseline}", {}).get("median_t99_s"),
            configurations.get(f"{compare_at}x{allocator}", {}).get("median_t99_s"),
        )
    anomalies = [
        {"seed": row["seed"], "key": row["key"], "problems": problems}
        for row in rows
        if (problems := _problems(row))
    ]
    return {
        "configurations": configurations,
        "per_seed": per_seed,
        "medians": medians,
        "anomalies": anomalies,
    }


def _problems(row: dict[str, Any]) -> list[str]:
    """What was odd about a run: no T99, collisions, failed goals, unreached bound cells."""
    problems = []
    if row["phase"] == "timed_out":
        problems.append(f"timed out at {row['sim_time_s']:.0f} s, coverage {row['coverage']:.3f}")
    elif row["t99_s"] is None:
        problems.append(
            f"ended ({row['phase']}) at {row['sim_time_s']:.0f} s with coverage "
            f"{row['coverage']:.3f} < 0.99"
        )
    if row["collisions"]:
        problems.append(f"{row['collisions']} collision(s)")
    if row["goals_failed"]:
        problems.append(f"{row['goals_failed']} failed goal(s) {row['goal_failures']}")
    if row["bound"]["unreached_cells"]:
        problems.append(f"{row['bound']['unreached_cells']} reference cells off the geodesic field")
    return problems


def _verdict(value: float | None, target: float) -> str:
    if value is None:
        return "n/a"
    return "PASS" if value >= target else "FAIL"


def print_summary(
    summary: dict[str, Any], robots: list[int], allocator: str, baseline: str, compare_at: int
) -> None:
    """The configuration table, the per-seed ratios and the targets."""
    print("\n== configurations (medians over seeds; a run without T99 counts as T99 = inf) ==")
    print(
        f"{'config':>13} {'runs':>4} {'T99ok':>5} {'early':>5} {'tmo':>3} {'coll':>4} {'T99':>6} "
        f"{'sweep':>6} {'travel':>6} {'bound':>6} {'T99/LB':>6} {'T99/RS':>6} {'cov':>6} "
        f"{'sim s':>6} "
        f"{'wall s':>6} {'RTF':>5} {'path m':>6} {'overlap':>7} {'cov_std':>7}"
    )
    for key, c in summary["configurations"].items():
        print(
            f"{key:>13} {c['runs']:>4} {c['reached_t99']:>5} {c['ended_below_t99']:>5} "
            f"{c['timed_out']:>3} "
            f"{c['collisions']:>4} {_fmt(c['median_t99_s'], '6.0f'):>6} "
            f"{c['median_sweep_s']:>6.0f} {c['median_travel_s']:>6.0f} "
            f"{c['median_bound_s']:>6.0f} {_fmt(c['median_t99_over_bound'], '6.2f'):>6} "
            f"{_fmt(c['median_t99_over_split'], '6.2f'):>6} "
            f"{c['median_coverage']:>6.3f} {c['median_sim_time_s']:>6.0f} "
            f"{c['median_wall_time_s']:>6.0f} {c['median_rtf']:>5.1f} "
            f"{c['median_path_length_total_m']:>6.0f} {c['median_overlap_rate']:>7.3f} "
            f"{c['median_coverage_std']:>7.3f}"
        )
    multi = _speedup_sizes(robots)
    columns = [f"T99({count})" for count in robots] + [f"S{count}" for count in multi]
    if compare_at > 1:
        columns += [
            f"T99({compare_at},{baseline[:4]})",
            f"{baseline[:4]}/{allocator[:4]}",
            f"split({compare_at})",
        ]
    print("\n== per seed (T99 in sim s, inf = never reached; S<N> = T99(1)/T99(N)) ==")
    print(f"{'seed':>6} " + " ".join(f"{column:>13}" for column in columns))

    def cells(entry: dict[str, Any]) -> list[str]:
        out = [_fmt(entry.get(f"t99_{count}"), ".0f") for count in robots]
        out += [_fmt(entry.get(f"speedup_{count}"), ".2f") for count in multi]
        if compare_at > 1:
            out += [
                _fmt(entry.get(f"t99_{compare_at}_{baseline}"), ".0f"),
                _fmt(entry.get("allocator_ratio"), ".2f"),
                _fmt(entry.get(f"split_{compare_at}"), ".0f"),
            ]
        return out

    for entry in summary["per_seed"]:
        print(f"{entry['seed']:>6} " + " ".join(f"{cell:>13}" for cell in cells(entry)))
    medians = summary["medians"]
    median_entry = {f"speedup_{count}": medians.get(f"speedup_{count}") for count in multi}
    median_entry["allocator_ratio"] = medians.get("allocator_ratio")
    for count in robots:
        median_entry[f"t99_{count}"] = (
            summary["configurations"].get(f"{count}x{allocator}", {}).get("median_t99_s")
        )
    median_entry[f"t99_{compare_at}_{baseline}"] = (
        summary["configurations"].get(f"{compare_at}x{baseline}", {}).get("median_t99_s")
    )
    median_entry[f"split_{compare_at}"] = _median(
        [entry.get(f"split_{compare_at}") for entry in summary["per_seed"]]
    )
    print(f"{'median':>6} " + " ".join(f"{cell:>13}" for cell in cells(median_entry)))

    print("\n== targets (median over seeds of the per-seed ratio) ==")
    for count in multi:
        value, target = medians.get(f"speedup_{count}"), TARGET_SPEEDUP.get(count)
        of_medians = _fmt(medians.get(f"speedup_{count}_of_medians"), ".2f")
        verdict = _verdict(value, target) if target is not None else "(no target)"
        print(
            f"T99(1)/T99({count}) = {_fmt(value, '.2f')}x (ratio of medians {of_medians}x), "
            f"target >= {target}x: {verdict}"
        )
    if compare_at > 1:
        value = medians.get("allocator_ratio")
        of_medians = _fmt(medians.get("allocator_ratio_of_medians"), ".2f")
        print(
            f"T99({baseline})/T99({allocator}) at {compare_at} robots = {_fmt(value, '.2f')} "
            f"(ratio of medians {of_medians}), target >= {TARGET_ALLOCATOR_RATIO}: "
            f"{_verdict(value, TARGET_ALLOCATOR_RATIO)}"
        )
        asked = medians.get("target_over_split")
        if asked is not None:
            configurations = summary["configurations"]
            at = {
                name: _fmt(
                    configurations.get(f"{compare_at}x{name}", {}).get("median_t99_over_split"),
                    ".2f",
                )
                for name in (allocator, baseline)
            }
            print(
                f"  T99 / split({compare_at}), one robot's route divided in hindsight (medians): "
                f"{allocator} {at[allocator]}, {baseline} {at[baseline]};\n  the target asks "
                f"{allocator} for T99({baseline}) / {TARGET_ALLOCATOR_RATIO} = {asked:.2f} x "
                f"split({compare_at})"
            )
    on_t90 = [f"S{count} {_fmt(medians.get(f'speedup_{count}_t90'), '.2f')}x" for count in multi]
    if compare_at > 1:
        ratio_t90 = _fmt(medians.get("allocator_ratio_t90"), ".2f")
        on_t90.append(f"{baseline}/{allocator} {ratio_t90}")
    print("the same on T90 (medians): " + ", ".join(on_t90))
    if compare_at > 1 and medians.get("allocator_ratio_second_half") is not None:
        print(
            f"{baseline}/{allocator} by halves (medians): to 50 % coverage (T50) "
            f"{_fmt(medians.get('allocator_ratio_t50'), '.2f')}, from 50 to 99 % (T99 - T50) "
            f"{_fmt(medians.get('allocator_ratio_second_half'), '.2f')}"
        )
    print("\n== anomalies ==")
    for anomaly in summary["anomalies"]:
        print(f"seed {anomaly['seed']} {anomaly['key']}: " + "; ".join(anomaly["problems"]))
    if not summary["anomalies"]:
        print("none")


# -- driver -------------------------------------------------------------------------------------


def _git(*command: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *command],
            cwd=Path(__file__).resolve().parents[1],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        return None
    return done.stdout.strip()


def _setup_logging(level: str) -> None:
    logging.basicConfig(
        level=level, format="%(asctime)s %(processName)s %(levelname)s %(name)s: %(message)s"
    )


def _jsonable(value: Any) -> Any:
    """``value`` with every infinite float (a time never reached) as the string ``"inf"``."""
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, dict):
        return {key: _jsonable(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(item) for item in value]
    return value


def _write(path: Path, meta: dict[str, Any], rows: list[dict[str, Any]], summary: Any) -> None:
    ordered = sorted(rows, key=lambda row: (row["seed"], row["robots"], row["allocator"]))
    payload = {"meta": meta, "runs": ordered, "summary": summary}
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(_jsonable(payload), indent=1, allow_nan=False))
    temporary.replace(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="number of seeds (0 .. seeds-1)")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--size", type=float, default=25.0, help="world side, m")
    parser.add_argument("--world", default="office")
    parser.add_argument("--allocator", default="hungarian")
    parser.add_argument("--baseline-allocator", default="nearest")
    parser.add_argument(
        "--compare-at", type=int, default=None, help="fleet size of the allocator comparison"
    )
    parser.add_argument("--max-sim-time", type=float, default=3000.0, help="per run, sim s")
    parser.add_argument(
        "--until-coverage", type=float, default=1.0, help="stop a run at this coverage"
    )
    parser.add_argument("--jobs", type=int, default=1, help="parallel simulation processes")
    parser.add_argument("--out", type=Path, default=Path("results.json"))
    parser.add_argument("--log-level", default="WARNING")
    args = parser.parse_args()
    robots = sorted(set(args.robots))
    compare_at = args.compare_at if args.compare_at is not None else max(robots)
    _setup_logging(args.log_level)

    # a 1-robot run divides its route among every larger fleet the benchmark runs
    fleets = tuple(sorted({*robots, compare_at} - {1}))
    specs = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        configurations = [(count, args.allocator) for count in robots]
        if compare_at > 1:
            configurations.append((compare_at, args.baseline_allocator))
        specs += [
            RunSpec(
                seed,
                count,
                allocator,
                args.world,
                args.size,
                args.max_sim_time,
                args.until_coverage,
                split_robots=fleets if count == 1 else (),
            )
            for count, allocator in configurations
        ]
    meta = {
        "argv": sys.argv[1:],
        "args": {key: str(value) for key, value in vars(args).items()},
        "git_commit": _git("rev-parse", "HEAD"),
        # the benchmark measures the code it imported at start: say whether that was committed
        "git_dirty": _git(
            "status", "--porcelain", "--untracked-files=no", "fleetd", "plugins_builtin"
        ),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average_at_start": os.getloadavg(),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    print(
        f"{len(specs)} runs: {args.world} {args.size:g} m, seeds {args.first_seed}.."
        f"{args.first_seed + args.seeds - 1}, robots {robots} ({args.allocator}), "
        f"{args.baseline_allocator} at {compare_at}; jobs {args.jobs}",
        flush=True,
    )
    print(_ROW_HEADER, flush=True)
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()

    def finished(row: dict[str, Any]) -> None:
        rows.append(row)
        print(format_row(row), flush=True)
        _write(args.out, meta, rows, None)

    if args.jobs <= 1:
        for spec in specs:
            finished(run_one(spec))
    else:
        context = multiprocessing.get_context("spawn")
        with context.Pool(
            args.jobs, initializer=_setup_logging, initargs=(args.log_level,)
        ) as pool:
            for row in pool.imap_unordered(run_one, specs):
                finished(row)
    summary = summarize_runs(rows, robots, args.allocator, args.baseline_allocator, compare_at)
    meta["total_wall_s"] = round(time.perf_counter() - started, 1)
    _write(args.out, meta, rows, summary)
    print_summary(summary, robots, args.allocator, args.baseline_allocator, compare_at)
    print(f"\n{len(rows)} runs in {meta['total_wall_s']:.0f} s wall; rows in {args.out}")


if __name__ == "__main__":
    main()
