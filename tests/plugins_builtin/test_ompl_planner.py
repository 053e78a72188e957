"""The `ompl` planner plugin: options, result codes, the solver process, the GIL, the hook."""

from __future__ import annotations

import asyncio
import logging
import multiprocessing
import os
import threading
import time

import numpy as np
import pluggy
import pytest

import plugins_builtin.ompl_planner as ompl_plugin
from fleetd.core.costmap.values import Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.planning.protocol import Planner
from fleetd.core.planning.result import PlanStatus
from fleetd.plugins.manager import DEFAULT_PLUGINS
from plugins_builtin.ompl_planner import OmplPlanner, worker

SPEC = GridSpec(resolution=0.05, origin_x=0.0, origin_y=0.0, width=80, height=60)
START, GOAL = Pose2D(0.5, 0.5), Pose2D(3.5, 0.5)


def walled() -> Costmap:
    """A wall at col 40 with a gap at the top: no line of sight from START to GOAL."""
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:50, 40] = 254
    return Costmap(cost, SPEC)


@pytest.fixture(scope="module", autouse=True)
def _no_leaked_processes():
    yield
    worker.shutdown()
    assert multiprocessing.active_children() == []


def test_options_and_clear_errors() -> None:
    planner = OmplPlanner()
    assert (planner.planner_id, planner.state_space) == ("RRTstar", "R2")
    assert planner.time_budget_s == 0.5
    assert planner.name == "ompl" and isinstance(planner, Planner)
    built = OmplPlanner({"planner_id": "BITstar", "time_budget_s": 2, "seed": 5})
    assert (built.planner_id, built.time_budget_s, built.seed) == ("BITstar", 2.0, 5)
    cases = [
        ({"planer_id": "RRTstar"}, r"unknown option 'planer_id'; valid options: clearance_cost"),
        ({"planner_id": "RRT"}, r"planner_id must be one of RRTstar, InformedRRTstar, PRMstar"),
        ({"time_budget_s": 0}, r"time_budget_s must be a number > 0, got 0"),
        ({"time_budget_s": "1"}, r"time_budget_s must be a number > 0"),
        ({"range_m": -1.0}, r"range_m must be a number > 0"),
        ({"goal_bias": 1.5}, r"goal_bias must be a number in \[0, 1\]"),
        ({"state_space": "SE3"}, r"state_space must be one of R2, SE2, dubins, reeds_shepp"),
        ({"simplify": 1}, r"simplify must be true or false"),
        ({"max_iterations": 0}, r"max_iterations must be an integer >= 1"),
        ({"seed": -1}, r"seed must be an integer >= 0"),
        ({"execution": "thread"}, r"execution must be one of process, inline"),
        ({"clearance_cost": 254}, r"clearance_cost must be an integer in 1..253, got 254"),
        ({"planner_id": "BITstar", "range_m": 1.0}, r"range_m does not apply to planner_id='BIT"),
        ({"planner_id": "RRTConnect", "goal_bias": 0.1}, r"goal_bias does not apply to planner"),
        ({"planner_id": "PRMstar", "max_iterations": 10}, r"max_iterations does not apply"),
        ({"turning_radius_m": 0.5}, r"turning_radius_m does not apply to state_space='R2'"),
    ]
    for options, message in cases:
        with pytest.raises(ValueError, match=message):
            OmplPlanner(options)


def test_creating_a_planner_starts_no_process() -> None:
    for planner_id in ompl_plugin.PLANNER_IDS:
        OmplPlanner({"planner_id": planner_id})
    assert multiprocessing.active_children() == []
    assert worker.shared_process().pid is None


def test_budget_exhausted_is_no_valid_path_and_call_timeout_is_timeout() -> None:
    # a one-cell door in a long wall: far too hard for a 2-iteration budget
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:, 40] = 254
    cost[57, 40] = 0
    costmap = Costmap(cost, SPEC)
    starved = OmplPlanner({"max_iterations": 2, "time_budget_s": 5.0, "execution": "inline"})
    result = starved.plan(costmap, START, GOAL, timeout_s=10.0)
    assert result.status is PlanStatus.NO_VALID_PATH
    assert "within max_iterations=2" in result.message and "connected on the grid" in result.message
    capped = OmplPlanner({"planner_id": "BITstar", "time_budget_s": 5.0, "execution": "inline"})
    blocked = cost.copy()
    blocked[:, 39:42] = 254
    blocked[57, 39:42] = 0
    result = capped.plan(Costmap(blocked, SPEC), START, GOAL, timeout_s=0.01)
    if result.status is not PlanStatus.NONE:  # a lucky sample may find the door at once
        assert result.status is PlanStatus.TIMEOUT and "within timeout_s=0.01 s" in result.message


@pytest.mark.parametrize("state_space", ["SE2", "dubins", "reeds_shepp"])
def test_se2_spaces(state_space) -> None:
    options = {"state_space": state_space, "planner_id": "RRTConnect", "time_budget_s": 2.0}
    if state_space != "SE2":
        options["turning_radius_m"] = 0.2
    result = OmplPlanner(options).plan(walled(), START, GOAL, timeout_s=10.0)
    assert result.ok, result.message
    rows, cols = SPEC.world_to_cell(result.path_xy[:, 0], result.path_xy[:, 1])
    assert (walled().cost[rows, cols] < 253).all() and rows.max() >= 50
    if state_space != "SE2":  # sampled along the curves, about a quarter cell apart
        steps = np.hypot(*np.diff(result.path_xy, axis=0).T)
        assert steps.max() <= 1.25 * SPEC.resolution / 4


