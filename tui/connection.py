"""The TUI's link to the daemon: one subscribed connection, re-opened with backoff when lost.

:meth:`DaemonLink.run` is the app's connection worker. It turns the daemon's notifications
into messages (:func:`message_for`), fetches the map when ``status.map_version`` moves and the
task list when the queue counts move, and posts :class:`LinkDown` with the next retry time
whenever it is not connected. Calls for the user go through :meth:`DaemonLink.call`.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import TYPE_CHECKING, Any

from fleetd.api.client import DaemonNotRunning, FleetClient, RemoteError
from tui.map_data import MapFormatError, decode_map
from tui.messages import (
    EventArrived,
    LinkDown,
    LinkUp,
    MapArrived,
    SnapshotArrived,
    TasksListed,
)

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from textual.message import Message

    from fleetd.api.client import Notification

logger = logging.getLogger(__name__)

FIRST_RETRY_S = 0.1
"""Wait before the first reconnection attempt, s of wall time."""
MAX_RETRY_S = 2.0
"""Longest wait between attempts (the backoff doubles up to this), s."""
MAP_PERIOD_S = 0.5
"""Shortest wall time between two map fetches: the map grows slowly, robots move at 5 Hz."""
CONNECT_TIMEOUT_S = 2.0
CALL_TIMEOUT_S = 10.0
EVENT_BACKLOG = 50
"""The daemon's latest events shown on the first connection (what happened before it)."""


class _HungUp(Exception):
    """The daemon closed the connection."""


def message_for(notification: Notification) -> Message | None:
    """The app message carrying a notification (None for a kind the TUI does not show)."""
    if notification.method == "snapshot":
        return SnapshotArrived(notification.params)
    if notification.method == "event":
        return EventArrived(notification.params)
    return None


def next_retry_s(previous_s: float | None) -> float:
    """The wait before the next attempt: doubling from FIRST_RETRY_S, at most MAX_RETRY_S."""
    if previous_s is None:
        return FIRST_RETRY_S
    return min(MAX_RETRY_S, 2 * previous_s)


