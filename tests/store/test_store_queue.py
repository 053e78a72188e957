"""Every task transition of the SQLite queue, on a real database file."""

from __future__ import annotations

import math
import sqlite3
from datetime import UTC, datetime

import pytest

from fleetd.core.geometry import Pose2D
from fleetd.core.tasks import TaskAssignment, TaskError, TaskStatus
from fleetd.store import TaskStore


@pytest.fixture
async def store(tmp_path):
    queue = await TaskStore.open(tmp_path / "tasks.db")
    await queue.register_bots(["bot0", "bot1", "bot2"])
    yield queue
    await queue.close()


def _table_of(path, task_id):
    with sqlite3.connect(path) as db:
        tables = [
            table
            for table in ("Pending", "Active", "Completed", "Withdrawn")
            if db.execute(f"SELECT 1 FROM {table} WHERE id = ?", (task_id,)).fetchone()
        ]
    return tables


async def test_submit_makes_a_pending_task_with_the_report_columns(store):
    task = await store.submit(1.5, -2.0)
    assert (task.status, task.x, task.y, task.attempts) == (TaskStatus.PENDING, 1.5, -2.0, 0)
    with sqlite3.connect(store.path) as db:
        row = db.execute(
            "SELECT x_coordinate, y_coordinate, timestamp_added FROM Pending WHERE id = ?",
            (task.id,),
        ).fetchone()
    assert row[:2] == (1.5, -2.0)
    assert row[2] == task.added_at.isoformat(timespec="microseconds")


async def test_pending_order_is_priority_then_age(store):
    low = await store.submit(0.0, 0.0)
    high = await store.submit(1.0, 0.0, priority=5)
    also_low = await store.submit(2.0, 0.0)
    assert [task.id for task in await store.pending()] == [high.id, low.id, also_low.id]


async def test_a_task_keeps_its_id_through_assignment_and_completion(store):
    task = await store.submit(3.0, 4.0)
    pose = Pose2D(0.5, 0.25, 1.0)
    [active] = await store.assign([TaskAssignment(task.id, "bot1", pose)])
    assert (active.id, active.status, active.bot) == (task.id, TaskStatus.ACTIVE, "bot1")
    assert active.bot_initial_pose == pose
    assert "bot1" not in await store.available_bots()
    assert _table_of(store.path, task.id) == ["Active"]

    done = await store.finish(task.id, distance_m=5.5, recoveries=1)
    assert (done.id, done.status, done.distance_m, done.recoveries) == (
        task.id,
        TaskStatus.SUCCEEDED,
        5.5,
        1,
    )
    assert done.started_at <= done.finished_at
    assert "bot1" in await store.available_bots()
    assert _table_of(store.path, task.id) == ["Completed"]
    with sqlite3.connect(store.path) as db:
        bot, initial = db.execute(
            "SELECT bot, bot_initial_pose FROM Completed WHERE id = ?", (task.id,)
        ).fetchone()
    assert bot == "bot1"
    assert '"theta": 1.0' in initial


async def test_assignment_is_all_or_nothing(store):
    first = await store.submit(0.0, 0.0)
    second = await store.submit(1.0, 1.0)
    await store.cancel(second.id)
    with pytest.raises(TaskError, match=f"task {second.id}.*canceled"):
        await store.assign(
            [
                TaskAssignment(first.id, "bot0", Pose2D(0, 0)),
                TaskAssignment(second.id, "bot1", Pose2D(0, 0)),
            ]
        )
    assert (await store.get(first.id)).status is TaskStatus.PENDING
    assert await store.available_bots() == ["bot0", "bot1", "bot2"]


