"""The tasks: id, goal, status, robot, age, error (the newest ones, oldest first)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rich.text import Text

from tui.formatting import age_text, seconds_text
from tui.widgets.line_table import LineTable

if TYPE_CHECKING:
    from collections.abc import Iterable
    from datetime import datetime

SHOWN_TASKS = 100
"""Rows kept: the newest tasks by id."""

_STATUS_STYLES = {
    "pending": "yellow",
    "active": "bold cyan",
    "succeeded": "green",
    "failed": "bold red",
    "canceled": "dim",
}


def task_cells(task: dict[str, Any], now: datetime | None) -> tuple[str | Text, ...]:
    """One row of the tasks table; the age counts to ``now`` on the daemon's queue clock.

    Without ``now`` the age is the task's ``age_s`` (its age when the daemon sent it).
    """
    status = str(task.get("status", "?"))
    error = task.get("error_code") or ""
    if task.get("message") and status == "failed":
        error = f"{error} {task['message']}".strip()
    return (
        str(task["id"]),
        f"{task['x']:.1f}, {task['y']:.1f}",
        Text(status, style=_STATUS_STYLES.get(status, "")),
        task.get("bot") or "—",
        _age(task, now),
        str(error),
    )


def _age(task: dict[str, Any], now: datetime | None) -> str:
    if now is not None:
        return age_text(task.get("added_at"), now)
    if task.get("age_s") is not None:
        return seconds_text(float(task["age_s"]))
    return "?"


class TasksTable(LineTable):
    """Merges ``task.list`` results with the snapshots' open tasks, keyed by task id."""

    COLUMNS = (
        ("id", "id", 4),
        ("goal", "goal x, y", 12),
        ("status", "status", 9),
        ("bot", "robot", 5),
        ("age", "age", 6),
        ("error", "error", 10),
    )

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.tasks: dict[int, dict[str, Any]] = {}

    def merge_tasks(self, tasks: Iterable[dict[str, Any]], now: datetime | None) -> None:
        """Record newer versions of ``tasks`` and redraw the changed rows."""
        for task in tasks:
            self.tasks[int(task["id"])] = task
        newest = sorted(self.tasks)[-SHOWN_TASKS:]
        for task_id in sorted(self.tasks)[:-SHOWN_TASKS]:
            del self.tasks[task_id]
        self.sync_rows({str(task_id): task_cells(self.tasks[task_id], now) for task_id in newest})
