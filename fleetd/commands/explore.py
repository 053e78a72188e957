"""`fleetd explore`: headless exploration of one world, with live progress and a summary."""

from __future__ import annotations

import dataclasses
import json
import logging
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from fleetd.assembly import build_exploration
from fleetd.core.metrics.summary import ExplorationSummary, summarize
from fleetd.core.world.mapio import save_map
from fleetd.core.world.occupancy_map import OccupancyMap
from fleetd.services.pacing import WallClockPacer

if TYPE_CHECKING:
    from fleetd.config import FleetConfig
    from fleetd.core.fleet.mission import FleetMission
    from fleetd.plugins.manager import PluginManager

logger = logging.getLogger(__name__)

_PROGRESS_PERIOD_S = 0.25


class ProgressLine:
    """One status line on a terminal, rewritten in place (nothing when not a terminal)."""

    def __init__(self, stream: TextIO, enabled: bool) -> None:
        self._stream = stream
        self._enabled = enabled and stream.isatty()
        self._last_wall = 0.0

    def update(self, mission: FleetMission, started_wall: float, force: bool = False) -> None:
        """Redraw the line if enough wall time passed (or ``force``)."""
        if not self._enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last_wall < _PROGRESS_PERIOD_S:
            return
        self._last_wall = now
        sim_time = mission.backend.time_s
        elapsed = max(now - started_wall, 1e-9)
        busy = sum(1 for goal in mission.goals.values() if goal is not None)
        line = (
            f"sim {sim_time:7.1f} s | coverage {100.0 * mission.coverage.latest:5.1f} % | "
            f"x{sim_time / elapsed:5.1f} real time | {busy}/{len(mission.agents)} robots busy | "
            f"{mission.phase.value}"
        )
        self._stream.write("\r\x1b[2K" + line)
        self._stream.flush()

    def finish(self) -> None:
        """End the line."""
        if self._enabled:
            self._stream.write("\n")
            self._stream.flush()


def write_outputs(mission: FleetMission, summary: ExplorationSummary, out_dir: Path) -> None:
    """Write map.yaml + map.pgm (merged map), coverage.csv and summary.json to ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    merged = mission.merged
    if merged is not None:
        save_map(OccupancyMap(merged.occupancy(), merged.spec), out_dir / "map.yaml")
    (out_dir / "coverage.csv").write_text(mission.coverage.to_csv(), encoding="utf-8")
    (out_dir / "summary.json").write_text(
        json.dumps(dataclasses.asdict(summary), indent=2) + "\n", encoding="utf-8"
    )


def format_summary(summary: ExplorationSummary, out_dir: Path) -> str:
    """The human-readable end-of-run report."""

    def seconds(value: float | None) -> str:
        return "not reached" if value is None else f"{value:.1f} s"

    lengths = ", ".join(f"{length:.1f}" for length in summary.path_length_m)
    localization = [f"  poses           {summary.pose_source}"]
    if summary.ate_m:
        errors = ", ".join(
            f"{m:.2f} m / {deg:.1f} deg"
            for m, deg in zip(summary.ate_m, summary.ate_deg, strict=True)
        )
        localization.append(f"  ATE             {errors}")
    matching = summary.scan_matching
    if matching:
        localization.append(
            f"  scan matching   {matching['accepted']} of {matching['scans']} scans matched, "
            f"{matching['fallbacks']} fell back to odometry, "
            f"{matching['median_match_ms']:.1f} ms median"
        )
    if summary.map_agreement is not None:
        localization.append(f"  map agreement   {100.0 * summary.map_agreement:.2f} %")
    return "\n".join(
        [
            f"exploration {'complete' if summary.complete else 'incomplete'} ({summary.phase})",
            f"  coverage        {100.0 * summary.coverage:.2f} %",
            f"  T90 / T99       {seconds(summary.t90_s)} / {seconds(summary.t99_s)}",
            f"  sim time        {summary.sim_time_s:.1f} s "
            f"(wall {summary.wall_time_s:.1f} s, x{summary.real_time_factor:.1f} real time)",
            f"  path length     {lengths} m",
            f"  collisions      {summary.collisions}",
            f"  goals           {summary.goals_assigned} assigned: {summary.goals_reached} "
            f"reached, {summary.goals_replaced} replaced, {summary.goals_failed} failed",
            *localization,
            f"  outputs         {out_dir}/map.yaml, map.pgm, coverage.csv, summary.json",
        ]
    )


def run_explore(config: FleetConfig, plugins: PluginManager, *, as_json: bool) -> int:
    """Run one exploration; return the exit code (0 complete, 1 incomplete)."""
    setup = build_exploration(config, plugins)
    mission = setup.mission
    progress = ProgressLine(sys.stderr, enabled=not as_json)
    started = time.perf_counter()
    pacer = WallClockPacer(mission.backend.time_s) if config.sim.realtime else None
    try:
        while not mission.done:
            mission.step()
            progress.update(mission, started)
            if pacer is not None:
                time.sleep(pacer.delay_s(mission.backend.time_s))
    except KeyboardInterrupt:
        logger.warning("interrupted at sim time %.1f s", mission.backend.time_s)
    finally:
        progress.update(mission, started, force=True)
        progress.finish()
        wall = time.perf_counter() - started
        summary = summarize(mission, wall)
        out_dir = Path(config.run.out_dir)
        write_outputs(mission, summary, out_dir)
        setup.close()
    if as_json:
        sys.stdout.write(json.dumps(dataclasses.asdict(summary)) + "\n")
    else:
        sys.stdout.write(format_summary(summary, out_dir) + "\n")
    return 0 if summary.complete else 1
