"""The daemon's log lines as ``event`` notifications, from whichever thread logged them."""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Callable

_LEVELS = {logging.INFO: "info", logging.WARNING: "warning", logging.ERROR: "error"}


class EventStream(logging.Handler):
    """A logging handler that hands each record to ``publish`` on the event loop.

    Records logged on worker threads (the fleet runs on one) reach the loop through
    ``call_soon_threadsafe``. The latest ``backlog`` events are kept for new subscribers.

    Parameters
    ----------
    loop : asyncio.AbstractEventLoop
        The daemon's loop.
    publish : callable
        ``publish(event)`` with the event object, called on the loop.
    sim_time : callable
        The current sim time, s (stamped on each event).
    backlog : int
        Events kept.
    """

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        publish: Callable[[dict[str, Any]], None],
        sim_time: Callable[[], float],
        backlog: int = 200,
    ) -> None:
        super().__init__(logging.INFO)
        self._loop = loop
        self._publish = publish
        self._sim_time = sim_time
        self.recent: collections.deque[dict[str, Any]] = collections.deque(maxlen=backlog)

    def emit(self, record: logging.LogRecord) -> None:
        try:
            event = {
                "sim_time_s": round(self._sim_time(), 2),
                "level": _LEVELS.get(record.levelno, "error" if record.levelno > 30 else "info"),
                "source": record.name,
                "message": record.getMessage(),
            }
        except Exception:  # a bad log call must not break the fleet's thread
            self.handleError(record)
            return
        # a closed loop raises RuntimeError: the daemon is gone and nobody listens
        with contextlib.suppress(RuntimeError):
            self._loop.call_soon_threadsafe(self._deliver, event)

    def _deliver(self, event: dict[str, Any]) -> None:
        self.recent.append(event)
        self._publish(event)
