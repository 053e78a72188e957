"""Allocation cycles: traversable distance, priorities, unreachable and excluded pairs."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.layered import LayeredCostmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.tasks.allocation import UNREACHABLE, WAITING, TaskOffer, allocate_tasks
from plugins_builtin.greedy import GreedyAllocator
from plugins_builtin.hungarian import HungarianAllocator
from plugins_builtin.nearest import NearestAllocator

RES = 0.05


def _costmap(solid: np.ndarray):
    spec = GridSpec(RES, 0.0, 0.0, solid.shape[1], solid.shape[0])
    layered = LayeredCostmap(spec, inflation_layer=InflationLayer(0.14, 0.4, 3.0))
    layered.update_from_map(np.where(solid, 100, 0).astype(np.int8), spec)
    return layered.costmap()


def _walled() -> np.ndarray:
    """10 m x 6 m; a wall at x = 5 m with a gap at the top; a closed 1 m box at (8.5, 1.5)."""
    solid = np.zeros((120, 200), dtype=bool)
    solid[[0, -1], :] = solid[:, [0, -1]] = True
    solid[:100, 98:102] = True
    solid[20:40, 160:180] = True
    solid[24:36, 164:176] = False
    return solid


COSTMAP = _costmap(_walled())


def test_traversable_distance_beats_straight_line_distance():
    # bot_near is 1 m from the task in a straight line, but behind the wall
    robots = {"bot_near": Pose2D(4.5, 1.0), "bot_far": Pose2D(9.0, 4.0)}
    cycle = allocate_tasks(COSTMAP, robots, [TaskOffer(1, 5.5, 1.0)], HungarianAllocator({}))
    assert [(m.task_id, m.bot) for m in cycle.matches] == [(1, "bot_far")]
    near_row = cycle.bots.index("bot_near")
    assert cycle.distance_m[near_row, 0] > 8.0  # up around the wall's end at y = 5 m and back
    assert cycle.waiting == {}


def test_hungarian_pairs_each_robot_with_its_own_task():
    robots = {"a": Pose2D(1.0, 1.0), "b": Pose2D(1.0, 4.0)}
    tasks = [TaskOffer(10, 2.0, 4.0), TaskOffer(11, 2.0, 1.0)]
    cycle = allocate_tasks(COSTMAP, robots, tasks, HungarianAllocator({}))
    assert sorted((m.task_id, m.bot) for m in cycle.matches) == [(10, "b"), (11, "a")]
    for match in cycle.matches:
        assert 0.9 < match.distance_m < 1.3


def test_higher_priority_is_served_first_even_when_farther():
    robots = {"a": Pose2D(1.0, 1.0)}
    tasks = [TaskOffer(1, 1.5, 1.0, priority=0), TaskOffer(2, 3.5, 4.5, priority=5)]
    cycle = allocate_tasks(COSTMAP, robots, tasks, HungarianAllocator({}))
    assert [(m.task_id, m.bot) for m in cycle.matches] == [(2, "a")]
    assert cycle.waiting == {1: WAITING}


def test_unreachable_tasks_wait_with_the_reason_and_are_never_assigned():
    robots = {"a": Pose2D(1.0, 1.0), "b": Pose2D(9.0, 4.0)}
    tasks = [TaskOffer(1, 8.5, 1.5), TaskOffer(2, 50.0, 50.0), TaskOffer(3, 2.0, 2.0)]
    cycle = allocate_tasks(COSTMAP, robots, tasks, HungarianAllocator({}))
    assert [m.task_id for m in cycle.matches] == [3]
    assert cycle.waiting == {1: UNREACHABLE, 2: UNREACHABLE}
    assert np.isinf(cycle.distance_m[:, :2]).all()


def test_excluded_robots_are_not_given_the_task_again():
    robots = {"a": Pose2D(1.0, 1.0), "b": Pose2D(1.0, 4.0)}
    task = TaskOffer(7, 1.5, 1.0, excluded_bots=frozenset({"a"}))
    cycle = allocate_tasks(COSTMAP, robots, [task], GreedyAllocator({}))
    assert [(m.task_id, m.bot) for m in cycle.matches] == [(7, "b")]


def test_a_task_chosen_by_several_robots_goes_to_the_nearest():
    robots = {"a": Pose2D(1.0, 1.0), "b": Pose2D(3.0, 1.0)}
    tasks = [TaskOffer(1, 2.5, 1.0), TaskOffer(2, 1.0, 5.0)]
    cycle = allocate_tasks(COSTMAP, robots, tasks, NearestAllocator({}))
    assert ("b", 1) in {(m.bot, m.task_id) for m in cycle.matches}
    assert len({m.task_id for m in cycle.matches}) == len(cycle.matches)


@pytest.mark.parametrize(
    ("robots", "tasks"), [({}, [TaskOffer(1, 1.0, 1.0)]), ({"a": Pose2D(1, 1)}, [])]
)
def test_empty_sides(robots, tasks):
    cycle = allocate_tasks(COSTMAP, robots, tasks, HungarianAllocator({}))
    assert cycle.matches == ()
    # with no robot free, a task waits for one; it is not called unreachable
    assert cycle.waiting == {task.task_id: WAITING for task in tasks}
