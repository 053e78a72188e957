"""Exploration decisions taken in the background: computed on a snapshot, applied later.

A decision (frontiers, a distance field per robot, the allocation) takes tens of milliseconds
at eight robots. Taken inside a control period it holds up the whole fleet, while the
simulation process, a period ahead, waits for commands. Here the strategy runs in a background
thread on a snapshot of the state of the period that asked for it, and the decision takes effect
a fixed sim time later, ``latency_s``. The robots keep driving meanwhile, as they do while a
ROS explorer plans. A run does not depend on the machine's speed: a decision not ready when
its time comes is waited for. With ``latency_s`` 0 a decision is computed when asked for and
applied in the same control period.

One thread computes every decision, in the order they were asked for. A strategy that keeps
state between decisions therefore sees them in that order and never two at once.
"""

from __future__ import annotations

import os
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fleetd.core.exploration.protocol import (
        ExplorationDecision,
        ExplorationStrategy,
        ExplorationView,
    )

_DUE_TOLERANCE_S = 1e-6
"""A decision is due when the clock is this close to its time (sim time is a float sum)."""


@cache
def _thread() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="fleetd-decide")


# a forked child inherits the executor object but not its thread: it must make its own
os.register_at_fork(after_in_child=_thread.cache_clear)


@dataclass(frozen=True, slots=True)
class DueDecision:
    """A decision whose time has come.

    Attributes
    ----------
    key : str
        Who asked: ``SHARED`` for the merged robots, a robot's name for its own map.
    view : ExplorationView
        The snapshot it was taken on.
    decision : ExplorationDecision
        The strategy's answer.
    """

    key: str
    view: ExplorationView
    decision: ExplorationDecision


@dataclass(frozen=True, slots=True)
class _Pending:
    key: str
    view: ExplorationView
    due_s: float
    result: Future[ExplorationDecision]


class DeferredDecisions:
    """Exploration decisions in flight, each applied ``latency_s`` after the state it was
    taken on.

    Parameters
    ----------
    latency_s : float
        Sim time from a decision's snapshot to its effect, s (>= 0; 0: at once, in the
        caller's thread).
    """

    SHARED = ""
    """The key of the decision for the robots on the merged map (no robot is named so)."""

    def __init__(self, latency_s: float) -> None:
        if not latency_s >= 0.0:
            raise ValueError(f"decision latency must be >= 0 s, got {latency_s}")
        self.latency_s = latency_s
        self._pending: list[_Pending] = []

    def in_flight(self, key: str) -> bool:
        """True while a decision asked for by ``key`` has not been handed out or discarded."""
        return any(pending.key == key for pending in self._pending)

    def submit(self, key: str, strategy: ExplorationStrategy, view: ExplorationView) -> None:
        """Start ``strategy.decide(view)``; it is due at ``view.now_s + latency_s``.

        ``view`` must not change afterwards: it is read in the background.
        """
        if self.latency_s > 0.0:
            result = _thread().submit(strategy.decide, view)
        else:
            result = Future()
            result.set_result(strategy.decide(view))
        self._pending.append(_Pending(key, view, view.now_s + self.latency_s, result))

    def due(self, now_s: float) -> list[DueDecision]:
        """The decisions whose time has come, in the order asked for (waits for unfinished
        ones; a strategy's exception is raised here)."""
        ready = []
        while self._pending and self._pending[0].due_s <= now_s + _DUE_TOLERANCE_S:
            pending = self._pending.pop(0)
            ready.append(DueDecision(pending.key, pending.view, pending.result.result()))
        return ready

    def discard(self) -> None:
        """Forget every decision in flight (what was running finishes, unused)."""
        self._pending.clear()
