"""`fleetd serve`: queue the tasks of a CSV file, serve them with the fleet, report each one."""

from __future__ import annotations

import asyncio
import json
import logging
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from fleetd.assembly import build_exploration, build_task_service
from fleetd.core.tasks.model import TaskError, TaskStatus
from fleetd.core.tasks.task_file import read_task_file
from fleetd.services.pacing import WallClockPacer
from fleetd.services.sim_time_store import open_sim_time_store
from fleetd.services.task_service import ScheduledFault

if TYPE_CHECKING:
    from fleetd.config import FleetConfig
    from fleetd.core.fleet.mission import FleetMission
    from fleetd.core.tasks.model import Task
    from fleetd.core.tasks.task_file import TaskRow
    from fleetd.plugins.manager import PluginManager
    from fleetd.services.task_service import TaskService

logger = logging.getLogger(__name__)

_SLICE_S = 1.0
"""Sim time the fleet runs between two visits of the queue, s."""


def database_path(config: FleetConfig) -> Path:
    """The task database ``[tasks] database`` names, or ``tasks.db`` in ``run.state_dir``."""
    if config.tasks.database:
        return Path(config.tasks.database).expanduser()
    return Path(config.run.state_dir).expanduser() / "tasks.db"


@dataclass(slots=True)
class TaskReport:
    """One row of the task file and what became of it (sim-time durations, s)."""

    line: int
    x: float
    y: float
    priority: int
    status: str
    id: int | None = None
    bot: str | None = None
    wait_s: float | None = None
    travel_s: float | None = None
    distance_m: float = 0.0
    attempts: int = 0
    recoveries: int = 0
    error_code: int = 0
    message: str = ""


@dataclass(slots=True)
class ServeSummary:
    """The ``--json`` object of ``fleetd serve``."""

    tasks: list[TaskReport]
    counts: dict[str, int]
    makespan_s: float | None
    total_distance_m: float
    success_rate: float
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    collisions: int
    exploration_complete: bool
    database: str
    robots_out_of_service: list[str] = field(default_factory=list)


def _report(row: TaskRow, task: Task | None, problem: str = "", code: int = 0) -> TaskReport:
    report = TaskReport(row.line, row.x, row.y, row.priority, "rejected", message=problem)
    report.error_code = code
    if task is None:
        return report
    report.id, report.status, report.bot = task.id, task.status.value, task.bot
    report.attempts, report.recoveries = task.attempts, task.recoveries
    report.error_code, report.message, report.distance_m = (
        task.error_code,
        task.message,
        task.distance_m,
    )
    if task.started_at is not None:
        report.wait_s = (task.started_at - task.added_at).total_seconds()
        if task.finished_at is not None:
            report.travel_s = (task.finished_at - task.started_at).total_seconds()
    return report


async def _serve(
    config: FleetConfig, plugins: PluginManager, rows: list[TaskRow], explore_first: bool
) -> ServeSummary:
    setup = build_exploration(config, plugins, explore=explore_first, serve_tasks=True)
    mission = setup.mission
    faults = config.faults
    scheduled = [ScheduledFault(faults.stuck_at_s, bot, "stick") for bot in faults.stuck_bots]
    scheduled += [
        ScheduledFault(faults.disabled_at_s, bot, "disable") for bot in faults.disabled_bots
    ]
    database = database_path(config)
    started = time.perf_counter()
    try:
        async with open_sim_time_store(database, mission.backend) as store:
            service = build_task_service(
                config,
                plugins,
                setup,
                store,
                scheduled=scheduled,
                allocate_while_exploring=not explore_first,
            )
            recovery = await service.start()
            if recovery.requeued or recovery.resumed:
                logger.warning(
                    "%s held unfinished tasks of an earlier run: %d back in the queue, %d resumed",
                    database,
                    len(recovery.requeued),
                    len(recovery.resumed),
                )
            submitted: list[tuple[TaskRow, Task | None, str, int]] = []
            for row in rows:
                if row.problem:
                    submitted.append((row, None, row.problem, 0))
                    continue
                try:
                    task = await service.submit(row.x, row.y, priority=row.priority)
                except TaskError as error:
                    submitted.append((row, None, error.message, error.code))
                else:
                    submitted.append((row, task, "", 0))
            pacer = WallClockPacer(mission.backend.time_s)
            while not mission.done and await service.unfinished():
                await service.advance(_SLICE_S)
                if config.sim.realtime:
                    await asyncio.sleep(pacer.delay_s(mission.backend.time_s))
            mission.stop()
            reports = [
                _report(row, None if task is None else await store.get(task.id), problem, code)
                for row, task, problem, code in submitted
            ]
            finished_tasks = [
                await store.get(task.id) for _, task, _, _ in submitted if task is not None
            ]
    finally:
        wall = time.perf_counter() - started
        collisions = setup.sim.collision_count()
        sim_time = mission.backend.time_s
        setup.close()
    return _summary(reports, finished_tasks, service, database, sim_time, wall, collisions, mission)