class DaemonLink:
    """Keeps the app connected to the daemon at ``socket``; posts what it learns via ``post``."""

    def __init__(self, socket: Path, post: Callable[[Message], object]) -> None:
        self.socket = socket
        self._post = post
        self._client: FleetClient | None = None
        self._retry_now = asyncio.Event()
        self._map_wanted = asyncio.Event()
        self._tasks_wanted = asyncio.Event()
        self._map_version: int | None = None
        self._queue_counts: tuple[tuple[str, int], ...] | None = None
        self._events_replayed = False

    @property
    def connected(self) -> bool:
        """Whether a subscribed connection is open."""
        return self._client is not None and self._client.connected

    def reconnect(self) -> None:
        """Try again now (when connected: hang up and connect afresh)."""
        self._retry_now.set()

    async def call(self, method: str, **params: Any) -> Any:
        """One request to the daemon.

        Raises
        ------
        DaemonNotRunning
            Not connected.
        RemoteError
            The daemon refused it.
        """
        client = self._client
        if client is None or not client.connected:
            raise DaemonNotRunning(f"not connected to the daemon at {self.socket}")
        return await client.call(method, CALL_TIMEOUT_S, **params)

    async def run(self) -> None:
        """Connect, serve the session, and reconnect with backoff, until cancelled."""
        retry_s: float | None = None
        while True:
            self._retry_now.clear()
            try:
                reason = await self._session()
            except Exception as error:  # a bug here must not leave the UI showing frozen data
                logger.exception("the daemon link failed")
                reason = f"the TUI's link failed: {error!r}"
            if reason is None:  # it was up: start the backoff afresh
                retry_s = None
            if self._retry_now.is_set():  # the user asked for a fresh connection
                reason = reason or "reconnecting, as asked"
                wait_s = 0.0
            else:
                retry_s = next_retry_s(retry_s)
                wait_s = retry_s
            self._post(LinkDown(reason or "the daemon hung up", wait_s))
            if wait_s > 0:
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._retry_now.wait(), wait_s)

    async def _session(self) -> str | None:
        """One connection from open to loss: None if it was up, else why it failed to open."""
        try:
            client = await FleetClient.connect(self.socket, timeout_s=CONNECT_TIMEOUT_S)
        except (DaemonNotRunning, OSError) as error:
            return str(error)
        self._client = client
        try:
            try:
                await client.call("subscribe", CALL_TIMEOUT_S)
                first = await self._first_snapshot(client)
            except (DaemonNotRunning, RemoteError, TimeoutError) as error:
                return f"the daemon did not accept a subscription: {error}"
            self._map_version = None
            self._queue_counts = None
            self._post(LinkUp(str(self.socket)))
            self._note(first)
            self._post(SnapshotArrived(first))
            for event in await self._missed_events(client):
                self._post(EventArrived(event))
            try:
                async with asyncio.TaskGroup() as session:
                    session.create_task(self._pump(client))
                    session.create_task(self._fetch_maps(client))
                    session.create_task(self._fetch_tasks(client))
                    session.create_task(self._until_reconnect())
            except* (_HungUp, DaemonNotRunning):
                pass
            return None
        finally:
            if self._client is client:
                self._client = None
            await client.close()

    async def _missed_events(self, client: FleetClient) -> list[dict[str, Any]]:
        """The daemon's latest events from before the subscription (none on a reconnect)."""
        if self._events_replayed:
            return []
        self._events_replayed = True
        try:
            return await client.call("events.recent", CALL_TIMEOUT_S, limit=EVENT_BACKLOG)
        except (RemoteError, TimeoutError) as error:  # an older daemon: just go on
            logger.info("events.recent failed: %s", error)
            return []

    async def _first_snapshot(self, client: FleetClient) -> dict[str, Any]:
        """A snapshot-shaped picture from ``status`` and ``robots.list``, not to wait for one."""
        status = await client.call("status", CALL_TIMEOUT_S)
        robots = await client.call("robots.list", CALL_TIMEOUT_S)
        return {"status": status, "robots": robots, "frontier_goals": [], "tasks": []}

    def _note(self, snapshot: dict[str, Any]) -> None:
        """Ask for the map or the task list when the snapshot says they changed."""
        status = snapshot.get("status") or {}
        version = status.get("map_version")
        # a negative version: no robot has scanned yet, there is no map to fetch
        if version is not None and version >= 0 and version != self._map_version:
            self._map_wanted.set()
        counts = tuple(sorted((status.get("queue") or {}).items()))
        if counts != self._queue_counts:
            self._queue_counts = counts
            self._tasks_wanted.set()

    async def _pump(self, client: FleetClient) -> None:
        async for notification in client.notifications():
            message = message_for(notification)
            if message is None:
                continue
            if isinstance(message, SnapshotArrived):
                self._note(message.snapshot)
            self._post(message)
        raise _HungUp

    async def _until_reconnect(self) -> None:
        await self._retry_now.wait()
        raise _HungUp

    async def _fetch_maps(self, client: FleetClient) -> None:
        while True:
            await self._map_wanted.wait()
            self._map_wanted.clear()
            await self._fetch_map(client)
            await asyncio.sleep(MAP_PERIOD_S)

    async def _fetch_map(self, client: FleetClient) -> None:
        since = {} if self._map_version is None else {"since": self._map_version}
        try:
            payload = await client.call("map.get", CALL_TIMEOUT_S, **since)
        except (RemoteError, TimeoutError) as error:
            logger.warning("map.get failed: %s", error)
            return
        if payload.get("unchanged"):
            self._map_version = payload.get("version", self._map_version)
            return
        try:
            grid = await asyncio.to_thread(decode_map, payload)
        except MapFormatError as error:
            logger.warning("the daemon sent a map the TUI cannot read: %s", error)
            return
        self._map_version = grid.version
        self._post(MapArrived(grid))

    async def _fetch_tasks(self, client: FleetClient) -> None:
        while True:
            await self._tasks_wanted.wait()
            self._tasks_wanted.clear()
            try:
                tasks = await client.call("task.list", CALL_TIMEOUT_S)
            except (RemoteError, TimeoutError) as error:
                logger.warning("task.list failed: %s", error)
                continue
            self._post(TasksListed(tasks))