async def test_assignment_refuses_busy_unknown_and_repeated_robots(store):
    one, two = await store.submit(0.0, 0.0), await store.submit(1.0, 0.0)
    await store.assign([TaskAssignment(one.id, "bot0", Pose2D(0, 0))])
    with pytest.raises(TaskError, match="bot0 is not available"):
        await store.assign([TaskAssignment(two.id, "bot0", Pose2D(0, 0))])
    with pytest.raises(TaskError, match="ghost is not available"):
        await store.assign([TaskAssignment(two.id, "ghost", Pose2D(0, 0))])
    with pytest.raises(TaskError, match="named twice"):
        await store.assign(
            [
                TaskAssignment(two.id, "bot1", Pose2D(0, 0)),
                TaskAssignment(two.id, "bot2", Pose2D(0, 0)),
            ]
        )
    assert (await store.get(two.id)).status is TaskStatus.PENDING


async def test_requeue_counts_attempts_then_fails_with_the_code(store):
    task = await store.submit(2.0, 2.0)
    for attempt in (1, 2):
        await store.assign([TaskAssignment(task.id, "bot0", Pose2D(0, 0))])
        back = await store.requeue(task.id, error_code=105, message="no progress", max_attempts=3)
        assert (back.status, back.attempts, back.message) == (
            TaskStatus.PENDING,
            attempt,
            "no progress",
        )
        assert "bot0" in await store.available_bots()
    await store.assign([TaskAssignment(task.id, "bot2", Pose2D(0, 0))])
    failed = await store.requeue(
        task.id, error_code=105, message="no progress", max_attempts=3, bot_available=False
    )
    assert (failed.status, failed.attempts, failed.error_code, failed.bot) == (
        TaskStatus.FAILED,
        3,
        105,
        "bot2",
    )
    assert "gave up after 3 attempt(s)" in failed.message
    assert "bot2" not in await store.available_bots()


async def test_requeued_task_goes_to_another_robot(store):
    task = await store.submit(2.0, 2.0)
    await store.assign([TaskAssignment(task.id, "bot0", Pose2D(0, 0))])
    await store.requeue(
        task.id, error_code=105, message="bot0 stuck", max_attempts=3, bot_available=False
    )
    assert "bot0" not in await store.available_bots()
    [again] = await store.assign([TaskAssignment(task.id, "bot1", Pose2D(1, 1))])
    assert (again.bot, again.attempts) == ("bot1", 1)


async def test_cancel_pending_and_active_tasks(store):
    waiting = await store.submit(0.0, 0.0)
    driving = await store.submit(1.0, 0.0)
    await store.assign([TaskAssignment(driving.id, "bot2", Pose2D(0, 0))])
    canceled = await store.cancel(waiting.id)
    assert (canceled.status, canceled.bot) == (TaskStatus.CANCELED, None)
    assert _table_of(store.path, waiting.id) == ["Withdrawn"]
    stopped = await store.cancel(driving.id, "operator stop")
    assert (stopped.status, stopped.bot, stopped.message) == (
        TaskStatus.CANCELED,
        "bot2",
        "operator stop",
    )
    assert "bot2" in await store.available_bots()


async def test_finished_and_unknown_tasks_cannot_change(store):
    task = await store.submit(0.0, 0.0)
    await store.cancel(task.id)
    with pytest.raises(TaskError, match=f"task {task.id}: is canceled; only pending or active"):
        await store.cancel(task.id)
    with pytest.raises(TaskError, match="task 999: no such task"):
        await store.cancel(999)
    with pytest.raises(TaskError, match="task 999: no such task"):
        await store.get(999)
    with pytest.raises(TaskError, match="only active tasks can be finished"):
        await store.finish(task.id)
    assert (await store.counts())[TaskStatus.CANCELED] == 1


async def test_fail_pending_and_notes_for_unreachable_tasks(store):
    task = await store.submit(9.0, 9.0)
    await store.note_pending({task.id: "no available robot can reach it yet"})
    assert (await store.get(task.id)).message == "no available robot can reach it yet"
    failed = await store.fail_pending(task.id, 308, "unreachable after exploration")
    assert (failed.status, failed.error_code, failed.bot) == (TaskStatus.FAILED, 308, None)


