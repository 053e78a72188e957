"""The daemon's control methods (docs/control-api.md): params checked, fleet changed safely.

Reads answer from the published snapshot at once. Changes to the fleet wait for the end of
the running slice (the daemon's ``fleet_lock``), so the fleet's thread never sees them half
made; a teleop command to a robot already under manual control is one atomic swap of its
latest command and does not wait.
"""

from __future__ import annotations

import asyncio
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleetd.api.map_codec import encode_map
from fleetd.api.protocol import (
    DAEMON_BUSY,
    INVALID_PARAMS,
    ProtocolError,
    reject_unknown,
    require_int,
    require_number,
    require_str,
)
from fleetd.api.views import exploration_state, task_view
from fleetd.config import ConfigError
from fleetd.core.fleet.operator import FleetOperator
from fleetd.core.tasks.model import TaskError, TaskStatus
from fleetd.core.world.mapio import save_map
from fleetd.core.world.occupancy_map import OccupancyMap
from fleetd.plugins.registry import PluginError
from fleetd.services.reconfigure import PLUGIN_KEYS, plan_reload, selected_plugins

if TYPE_CHECKING:
    from collections.abc import Awaitable, Callable

    from fleetd.daemon import FleetDaemon
    from fleetd.services.task_service import TaskService

logger = logging.getLogger(__name__)

CONFIG_REJECTED = -32003
"""JSON-RPC error code of a config reload that was refused (the old config is kept)."""

FAULT_KINDS = ("stick", "unstick", "disable")
_TELEOP_TIMEOUT_S = (0.05, 5.0)


