"""Benchmark the TUI's cost to the simulation: real-time factor with and without it attached.

Run from the repository root: ``python bench/bench_tui.py [--robots 8] [--sim-s 60] [--runs 3]``.

Each run builds an in-process :class:`fleetd.daemon.FleetDaemon` (the default office world,
simulating as fast as it can) and measures its real-time factor over ``--sim-s`` seconds of
sim time, after a warm-up: sim time over wall time, read from the daemon's own snapshot so
the measurement costs nothing. The baseline runs the daemon alone (headless); the other
runs it inside ``FleetApp(...).run_test()``: the TUI in the same process and event loop,
subscribed, fetching every map version and redrawing map, header and tables, as
``fleetd run`` with the TUI does (Textual's headless driver: everything but the bytes to a
terminal). Runs alternate headless / TUI so drift in the machine's load hits both; the
medians and their ratio are printed (target: ratio >= 0.90).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fleetd.config import load_config  # noqa: E402
from fleetd.daemon import FleetDaemon  # noqa: E402
from fleetd.plugins.manager import PluginManager  # noqa: E402
from tui.app import FleetApp  # noqa: E402
from tui.widgets.map_view import MapView  # noqa: E402

WARM_UP_SIM_S = 5.0
"""Sim time left out at the start (world building, first plans), s."""
TERMINAL = (160, 48)
"""The TUI's terminal size, cells (a typical full-screen terminal)."""
_POLL_S = 0.05
_START_TIMEOUT_S = 180.0


@dataclass(frozen=True, slots=True)
class RunResult:
    """One measured run: sim seconds over wall seconds, and what the TUI drew."""

    with_tui: bool
    sim_s: float
    wall_s: float
    real_time_factor: float
    map_renders: int


def _daemon(directory: Path, robots: int) -> FleetDaemon:
    config = load_config(None).with_overrides(
        {
            "robots.count": robots,
            "run.socket": str(directory / "fleetd.sock"),
            "run.state_dir": str(directory),
            "run.max_sim_time_s": 1e7,
        },
        source="bench",
    )
    plugins = PluginManager()
    plugins.load()
    return FleetDaemon(config, plugins, directory / "tasks.db", handle_signals=False)


def _sim_time_s(daemon: FleetDaemon) -> float:
    return float(daemon.snapshot.status.get("sim_time_s", 0.0))


async def _measure(daemon: FleetDaemon, sim_s: float) -> tuple[float, float]:
    """(sim seconds, wall seconds) from the end of the warm-up to ``sim_s`` later.

    It polls with a plain sleep in both kinds of run: ``Pilot.pause`` would force a screen
    update and a wait on every widget at each poll, work the TUI does not do on its own.
    """
    deadline = time.monotonic() + _START_TIMEOUT_S
    while _sim_time_s(daemon) < WARM_UP_SIM_S:
        if time.monotonic() > deadline:
            raise RuntimeError("the daemon did not get through its warm-up")
        await asyncio.sleep(_POLL_S)
    sim_start, wall_start = _sim_time_s(daemon), time.perf_counter()
    while _sim_time_s(daemon) < sim_start + sim_s:
        await asyncio.sleep(_POLL_S)
    return _sim_time_s(daemon) - sim_start, time.perf_counter() - wall_start


async def _headless_run(robots: int, sim_s: float) -> RunResult:
    with tempfile.TemporaryDirectory() as directory:
        daemon = _daemon(Path(directory), robots)
        running = asyncio.create_task(daemon.run())
        try:
            measured_sim_s, wall_s = await _measure(daemon, sim_s)
        finally:
            daemon.stop()
            await running
    return RunResult(False, measured_sim_s, wall_s, measured_sim_s / wall_s, 0)


async def _tui_run(robots: int, sim_s: float) -> RunResult:
    with tempfile.TemporaryDirectory() as directory:
        daemon = _daemon(Path(directory), robots)
        app = FleetApp(daemon.socket, daemon=daemon)
        async with app.run_test(size=TERMINAL) as pilot:
            measured_sim_s, wall_s = await _measure(daemon, sim_s)
            renders = app.query_one(MapView).render_count
            await pilot.press("q")  # stops the daemon, then the app
            while app.is_running:
                await asyncio.sleep(_POLL_S)
    return RunResult(True, measured_sim_s, wall_s, measured_sim_s / wall_s, renders)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=8)
    parser.add_argument("--sim-s", type=float, default=60.0, help="measured sim time per run")
    parser.add_argument("--runs", type=int, default=3, help="runs of each kind")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)

    results: list[RunResult] = []
    for run in range(args.runs):
        for with_tui in (False, True):
            kind = _tui_run if with_tui else _headless_run
            result = asyncio.run(kind(args.robots, args.sim_s))
            results.append(result)
            print(
                f"run {run + 1} {'tui     ' if with_tui else 'headless'}: "
                f"RTF {result.real_time_factor:5.2f} ({result.sim_s:.0f} s sim in "
                f"{result.wall_s:.1f} s; {result.map_renders} map renders)",
                file=sys.stderr,
            )
    headless = statistics.median(r.real_time_factor for r in results if not r.with_tui)
    attached = statistics.median(r.real_time_factor for r in results if r.with_tui)
    ratio = attached / headless
    if args.json:
        summary = {"headless_rtf": headless, "tui_rtf": attached, "ratio": ratio}
        print(json.dumps({**summary, "runs": [asdict(r) for r in results]}, indent=1))
    else:
        print(f"robots {args.robots}, {args.sim_s:.0f} s sim per run, medians of {args.runs}")
        print(f"headless RTF   {headless:6.2f}")
        print(f"with TUI RTF   {attached:6.2f}")
        print(f"ratio          {ratio:6.3f}  (target >= 0.90)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
