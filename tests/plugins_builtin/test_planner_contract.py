"""The contract every global planner keeps, checked on the same small costmaps for each one.

Parametrised over ``astar`` and every OMPL ``planner_id``, all built through the plugin
manager from their options, as the daemon builds them.
"""

from __future__ import annotations

import itertools
import multiprocessing

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.costmap.values import Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.planning.protocol import Planner
from fleetd.core.planning.result import PlanResult, PlanStatus
from fleetd.core.planning.smoothing import blocked_samples
from fleetd.plugins.manager import PluginManager
from plugins_builtin.ompl_planner import PLANNER_IDS, worker

SPEC = GridSpec(resolution=0.05, origin_x=-2.0, origin_y=-1.0, width=80, height=60)
OMPL_BUDGET_S = 0.25
DENSE_STEP_M = SPEC.resolution / 20

PLANNERS = [("astar", {})] + [
    ("ompl", {"planner_id": planner_id, "time_budget_s": OMPL_BUDGET_S, "seed": 3})
    for planner_id in PLANNER_IDS
]
IDS = ["astar"] + [f"ompl-{planner_id}" for planner_id in PLANNER_IDS]


@pytest.fixture(scope="module", autouse=True)
def _stop_the_solver_process():
    yield
    worker.shutdown()
    assert multiprocessing.active_children() == []


@pytest.fixture(scope="module")
def plugins() -> PluginManager:
    manager = PluginManager()
    manager.load()
    return manager


@pytest.fixture(params=PLANNERS, ids=IDS)
def planner(request, plugins) -> Planner:
    name, options = request.param
    return plugins.planners.create(name, options)


@pytest.fixture(scope="module")
def astar(plugins) -> Planner:
    return plugins.planners.create("astar", {})


def pose(row: float, col: float) -> Pose2D:
    x, y = SPEC.cell_to_world(row, col)
    return Pose2D(float(x) + 0.01, float(y) - 0.02)


def room() -> Costmap:
    """A wall at col 40 with a gap at the top, inflated beside it (as in test_astar)."""
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:50, 40] = 254
    cost[:50, 39] = cost[:50, 41] = 253
    cost[:51, 38] = cost[:51, 42] = 150
    return Costmap(cost=cost, spec=SPEC)


def diagonal_pinch(closed: bool) -> Costmap:
    """A wall whose two halves touch only at a cell corner: no robot passes between them.

    With ``closed=False`` a one-cell door opens further down the wall.
    """
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:30, 40] = 254
    cost[30:, 41] = 254
    if not closed:
        cost[50, 41] = 0
    return Costmap(cost=cost, spec=SPEC)


def full_wall() -> Costmap:
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:, 40] = 254
    return Costmap(cost, SPEC)


def clutter() -> Costmap:
    """Seeded random discs and bars, Nav2-style inflation: many homotopies, tight passages."""
    rng = np.random.default_rng(11)
    occupied = np.zeros(SPEC.shape, dtype=bool)
    rows, cols = rng.integers(0, SPEC.height, 14), rng.integers(8, SPEC.width - 8, 14)
    occupied[rows, cols] = True
    occupied = ndimage.binary_dilation(occupied, iterations=2)
    occupied[10:12, 20:45] = True
    occupied[35:50, 55:57] = True
    distance_m = ndimage.distance_transform_edt(~occupied) * SPEC.resolution
    decay = 252.0 * np.exp(-3.0 * (distance_m - 0.1)) * (distance_m < 0.4)
    cost = np.where(occupied, 254, np.where(distance_m < 0.1, 253, np.clip(decay, 0, 252)))
    return Costmap(cost.astype(np.uint8), SPEC)


def assert_valid_path(result: PlanResult, costmap: Costmap, start: Pose2D, goal: Pose2D) -> None:
    """Ends at the poses; every point of every segment, sampled every 2.5 mm, off blocked cells;
    where two samples lie in diagonal cells, 400 more between them are off blocked cells too."""
    assert result.ok and result.status is PlanStatus.NONE, result.message
    path = result.path_xy
    np.testing.assert_allclose(path[0], (start.x, start.y), atol=1e-9)
    np.testing.assert_allclose(path[-1], (goal.x, goal.y), atol=1e-9)
    dense = [path[:1]]
    for a, b in itertools.pairwise(path):
        count = max(2, int(np.ceil(np.hypot(*(b - a)) / DENSE_STEP_M)) + 1)
        dense.append(a + np.linspace(0.0, 1.0, count)[1:, None] * (b - a))
    points = np.vstack(dense)
    rows, cols = SPEC.world_to_cell(points[:, 0], points[:, 1])
    start_cell = SPEC.world_to_cell(start.x, start.y)
    # as every planner does, the start cell counts as passable (a robot may start in cost 253)
    blocked = blocked_samples(points, costmap) & ((rows != start_cell[0]) | (cols != start_cell[1]))
    assert not blocked.any(), f"path crosses blocked cells at {points[blocked][:3]}"
    passable = costmap.passable()
    passable[start_cell] = True
    diagonal = (np.abs(np.diff(rows)) == 1) & (np.abs(np.diff(cols)) == 1)
    for index in np.flatnonzero(diagonal):
        # past a cell corner: never between two blocked cells, and through the passable one
        beside = [(rows[index], cols[index + 1]), (rows[index + 1], cols[index])]
        assert any(passable[cell] for cell in beside), f"squeezed past a corner at {index}"
        a, b = points[index], points[index + 1]
        finer = a + np.linspace(0, 1, 400)[:, None] * (b - a)
        finer_rows, finer_cols = SPEC.world_to_cell(finer[:, 0], finer[:, 1])
        assert passable[finer_rows, finer_cols].all(), f"clipped a corner at sample {index}"
    assert result.length_m == pytest.approx(np.hypot(*np.diff(path, axis=0).T).sum())


