"""Pacing a simulation to the wall clock (``sim.realtime``), for people watching it."""

from __future__ import annotations

import time


class WallClockPacer:
    """How long to wait so that sim time does not run ahead of wall-clock time.

    Parameters
    ----------
    sim_start_s : float
        Sim time at the start, s.
    clock : callable, optional
        Monotonic wall clock, s (``time.monotonic``).
    """

    def __init__(self, sim_start_s: float, clock=time.monotonic) -> None:
        self._clock = clock
        self._wall_start_s = clock()
        self._sim_start_s = sim_start_s

    def delay_s(self, sim_now_s: float) -> float:
        """Seconds to wait before simulating past ``sim_now_s`` (0 when behind)."""
        ahead = (sim_now_s - self._sim_start_s) - (self._clock() - self._wall_start_s)
        return max(0.0, ahead)
