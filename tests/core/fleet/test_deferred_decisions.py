"""Exploration decisions taken in the background and applied a fixed sim time later."""

from __future__ import annotations

import threading
import time
from dataclasses import asdict, replace

import numpy as np
import pytest

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.exploration.blacklist import GoalBlacklist
from fleetd.core.exploration.protocol import ExplorationView
from fleetd.core.fleet.deferred_decisions import DeferredDecisions
from fleetd.core.fleet.operator import FleetOperator
from fleetd.core.metrics.summary import summarize
from fleetd.plugins.manager import PluginManager
from plugins_builtin.frontier import FrontierStrategy
from tests.support.exploration_views import corridor, idle, view_of


def corridor_view(now_s: float) -> ExplorationView:
    """Known free from x = 3 m to 7 m, unknown beyond both ends; one idle robot at x = 3.5 m."""
    return view_of(corridor(60, 140), [idle("a", 3.5)], now=now_s)


class RecordingStrategy(FrontierStrategy):
    """The real frontier strategy, noting which thread ran each decision and whether two ever
    overlapped; ``gate`` (when given) holds every decision until it is set."""

    def __init__(self, gate: threading.Event | None = None) -> None:
        super().__init__({})
        self.gate = gate
        self.threads: list[str] = []
        self.order: list[float] = []
        self.overlapped = False
        self._running = threading.Lock()

    def decide(self, view):
        if not self._running.acquire(blocking=False):
            self.overlapped = True
            self._running.acquire()
        try:
            if self.gate is not None:
                assert self.gate.wait(10.0)
            self.threads.append(threading.current_thread().name)
            self.order.append(view.now_s)
            return super().decide(view)
        finally:
            self._running.release()


def test_without_latency_a_decision_is_taken_at_once_in_the_callers_thread():
    decisions = DeferredDecisions(0.0)
    strategy = RecordingStrategy()
    decisions.submit(DeferredDecisions.SHARED, strategy, corridor_view(4.0))
    assert strategy.threads == [threading.current_thread().name]
    (due,) = decisions.due(4.0)
    assert due.key == DeferredDecisions.SHARED
    assert due.decision.goals["a"].x < 3.2  # the near end of the corridor
    assert not decisions.in_flight(DeferredDecisions.SHARED)


def test_a_decision_runs_in_the_background_and_takes_effect_latency_later():
    gate = threading.Event()
    decisions = DeferredDecisions(0.5)
    strategy = RecordingStrategy(gate)
    decisions.submit("bot1", strategy, corridor_view(4.0))  # returns while the strategy waits
    assert decisions.in_flight("bot1") and not decisions.in_flight(DeferredDecisions.SHARED)
    assert decisions.due(4.4) == []
    assert strategy.threads == []
    gate.set()
    (due,) = decisions.due(4.5)  # waits for the strategy to finish
    assert due.key == "bot1" and due.view.now_s == 4.0
    assert due.decision.goals["a"].x < 3.2
    assert strategy.threads[0].startswith("fleetd-decide")
    assert not decisions.in_flight("bot1")


def test_decisions_are_taken_one_at_a_time_in_the_order_asked_for():
    decisions = DeferredDecisions(0.3)
    strategy = RecordingStrategy()
    for step in range(6):
        decisions.submit(f"bot{step % 2}", strategy, corridor_view(1.0 + 0.1 * step))
    assert [d.view.now_s for d in decisions.due(1.45)] == pytest.approx([1.0, 1.1])
    assert [d.view.now_s for d in decisions.due(10.0)] == pytest.approx([1.2, 1.3, 1.4, 1.5])
    assert strategy.order == pytest.approx([1.0, 1.1, 1.2, 1.3, 1.4, 1.5])
    assert not strategy.overlapped


def test_discarded_decisions_never_take_effect():
    decisions = DeferredDecisions(0.5)
    decisions.submit(DeferredDecisions.SHARED, RecordingStrategy(), corridor_view(2.0))
    decisions.discard()
    assert not decisions.in_flight(DeferredDecisions.SHARED)
    assert decisions.due(100.0) == []


def test_a_strategy_failure_is_raised_when_its_decision_is_due():
    class Broken(FrontierStrategy):
        def decide(self, view):
            raise RuntimeError("strategy broke")

    decisions = DeferredDecisions(0.5)
    decisions.submit(DeferredDecisions.SHARED, Broken({}), corridor_view(0.0))
    with pytest.raises(RuntimeError, match="strategy broke"):
        decisions.due(0.5)
    assert decisions.due(0.5) == []  # it is handed out once