@pytest.mark.parametrize(
    ("world", "start_rc", "goal_rc"),
    [
        (room, (5, 10), (5, 70)),
        (room, (55, 5), (5, 75)),
        (lambda: diagonal_pinch(closed=False), (10, 30), (10, 50)),
        (clutter, (30, 2), (30, 77)),
        (clutter, (2, 2), (57, 77)),
    ],
    ids=["room-gap", "room-diagonal", "pinch-door", "clutter-across", "clutter-corners"],
)
def test_finds_a_collision_free_path(planner, world, start_rc, goal_rc) -> None:
    costmap = world()
    start, goal = pose(*start_rc), pose(*goal_rc)
    result = planner.plan(costmap, start, goal, timeout_s=5.0)
    assert_valid_path(result, costmap, start, goal)
    assert result.planning_time_s > 0


def test_line_of_sight_is_the_straight_segment(planner) -> None:
    costmap = room()
    start, goal = pose(5, 5), pose(45, 30)
    result = planner.plan(costmap, start, goal)
    assert_valid_path(result, costmap, start, goal)
    # astar keeps to cell centres; any-angle planners return the segment itself
    straight = np.hypot(goal.x - start.x, goal.y - start.y)
    assert result.length_m <= 1.09 * straight


@pytest.mark.parametrize(
    ("costmap", "start_rc", "goal_rc"),
    [
        (diagonal_pinch(closed=True), (10, 30), (10, 50)),
        (full_wall(), (5, 10), (5, 70)),
    ],
    ids=["corner-only", "full-wall"],
)
def test_blocked_goal_is_no_valid_path(planner, astar, costmap, start_rc, goal_rc) -> None:
    start, goal = pose(*start_rc), pose(*goal_rc)
    result = planner.plan(costmap, start, goal)
    assert result.status is PlanStatus.NO_VALID_PATH
    assert result.status is astar.plan(costmap, start, goal).status
    assert result.path_xy.shape == (0, 2) and "cannot be reached" in result.message


@pytest.mark.parametrize(
    ("start", "goal", "status"),
    [
        (Pose2D(-2.5, 0.0), pose(5, 5), PlanStatus.START_OUTSIDE_MAP),
        (pose(5, 5), Pose2D(0.0, 5.0), PlanStatus.GOAL_OUTSIDE_MAP),
        (Pose2D(float("nan"), 0.0), pose(5, 5), PlanStatus.START_OUTSIDE_MAP),
        (pose(5, 40), pose(5, 5), PlanStatus.START_OCCUPIED),
        (pose(5, 5), pose(5, 41), PlanStatus.GOAL_OCCUPIED),
        (pose(5, 5), pose(5, 40), PlanStatus.GOAL_OCCUPIED),
    ],
    ids=["start-outside", "goal-outside", "start-nan", "start-lethal", "goal-inscribed",
         "goal-lethal"],
)  # fmt: skip
def test_endpoint_failures_match_astar(planner, astar, start, goal, status) -> None:
    costmap = room()
    result = planner.plan(costmap, start, goal)
    assert result.status is status is astar.plan(costmap, start, goal).status
    assert not result.ok and result.path_xy.shape == (0, 2) and result.message


def test_start_in_inscribed_cost_plans_out(planner) -> None:
    costmap = room()
    start, goal = pose(10, 39), pose(40, 20)
    result = planner.plan(costmap, start, goal, timeout_s=5.0)
    assert result.ok, result.message
    assert_valid_path(result, costmap, start, goal)


def test_boxed_in_start_is_start_occupied(planner, astar) -> None:
    cost = room().cost.copy()
    cost[19:22, 19:22] = 253
    costmap = Costmap(cost, SPEC)
    result = planner.plan(costmap, pose(20, 20), pose(5, 5))
    assert result.status is PlanStatus.START_OCCUPIED
    assert astar.plan(costmap, pose(20, 20), pose(5, 5)).status is PlanStatus.START_OCCUPIED


def test_unknown_space_is_crossed_only_when_allowed(planner) -> None:
    cost = room().cost.copy()
    cost[50:, 40] = 255
    lenient = Costmap(cost, SPEC, unknown_traversable=True)
    strict = Costmap(cost, SPEC, unknown_traversable=False)
    assert planner.plan(lenient, pose(5, 10), pose(5, 70), timeout_s=5.0).ok
    blocked = planner.plan(strict, pose(5, 10), pose(5, 70))
    assert blocked.status is PlanStatus.NO_VALID_PATH


def test_timeout_must_be_positive(planner) -> None:
    with pytest.raises(ValueError, match="timeout_s must be > 0"):
        planner.plan(room(), pose(5, 5), pose(5, 70), timeout_s=0.0)


@pytest.mark.parametrize(("name", "options"), PLANNERS, ids=IDS)
def test_deterministic_for_a_seed(plugins, name, options) -> None:
    """Same request, same seed, same path -- for OMPL when an iteration limit ends solve().

    PRMstar is left out: it grows its roadmap while a second thread looks for solutions, so
    its result depends on thread timing, and it takes no iteration limit.
    """
    if options.get("planner_id") == "PRMstar":
        pytest.skip("PRMstar is multi-threaded inside OMPL: not reproducible")
    if name == "ompl":
        options = {**options, "time_budget_s": 30.0, "max_iterations": 1500}
    costmap = clutter()
    start, goal = pose(2, 2), pose(57, 77)
    first = plugins.planners.create(name, options).plan(costmap, start, goal, timeout_s=60.0)
    again = plugins.planners.create(name, options).plan(costmap, start, goal, timeout_s=60.0)
    assert first.ok and again.ok
    np.testing.assert_array_equal(first.path_xy, again.path_xy)
