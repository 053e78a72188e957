"""Open the queue database: lock it, check it, set durability pragmas, migrate its schema."""

from __future__ import annotations

import logging
import sqlite3
from typing import TYPE_CHECKING

import aiosqlite

from fleetd.store.errors import StoreCorruptError, StoreError, StoreVersionError
from fleetd.store.lock import DatabaseLock
from fleetd.store.schema import APPLICATION_ID, MIGRATIONS

if TYPE_CHECKING:
    from collections.abc import Sequence
    from pathlib import Path

logger = logging.getLogger(__name__)

BUSY_TIMEOUT_MS = 5000
"""How long a statement waits for a reader's lock before failing (another process reading)."""


async def open_database(
    path: Path, migrations: Sequence[Sequence[str]] = MIGRATIONS
) -> tuple[aiosqlite.Connection, DatabaseLock]:
    """Lock, open, check and migrate the queue database at ``path`` (created if missing).

    The connection is in autocommit mode: callers run every state change as one
    ``BEGIN IMMEDIATE`` ... ``COMMIT``. Journal mode is WAL with ``synchronous=FULL``: a commit
    that returned survives a crash of the process and of the machine.

    Parameters
    ----------
    path : Path
        The database file.
    migrations : sequence of sequence of str
        SQL statements per schema version (the real schema unless testing migrations).

    Returns
    -------
    (aiosqlite.Connection, DatabaseLock)
        The one writer connection and the held lock; close the first, then release the second.

    Raises
    ------
    StoreLockedError
        Another process holds the database.
    StoreCorruptError
        The file is not a readable SQLite database, fails its integrity check, or belongs to
        another application.
    StoreVersionError
        The database's schema is newer than this fleetd.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    lock = DatabaseLock(path)
    lock.acquire()
    try:
        connection = await aiosqlite.connect(path, isolation_level=None)
    except sqlite3.Error as error:
        lock.release()
        raise StoreCorruptError(path, f"cannot open the task database: {error}") from error
    try:
        await _check(connection, path, len(migrations))
        await _configure(connection, path)
        await _migrate(connection, path, migrations)
    except BaseException:
        await connection.close()
        lock.release()
        raise
    return connection, lock


async def _scalar(connection: aiosqlite.Connection, sql: str) -> object:
    async with connection.execute(sql) as cursor:
        row = await cursor.fetchone()
    return None if row is None else row[0]


async def _check(connection: aiosqlite.Connection, path: Path, known_version: int) -> None:
    hint = "it was left untouched; move it away to start with an empty queue"
    try:
        verdict = await _scalar(connection, "PRAGMA quick_check")
        application_id = await _scalar(connection, "PRAGMA application_id")
        version = await _scalar(connection, "PRAGMA user_version")
        tables = await _scalar(connection, "SELECT count(*) FROM sqlite_schema")
    except sqlite3.DatabaseError as error:
        message = f"not a readable SQLite database ({error}); {hint}"
        raise StoreCorruptError(path, message) from error
    if verdict != "ok":
        raise StoreCorruptError(path, f"integrity check failed ({verdict}); {hint}")
    if application_id != APPLICATION_ID and (application_id != 0 or tables):
        raise StoreCorruptError(
            path, f"an SQLite database of another application (application_id {application_id})"
        )
    if isinstance(version, int) and version > known_version:
        raise StoreVersionError(
            path,
            f"schema version {version} was written by a newer fleetd (this one knows up to "
            f"{known_version}); upgrade fleetd or use another state directory",
        )


async def _configure(connection: aiosqlite.Connection, path: Path) -> None:
    mode = await _scalar(connection, "PRAGMA journal_mode = WAL")
    if mode != "wal":
        raise StoreError(path, f"cannot switch the database to WAL mode (journal_mode is {mode})")
    await connection.execute("PRAGMA synchronous = FULL")
    await connection.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")


async def _migrate(
    connection: aiosqlite.Connection, path: Path, migrations: Sequence[Sequence[str]]
) -> None:
    version = await _scalar(connection, "PRAGMA user_version")
    assert isinstance(version, int)
    for target in range(version + 1, len(migrations) + 1):
        await connection.execute("BEGIN IMMEDIATE")
        try:
            for statement in migrations[target - 1]:
                await connection.execute(statement)
            await connection.execute(f"PRAGMA user_version = {target}")
            await connection.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            await connection.execute("COMMIT")
        except BaseException:
            await connection.execute("ROLLBACK")
            raise
        logger.info("task database %s migrated to schema version %d", path, target)