class ControlMethods:
    """The handlers of one daemon's control server.

    Parameters
    ----------
    daemon : FleetDaemon
        The running daemon (its service, snapshot, lock and config).
    """

    def __init__(self, daemon: FleetDaemon) -> None:
        self.daemon = daemon
        self._encoded: tuple[int, dict[str, Any]] | None = None

    def handlers(self) -> dict[str, Callable[[dict[str, Any]], Awaitable[Any]]]:
        """Method name -> handler, for :class:`~fleetd.server.ControlServer`."""
        return {
            "status": self.status,
            "robots.list": self.robots,
            "task.submit": self.task_submit,
            "task.cancel": self.task_cancel,
            "task.list": self.task_list,
            "map.get": self.map_get,
            "map.save": self.map_save,
            "exploration.start": self.exploration_start,
            "exploration.pause": self.exploration_pause,
            "exploration.resume": self.exploration_resume,
            "plugins.list": self.plugins_list,
            "config.reload": self.config_reload,
            "teleop": self.teleop,
            "teleop.release": self.teleop_release,
            "fault.inject": self.fault_inject,
            "events.recent": self.events_recent,
        }

    @property
    def _operator(self) -> FleetOperator:
        return FleetOperator(self._service.mission)

    @property
    def _service(self) -> TaskService:
        service = self.daemon.service
        assert service is not None
        return service

    # -- reads ------------------------------------------------------------------------------

    async def status(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ())
        counts = await self._service.store.counts()
        return {
            **self.daemon.snapshot.status,
            "real_time_factor": self.daemon.real_time_factor(),
            "queue": {status.value: count for status, count in counts.items()},
            "loop": self.daemon.loop_monitor.summary(),
            "clock": self._service.store.now().isoformat(),
        }

    async def robots(self, params: dict[str, Any]) -> list[dict[str, Any]]:
        reject_unknown(params, ())
        return list(self.daemon.snapshot.robots)

    async def task_list(self, params: dict[str, Any]) -> list[dict[str, Any]]:
        reject_unknown(params, ("status",))
        names = [status.value for status in TaskStatus]
        wanted = require_str(params, "status", choices=names, default=None)
        statuses = None if wanted is None else [TaskStatus(wanted)]
        store = self._service.store
        now = store.now()
        return [task_view(task, now) for task in await store.tasks(statuses)]

    async def map_get(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("since",))
        since = require_int(params, "since", default=None)
        snapshot = self.daemon.snapshot
        version = snapshot.map_version
        if since is not None and since == version:
            return {"version": version, "unchanged": True}
        if snapshot.occupancy is None or snapshot.map_spec is None:
            raise ProtocolError(DAEMON_BUSY, "no map yet: the robots have not scanned")
        if self._encoded is None or self._encoded[0] != version:
            encoded = await asyncio.to_thread(
                encode_map, snapshot.occupancy, snapshot.map_spec, version
            )
            self._encoded = (version, encoded)
        return self._encoded[1]

    async def events_recent(self, params: dict[str, Any]) -> list[dict[str, Any]]:
        reject_unknown(params, ("limit",))
        limit = require_int(params, "limit", minimum=1, maximum=1000, default=100)
        events = self.daemon.events
        return [] if events is None else list(events.recent)[-limit:]

    async def plugins_list(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ())
        installed = {
            role: [name for name, _ in entries]
            for role, entries in self.daemon.plugins.describe().items()
        }
        return {"installed": installed, "selected": selected_plugins(self.daemon.config)}

    # -- tasks ------------------------------------------------------------------------------

    async def task_submit(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("x", "y", "priority", "key"))
        x, y = require_number(params, "x"), require_number(params, "y")
        priority = require_int(params, "priority", minimum=-1000, maximum=1000, default=0)
        key = require_str(params, "key", default=None)
        async with self.daemon.fleet_lock:
            try:
                task = await self._service.submit(x, y, priority=priority, key=key)
            except TaskError as error:
                raise ProtocolError(
                    INVALID_PARAMS,
                    f"{error.field}: {error.message}",
                    data={"field": f"params.{error.field}", "code": error.code},
                ) from None
        return task_view(task, self._service.store.now())

    async def task_cancel(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("id",))
        task_id = require_int(params, "id", minimum=1)
        async with self.daemon.fleet_lock:
            try:
                task = await self._service.cancel(task_id)
            except TaskError as error:
                raise ProtocolError(
                    INVALID_PARAMS, f"{error.field}: {error.message}", data={"field": "params.id"}
                ) from None
        return task_view(task, self._service.store.now())

    # -- the map ----------------------------------------------------------------------------

    async def map_save(self, params: dict[str, Any]) -> dict[str, str]:
        reject_unknown(params, ("dir",))
        directory = Path(require_str(params, "dir")).expanduser()
        if not directory.is_absolute():
            raise _bad("dir", f"{str(directory)!r} is not an absolute path")
        snapshot = self.daemon.snapshot
        if snapshot.occupancy is None or snapshot.map_spec is None:
            raise ProtocolError(DAEMON_BUSY, "no map yet: the robots have not scanned")
        grid = OccupancyMap(snapshot.occupancy, snapshot.map_spec)
        try:
            yaml_path, image_path = await asyncio.to_thread(_save_in, grid, directory)
        except OSError as error:
            raise _bad("dir", f"cannot write the map to {directory}: {error.strerror}") from None
        logger.info("map saved to %s", yaml_path)
        return {"yaml": str(yaml_path), "pgm": str(image_path)}

    # -- exploration ------------------------------------------------------------------------

    async def exploration_start(self, params: dict[str, Any]) -> dict[str, str]:
        reject_unknown(params, ())
        async with self.daemon.fleet_lock:
            self._operator.restart_exploration()
            await self.daemon.publish()
        return {"exploration": exploration_state(self._service.mission)}

    async def exploration_pause(self, params: dict[str, Any]) -> dict[str, str]:
        reject_unknown(params, ())
        async with self.daemon.fleet_lock:
            self._operator.pause_exploration()
            await self.daemon.publish()
        return {"exploration": exploration_state(self._service.mission)}

    async def exploration_resume(self, params: dict[str, Any]) -> dict[str, str]:
        reject_unknown(params, ())
        async with self.daemon.fleet_lock:
            self._operator.resume_exploration()
            await self.daemon.publish()
        return {"exploration": exploration_state(self._service.mission)}

    # -- teleop and faults ------------------------------------------------------------------

    async def teleop(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("bot", "linear", "angular", "timeout_s"))
        robots = self.daemon.config.robots
        bot = self._robot(params)
        top, turn = robots.max_linear_speed, robots.max_angular_speed
        linear = require_number(params, "linear", minimum=-top, maximum=top)
        angular = require_number(params, "angular", minimum=-turn, maximum=turn)
        timeout_s = require_number(
            params, "timeout_s", minimum=_TELEOP_TIMEOUT_S[0], maximum=_TELEOP_TIMEOUT_S[1],
            default=0.5,
        )  # fmt: skip
        mission = self._service.mission
        if bot in mission.manual:  # already driven by hand: swap the command, no waiting
            now = mission.backend.time_s
            until = mission.manual.command(bot, linear, angular, now, timeout_s).until_s
        else:
            async with self.daemon.fleet_lock:
                try:
                    until = self._operator.drive_manually(bot, linear, angular, timeout_s)
                    await self.daemon.publish()
                except ValueError as error:
                    raise ProtocolError(DAEMON_BUSY, str(error), data={"bot": bot}) from None
        return {"bot": bot, "manual": True, "until_s": round(until, 3)}

    async def teleop_release(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("bot",))
        bot = self._robot(params)
        async with self.daemon.fleet_lock:
            self._operator.release_manual(bot)
            await self.daemon.publish()
        return {"bot": bot, "manual": False}

    async def fault_inject(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ("bot", "kind"))
        bot = self._robot(params)
        kind = require_str(params, "kind", choices=FAULT_KINDS)
        service = self._service
        async with self.daemon.fleet_lock:
            mission = service.mission
            if kind == "disable":
                self._operator.release_manual(bot)
                mission.tasks.disable(bot, "disabled by fault injection")
            else:
                mission.backend.stick(bot, kind == "stick")  # type: ignore[attr-defined]
                logger.info("fault: %s wheels %s", bot, "locked" if kind == "stick" else "free")
            await service.settle()
            await self.daemon.publish()
        return {"bot": bot, "kind": kind, "sim_time_s": round(mission.backend.time_s, 3)}

    def _robot(self, params: dict[str, Any]) -> str:
        names = [agent.name for agent in self._service.mission.agents]
        return require_str(params, "bot", choices=names)

    # -- config -----------------------------------------------------------------------------

    async def config_reload(self, params: dict[str, Any]) -> dict[str, Any]:
        reject_unknown(params, ())
        return await reload_config(self.daemon)