def test_a_negative_latency_is_refused():
    with pytest.raises(ValueError, match="latency"):
        DeferredDecisions(-0.1)


def test_a_blacklist_snapshot_does_not_see_later_failures():
    blacklist = GoalBlacklist(radius_m=0.5, ttl_s=30.0)
    blacklist.add(1.0, 1.0, now_s=0.0)
    snapshot = blacklist.snapshot()
    blacklist.add(1.0, 1.0, now_s=5.0)
    blacklist.add(4.0, 4.0, now_s=5.0)
    goals = np.array([[1.0, 1.0], [4.0, 4.0]])
    assert snapshot.blocked(goals, 31.0).tolist() == [False, False]  # expired at 30 s
    assert blacklist.blocked(goals, 31.0).tolist() == [True, True]
    assert len(snapshot) == 1 and len(blacklist) == 2


# -- in the mission: real PyBullet, the real strategy ----------------------------------------


@pytest.fixture(scope="module")
def plugins() -> PluginManager:
    manager = PluginManager()
    manager.load()
    return manager


def _config(latency_s: float) -> FleetConfig:
    return FleetConfig().with_overrides(
        {
            "world.name": "office",
            "world.size_m": 12.0,
            "world.seed": 5,
            "robots.count": 2,
            "robots.start_mode": "close",
            "run.max_sim_time_s": 40.0,
            "exploration.decision_latency_s": latency_s,
        }
    )


@pytest.fixture
def asked(plugins):
    """A mission (latency 0.5 s) stepped until its first shared decision is in flight, and the
    sim time it was asked for."""
    setup = build_exploration(_config(0.5), plugins)
    mission = setup.mission
    try:
        while not mission.decisions.in_flight(DeferredDecisions.SHARED):
            mission.step()
        yield mission, mission.backend.time_s
    finally:
        setup.close()


@pytest.mark.slow
def test_goals_take_effect_latency_after_the_state_they_were_chosen_on(asked):
    mission, asked_s = asked
    assert all(goal is None for goal in mission.goals.values())
    while mission.backend.time_s < asked_s + 0.5 - 1e-6:
        assert all(goal is None for goal in mission.goals.values())
        mission.step()
    assert mission.backend.time_s == pytest.approx(asked_s + 0.5)
    assert all(goal is not None for goal in mission.goals.values())
    assert mission.stats.decisions == 1


class LateStrategy:
    """A strategy whose every decision takes longer in wall time than the sim time it has."""

    def __init__(self, strategy) -> None:
        self.strategy = strategy
        self.name = strategy.name

    def decide(self, view):
        time.sleep(0.2)  # the runs here go at ~20x: 0.5 s of sim time is 25 ms
        return self.strategy.decide(view)


@pytest.mark.slow
def test_a_slow_machine_explores_exactly_as_a_fast_one(plugins):
    """The decisions' timing in wall time does not change a run: each is applied at its sim
    time, waited for when late."""

    def run(slow: bool) -> dict:
        setup = build_exploration(_config(0.5), plugins)
        mission = setup.mission
        if slow:
            mission.strategy = LateStrategy(mission.strategy)
        try:
            mission.run()
            summary = summarize(mission, wall_time_s=1.0)
            return asdict(replace(summary, wall_time_s=0.0, real_time_factor=0.0)) | {
                "pose": setup.sim.true_pose("bot1")
            }
        finally:
            setup.close()

    fast, slow = run(slow=False), run(slow=True)
    assert fast["goals_assigned"] >= 4
    assert fast == slow


@pytest.mark.slow
def test_pausing_drops_the_decision_in_flight(asked):
    mission, _ = asked
    FleetOperator(mission).pause_exploration()
    mission.run_for(2.0)
    assert all(goal is None for goal in mission.goals.values())
    assert mission.stats.decisions == 0


@pytest.mark.slow
def test_a_goal_that_failed_while_the_decision_was_in_flight_is_not_started(asked):
    mission, asked_s = asked
    # every place fails meanwhile (blacklist disks 0.5 m apart cover the world)
    for x in np.arange(-7.0, 7.0, 0.5):
        for y in np.arange(-7.0, 7.0, 0.5):
            mission.blacklist.add(float(x), float(y), asked_s)
    mission.run_for(0.5)
    assert mission.stats.decisions == 1
    assert all(goal is None for goal in mission.goals.values())
