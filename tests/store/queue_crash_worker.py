"""Drive a task queue with random operations until killed; print each committed change.

Run by ``test_store_crash.py``: ``python queue_crash_worker.py DB SEED BOT...``. After an
operation's ``await`` returns (its transaction committed) it prints ``S id key`` for a submitted
task or ``T id`` for a task that reached a terminal state, so the test knows what must survive.
"""

from __future__ import annotations

import asyncio
import random
import sys

from fleetd.core.geometry import Pose2D
from fleetd.core.tasks import TaskAssignment, TaskStatus
from fleetd.store import TaskStore


def _ack(*fields: object) -> None:
    print(*fields, flush=True)


async def _drive(path: str, seed: int, bots: list[str]) -> None:
    rng = random.Random(seed)
    store = await TaskStore.open(path)
    await store.register_bots(bots)
    _ack("ready")
    keys: list[tuple[str, float, float, int]] = []
    while True:
        choice = rng.random()
        if choice < 0.35:
            key = f"s{seed}-{len(keys)}"
            goal = (round(rng.uniform(-5, 5), 3), round(rng.uniform(-5, 5), 3), rng.randint(0, 3))
            task = await store.submit(goal[0], goal[1], priority=goal[2], key=key)
            keys.append((key, *goal))
            _ack("S", task.id, key)
        elif choice < 0.42 and keys:
            key, x, y, priority = rng.choice(keys)
            task = await store.submit(x, y, priority=priority, key=key)
            _ack("S", task.id, key)
        elif choice < 0.62:
            pending = await store.pending()
            available = await store.available_bots()
            rng.shuffle(available)
            pairs = list(zip(pending, available, strict=False))[: rng.randint(1, 3)]
            await store.assign(
                [
                    TaskAssignment(task.id, bot, Pose2D(rng.random(), rng.random()))
                    for task, bot in pairs
                ]
            )
        else:
            active = await store.tasks([TaskStatus.ACTIVE])
            if not active:
                continue
            task = rng.choice(active)
            if choice < 0.78:
                done = await store.finish(task.id, distance_m=rng.uniform(0, 10))
            elif choice < 0.9:
                done = await store.requeue(
                    task.id, error_code=105, message="no progress", max_attempts=3
                )
            else:
                done = await store.cancel(task.id)
            if done.status.terminal:
                _ack("T", done.id)


if __name__ == "__main__":
    asyncio.run(_drive(sys.argv[1], int(sys.argv[2]), sys.argv[3:]))