async def reload_config(daemon: FleetDaemon) -> dict[str, Any]:
    """Read the config again and swap the plugins it changes; the reply of ``config.reload``.

    Raises
    ------
    ProtocolError
        CONFIG_REJECTED, naming the file and key, when the new config does not load or
        selects a plugin that cannot be built; the running config stays as it was.
    """
    if daemon.reload_config is None:
        raise ProtocolError(CONFIG_REJECTED, "this daemon was started without a reloadable config")
    try:
        new = daemon.reload_config()
        daemon.plugins.validate_selection(new)
        plan = plan_reload(daemon.config, new)
        built = _build_plugins(daemon, new, plan.roles)
    except ConfigError as error:
        raise ProtocolError(CONFIG_REJECTED, str(error), data={"key": error.key}) from None
    except (PluginError, ValueError, TypeError) as error:
        key = next((k for k in PLUGIN_KEYS.values() if k in str(error)), None)
        raise ProtocolError(CONFIG_REJECTED, str(error), data={"key": key}) from None
    service = daemon.service
    assert service is not None
    async with daemon.fleet_lock:
        FleetOperator(service.mission).use_plugins(**built)
        if "allocator" in built:
            service.allocator = built["allocator"]
        if "planner" in plan.roles:
            service.planners[new.planning.planner] = built["planner"]()
        daemon.config = new
        await daemon.publish()
    if plan.roles:
        logger.info("config reloaded: plugins %s now %s", plan.roles, selected_plugins(new))
    if plan.restart_required:
        logger.warning("config reloaded: %s take effect after a restart", plan.restart_required)
    return {
        "changed": plan.changed,
        "applied": plan.roles,
        "restart_required": plan.restart_required,
        "selected": selected_plugins(new),
    }


async def reload_and_log(daemon: FleetDaemon) -> None:
    """SIGHUP: reload, logging the outcome (there is nobody to reply to)."""
    try:
        await reload_config(daemon)
    except ProtocolError as error:
        logger.error("config reload refused, the running config is kept: %s", error.message)


def _build_plugins(daemon: FleetDaemon, config: Any, roles: list[str]) -> dict[str, Any]:
    """New instances (factories for per-robot plugins) of the roles to swap, built up front
    so that a plugin that cannot be built leaves the fleet as it was."""
    plugins = daemon.plugins
    built: dict[str, Any] = {}
    if "exploration" in roles:
        built["strategy"] = plugins.create_exploration_strategy(config)
    if "merger" in roles:
        built["merger"] = plugins.create_merger(config)
    if "allocator" in roles:
        built["allocator"] = plugins.create_allocator(config)
    if "planner" in roles:
        plugins.create_planner(config)  # fails here, not inside the fleet
        built["planner"] = lambda: plugins.create_planner(config)
    if "smoother" in roles:
        plugins.create_smoother(config)
        built["smoother"] = lambda: plugins.create_smoother(config)
    return built


def _save_in(grid: OccupancyMap, directory: Path) -> tuple[Path, Path]:
    directory.mkdir(parents=True, exist_ok=True)
    return save_map(grid, directory / "map.yaml")


def _bad(name: str, problem: str) -> ProtocolError:
    field = f"params.{name}"
    return ProtocolError(INVALID_PARAMS, f"{field}: {problem}", data={"field": field})
