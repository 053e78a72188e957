"""Human-readable text of the daemon's answers: short aligned tables, no I/O.

Every formatter takes the JSON result as the daemon sent it (docs/control-api.md) and
shows ``-`` for a field an older daemon does not send, so the client never fails on a
missing key.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

MISSING = "-"
"""Shown for a value the daemon did not send."""

QUEUE_STATES = ("pending", "active", "succeeded", "failed", "canceled")
"""Task states in the order the status line counts them."""

_UNSUCCESSFUL = frozenset({"failed", "canceled"})
_RIGHT_ALIGNED = frozenset({"id", "priority", "attempts", "age"})


def table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """Columns padded to their widest cell; numeric columns (by header) right-aligned."""
    widths = [max(len(cell) for cell in column) for column in zip(headers, *rows, strict=True)]

    def line(cells: Sequence[str]) -> str:
        padded = [
            cell.rjust(width) if header in _RIGHT_ALIGNED else cell.ljust(width)
            for header, cell, width in zip(headers, cells, widths, strict=True)
        ]
        return "  ".join(padded).rstrip()

    return "\n".join([line(headers), *(line(row) for row in rows)])


def format_status(status: Mapping[str, Any]) -> str:
    """The ``status`` object as label/value lines."""
    queue = status.get("queue") or {}
    counts = ", ".join(f"{queue.get(state, 0)} {state}" for state in QUEUE_STATES)
    robots = status.get("robots")
    online = status.get("robots_online")
    selected = status.get("selected") or {}
    chosen = ", ".join(f"{role} {name or 'none'}" for role, name in selected.items())
    loop = status.get("loop") or {}
    rows: list[tuple[str, str]] = [
        ("sim time", _number(status.get("sim_time_s"), "{:.1f} s")),
        ("RTF", _number(status.get("real_time_factor"), "x{:.2f}")),
        ("phase", str(status.get("phase", MISSING))),
        ("exploration", str(status.get("exploration", MISSING))),
        ("coverage", _percent(status.get("coverage"))),
        ("robots", f"{_or_missing(online)}/{_or_missing(robots)} online"),
        ("queue", counts if queue else MISSING),
        ("map version", _or_missing(status.get("map_version"))),
        ("selected", chosen or MISSING),
    ]
    if loop:
        rows.append(
            (
                "loop stall",
                f"worst {_number(loop.get('worst_stall_ms'), '{:.1f} ms')}, "
                f"p99 {_number(loop.get('p99_stall_ms'), '{:.1f} ms')}",
            )
        )
    width = max(len(label) for label, _ in rows)
    return "\n".join(f"{label:<{width}}  {value}" for label, value in rows)


def format_tasks(tasks: Sequence[Mapping[str, Any]]) -> str:
    """The task list: id, goal, status, priority, robot, attempts, age (sim time), error.

    Parameters
    ----------
    tasks : sequence of task objects
        As ``task.list`` returns them.
    """
    if not tasks:
        return "no tasks"
    headers = ("id", "goal", "status", "priority", "robot", "attempts", "age", "error")
    rows = [
        (
            str(task.get("id", MISSING)),
            _goal(task),
            str(task.get("status", MISSING)),
            str(task.get("priority", MISSING)),
            task.get("bot") or MISSING,
            str(task.get("attempts", MISSING)),
            _age(task.get("age_s")),
            _task_error(task),
        )
        for task in tasks
    ]
    return table(headers, rows)


def format_task(task: Mapping[str, Any]) -> str:
    """One task on one line, as ``task.submit`` and ``task.cancel`` return it."""
    robot = f", robot {task['bot']}" if task.get("bot") else ""
    error = _task_error(task)
    problem = "" if error == MISSING else f": {error}"
    return (
        f"task {task.get('id', MISSING)} {task.get('status', MISSING)}: goal {_goal(task)}, "
        f"priority {task.get('priority', MISSING)}{robot}{problem}"
    )


def format_daemon_plugins(listing: Mapping[str, Any], socket: str) -> str:
    """``plugins.list``: each role, its installed plugins, the daemon's choice marked ``*``.

    Accepts the documented ``{"installed": ..., "selected": ...}`` and the older
    ``{role: [name, ...]}`` shape (nothing marked).
    """
    installed = listing.get("installed", listing)
    selected = listing.get("selected", {}) if "installed" in listing else {}
    lines = [f"plugins of the daemon at {socket}:"]
    for role, names in installed.items():
        lines.append(f"{role}:")
        if not names:
            lines.append("  (none installed)")
        for name in names:
            lines.append(f"  {'*' if selected.get(role) == name else ' '} {name}")
    lines.append("(* = selected by the daemon)")
    return "\n".join(lines)


def format_saved_map(saved: Mapping[str, Any]) -> str:
    """``map.save``'s answer: the two files written."""
    return f"map saved: {saved.get('yaml', MISSING)} and {saved.get('pgm', MISSING)}"


def _number(value: Any, template: str) -> str:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return MISSING
    return template.format(value)


def _percent(fraction: Any) -> str:
    if isinstance(fraction, bool) or not isinstance(fraction, int | float):
        return MISSING
    return f"{100.0 * fraction:.1f} %"


def _or_missing(value: Any) -> str:
    return MISSING if value is None else str(value)


def _goal(task: Mapping[str, Any]) -> str:
    x, y = task.get("x"), task.get("y")
    if not isinstance(x, int | float) or not isinstance(y, int | float):
        return MISSING
    return f"({x:.2f}, {y:.2f})"


def _task_error(task: Mapping[str, Any]) -> str:
    """The error code and message of a task that failed or was canceled; ``-`` otherwise.

    A task that succeeded carries a message too ("goal reached"): that is no error.
    """
    code = task.get("error_code") or 0
    message = task.get("message") or ""
    if not code and (not message or task.get("status") not in _UNSUCCESSFUL):
        return MISSING
    return f"{code} {message}".strip() if code else message


def _age(age_s: Any) -> str:
    """A task's age in sim seconds, as ``42s``, ``3m05s`` or ``2h04m``."""
    if isinstance(age_s, bool) or not isinstance(age_s, int | float) or age_s < 0:
        return MISSING
    seconds = int(age_s)
    if seconds < 60:
        return f"{seconds}s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes}m{seconds:02d}s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m"