@pytest.mark.parametrize(
    ("arguments", "field"),
    [
        ({"x": math.nan, "y": 0.0}, "x"),
        ({"x": 0.0, "y": math.inf}, "y"),
        ({"x": "1", "y": 0.0}, "x"),
        ({"x": 0.0, "y": 0.0, "priority": 1.5}, "priority"),
        ({"x": 0.0, "y": 0.0, "priority": 10**9}, "priority"),
        ({"x": 0.0, "y": 0.0, "key": "  "}, "key"),
        ({"x": 0.0, "y": 0.0, "key": "k" * 201}, "key"),
    ],
)
async def test_bad_submissions_name_the_field_and_change_nothing(store, arguments, field):
    with pytest.raises(TaskError) as raised:
        await store.submit(**arguments)
    assert raised.value.field == field
    assert sum((await store.counts()).values()) == 0


async def test_a_key_makes_submission_idempotent(store):
    first = await store.submit(1.0, 2.0, key="client-7")
    await store.assign([TaskAssignment(first.id, "bot0", Pose2D(0, 0))])
    again = await store.submit(1.0, 2.0, key="client-7")
    assert (again.id, again.status) == (first.id, TaskStatus.ACTIVE)
    with pytest.raises(TaskError, match="already used by task"):
        await store.submit(5.0, 2.0, key="client-7")
    assert sum((await store.counts()).values()) == 1


async def test_ids_are_never_reused(store):
    first = await store.submit(0.0, 0.0)
    await store.cancel(first.id)
    second = await store.submit(0.0, 0.0)
    assert second.id > first.id


async def test_restart_requeues_tasks_of_missing_robots_and_resumes_the_others(tmp_path):
    path = tmp_path / "tasks.db"
    queue = await TaskStore.open(path)
    await queue.register_bots(["bot0", "bot1"])
    kept, orphaned = await queue.submit(0.0, 0.0), await queue.submit(1.0, 1.0)
    await queue.assign(
        [
            TaskAssignment(kept.id, "bot0", Pose2D(0, 0)),
            TaskAssignment(orphaned.id, "bot1", Pose2D(0, 0)),
        ]
    )
    await queue.close()

    queue = await TaskStore.open(path)
    recovery = await queue.register_bots(["bot0", "bot2"])
    assert recovery.resumed == (kept.id,)
    assert recovery.requeued == (orphaned.id,)
    assert recovery.available == ("bot2",)
    back = await queue.get(orphaned.id)
    assert (back.status, back.attempts) == (TaskStatus.PENDING, 0)
    assert (await queue.get(kept.id)).bot == "bot0"
    recovery = await queue.register_bots(["bot0", "bot2"], resume=False)
    assert recovery.requeued == (kept.id,)
    assert await queue.available_bots() == ["bot0", "bot2"]
    await queue.close()


async def test_fault_switch_takes_a_robot_out_of_the_pool(store):
    await store.set_available("bot1", False)
    assert await store.available_bots() == ["bot0", "bot2"]
    task = await store.submit(0.0, 0.0)
    with pytest.raises(TaskError, match="bot1 is not available"):
        await store.assign([TaskAssignment(task.id, "bot1", Pose2D(0, 0))])
    await store.assign([TaskAssignment(task.id, "bot0", Pose2D(0, 0))])
    with pytest.raises(TaskError, match="holds active task"):
        await store.set_available("bot0", True)
    await store.set_available("bot1", True)
    assert "bot1" in await store.available_bots()


async def test_latest_timestamp_covers_every_state(tmp_path):
    moments = iter(datetime(2026, 1, 1, 0, 0, second, tzinfo=UTC) for second in range(60))
    queue = await TaskStore.open(tmp_path / "tasks.db", lambda: next(moments))
    try:
        assert await queue.latest_timestamp() is None
        await queue.register_bots(["bot0"])
        task = await queue.submit(1.0, 1.0)
        await queue.assign([TaskAssignment(task.id, "bot0", Pose2D(0, 0))])
        done = await queue.finish(task.id)
        assert await queue.latest_timestamp() == done.finished_at
        later = await queue.submit(2.0, 2.0)
        assert await queue.latest_timestamp() == later.added_at
    finally:
        await queue.close()
