"""The daemon: one asyncio process owning the fleet, the task queue and the control socket.

The fleet advances in slices of sim time on a worker thread (:class:`TaskService`), so the
event loop keeps answering the socket while the robots move. Everything that changes the
fleet (a task, a cancel, a fault, a plugin swap) waits for the end of the running slice
(``fleet_lock``); reads (status, robots, the map) see the snapshot published after every
slice and never wait. Subscribers get that snapshot streamed, at most five times a second,
and the daemon's log lines as events.

SIGTERM and SIGINT stop it cleanly: the slice ends, the fleet stops, the socket is removed
and the database closed, exit code 0. SIGHUP reloads the config (plugin changes apply at
once; a bad config is refused and the old one kept), unless a UI in the same process owns
the terminal: then it means the terminal hung up, and stops the daemon too.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import logging
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fleetd.api.protocol import PROTOCOL_VERSION
from fleetd.api.socket_path import socket_path
from fleetd.api.views import exploration_state, path_points, robot_view, task_view
from fleetd.assembly import build_exploration, build_task_service
from fleetd.core.tasks.model import TaskStatus
from fleetd.daemon_methods import ControlMethods, reload_and_log
from fleetd.server import ControlServer
from fleetd.services.event_stream import EventStream
from fleetd.services.loop_monitor import LoopMonitor
from fleetd.services.pacing import WallClockPacer
from fleetd.services.reconfigure import selected_plugins
from fleetd.services.sim_time_store import open_sim_time_store

if TYPE_CHECKING:
    from collections.abc import Callable

    from fleetd.assembly import ExplorationSetup
    from fleetd.config import FleetConfig
    from fleetd.core.grid import GridSpec
    from fleetd.plugins.manager import PluginManager
    from fleetd.services.task_service import TaskService

logger = logging.getLogger(__name__)

SLICE_S = 1.0
"""Sim time the fleet runs between two looks at the queue and the socket, s."""
REALTIME_SLICE_S = 0.2
"""The slice when paced to the wall clock: short, so that teleop and the UI feel live, s."""
_SNAPSHOT_PERIOD_S = 0.2
"""Wall time between two streamed snapshots, at least, s."""
_RTF_WINDOW_S = 5.0
"""Wall time the real-time factor is averaged over, s."""
_FRONTIER_POINTS = 200
"""Most frontier candidate points a snapshot carries."""


@dataclass(slots=True)
class FleetSnapshot:
    """The fleet as it was at the end of the last slice: what reads and subscribers see."""

    status: dict[str, Any] = field(default_factory=dict)
    robots: list[dict[str, Any]] = field(default_factory=list)
    tasks: list[dict[str, Any]] = field(default_factory=list)
    frontier_goals: list[list[float]] = field(default_factory=list)
    map_version: int = -1
    occupancy: np.ndarray | None = None
    map_spec: GridSpec | None = None


class FleetDaemon:
    """Runs the fleet and serves its control socket until stopped.

    Parameters
    ----------
    config : FleetConfig
        The validated configuration.
    plugins : PluginManager
        Loaded plugins.
    database : Path
        The task queue's SQLite file.
    reload_config : callable, optional
        Reads the config again (the file and the command line's overrides), for
        ``config.reload`` and SIGHUP; without it a reload is refused.
    handle_signals : bool
        Install the SIGTERM/SIGINT/SIGHUP handlers.
    on_hangup : callable, optional
        What SIGHUP does instead of reloading the config (a service manager's convention):
        a UI in the same process stops the daemon with it when its terminal is closed.
    """

    def __init__(
        self,
        config: FleetConfig,
        plugins: PluginManager,
        database: Path,
        *,
        reload_config: Callable[[], FleetConfig] | None = None,
        handle_signals: bool = True,
        on_hangup: Callable[[], None] | None = None,
    ) -> None:
        self.config = config
        self.plugins = plugins
        self.database = database
        self.reload_config = reload_config
        self.handle_signals = handle_signals
        self.on_hangup = on_hangup
        self.finished = threading.Event()
        """Set once :meth:`run` has returned or raised (fleet stopped, queue closed); other
        threads may wait for it."""
        self.socket = socket_path(config)
        self.fleet_lock = asyncio.Lock()
        self.snapshot = FleetSnapshot()
        self.loop_monitor = LoopMonitor()
        self.service: TaskService | None = None
        self.setup: ExplorationSetup | None = None
        self.server: ControlServer | None = None
        self.events: EventStream | None = None
        self._stop = asyncio.Event()
        self._rtf_samples: collections.deque[tuple[float, float]] = collections.deque()
        self._last_broadcast_wall = -1e9
        self._merges_seen = -1
        self._background: set[asyncio.Task[Any]] = set()

    @property
    def slice_s(self) -> float:
        """Sim time per slice."""
        return REALTIME_SLICE_S if self.config.sim.realtime else SLICE_S

    def stop(self) -> None:
        """Ask the daemon to stop after the running slice."""
        if not self._stop.is_set():
            logger.info("stopping")
        self._stop.set()

    async def run(self) -> int:
        """Serve until :meth:`stop` (or a signal); the exit code."""
        try:
            return await self._run()
        finally:
            self.finished.set()

    async def _run(self) -> int:
        loop = asyncio.get_running_loop()
        self._install_signals(loop)
        self.setup = setup = build_exploration(
            self.config, self.plugins, explore=True, serve_tasks=True
        )
        mission = setup.mission
        self.events = EventStream(loop, self._broadcast_event, lambda: mission.backend.time_s)
        fleet_logger = logging.getLogger("fleetd")
        fleet_logger.addHandler(self.events)
        if fleet_logger.getEffectiveLevel() > logging.INFO:
            fleet_logger.setLevel(logging.INFO)  # events carry info lines; stderr keeps its level
        monitor = loop.create_task(self.loop_monitor.run())
        try:
            async with open_sim_time_store(self.database, mission.backend) as store:
                self.service = build_task_service(self.config, self.plugins, setup, store)
                await self.service.start()
                await self.publish()
                methods = ControlMethods(self)
                async with ControlServer(self.socket, methods.handlers()) as server:
                    self.server = server
                    logger.info(
                        "fleetd running: %d robot(s), socket %s", len(mission.agents), self.socket
                    )
                    await self._serve(mission)
                    mission.stop()
                    self.server = None
        finally:
            monitor.cancel()
            for task in list(self._background):
                task.cancel()
            fleet_logger.removeHandler(self.events)
            setup.close()
            self._remove_signals(loop)
        logger.info("fleetd stopped at sim time %.1f s", mission.backend.time_s)
        return 0

    async def _serve(self, mission: Any) -> None:
        assert self.service is not None
        pacer = WallClockPacer(mission.backend.time_s)
        while not self._stop.is_set() and not mission.done:
            async with self.fleet_lock:
                await self.service.advance(self.slice_s)
            await self.publish()
            delay = pacer.delay_s(mission.backend.time_s) if self.config.sim.realtime else 0.0
            # a zero wait still yields, so requests are answered between slices
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self._stop.wait(), delay)

    # -- signals ----------------------------------------------------------------------------

    def _install_signals(self, loop: asyncio.AbstractEventLoop) -> None:
        if not self.handle_signals:
            return
        for signum in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(signum, self.stop)
        loop.add_signal_handler(signal.SIGHUP, self.on_hangup or self._reload_on_signal)

    def _remove_signals(self, loop: asyncio.AbstractEventLoop) -> None:
        if not self.handle_signals:
            return
        for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            loop.remove_signal_handler(signum)

    def _reload_on_signal(self) -> None:
        task = asyncio.get_running_loop().create_task(reload_and_log(self))
        self._background.add(task)
        task.add_done_callback(self._background.discard)

    # -- state ------------------------------------------------------------------------------

    def real_time_factor(self) -> float:
        """Sim seconds per wall second over the last few wall seconds."""
        samples = self._rtf_samples
        if len(samples) < 2:
            return 0.0
        (wall0, sim0), (wall1, sim1) = samples[0], samples[-1]
        return round((sim1 - sim0) / max(wall1 - wall0, 1e-9), 2)

    async def publish(self) -> None:
        """Take the snapshot reads see and stream it (between slices, or under ``fleet_lock``:
        the fleet is still)."""
        assert self.service is not None
        mission = self.service.mission
        wall = time.monotonic()
        self._rtf_samples.append((wall, mission.backend.time_s))
        while len(self._rtf_samples) > 2 and wall - self._rtf_samples[0][0] > _RTF_WINDOW_S:
            self._rtf_samples.popleft()
        snapshot = self.snapshot
        merged = mission.merged
        if mission.stats.map_updates != self._merges_seen and merged is not None:
            self._merges_seen = mission.stats.map_updates
            occupancy = merged.occupancy()
            unchanged = (
                snapshot.occupancy is not None
                and snapshot.map_spec == merged.spec
                and np.array_equal(snapshot.occupancy, occupancy)
            )
            if not unchanged:  # the version counts changes, so clients fetch only those
                snapshot.occupancy, snapshot.map_spec = occupancy, merged.spec
                snapshot.map_version += 1
        snapshot.robots = [robot_view(agent, mission) for agent in mission.agents]
        snapshot.frontier_goals = path_points(mission.frontier_points, _FRONTIER_POINTS)
        live = await self.service.store.tasks([TaskStatus.PENDING, TaskStatus.ACTIVE])
        now = self.service.store.now()
        snapshot.tasks = [task_view(task, now) for task in live]
        counts = await self.service.store.counts()
        snapshot.status = self._status(mission, counts)
        if self.server is not None and wall - self._last_broadcast_wall >= _SNAPSHOT_PERIOD_S:
            self._last_broadcast_wall = wall
            self.server.broadcast(
                "snapshot",
                {
                    "status": snapshot.status,
                    "robots": snapshot.robots,
                    "frontier_goals": snapshot.frontier_goals,
                    "tasks": snapshot.tasks,
                },
            )

    def _status(self, mission: Any, counts: dict[TaskStatus, int]) -> dict[str, Any]:
        assert self.service is not None
        online = sum(robot["online"] for robot in self.snapshot.robots)
        return {
            "protocol": PROTOCOL_VERSION,
            "sim_time_s": round(mission.backend.time_s, 3),
            "real_time_factor": self.real_time_factor(),
            "phase": mission.phase.value,
            "exploration": exploration_state(mission),
            "coverage": round(mission.coverage.latest, 5),
            "robots": len(mission.agents),
            "robots_online": online,
            "queue": {status.value: count for status, count in counts.items()},
            "selected": selected_plugins(self.config),
            "map_version": self.snapshot.map_version,
            "loop": self.loop_monitor.summary(),
            "clock": self.service.store.now().isoformat(),
        }

    def _broadcast_event(self, event: dict[str, Any]) -> None:
        if self.server is not None:
            self.server.broadcast("event", event)
