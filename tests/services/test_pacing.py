"""sim.realtime paces the simulation to the wall clock."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from fleetd.services.pacing import WallClockPacer

ROOT = Path(__file__).resolve().parents[2]


def test_the_pacer_waits_only_while_sim_time_is_ahead():
    now = [100.0]
    pacer = WallClockPacer(sim_start_s=5.0, clock=lambda: now[0])
    assert pacer.delay_s(5.0) == 0.0
    assert pacer.delay_s(7.5) == 2.5  # 2.5 s simulated in no wall time
    now[0] = 101.0
    assert pacer.delay_s(7.5) == 1.5
    now[0] = 110.0
    assert pacer.delay_s(7.5) == 0.0  # behind the wall clock: no wait


def test_a_realtime_exploration_takes_as_long_as_it_simulates(tmp_path):
    started = time.monotonic()
    result = subprocess.run(
        [sys.executable, "-m", "fleetd", "explore", "--set", "world.size_m=8",
         "--set", "sim.realtime=true", "--max-sim-time", "3", "--out", str(tmp_path), "--json"],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    elapsed = time.monotonic() - started
    summary = json.loads(result.stdout)
    assert summary["sim_time_s"] == 3.0
    assert summary["wall_time_s"] >= 2.9 and elapsed >= 2.9
    assert summary["real_time_factor"] <= 1.05
