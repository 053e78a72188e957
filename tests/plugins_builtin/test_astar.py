"""The built-in `astar` planner plugin: options, world-frame paths, Nav2 failure codes, hook."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pluggy
import pytest

import plugins_builtin.astar as astar_plugin
from fleetd.core.costmap.values import Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.planning.gridsearch import astar, path_cost
from fleetd.core.planning.protocol import Planner
from fleetd.core.planning.result import PlanStatus
from plugins_builtin.astar import AStarPlanner

SPEC = GridSpec(resolution=0.05, origin_x=-2.0, origin_y=-1.0, width=80, height=60)


def room() -> np.ndarray:
    """4 m x 3 m, a wall at x = 0 (col 40) with a gap near the top, inflated beside it."""
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:50, 40] = 254
    cost[:50, 39] = cost[:50, 41] = 253
    cost[:51, 38] = cost[:51, 42] = 150
    return cost


def pose(row: float, col: float) -> Pose2D:
    x, y = SPEC.cell_to_world(row, col)
    return Pose2D(float(x) + 0.01, float(y) - 0.02)


@pytest.fixture
def costmap() -> Costmap:
    return Costmap(cost=room(), spec=SPEC)


def test_options() -> None:
    assert AStarPlanner({}).cost_weight == 3.0
    assert AStarPlanner().max_expansions is None
    planner = AStarPlanner({"cost_weight": 2.0, "max_expansions": 500})
    assert (planner.cost_weight, planner.max_expansions) == (2.0, 500)
    assert planner.name == "astar" and isinstance(planner, Planner)
    with pytest.raises(ValueError, match=r"unknown option 'weight'; valid options: cost_weight"):
        AStarPlanner({"weight": 1.0})
    for bad in ({"cost_weight": -1.0}, {"cost_weight": "3"}, {"cost_weight": math.inf}):
        with pytest.raises(ValueError, match="cost_weight must be a number >= 0"):
            AStarPlanner(bad)
    for bad in ({"max_expansions": 0}, {"max_expansions": 2.5}, {"max_expansions": True}):
        with pytest.raises(ValueError, match="max_expansions must be an integer >= 1"):
            AStarPlanner(bad)


def test_plans_through_the_gap_in_world_metres(costmap: Costmap) -> None:
    start, goal = pose(5, 10), pose(5, 70)
    result = AStarPlanner({"cost_weight": 2.0}).plan(costmap, start, goal)
    assert result.ok and result.status is PlanStatus.NONE and "path of" in result.message
    assert result.path_xy[0].tolist() == [start.x, start.y]
    assert result.path_xy[-1].tolist() == [goal.x, goal.y]
    rows, cols = SPEC.world_to_cell(result.path_xy[:, 0], result.path_xy[:, 1])
    cells = np.column_stack([rows, cols])
    assert np.all(costmap.cost[rows, cols] < 253) and rows.max() >= 50
    assert path_cost(costmap.cost, cells, SPEC.resolution, 2.0) == pytest.approx(result.cost)
    kernel = astar(costmap.cost, tuple(cells[0]), tuple(cells[-1]), SPEC.resolution, 2.0)
    assert result.cost == kernel.total_cost and result.expansions == kernel.expansions
    steps = np.diff(result.path_xy, axis=0)
    assert result.length_m == pytest.approx(np.hypot(steps[:, 0], steps[:, 1]).sum())
    assert result.planning_time_s > 0


def test_cost_weight_trades_length_for_clearance() -> None:
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[20:40, :] = 200  # a costly band the straight line crosses lengthwise
    costmap = Costmap(cost=cost, spec=SPEC)
    start, goal = pose(30, 2), pose(30, 77)
    short = AStarPlanner({"cost_weight": 0.0}).plan(costmap, start, goal)
    careful = AStarPlanner({"cost_weight": 10.0}).plan(costmap, start, goal)
    assert short.ok and careful.ok
    assert careful.length_m > short.length_m
    assert short.length_m == pytest.approx(75 * SPEC.resolution, abs=0.06)


def test_start_in_inscribed_cost_plans_out(costmap: Costmap) -> None:
    result = AStarPlanner().plan(costmap, pose(10, 39), pose(10, 20))
    assert result.ok


def test_boxed_in_start_is_start_occupied(costmap: Costmap) -> None:
    cost = room()
    cost[19:22, 19:22] = 253  # the robot's centre is deep in inscribed cost
    result = AStarPlanner().plan(Costmap(cost=cost, spec=SPEC), pose(20, 20), pose(5, 5))
    assert result.status is PlanStatus.START_OCCUPIED and result.expansions == 1
    assert "start cell (20, 20) has no passable neighbour" in result.message


def test_same_cell_gives_a_two_point_path(costmap: Costmap) -> None:
    start = pose(3, 3)
    goal = Pose2D(start.x + 0.01, start.y + 0.01)
    result = AStarPlanner().plan(costmap, start, goal)
    assert result.ok and result.path_xy.tolist() == [[start.x, start.y], [goal.x, goal.y]]
    assert result.cost == 0.0 and result.length_m == pytest.approx(math.hypot(0.01, 0.01))


@pytest.mark.parametrize(
    ("start", "goal", "status", "needle"),
    [
        (Pose2D(-2.5, 0.0), pose(5, 5), PlanStatus.START_OUTSIDE_MAP, "start pose (x=-2.500"),
        (pose(5, 5), Pose2D(0.0, 5.0), PlanStatus.GOAL_OUTSIDE_MAP, "goal pose (x=0.000, y=5.000)"),
        (pose(5, 40), pose(5, 5), PlanStatus.START_OCCUPIED, "cost 254 (lethal obstacle)"),
        (pose(5, 5), pose(5, 41), PlanStatus.GOAL_OCCUPIED, "cost 253 (inscribed inflated"),
    ],
)
def test_endpoint_failures(costmap, start, goal, status, needle) -> None:
    result = AStarPlanner().plan(costmap, start, goal)
    assert result.status is status and not result.ok and needle in result.message
    assert result.path_xy.shape == (0, 2)


def test_no_valid_path_names_the_cells() -> None:
    cost = room()
    cost[:, 40] = 254
    result = AStarPlanner().plan(Costmap(cost=cost, spec=SPEC), pose(5, 10), pose(5, 70))
    assert result.status is PlanStatus.NO_VALID_PATH
    assert "goal cell (5, 70) cannot be reached from start cell (5, 10)" in result.message
    assert result.expansions > 0


def test_unknown_space_is_crossed_only_when_allowed() -> None:
    cost = room()
    cost[50:, 40] = 255  # the gap is unexplored
    lenient = Costmap(cost=cost, spec=SPEC, unknown_traversable=True)
    strict = Costmap(cost=cost, spec=SPEC, unknown_traversable=False)
    assert AStarPlanner().plan(lenient, pose(5, 10), pose(5, 70)).ok
    blocked = AStarPlanner().plan(strict, pose(5, 10), pose(5, 70))
    assert blocked.status is PlanStatus.NO_VALID_PATH


def test_max_expansions_gives_up_as_nav2_does(costmap: Costmap) -> None:
    result = AStarPlanner({"max_expansions": 25}).plan(costmap, pose(5, 10), pose(5, 70))
    assert result.status is PlanStatus.NO_VALID_PATH and result.expansions == 25
    assert "gave up after 25 expansions (max_expansions=25)" in result.message


def test_timeout() -> None:
    spec = GridSpec(0.05, 0.0, 0.0, 600, 600)
    cost = np.zeros(spec.shape, dtype=np.uint8)
    cost[300, :599] = 254  # a long detour keeps the search busy
    result = AStarPlanner().plan(
        Costmap(cost=cost, spec=spec), Pose2D(1.0, 1.0), Pose2D(1.0, 29.0), timeout_s=0.003
    )
    assert result.status is PlanStatus.TIMEOUT
    assert "within timeout_s=0.003 s" in result.message and result.expansions > 0
    with pytest.raises(ValueError, match="timeout_s must be > 0"):
        AStarPlanner().plan(Costmap(cost=cost, spec=spec), Pose2D(1, 1), Pose2D(2, 2), timeout_s=0)


def test_plans_from_threads(costmap: Costmap) -> None:
    planner = AStarPlanner()
    jobs = [(pose(5, 10 + k), pose(5, 60 + k)) for k in range(6)]
    with ThreadPoolExecutor(max_workers=3) as pool:
        threaded = list(pool.map(lambda job: planner.plan(costmap, *job), jobs))
    serial = [planner.plan(costmap, *job) for job in jobs]
    for one, other in zip(serial, threaded, strict=True):
        assert one.ok and other.ok and one.cost == other.cost
        np.testing.assert_array_equal(one.path_xy, other.path_xy)


def test_registers_through_the_fleetd_hook() -> None:
    from fleetd.plugins import hookspecs

    manager = pluggy.PluginManager("fleetd")
    manager.add_hookspecs(hookspecs)
    manager.register(astar_plugin)
    registered: dict[str, object] = {}
    manager.hook.fleetd_register_planners(register=registered.__setitem__)
    assert registered == {"astar": AStarPlanner}
    built = registered["astar"]({"cost_weight": 1.5})
    assert isinstance(built, AStarPlanner) and built.cost_weight == 1.5
