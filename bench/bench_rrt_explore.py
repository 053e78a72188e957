"""Exploration benchmark: the `rrtstar` strategy against `frontier` on the same worlds and seeds.

Run from the repository root::

    python bench/bench_rrt_explore.py [--seeds 3] [--robots 1 4] [--world office] [--size 0]
                                      [--jobs 1] [--out rrt_results.json]

Every run is :func:`bench_explore.run_one` (the real pipeline, close starts, ``hungarian``,
``world.seed = sim.seed = seed``, ``sim.execution = "inline"``) with ``exploration.strategy``
set; both strategies see identical worlds, starts and seeds. Reported per seed and fleet size,
and as medians over seeds: T90, T99 (sim s; a run that never got there counts as ``inf``) and
total path length of `rrtstar` over `frontier` (below 1 is better for `rrtstar`), plus the
`rrtstar` decision times (ms of wall time, from the strategy's debug log).
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_explore import (
    _ROW_HEADER,
    RunSpec,
    _jsonable,
    _median,
    _ratio,
    _setup_logging,
    _time_to,
    format_row,
    run_one,
)

from fleetd.config import FleetConfig

STRATEGIES = ("frontier", "rrtstar")
BASELINE = "frontier"


@dataclass(frozen=True, slots=True)
class StrategyRunSpec(RunSpec):
    """A :class:`bench_explore.RunSpec` with the exploration strategy chosen."""

    strategy: str = BASELINE

    @property
    def key(self) -> str:
        """``"<robots>x<strategy>"``."""
        return f"{self.robots}x{self.strategy}"

    def config(self) -> FleetConfig:
        """The run's configuration: bench_explore's, with ``exploration.strategy`` set."""
        return RunSpec.config(self).with_overrides(
            {"exploration.strategy": self.strategy}, source="bench_rrt_explore"
        )


class _DecisionTimes(logging.Handler):
    """Collects the total decision time (ms) of every `rrtstar` debug record."""

    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.total_ms: list[float] = []

    def emit(self, record: logging.LogRecord) -> None:
        if isinstance(record.msg, str) and record.msg.startswith("rrtstar: %.1f") and record.args:
            self.total_ms.append(float(record.args[0]))  # type: ignore[index]


def run_strategy(spec: StrategyRunSpec) -> dict[str, Any]:
    """One run; the row of :func:`bench_explore.run_one` with the strategy and decision times."""
    times = _DecisionTimes()
    strategy_log = logging.getLogger("plugins_builtin.rrtstar")
    strategy_log.setLevel(logging.DEBUG)
    strategy_log.propagate = False  # the records are for this handler, not the console
    strategy_log.addHandler(times)
    try:
        row = run_one(spec)
    finally:
        strategy_log.removeHandler(times)
    row["strategy"] = spec.strategy
    if times.total_ms:
        ordered = sorted(times.total_ms)
        row["decision_ms"] = {
            "count": len(ordered),
            "median": round(statistics.median(ordered), 1),
            "p95": round(ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))], 1),
            "max": round(ordered[-1], 1),
        }
    return row


def compare(rows: list[dict[str, Any]], robots: list[int]) -> list[dict[str, Any]]:
    """Per (seed, fleet size): both strategies' T90, T99 and path length, and their ratios."""
    by = {(row["seed"], row["robots"], row["strategy"]): row for row in rows}
    entries = []
    for seed in sorted({row["seed"] for row in rows}):
        for count in robots:
            rrt, base = by.get((seed, count, "rrtstar")), by.get((seed, count, BASELINE))
            if rrt is None or base is None:
                continue
            entry: dict[str, Any] = {"seed": seed, "robots": count}
            for level in ("t90", "t99"):
                entry[f"{level}_rrt"] = _time_to(rrt, level)
                entry[f"{level}_frontier"] = _time_to(base, level)
                entry[f"{level}_ratio"] = _ratio(entry[f"{level}_rrt"], entry[f"{level}_frontier"])
            entry["path_rrt"] = rrt["path_length_total_m"]
            entry["path_frontier"] = base["path_length_total_m"]
            entry["path_ratio"] = _ratio(entry["path_rrt"], entry["path_frontier"])
            entry["decision_ms"] = rrt.get("decision_ms")
            entries.append(entry)
    return entries


