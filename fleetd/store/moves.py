"""Moving a task from one table to the next: the statements inside a queue transaction.

Each function runs inside the caller's ``BEGIN IMMEDIATE`` transaction; a task leaves one table
and enters the next under its own id, so it is never in two tables nor in none.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from fleetd.store.rows import format_pose, format_timestamp

if TYPE_CHECKING:
    from collections.abc import Mapping

    import aiosqlite

    from fleetd.core.geometry import Pose2D
    from fleetd.core.tasks.model import Task, TaskStatus


def _carried(task: Task) -> dict[str, Any]:
    """The columns a task keeps in every table it moves through."""
    return {
        "id": task.id,
        "x_coordinate": task.x,
        "y_coordinate": task.y,
        "timestamp_added": format_timestamp(task.added_at),
        "priority": task.priority,
        "client_key": task.key,
        "attempts": task.attempts,
    }


async def _insert(db: aiosqlite.Connection, table: str, row: Mapping[str, Any]) -> None:
    """INSERT one row; ``table`` and the column names are this module's constants."""
    columns = ", ".join(row)
    marks = ", ".join("?" * len(row))
    await db.execute(f"INSERT INTO {table} ({columns}) VALUES ({marks})", tuple(row.values()))


async def free_bot(db: aiosqlite.Connection, bot: str) -> None:
    """Put a robot back in the available pool (no-op when it is there)."""
    await db.execute("INSERT OR IGNORE INTO AvailableBots (namespace) VALUES (?)", (bot,))


async def insert_active(
    db: aiosqlite.Connection, task: Task, bot: str, started_at: str, pose: Pose2D
) -> None:
    """Pending -> Active: ``bot`` takes the task at ``started_at`` from ``pose``."""
    await db.execute("DELETE FROM Pending WHERE id = ?", (task.id,))
    await db.execute("DELETE FROM AvailableBots WHERE namespace = ?", (bot,))
    row = {
        **_carried(task),
        "bot": bot,
        "timestamp_started": started_at,
        "bot_initial_pose": format_pose(pose),
    }
    await _insert(db, "Active", row)


async def to_pending(db: aiosqlite.Connection, task: Task, attempts: int, message: str) -> None:
    """Active -> Pending, with the attempts so far and why it came back."""
    await db.execute("DELETE FROM Active WHERE id = ?", (task.id,))
    await _insert(db, "Pending", {**_carried(task), "attempts": attempts, "message": message})


async def withdraw(
    db: aiosqlite.Connection,
    task: Task,
    status: TaskStatus,
    error_code: int,
    message: str,
    closed_at: str,
) -> None:
    """Pending -> Withdrawn: the task ends without a robot (canceled, or failed unreachable)."""
    await db.execute("DELETE FROM Pending WHERE id = ?", (task.id,))
    row = {
        **_carried(task),
        "timestamp_closed": closed_at,
        "status": status.value,
        "error_code": error_code,
        "message": message,
    }
    await _insert(db, "Withdrawn", row)


async def complete(
    db: aiosqlite.Connection,
    task: Task,
    status: TaskStatus,
    error_code: int,
    message: str,
    distance_m: float,
    recoveries: int,
    bot_available: bool,
    completed_at: str,
) -> None:
    """Active -> Completed: the robot's run ended; the robot is freed when ``bot_available``."""
    assert task.bot is not None and task.started_at is not None
    assert task.bot_initial_pose is not None
    await db.execute("DELETE FROM Active WHERE id = ?", (task.id,))
    row = {
        **_carried(task),
        "bot": task.bot,
        "timestamp_completed": completed_at,
        "timestamp_started": format_timestamp(task.started_at),
        "bot_initial_pose": format_pose(task.bot_initial_pose),
        "status": status.value,
        "error_code": error_code,
        "message": message,
        "distance_m": float(distance_m),
        "recoveries": int(recoveries),
    }
    await _insert(db, "Completed", row)
    if bot_available:
        await free_bot(db, task.bot)
