"""Conversions between the queue's rows and :class:`~fleetd.core.tasks.model.Task` values."""

from __future__ import annotations

import json
from datetime import datetime
from typing import Any

from fleetd.core.geometry import Pose2D
from fleetd.core.tasks.model import Task, TaskStatus

TASK_COLUMNS = (
    "id, x_coordinate, y_coordinate, status, priority, client_key, attempts, timestamp_added, "
    "timestamp_started, timestamp_finished, bot, bot_initial_pose, error_code, message, "
    "distance_m, recoveries"
)
"""The columns of the ``Tasks`` view, in the order :func:`task_from_row` reads them."""


def format_timestamp(moment: datetime) -> str:
    """ISO 8601 text for a TIMESTAMP column (microseconds, with the UTC offset)."""
    return moment.isoformat(timespec="microseconds")


def _parse_timestamp(text: str | None) -> datetime | None:
    return None if text is None else datetime.fromisoformat(text)


def format_pose(pose: Pose2D) -> str:
    """JSON text for ``bot_initial_pose``: ``{"x": m, "y": m, "theta": rad}``."""
    return json.dumps({"x": pose.x, "y": pose.y, "theta": pose.theta})


def _parse_pose(text: str | None) -> Pose2D | None:
    if text is None:
        return None
    fields = json.loads(text)
    return Pose2D(float(fields["x"]), float(fields["y"]), float(fields["theta"]))


def task_from_row(row: tuple[Any, ...]) -> Task:
    """Build a task from one row of ``SELECT TASK_COLUMNS FROM Tasks``."""
    added_at = _parse_timestamp(row[7])
    assert added_at is not None
    return Task(
        id=int(row[0]),
        x=float(row[1]),
        y=float(row[2]),
        status=TaskStatus(row[3]),
        priority=int(row[4]),
        key=row[5],
        attempts=int(row[6]),
        added_at=added_at,
        started_at=_parse_timestamp(row[8]),
        finished_at=_parse_timestamp(row[9]),
        bot=row[10],
        bot_initial_pose=_parse_pose(row[11]),
        error_code=int(row[12]),
        message=row[13],
        distance_m=float(row[14]),
        recoveries=int(row[15]),
    )
