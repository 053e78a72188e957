"""SIGKILL a process driving the queue at random moments: no task is ever lost or duplicated."""

from __future__ import annotations

import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fleetd.core.tasks import TaskStatus
from fleetd.store import TaskStore

WORKER = Path(__file__).with_name("queue_crash_worker.py")
KILLS = 50
FLEET = ["bot0", "bot1", "bot2", "bot3"]
TABLES = ("Pending", "Active", "Completed", "Withdrawn")


def _run_until_killed(path: Path, seed: int, bots: list[str], rng: random.Random) -> list[str]:
    worker = subprocess.Popen(
        [sys.executable, str(WORKER), str(path), str(seed), *bots],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert worker.stdout is not None
    ready = worker.stdout.readline().strip()
    if ready != "ready":
        worker.kill()
        raise AssertionError(f"worker did not start: {ready!r} {worker.communicate()[1]}")
    time.sleep(rng.uniform(0.0, 0.25))
    worker.send_signal(signal.SIGKILL)
    output, errors = worker.communicate(timeout=30)
    assert worker.returncode == -signal.SIGKILL, errors
    # a line the kill cut short was never acknowledged: only whole lines count
    complete, _, _ = output.rpartition("\n")
    return complete.splitlines()


def _check_raw_state(path: Path, submitted: dict[int, str], ended: set[int]) -> None:
    """Every acknowledged task in exactly one table, terminal ones in a terminal table."""
    with sqlite3.connect(path) as db:
        where = {
            table: {row[0] for row in db.execute(f"SELECT id FROM {table}")} for table in TABLES
        }
        keys = dict(db.execute("SELECT client_key, id FROM TaskKeys"))
        active_bots = [row[0] for row in db.execute("SELECT bot FROM Active")]
        available = [row[0] for row in db.execute("SELECT namespace FROM AvailableBots")]
    every = [task_id for ids in where.values() for task_id in ids]
    assert len(every) == len(set(every)), "a task id sits in two tables"
    missing = set(submitted) - set(every)
    assert not missing, f"acknowledged tasks lost: {sorted(missing)}"
    terminal = where["Completed"] | where["Withdrawn"]
    assert ended <= terminal, f"finished tasks came back: {sorted(ended - terminal)}"
    assert set(keys.values()) == set(every), "a task without its key, or a key without a task"
    for task_id, key in submitted.items():
        assert keys[key] == task_id, f"key {key} points to {keys[key]}, acknowledged {task_id}"
    assert len(active_bots) == len(set(active_bots)), "a robot holds two tasks"
    assert not set(active_bots) & set(available), "a busy robot is also available"


@pytest.mark.slow
async def test_no_task_is_lost_or_duplicated_across_random_kills(tmp_path):
    path = tmp_path / "tasks.db"
    rng = random.Random(20261216)
    submitted: dict[int, str] = {}
    ended: set[int] = set()
    for kill in range(KILLS):
        fleet = FLEET if kill % 5 else FLEET[: rng.randint(1, 3)]
        for line in _run_until_killed(path, kill, fleet, rng):
            kind, *fields = line.split()
            if kind == "S":
                task_id, key = int(fields[0]), fields[1]
                assert submitted.setdefault(task_id, key) == key
            elif kind == "T":
                ended.add(int(fields[0]))
        _check_raw_state(path, submitted, ended)

        store = await TaskStore.open(path)
        try:
            recovery = await store.register_bots(FLEET)
            active = await store.tasks([TaskStatus.ACTIVE])
            assert {task.bot for task in active} <= set(FLEET)
            assert set(recovery.available) == set(FLEET) - {task.bot for task in active}
            counts = await store.counts()
            assert sum(counts.values()) == len(await store.tasks())
        finally:
            await store.close()
    assert len(submitted) > 100, "the workers did too little to test anything"
    assert len(ended) > 30