def test_ompl_log_goes_to_python_logging(caplog, capfd) -> None:
    with caplog.at_level(logging.DEBUG, logger="plugins_builtin.ompl_planner"):
        assert OmplPlanner({"time_budget_s": 0.1}).plan(walled(), START, GOAL).ok
    assert any("OMPL info: RRTstar" in record.getMessage() for record in caplog.records)
    out, err = capfd.readouterr()
    assert "RRTstar" not in out + err


def test_solver_process_is_started_once_reused_and_shut_down() -> None:
    planner = OmplPlanner({"planner_id": "RRTConnect"})
    assert planner.plan(walled(), START, GOAL).ok
    pid = worker.shared_process().pid
    assert pid is not None and [p.pid for p in multiprocessing.active_children()] == [pid]
    assert (
        OmplPlanner({"planner_id": "BITstar", "time_budget_s": 0.1}).plan(walled(), START, GOAL).ok
    )
    assert worker.shared_process().pid == pid
    worker.shutdown()
    assert worker.shared_process().pid is None
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)
    assert planner.plan(walled(), START, GOAL).ok  # restarts on demand


def test_plans_in_a_daemonic_pool_worker_solve_in_process() -> None:
    context = multiprocessing.get_context("fork")
    with context.Pool(1) as pool:
        ok, children = pool.apply(_plan_in_daemonic_worker)
    assert ok and children == 0  # solved without a solver process of its own


def _plan_in_daemonic_worker() -> tuple[bool, int]:
    assert multiprocessing.current_process().daemon
    ok = OmplPlanner({"planner_id": "RRTConnect"}).plan(walled(), START, GOAL).ok
    return ok, len(multiprocessing.active_children())


def test_a_forked_child_starts_its_own_solver_process() -> None:
    assert OmplPlanner({"planner_id": "RRTConnect"}).plan(walled(), START, GOAL).ok
    parent_solver = worker.shared_process().pid
    context = multiprocessing.get_context("fork")
    reader, writer = context.Pipe(duplex=False)
    child = context.Process(target=_plan_in_forked_child, args=(writer,))
    child.start()
    writer.close()
    ok, child_solver = reader.recv()
    child.join(30)
    reader.close()
    assert child.exitcode == 0 and ok
    assert child_solver not in (None, parent_solver)
    assert worker.shared_process().pid == parent_solver


def _plan_in_forked_child(writer) -> None:
    ok = OmplPlanner({"planner_id": "RRTConnect"}).plan(walled(), START, GOAL).ok
    writer.send((ok, worker.shared_process().pid))
    worker.shutdown()


def _ticks_during(work) -> tuple[int, float, float]:
    """Run ``work()`` in a thread while an asyncio loop's 10 ms timer ticks.

    Returns the ticks, the work's wall time and the longest gap between ticks, s.
    """

    async def measure() -> tuple[int, float, float]:
        stamps: list[float] = []
        done = threading.Event()

        def tick() -> None:
            stamps.append(time.perf_counter())
            if not done.is_set():
                loop.call_later(0.01, tick)

        loop = asyncio.get_running_loop()
        t0 = time.perf_counter()
        loop.call_later(0.01, tick)
        await asyncio.to_thread(work)
        elapsed = time.perf_counter() - t0
        done.set()
        gaps = np.diff([t0, *stamps])
        return len(stamps), elapsed, float(gaps.max())

    return asyncio.run(measure())


def test_a_one_second_solve_leaves_the_event_loop_running() -> None:
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:50, 40] = 254
    costmap = Costmap(cost, SPEC)
    planner = OmplPlanner({"time_budget_s": 1.0})
    planner.plan(costmap, START, GOAL, timeout_s=10.0)  # start the solver outside the measurement
    results = []

    def plan() -> None:
        results.append(planner.plan(costmap, START, GOAL, timeout_s=5.0))

    ticks, elapsed, longest_gap = _ticks_during(plan)
    # the baseline, on the same machine now: the loop while a thread merely sleeps as long
    idle_ticks, _, idle_gap = _ticks_during(lambda: time.sleep(elapsed))
    print(
        f"\nsolver process: {ticks} ticks of 10 ms in {elapsed:.2f} s (idle: {idle_ticks}), "
        f"longest gap {1e3 * longest_gap:.0f} ms (idle: {1e3 * idle_gap:.0f} ms)"
    )
    assert results[0].ok, results[0].message
    assert elapsed >= 1.0 and ticks >= 0.7 * idle_ticks
    assert longest_gap < max(0.25, 2.0 * idle_gap)


def test_registers_through_the_fleetd_hook() -> None:
    from fleetd.plugins import hookspecs

    manager = pluggy.PluginManager("fleetd")
    manager.add_hookspecs(hookspecs)
    manager.register(ompl_plugin)
    registered: dict[str, object] = {}
    manager.hook.fleetd_register_planners(register=registered.__setitem__)
    assert registered == {"ompl": OmplPlanner}
    assert "plugins_builtin.ompl_planner" in DEFAULT_PLUGINS