def _cell(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def print_comparison(entries: list[dict[str, Any]], robots: list[int]) -> None:
    """The per-seed table and the medians of the ratios per fleet size."""
    print("\n== rrtstar vs frontier (sim s; inf = never reached; ratio = rrtstar / frontier) ==")
    print(
        f"{'seed':>4} {'N':>2} {'T90 rrt':>8} {'T90 fr':>7} {'ratio':>6} {'T99 rrt':>8} "
        f"{'T99 fr':>7} {'ratio':>6} {'path rrt':>8} {'path fr':>7} {'ratio':>6} "
        f"{'dec ms med/p95/max':>19}"
    )
    for e in entries:
        timing = e["decision_ms"]
        decisions = (
            "-" if not timing else f"{timing['median']:.0f}/{timing['p95']:.0f}/{timing['max']:.0f}"
        )
        print(
            f"{e['seed']:>4} {e['robots']:>2} {e['t90_rrt']:>8.0f} {e['t90_frontier']:>7.0f} "
            f"{_cell(e['t90_ratio'], '6.2f'):>6} {e['t99_rrt']:>8.0f} {e['t99_frontier']:>7.0f} "
            f"{_cell(e['t99_ratio'], '6.2f'):>6} {e['path_rrt']:>8.0f} {e['path_frontier']:>7.0f} "
            f"{_cell(e['path_ratio'], '6.2f'):>6} {decisions:>19}"
        )
    print("\n== medians over seeds of the per-seed ratios ==")
    for count in robots:
        mine = [e for e in entries if e["robots"] == count]
        if not mine:
            continue
        medians = {
            name: _median([e[f"{name}_ratio"] for e in mine]) for name in ("t90", "t99", "path")
        }
        print(
            f"{count} robot(s): T90 {_cell(medians['t90'], '.2f')}, "
            f"T99 {_cell(medians['t99'], '.2f')}, path {_cell(medians['path'], '.2f')} "
            f"({len(mine)} seeds)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="number of seeds (0 .. seeds-1)")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 4])
    parser.add_argument(
        "--size", type=float, default=0.0, help="world side, m (0: the world's default size)"
    )
    parser.add_argument("--world", default="office")
    parser.add_argument("--allocator", default="hungarian")
    parser.add_argument("--max-sim-time", type=float, default=3000.0, help="per run, sim s")
    parser.add_argument("--jobs", type=int, default=1, help="parallel simulation processes")
    parser.add_argument("--out", type=Path, default=Path("rrt_results.json"))
    parser.add_argument("--log-level", default="WARNING")
    args = parser.parse_args()
    robots = sorted(set(args.robots))
    _setup_logging(args.log_level)
    specs = [
        StrategyRunSpec(
            seed,
            count,
            args.allocator,
            args.world,
            args.size,
            args.max_sim_time,
            1.0,
            strategy,
        )
        for seed in range(args.first_seed, args.first_seed + args.seeds)
        for count in robots
        for strategy in STRATEGIES
    ]
    size = f"{args.size:g} m" if args.size else "(its default size)"
    print(
        f"{len(specs)} runs: {args.world} {size}, seeds {args.first_seed}.."
        f"{args.first_seed + args.seeds - 1}, robots {robots}, {' vs '.join(STRATEGIES)}; "
        f"jobs {args.jobs}",
        flush=True,
    )
    print(f"{'strategy':>8} " + _ROW_HEADER, flush=True)
    rows: list[dict[str, Any]] = []
    started = time.perf_counter()

    def finished(row: dict[str, Any]) -> None:
        rows.append(row)
        print(f"{row['strategy']:>8} " + format_row(row), flush=True)
        payload = {"args": {k: str(v) for k, v in vars(args).items()}, "runs": rows}
        args.out.write_text(json.dumps(_jsonable(payload), indent=1, allow_nan=False))

    if args.jobs <= 1:
        for spec in specs:
            finished(run_strategy(spec))
    else:
        context = multiprocessing.get_context("spawn")
        with context.Pool(
            args.jobs, initializer=_setup_logging, initargs=(args.log_level,)
        ) as pool:
            for row in pool.imap_unordered(run_strategy, specs):
                finished(row)
    entries = compare(rows, robots)
    payload = {"args": {k: str(v) for k, v in vars(args).items()}, "runs": rows, "compare": entries}
    args.out.write_text(json.dumps(_jsonable(payload), indent=1, allow_nan=False))
    print_comparison(entries, robots)
    print(f"\n{len(rows)} runs in {time.perf_counter() - started:.0f} s wall; rows in {args.out}")


if __name__ == "__main__":
    main()
