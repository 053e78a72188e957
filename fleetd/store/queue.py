"""The durable ticket queue: every task transition is one SQLite transaction."""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import logging
from collections.abc import AsyncIterator, Callable, Iterable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fleetd.core.tasks.goals import check_finite_goal
from fleetd.core.tasks.model import Recovery, Task, TaskError, TaskStatus
from fleetd.store.connection import open_database
from fleetd.store.moves import complete, free_bot, insert_active, to_pending, withdraw
from fleetd.store.rows import TASK_COLUMNS, format_timestamp, task_from_row

if TYPE_CHECKING:
    import aiosqlite

    from fleetd.core.tasks.model import TaskAssignment
    from fleetd.store.lock import DatabaseLock

logger = logging.getLogger(__name__)

MAX_KEY_LENGTH = 200
"""Longest accepted client idempotency key, characters."""

PRIORITY_LIMIT = 1_000_000
"""Priorities lie in ``[-PRIORITY_LIMIT, PRIORITY_LIMIT]``."""

_FINISHED_BY_ROBOT = (TaskStatus.SUCCEEDED, TaskStatus.FAILED, TaskStatus.CANCELED)


def utc_now() -> datetime:
    """The default clock: the current time in UTC."""
    return datetime.now(UTC)


class TaskStore:
    """The task queue of one fleet, in one SQLite file with one writer connection.

    Use :func:`open_store` (or :meth:`open` and :meth:`close`). Every method that changes state
    runs as one ``BEGIN IMMEDIATE`` transaction and either changes everything it says or, when it
    raises, nothing. Operations are serialised on the connection, so readers never see a task
    between two tables.

    Parameters
    ----------
    connection : aiosqlite.Connection
        The open, migrated database (autocommit mode).
    lock : DatabaseLock
        The held lock file, released by :meth:`close`.
    clock : callable returning datetime
        Source of timestamps (UTC).
    """

    def __init__(
        self,
        connection: aiosqlite.Connection,
        lock: DatabaseLock,
        clock: Callable[[], datetime] = utc_now,
    ) -> None:
        self._connection = connection
        self._lock = lock
        self._clock = clock
        self._serial = asyncio.Lock()
        self.path = lock.database

    @classmethod
    async def open(cls, path: Path | str, clock: Callable[[], datetime] = utc_now) -> TaskStore:
        """Lock, open, check and migrate the database at ``path`` (see ``open_database``)."""
        connection, lock = await open_database(Path(path))
        return cls(connection, lock, clock)

    async def close(self) -> None:
        """Close the connection and release the lock file."""
        async with self._serial:
            await self._connection.close()
            self._lock.release()

    # -- plumbing -------------------------------------------------------------------------------

    @contextlib.asynccontextmanager
    async def _transaction(self) -> AsyncIterator[aiosqlite.Connection]:
        async with self._serial:
            await self._connection.execute("BEGIN IMMEDIATE")
            try:
                yield self._connection
            except BaseException:
                await self._connection.execute("ROLLBACK")
                raise
            await self._connection.execute("COMMIT")

    async def _rows(self, sql: str, parameters: Sequence[Any] = ()) -> list[tuple[Any, ...]]:
        async with self._connection.execute(sql, parameters) as cursor:
            return [tuple(row) for row in await cursor.fetchall()]

    async def _task(self, task_id: int) -> Task | None:
        rows = await self._rows(f"SELECT {TASK_COLUMNS} FROM Tasks WHERE id = ?", (task_id,))
        return task_from_row(rows[0]) if rows else None

    async def _existing(self, task_id: int) -> Task:
        task = await self._task(task_id)
        if task is None:
            raise TaskError(f"task {task_id}", "no such task in the queue")
        return task

    async def _holding(self, task_id: int, wanted: Iterable[TaskStatus], action: str) -> Task:
        task = await self._existing(task_id)
        wanted = tuple(wanted)
        if task.status not in wanted:
            allowed = " or ".join(status.value for status in wanted)
            raise TaskError(
                f"task {task_id}", f"is {task.status.value}; only {allowed} tasks can be {action}"
            )
        return task

    def _now(self) -> str:
        return format_timestamp(self._clock())

    def now(self) -> datetime:
        """The queue clock's time now (what it stamps ``added_at`` with)."""
        return self._clock()

    # -- reads ----------------------------------------------------------------------------------

    async def get(self, task_id: int) -> Task:
        """The task with this id; :class:`TaskError` if there is none."""
        async with self._serial:
            return await self._existing(task_id)

    async def tasks(self, statuses: Iterable[TaskStatus] | None = None) -> list[Task]:
        """Every task (or those in ``statuses``), by id."""
        async with self._serial:
            rows = await self._rows(f"SELECT {TASK_COLUMNS} FROM Tasks ORDER BY id")
        wanted = None if statuses is None else set(statuses)
        tasks = [task_from_row(row) for row in rows]
        return [task for task in tasks if wanted is None or task.status in wanted]

    async def pending(self) -> list[Task]:
        """Pending tasks in serving order: highest priority first, then oldest first."""
        async with self._serial:
            rows = await self._rows(
                f"SELECT {TASK_COLUMNS} FROM Tasks WHERE status = 'pending' "
                "ORDER BY priority DESC, id"
            )
        return [task_from_row(row) for row in rows]

    async def available_bots(self) -> list[str]:
        """Namespaces of the robots ready to take a task, in registration order."""
        async with self._serial:
            rows = await self._rows("SELECT namespace FROM AvailableBots ORDER BY id")
        return [row[0] for row in rows]

    async def latest_timestamp(self) -> datetime | None:
        """The latest time any task was added, started or finished (None: empty queue)."""
        async with self._serial:
            rows = await self._rows(
                "SELECT max(max(timestamp_added, coalesce(timestamp_started, ''), "
                "coalesce(timestamp_finished, ''))) FROM Tasks"
            )
        latest = rows[0][0] if rows else None
        return datetime.fromisoformat(latest) if latest else None

    async def counts(self) -> dict[TaskStatus, int]:
        """How many tasks are in each state."""
        async with self._serial:
            rows = await self._rows("SELECT status, count(*) FROM Tasks GROUP BY status")
        counts = dict.fromkeys(TaskStatus, 0)
        counts.update({TaskStatus(status): int(count) for status, count in rows})
        return counts

    # -- submission and cancellation ------------------------------------------------------------

    async def submit(
        self, x: float, y: float, *, priority: int = 0, key: str | None = None
    ) -> Task:
        """Add a pending task to drive a robot to (x, y), m, in the shared frame.

        Submitting a key again returns the task it made (whatever its state now), so a client
        that retries after a lost reply never creates a duplicate.

        Raises
        ------
        TaskError
            A coordinate that is not a finite number, a priority that is not an integer in
            range, a malformed key, or a key already used for a different goal.
        """
        check_finite_goal(x, y)
        if isinstance(priority, bool) or not isinstance(priority, int):
            raise TaskError("priority", f"must be an integer, got {priority!r}")
        if abs(priority) > PRIORITY_LIMIT:
            raise TaskError("priority", f"must lie in [-{PRIORITY_LIMIT}, {PRIORITY_LIMIT}]")
        if key is not None and (
            not isinstance(key, str) or not key.strip() or len(key) > MAX_KEY_LENGTH
        ):
            raise TaskError(
                "key", f"must be a non-blank string of at most {MAX_KEY_LENGTH} characters"
            )
        added_at = self._clock()
        async with self._transaction() as db:
            # one statement: insert unless the key is taken (the PendingKey trigger records it)
            inserted = await db.execute_fetchall(
                "INSERT INTO Pending (x_coordinate, y_coordinate, timestamp_added, priority, "
                "client_key) SELECT ?, ?, ?, ?, ? WHERE NOT EXISTS "
                "(SELECT 1 FROM TaskKeys WHERE client_key = ?) RETURNING id",
                (float(x), float(y), format_timestamp(added_at), priority, key, key),
            )
            if not inserted:
                rows = await self._rows("SELECT id FROM TaskKeys WHERE client_key = ?", (key,))
                return await self._replayed(rows[0][0], str(key), x, y, priority)
        [(task_id,)] = inserted
        return Task(task_id, float(x), float(y), TaskStatus.PENDING, priority, key, 0, added_at)

    async def _replayed(self, task_id: int, key: str, x: float, y: float, priority: int) -> Task:
        task = await self._existing(task_id)
        if (task.x, task.y, task.priority) != (float(x), float(y), priority):
            raise TaskError(
                "key",
                f"{key!r} was already used by task {task_id} with goal ({task.x}, {task.y}) and "
                f"priority {task.priority}; use a new key for a new task",
            )
        return task

    async def cancel(self, task_id: int, message: str = "canceled by request") -> Task:
        """End a pending or active task as canceled; an active task's robot becomes available.

        Raises
        ------
        TaskError
            An unknown id, or a task that already finished.
        """
        async with self._transaction() as db:
            task = await self._holding(task_id, (TaskStatus.PENDING, TaskStatus.ACTIVE), "canceled")
            if task.status is TaskStatus.PENDING:
                await withdraw(db, task, TaskStatus.CANCELED, 0, message, self._now())
            else:
                await complete(db, task, TaskStatus.CANCELED, 0, message, 0.0, 0, True, self._now())
            return await self._existing(task_id)

    async def fail_pending(self, task_id: int, error_code: int, message: str) -> Task:
        """End a pending task as failed without a robot (e.g. no robot can ever reach it)."""
        async with self._transaction() as db:
            task = await self._holding(task_id, (TaskStatus.PENDING,), "failed unassigned")
            await withdraw(db, task, TaskStatus.FAILED, error_code, message, self._now())
            return await self._existing(task_id)

    async def note_pending(self, messages: Mapping[int, str]) -> None:
        """Record why pending tasks still wait (e.g. "no available robot can reach it").

        Ids that are no longer pending are skipped: the note only matters while a task waits.
        """
        async with self._transaction() as db:
            await db.executemany(
                "UPDATE Pending SET message = ? WHERE id = ?",
                [(message, task_id) for task_id, message in messages.items()],
            )

    # -- robots and allocation ------------------------------------------------------------------

    async def register_bots(self, namespaces: Sequence[str], resume: bool = True) -> Recovery:
        """Start-up: settle what a previous run left and register the fleet's robots.

        Active tasks whose robot is not in ``namespaces`` (or every active task, when
        ``resume`` is False) go back to pending; their attempts are not counted (the daemon
        stopped, the task did not fail). The others stay with their robot, which drives them
        again. Every other robot of ``namespaces`` becomes available.
        """
        fleet = list(dict.fromkeys(namespaces))
        async with self._transaction() as db:
            active = [
                task_from_row(row)
                for row in await self._rows(
                    f"SELECT {TASK_COLUMNS} FROM Tasks WHERE status = 'active' ORDER BY id"
                )
            ]
            requeued, resumed = [], []
            for task in active:
                if resume and task.bot in fleet:
                    resumed.append(task)
                    continue
                await to_pending(db, task, task.attempts, f"returned: {task.bot} is gone")
                requeued.append(task.id)
            busy = {task.bot for task in resumed}
            available = [bot for bot in fleet if bot not in busy]
            await db.execute("DELETE FROM AvailableBots")
            await db.executemany(
                "INSERT INTO AvailableBots (namespace) VALUES (?)", [(bot,) for bot in available]
            )
        if requeued or resumed:
            logger.info(
                "task queue recovered: %d active task(s) back to pending, %d resumed",
                len(requeued),
                len(resumed),
            )
        return Recovery(tuple(requeued), tuple(task.id for task in resumed), tuple(available))

    async def set_available(self, bot: str, available: bool) -> None:
        """Put a robot in or take it out of the available pool (fault switch, maintenance).

        Raises
        ------
        TaskError
            Making available a robot that holds an active task.
        """
        async with self._transaction() as db:
            if not available:
                await db.execute("DELETE FROM AvailableBots WHERE namespace = ?", (bot,))
                return
            held = await self._rows("SELECT id FROM Active WHERE bot = ?", (bot,))
            if held:
                raise TaskError("bot", f"{bot} holds active task {held[0][0]}; finish it first")
            await free_bot(db, bot)

    async def assign(self, assignments: Sequence[TaskAssignment]) -> list[Task]:
        """Give pending tasks to available robots, all in one transaction.

        Raises
        ------
        TaskError
            A task that is not pending, a robot that is not available, or a task or robot named
            twice; then nothing is assigned.
        """
        tasks = [assignment.task_id for assignment in assignments]
        bots = [assignment.bot for assignment in assignments]
        for name, values in (("task_id", tasks), ("bot", bots)):
            if len(set(values)) != len(values):
                raise TaskError(name, f"named twice in one allocation: {values}")
        async with self._transaction() as db:
            available = {row[0] for row in await self._rows("SELECT namespace FROM AvailableBots")}
            now = self._now()
            for assignment in assignments:
                task = await self._holding(assignment.task_id, (TaskStatus.PENDING,), "assigned")
                if assignment.bot not in available:
                    raise TaskError("bot", f"{assignment.bot} is not available for task {task.id}")
                await insert_active(db, task, assignment.bot, now, assignment.initial_pose)
            return [await self._existing(task_id) for task_id in tasks]

    # -- the end of a robot's run ---------------------------------------------------------------

    async def finish(
        self,
        task_id: int,
        status: TaskStatus = TaskStatus.SUCCEEDED,
        *,
        error_code: int = 0,
        message: str = "",
        distance_m: float = 0.0,
        recoveries: int = 0,
        bot_available: bool = True,
    ) -> Task:
        """End an active task (succeeded, failed or canceled) and free its robot.

        ``bot_available=False`` keeps the robot out of the pool (it is faulty or stopped).
        """
        if status not in _FINISHED_BY_ROBOT:
            raise TaskError("status", f"must be terminal, got {status.value}")
        async with self._transaction() as db:
            task = await self._holding(task_id, (TaskStatus.ACTIVE,), "finished")
            await complete(
                db,
                task,
                status,
                error_code,
                message,
                distance_m,
                recoveries,
                bot_available,
                self._now(),
            )
            return await self._existing(task_id)

    async def requeue(
        self,
        task_id: int,
        *,
        error_code: int,
        message: str,
        max_attempts: int,
        distance_m: float = 0.0,
        recoveries: int = 0,
        bot_available: bool = True,
    ) -> Task:
        """Give an active task back unfinished: pending again, or failed after ``max_attempts``.

        The attempt counts; once a task has been given back ``max_attempts`` times it fails with
        ``error_code`` and ``message``.
        """
        if max_attempts < 1:
            raise TaskError("max_attempts", f"must be at least 1, got {max_attempts}")
        async with self._transaction() as db:
            task = await self._holding(task_id, (TaskStatus.ACTIVE,), "requeued")
            attempts = task.attempts + 1
            if attempts >= max_attempts:
                reason = f"{message} (gave up after {attempts} attempt(s))"
                failed = dataclasses.replace(task, attempts=attempts)
                await complete(
                    db,
                    failed,
                    TaskStatus.FAILED,
                    error_code,
                    reason,
                    distance_m,
                    recoveries,
                    bot_available,
                    self._now(),
                )
            else:
                await to_pending(db, task, attempts, message)
                if bot_available and task.bot is not None:
                    await free_bot(db, task.bot)
            return await self._existing(task_id)


@contextlib.asynccontextmanager
async def open_store(
    path: Path | str, clock: Callable[[], datetime] = utc_now
) -> AsyncIterator[TaskStore]:
    """Open the task queue at ``path`` for the duration of an ``async with`` block."""
    store = await TaskStore.open(path, clock)
    try:
        yield store
    finally:
        await store.close()
