"""How responsive the event loop is: the lateness of a short periodic timer, measured."""

from __future__ import annotations

import asyncio
import collections

import numpy as np


class LoopMonitor:
    """Wakes every ``period_s`` and records how late each wake-up was (the loop's stall).

    Parameters
    ----------
    period_s : float
        Timer period, s.
    window : int
        Latest stalls kept for the percentile.
    """

    def __init__(self, period_s: float = 0.02, window: int = 3000) -> None:
        self.period_s = period_s
        self.worst_stall_s = 0.0
        self._stalls: collections.deque[float] = collections.deque(maxlen=window)

    async def run(self) -> None:
        """Measure until cancelled."""
        loop = asyncio.get_running_loop()
        while True:
            due = loop.time() + self.period_s
            await asyncio.sleep(self.period_s)
            stall = max(0.0, loop.time() - due)
            self._stalls.append(stall)
            self.worst_stall_s = max(self.worst_stall_s, stall)

    def summary(self) -> dict[str, float]:
        """``worst_stall_ms`` since start and ``p99_stall_ms`` of the latest window."""
        p99 = float(np.percentile(self._stalls, 99)) if self._stalls else 0.0
        return {
            "worst_stall_ms": round(self.worst_stall_s * 1e3, 2),
            "p99_stall_ms": round(p99 * 1e3, 2),
        }
