"""The task queue stamped in sim time, never going back in time across runs."""

from __future__ import annotations

from contextlib import asynccontextmanager
from datetime import UTC, datetime, timedelta
from typing import TYPE_CHECKING

from fleetd.store import open_store

if TYPE_CHECKING:
    from collections.abc import AsyncIterator
    from pathlib import Path

    from fleetd.core.sim.backend import RobotBackend
    from fleetd.store.queue import TaskStore


class SimTimeClock:
    """Now, in sim time: ``origin`` plus the backend's clock (as ROS nodes with use_sim_time).

    The queue's wait and travel times are then those of the simulated fleet.
    """

    def __init__(self, backend: RobotBackend) -> None:
        self._backend = backend
        self.origin = datetime.now(UTC)

    def __call__(self) -> datetime:
        return self.origin + timedelta(seconds=self._backend.time_s)


@asynccontextmanager
async def open_sim_time_store(database: Path, backend: RobotBackend) -> AsyncIterator[TaskStore]:
    """Open the queue with a sim-time clock that starts after the newest time it holds.

    An earlier run's sim clock may have run ahead of the wall clock: starting after it keeps
    time in the queue from going backwards.
    """
    clock = SimTimeClock(backend)
    async with open_store(database, clock) as store:
        latest = await store.latest_timestamp()
        if latest is not None and latest >= clock.origin:
            clock.origin = latest + timedelta(seconds=1)
        yield store