def _summary(
    reports: list[TaskReport],
    tasks: list[Task],
    service: TaskService,
    database: Path,
    sim_time: float,
    wall: float,
    collisions: int,
    mission: FleetMission,
) -> ServeSummary:
    counts = {status: 0 for status in ("succeeded", "failed", "canceled", "rejected")}
    for report in reports:
        counts[report.status] = counts.get(report.status, 0) + 1
    ended = [task for task in tasks if task.finished_at is not None]
    makespan = None
    if ended:
        first = min(task.added_at for task in tasks)
        last = max(task.finished_at for task in ended if task.finished_at is not None)
        makespan = (last - first).total_seconds()
    accepted = len(tasks)
    succeeded = sum(task.status is TaskStatus.SUCCEEDED for task in tasks)
    return ServeSummary(
        tasks=reports,
        counts=counts,
        makespan_s=makespan,
        total_distance_m=sum(task.distance_m for task in tasks),
        success_rate=succeeded / accepted if accepted else 0.0,
        sim_time_s=sim_time,
        wall_time_s=wall,
        real_time_factor=sim_time / wall if wall > 0 else 0.0,
        collisions=collisions,
        exploration_complete=mission.exploration_complete,
        database=str(database),
        robots_out_of_service=list(service.stats.taken_out),
    )


def format_summary(summary: ServeSummary) -> str:
    """The human-readable end-of-run report: one line per task, then the totals."""
    lines = [f"{'line':>4s} {'id':>4s} {'status':10s} {'bot':6s} {'wait s':>7s} {'travel s':>8s}"]
    for report in summary.tasks:
        wait = "-" if report.wait_s is None else f"{report.wait_s:.1f}"
        travel = "-" if report.travel_s is None else f"{report.travel_s:.1f}"
        lines.append(
            f"{report.line:4d} {report.id or '-':>4} {report.status:10s} {report.bot or '-':6s} "
            f"{wait:>7s} {travel:>8s}  {report.message}"
        )
    counts = ", ".join(f"{count} {status}" for status, count in summary.counts.items() if count)
    makespan = "-" if summary.makespan_s is None else f"{summary.makespan_s:.1f} s"
    lines += [
        f"tasks: {counts}; success rate {100.0 * summary.success_rate:.1f} %",
        f"makespan {makespan}, total distance {summary.total_distance_m:.1f} m, "
        f"{summary.collisions} collisions",
        f"sim {summary.sim_time_s:.1f} s in {summary.wall_time_s:.1f} s wall "
        f"(x{summary.real_time_factor:.1f}); queue {summary.database}",
    ]
    return "\n".join(lines)


def run_serve(
    config: FleetConfig,
    plugins: PluginManager,
    *,
    tasks_file: Path,
    explore_first: bool,
    as_json: bool,
) -> int:
    """Serve a task file; exit code 0 when every task ended, 1 when the time limit came first."""
    rows = read_task_file(tasks_file)
    try:
        summary = asyncio.run(_serve(config, plugins, rows, explore_first))
    except KeyboardInterrupt:
        logger.warning("interrupted: %s keeps every task for the next run", database_path(config))
        return 1
    if as_json:
        sys.stdout.write(json.dumps(asdict(summary)) + "\n")
    else:
        sys.stdout.write(format_summary(summary) + "\n")
    unfinished = any(report.status in ("pending", "active") for report in summary.tasks)
    return 1 if unfinished else 0
