"""Benchmark durable task submission: the fleetd queue against a bare aiosqlite insert.

Run from the repository root: ``python bench/bench_queue.py [--tasks 2000] [--repeats 5]``.

Both sides commit every task in its own transaction on a WAL database with
``synchronous=FULL``, so a submit that returned survives a crash of the process or the machine.
The baseline is the least a durable insert can cost on this disk: one INSERT between
``BEGIN IMMEDIATE`` and ``COMMIT`` on one aiosqlite connection. fleetd's submit adds input
checks, the idempotency key table and reading the task back. The target is >= 1000 submits/s.
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import tempfile
import time
from pathlib import Path

import aiosqlite

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.store import open_store

TARGET_PER_S = 1000.0


async def _bare_inserts(path: Path, count: int) -> float:
    async with aiosqlite.connect(path, isolation_level=None) as db:
        await db.execute("PRAGMA journal_mode = WAL")
        await db.execute("PRAGMA synchronous = FULL")
        await db.execute(
            "CREATE TABLE Pending (id INTEGER PRIMARY KEY AUTOINCREMENT, x_coordinate FLOAT, "
            "y_coordinate FLOAT, timestamp_added TIMESTAMP)"
        )
        start = time.perf_counter()
        for index in range(count):
            await db.execute("BEGIN IMMEDIATE")
            await db.execute(
                "INSERT INTO Pending (x_coordinate, y_coordinate, timestamp_added) "
                "VALUES (?, ?, datetime('now'))",
                (float(index), 1.0),
            )
            await db.execute("COMMIT")
        return count / (time.perf_counter() - start)


async def _fleetd_submits(path: Path, count: int, keyed: bool) -> float:
    async with open_store(path) as store:
        start = time.perf_counter()
        for index in range(count):
            await store.submit(float(index), 1.0, key=f"client-{index}" if keyed else None)
        return count / (time.perf_counter() - start)


async def _measure(count: int, repeats: int) -> dict[str, list[float]]:
    rates: dict[str, list[float]] = {"bare insert": [], "submit": [], "submit + key": []}
    for repeat in range(repeats):
        with tempfile.TemporaryDirectory() as folder:
            base = Path(folder)
            rates["bare insert"].append(await _bare_inserts(base / f"bare{repeat}.db", count))
            rates["submit"].append(await _fleetd_submits(base / f"plain{repeat}.db", count, False))
            rates["submit + key"].append(
                await _fleetd_submits(base / f"keyed{repeat}.db", count, True)
            )
    return rates


def main(argv: list[str] | None = None) -> int:
    """Print submits per second (median of the repeats) and the ratio to the bare insert."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=2000, help="submits per repeat")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    rates = asyncio.run(_measure(args.tasks, args.repeats))
    baseline = statistics.median(rates["bare insert"])
    print(f"durable submits, {args.tasks} per repeat, median of {args.repeats}")
    print(f"{'kind':14s} {'per s':>8s} {'vs bare':>8s}")
    for kind, values in rates.items():
        rate = statistics.median(values)
        print(f"{kind:14s} {rate:8.0f} {rate / baseline:8.2f}")
    keyed = statistics.median(rates["submit + key"])
    verdict = "MET" if keyed >= TARGET_PER_S else "MISSED"
    print(f"target >= {TARGET_PER_S:.0f} keyed submits/s: {verdict}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
