"""The daemon: one asyncio process owning the fleet, the task queue and the control socket.

The fleet advances in one-second sim slices on a worker thread (:class:`TaskService`), so
the event loop keeps answering the socket while the robots move. Everything that changes
the fleet (a task, a cancel) waits for the end of the running slice (``_fleet_lock``);
status requests read the snapshot published after every slice and never wait. SIGTERM and
SIGINT stop it cleanly: the slice ends, the fleet stops, the socket is removed and the
database closed, exit code 0.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import signal
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleetd.api.protocol import (
    INVALID_PARAMS,
    PROTOCOL_VERSION,
    ProtocolError,
    reject_unknown,
    require_int,
    require_number,
    require_str,
)
from fleetd.assembly import build_exploration, build_task_service
from fleetd.core.tasks.model import TaskError, TaskStatus
from fleetd.server import ControlServer
from fleetd.services.pacing import WallClockPacer
from fleetd.services.sim_time_store import open_sim_time_store

if TYPE_CHECKING:
    from collections.abc import Awaitable, Callable

    from fleetd.config import FleetConfig
    from fleetd.core.tasks.model import Task
    from fleetd.plugins.manager import PluginManager
    from fleetd.services.task_service import TaskService

logger = logging.getLogger(__name__)

_SLICE_S = 1.0
"""Sim time the fleet runs between two looks at the queue and the socket, s."""


def socket_path(config: FleetConfig) -> Path:
    """``run.socket``, else ``$XDG_RUNTIME_DIR/fleetd/fleetd.sock``, else in the state dir."""
    if config.run.socket:
        return Path(config.run.socket).expanduser()
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        return Path(runtime) / "fleetd" / "fleetd.sock"
    return Path(config.run.state_dir).expanduser() / "fleetd.sock"


@dataclass(frozen=True, slots=True)
class _Snapshot:
    """What status requests see: the fleet as it was at the end of the last slice."""

    sim_time_s: float
    phase: str
    coverage: float
    robots: tuple[dict[str, Any], ...]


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
    """

    def __init__(self, config: FleetConfig, plugins: PluginManager, database: Path) -> None:
        self.config = config
        self.plugins = plugins
        self.database = database
        self.socket = socket_path(config)
        self._stop = asyncio.Event()
        self._fleet_lock = asyncio.Lock()
        self._service: TaskService | None = None
        self._snapshot = _Snapshot(0.0, "starting", 0.0, ())

    def stop(self) -> None:
        """Ask the daemon to stop after the running slice."""
        if not self._stop.is_set():
            logger.info("stopping")
        self._stop.set()

    async def run(self) -> int:
        """Serve until :meth:`stop` (or a signal); the exit code."""
        loop = asyncio.get_running_loop()
        for signum in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(signum, self.stop)
        setup = build_exploration(self.config, self.plugins, explore=True, serve_tasks=True)
        mission = setup.mission
        try:
            async with open_sim_time_store(self.database, mission.backend) as store:
                self._service = build_task_service(self.config, self.plugins, setup, store)
                await self._service.start()
                self._publish()
                async with ControlServer(self.socket, self._handlers()):
                    logger.info(
                        "fleetd running: %d robot(s), socket %s", len(mission.agents), self.socket
                    )
                    pacer = WallClockPacer(mission.backend.time_s)
                    while not self._stop.is_set() and not mission.done:
                        async with self._fleet_lock:
                            await self._service.advance(_SLICE_S)
                        self._publish()
                        if self.config.sim.realtime:
                            with contextlib.suppress(TimeoutError):
                                delay = pacer.delay_s(mission.backend.time_s)
                                await asyncio.wait_for(self._stop.wait(), delay)
                    mission.stop()
        finally:
            setup.close()
            for signum in (signal.SIGTERM, signal.SIGINT):
                loop.remove_signal_handler(signum)
        logger.info("fleetd stopped at sim time %.1f s", mission.backend.time_s)
        return 0

    # -- state ------------------------------------------------------------------------------

    def _publish(self) -> None:
        """Take the snapshot status requests read (between slices: the fleet is still)."""
        assert self._service is not None
        mission = self._service.mission
        robots = []
        for agent in mission.agents:
            pose = agent.working_pose
            active = mission.tasks.active.get(agent.name)
            robots.append(
                {
                    "name": agent.name,
                    "pose": {
                        "x": round(pose.x, 3),
                        "y": round(pose.y, 3),
                        "theta": round(pose.theta, 4),
                    },
                    "state": agent.navigator.status.value,
                    "task": None if active is None else active.task_id,
                    "distance_m": round(agent.path_length_m, 2),
                    "merged": agent.merged,
                }
            )
        self._snapshot = _Snapshot(
            round(mission.backend.time_s, 3),
            mission.phase.value,
            round(mission.coverage.latest, 5),
            tuple(robots),
        )

    # -- methods ----------------------------------------------------------------------------

    def _handlers(self) -> dict[str, Callable[[dict[str, Any]], Awaitable[Any]]]:
        return {
            "status": self._status,
            "robots.list": self._robots,
            "task.submit": self._task_submit,
            "task.cancel": self._task_cancel,
            "task.list": self._task_list,
            "plugins.list": self._plugins,
        }

    async def _status(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ())
        assert self._service is not None
        counts = await self._service.store.counts()
        snapshot = self._snapshot
        return {
            "protocol": PROTOCOL_VERSION,
            "sim_time_s": snapshot.sim_time_s,
            "phase": snapshot.phase,
            "coverage": snapshot.coverage,
            "robots": len(snapshot.robots),
            "queue": {status.value: count for status, count in counts.items()},
        }

    async def _robots(self, params: dict[str, Any]) -> list[dict[str, Any]]:
        reject_unknown(params, ())
        return list(self._snapshot.robots)

    async def _task_submit(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("x", "y", "priority", "key"))
        x, y = require_number(params, "x"), require_number(params, "y")
        priority = require_int(params, "priority", minimum=-1000, maximum=1000, default=0)
        key = require_str(params, "key", default=None)
        assert self._service is not None
        async with self._fleet_lock:
            try:
                task = await self._service.submit(x, y, priority=priority, key=key)
            except TaskError as error:
                raise ProtocolError(
                    INVALID_PARAMS,
                    f"{error.field}: {error.message}",
                    data={"field": f"params.{error.field}", "code": error.code},
                ) from None
        return _task_json(task)

    async def _task_cancel(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("id",))
        task_id = require_int(params, "id", minimum=1)
        assert self._service is not None
        async with self._fleet_lock:
            try:
                task = await self._service.cancel(task_id)
            except TaskError as error:
                raise ProtocolError(
                    INVALID_PARAMS, f"{error.field}: {error.message}", data={"field": "params.id"}
                ) from None
        return _task_json(task)

    async def _task_list(self, params: dict[str, Any]) -> list[dict[str, Any]]:
        reject_unknown(params, ("status",))
        names = [status.value for status in TaskStatus]
        wanted = require_str(params, "status", choices=names, default=None)
        assert self._service is not None
        statuses = None if wanted is None else [TaskStatus(wanted)]
        return [_task_json(task) for task in await self._service.store.tasks(statuses)]

    async def _plugins(self, params: dict[str, Any]) -> dict[str, list[str]]:
        reject_unknown(params, ())
        return {
            role: [name for name, _ in entries] for role, entries in self.plugins.describe().items()
        }


def _task_json(task: Task) -> dict[str, Any]:
    """A task as the API shows it."""
    return {
        "id": task.id,
        "x": task.x,
        "y": task.y,
        "status": task.status.value,
        "priority": task.priority,
        "bot": task.bot,
        "attempts": task.attempts,
        "added_at": task.added_at.isoformat(),
        "error_code": task.error_code,
        "message": task.message,
    }
