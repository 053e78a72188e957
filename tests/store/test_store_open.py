"""Opening the queue database: locking, refusing bad files, schema versions and migrations."""

from __future__ import annotations

import asyncio
import sqlite3
import subprocess
import sys

import pytest

from fleetd.store import (
    StoreCorruptError,
    StoreLockedError,
    StoreVersionError,
    TaskStore,
    open_store,
)
from fleetd.store.connection import open_database
from fleetd.store.schema import APPLICATION_ID, MIGRATIONS, SCHEMA_VERSION


async def test_a_new_database_is_wal_versioned_and_survives_reopening(tmp_path):
    path = tmp_path / "state" / "tasks.db"
    async with open_store(path) as store:
        task = await store.submit(1.0, 1.0)
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        assert db.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
    async with open_store(path) as store:
        assert (await store.get(task.id)).x == 1.0


async def test_a_second_opener_is_refused_while_the_first_holds_it(tmp_path):
    path = tmp_path / "tasks.db"
    async with open_store(path):
        with pytest.raises(StoreLockedError, match="another fleetd process"):
            await TaskStore.open(path)
    async with open_store(path):
        pass


def test_a_second_process_is_refused_with_the_holders_pid(tmp_path):
    path = tmp_path / "tasks.db"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import asyncio, sys\n"
            "from fleetd.store import TaskStore\n"
            "async def main():\n"
            f"    store = await TaskStore.open({str(path)!r})\n"
            "    print('ready', flush=True)\n"
            "    sys.stdin.readline()\n"
            "    await store.close()\n"
            "asyncio.run(main())\n",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "ready"
        with pytest.raises(StoreLockedError, match=f"pid {holder.pid}"):
            asyncio.run(TaskStore.open(path))
    finally:
        holder.communicate("\n", timeout=30)


async def test_a_corrupt_file_is_refused_and_left_untouched(tmp_path):
    path = tmp_path / "tasks.db"
    garbage = b"this is not an SQLite database at all" * 100
    path.write_bytes(garbage)
    with pytest.raises(StoreCorruptError, match=r"tasks\.db: not a readable SQLite database"):
        await TaskStore.open(path)
    assert path.read_bytes() == garbage
    async with open_store(tmp_path / "other.db"):
        pass  # the lock of the refused file was released


async def test_a_damaged_database_fails_its_integrity_check(tmp_path):
    path = tmp_path / "tasks.db"
    async with open_store(path) as store:
        for index in range(300):
            await store.submit(float(index), 0.0, key=f"k{index}")
    with sqlite3.connect(path) as db:
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    page = 4096
    data = bytearray(path.read_bytes())
    data[2 * page : 4 * page] = b"\xa5" * (2 * page)
    path.write_bytes(bytes(data))
    with pytest.raises(StoreCorruptError, match=r"tasks\.db"):
        await TaskStore.open(path)
    assert path.read_bytes() == bytes(data)


async def test_another_applications_database_is_refused(tmp_path):
    path = tmp_path / "notes.db"
    with sqlite3.connect(path) as db:
        db.execute("CREATE TABLE notes (body TEXT)")
    with pytest.raises(StoreCorruptError, match="another application"):
        await TaskStore.open(path)


async def test_a_newer_schema_is_refused(tmp_path):
    path = tmp_path / "tasks.db"
    async with open_store(path):
        pass
    with sqlite3.connect(path) as db:
        db.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    with pytest.raises(StoreVersionError, match=f"schema version {SCHEMA_VERSION + 1}"):
        await TaskStore.open(path)


async def test_migrations_run_in_order_once_each(tmp_path):
    path = tmp_path / "tasks.db"
    async with open_store(path) as store:
        await store.submit(2.0, 3.0)
    extended = (*MIGRATIONS, ("ALTER TABLE Pending ADD COLUMN zone TEXT",))
    for _ in range(2):
        connection, lock = await open_database(path, extended)
        async with connection.execute("PRAGMA user_version") as cursor:
            assert (await cursor.fetchone())[0] == SCHEMA_VERSION + 1
        async with connection.execute("SELECT x_coordinate, zone FROM Pending") as cursor:
            assert await cursor.fetchall() == [(2.0, None)]
        await connection.close()
        lock.release()


async def test_a_failing_migration_changes_nothing(tmp_path):
    path = tmp_path / "tasks.db"
    async with open_store(path):
        pass
    broken = (*MIGRATIONS, ("ALTER TABLE Pending ADD COLUMN zone TEXT", "NOT SQL"))
    with pytest.raises(sqlite3.OperationalError):
        await open_database(path, broken)
    with sqlite3.connect(path) as db:
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        columns = [row[1] for row in db.execute("PRAGMA table_info(Pending)")]
    assert "zone" not in columns
