"""Messages from the daemon link and the widgets to the app (dataclasses; telemetry merges)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from textual.message import Message

if TYPE_CHECKING:
    from tui.map_data import MapGrid


@dataclass
class LinkUp(Message):
    """Connected and subscribed to the daemon at ``socket``."""

    socket: str


@dataclass
class LinkDown(Message):
    """Not connected: ``reason``, and the next attempt in ``retry_in_s`` seconds of wall time."""

    reason: str
    retry_in_s: float


@dataclass
class SnapshotArrived(Message):
    """A ``snapshot`` notification's params: status, robots, frontier goals, open tasks."""

    snapshot: dict[str, Any]

    def can_replace(self, message: Message) -> bool:
        # only the newest picture of the fleet matters: a queued older one is dropped
        return isinstance(message, SnapshotArrived)


@dataclass
class EventArrived(Message):
    """An ``event`` notification's params: sim_time_s, level, source, message."""

    event: dict[str, Any]


@dataclass
class MapArrived(Message):
    """A new version of the merged map."""

    grid: MapGrid

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, MapArrived)


@dataclass
class TasksListed(Message):
    """The result of ``task.list``: every task the daemon knows, oldest first."""

    tasks: list[dict[str, Any]]

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, TasksListed)


@dataclass
class CallDone(Message):
    """A daemon call made for the user finished: ``result``, or ``error`` (the daemon's words)."""

    method: str
    params: dict[str, Any]
    result: Any = None
    error: str | None = None
    code: int | None = None


@dataclass
class MapClicked(Message):
    """The user clicked the map at a shared-frame point (m), terminal cell ``(column, row)``."""

    x_m: float
    y_m: float
    column: int = 0
    row: int = 0


@dataclass
class DaemonExited(Message):
    """The in-process daemon's ``run()`` returned ``code`` (or raised: ``error``)."""

    code: int
    error: str | None = None
