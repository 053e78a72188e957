"""The client commands: ``fleetd status``, ``task add|list|cancel``, ``map save``, ``plugins``.

Each sends one request to the daemon at ``socket`` and prints its result, as JSON
(``as_json``: the daemon's result unchanged) or as a short table. Failures propagate as
:class:`~fleetd.commands.remote.ClientError`; the command line maps them to exit codes.
"""

from __future__ import annotations

import json
import sys
from functools import partial
from typing import TYPE_CHECKING, Any

from fleetd.commands.remote import DaemonUnreachable, call_daemon
from fleetd.commands.tables import (
    format_daemon_plugins,
    format_saved_map,
    format_status,
    format_task,
    format_tasks,
)

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path


def run_status(socket: Path, *, as_json: bool) -> int:
    """Print the daemon's ``status``."""
    return _print(call_daemon(socket, "status"), format_status, as_json=as_json)


def run_task_add(
    socket: Path, x: float, y: float, *, priority: int | None, key: str | None, as_json: bool
) -> int:
    """Queue a navigation goal at (``x``, ``y``) m; print the new task."""
    params: dict[str, Any] = {"x": x, "y": y}
    if priority is not None:
        params["priority"] = priority
    if key is not None:
        params["key"] = key
    return _print(call_daemon(socket, "task.submit", **params), format_task, as_json=as_json)


def run_task_list(socket: Path, *, status: str | None, as_json: bool) -> int:
    """Print the queue, or only its tasks in ``status``."""
    params = {} if status is None else {"status": status}
    tasks = call_daemon(socket, "task.list", **params)
    return _print(tasks, format_tasks, as_json=as_json)


def run_task_cancel(socket: Path, task_id: int, *, as_json: bool) -> int:
    """Cancel task ``task_id``; print it as it is now."""
    return _print(call_daemon(socket, "task.cancel", id=task_id), format_task, as_json=as_json)


def run_map_save(socket: Path, directory: Path, *, as_json: bool) -> int:
    """Have the daemon write its merged map to ``directory`` (map_server YAML + PGM).

    The daemon runs in its own working directory, so a relative ``directory`` is made
    absolute here, against the user's.
    """
    target = directory.expanduser().absolute()
    saved = call_daemon(socket, "map.save", dir=str(target))
    return _print(saved, format_saved_map, as_json=as_json)


def run_daemon_plugins(socket: Path, *, as_json: bool, list_local: Callable[[], int]) -> int:
    """Print the plugins the daemon has installed, marking the ones it selected.

    With no daemon at ``socket``, say so on stderr and run ``list_local`` (the listing of
    the plugins installed in this environment) instead.
    """
    try:
        listing = call_daemon(socket, "plugins.list")
    except DaemonUnreachable as error:
        sys.stderr.write(f"fleetd: {error.reason}; listing the plugins installed here\n")
        return list_local()
    human = partial(format_daemon_plugins, socket=str(socket))
    return _print(listing, human, as_json=as_json)


def _print(result: Any, human: Callable[[Any], str], *, as_json: bool) -> int:
    text = json.dumps(result) if as_json else human(result)
    sys.stdout.write(text + "\n")
    return 0
