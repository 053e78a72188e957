"""The `rrtstar` strategy on hand-made maps (trees, detection, completion) and end to end."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    MAX_NON_OBSTACLE,
    NO_INFORMATION,
    Costmap,
)
from fleetd.core.exploration.blacklist import GoalBlacklist
from fleetd.core.exploration.occupancy import known_free
from fleetd.core.exploration.protocol import RobotSnapshot
from fleetd.core.exploration.state_validity import GridValidity
from fleetd.core.exploration.tree_frontiers import cluster_candidates, edge_frontier_points
from fleetd.core.geometry import Pose2D
from plugins_builtin.rrtstar import ExplorationTree, RrtStarStrategy
from tests.support.exploration_views import SPEC, costmap_of, idle, view_of

# iteration-bound growth: the wall-time cap never binds, so runs are repeatable
EXACT = {"budget_ms": 60_000, "iterations": 600}


def corridor(known_from: int, known_to: int) -> np.ndarray:
    """Known free between two columns, unknown beyond both ends (open at the grid edge)."""
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[:, known_from:known_to] = 0
    occupancy[:3, known_from:known_to] = 100
    occupancy[-3:, known_from:known_to] = 100
    return occupancy


def test_candidates_are_found_at_both_ends_of_a_corridor():
    occupancy = corridor(60, 140)  # known 3..7 m; frontiers at x=3 and x=7
    decision = RrtStarStrategy(EXACT).decide(view_of(occupancy, [idle("a", 3.5), idle("b", 6.5)]))
    assert not decision.complete
    points = decision.candidate_points
    assert points is not None and len(points) >= 2
    assert (points[:, 0] < 3.1).any() and (points[:, 0] > 6.9).any()
    assert decision.goals["a"].x < 3.1 and decision.goals["b"].x > 6.9
    assert decision.candidates == len(points)


def test_candidates_are_never_inside_walls_or_inflation():
    occupancy = corridor(20, 180)
    occupancy[3:40, 100:104] = 100  # a wall across most of the corridor
    occupancy[20:57, 60:63] = 100
    view = view_of(occupancy, [idle("a", 2.0), idle("b", 8.0)], inflate=3)
    strategy = RrtStarStrategy({**EXACT, "iterations": 1500})
    passable = view.costmap.passable()
    for _ in range(3):
        decision = strategy.decide(view)
        points = decision.candidate_points
        assert points is not None and len(points) > 0
        rows, cols = SPEC.world_to_cell(points[:, 0], points[:, 1])
        assert known_free(occupancy[rows, cols]).all()
        assert passable[rows, cols].all()


def test_an_edge_through_a_wall_reaches_no_frontier_beyond_it():
    occupancy = corridor(0, 100)  # frontier at x = 5 m
    occupancy[:, 60] = 100  # a wall at x = 3 m
    costmap = costmap_of(occupancy)
    frontier = np.zeros(SPEC.shape, dtype=bool)
    frontier[3:-3, 99] = True
    passable = costmap.passable()
    through_wall = edge_frontier_points(
        np.array([[2.0, 1.5]]), np.array([[5.5, 1.5]]), frontier, passable, SPEC
    )
    clear = edge_frontier_points(
        np.array([[4.0, 1.5]]), np.array([[5.5, 1.5]]), frontier, passable, SPEC
    )
    assert len(through_wall) == 0
    np.testing.assert_allclose(clear, [[4.975, 1.525]])


def test_lethal_and_inscribed_states_are_invalid():
    cost = np.full(SPEC.shape, FREE_SPACE, dtype=np.uint8)
    cost[10, 10] = LETHAL_OBSTACLE
    cost[10, 11] = INSCRIBED_INFLATED_OBSTACLE
    cost[10, 12] = MAX_NON_OBSTACLE
    cost[10, 13] = NO_INFORMATION
    validity = GridValidity(Costmap(cost, SPEC))

    def at(col: int) -> bool:
        x, y = SPEC.cell_to_world(10, col)
        return validity.valid_xy(float(x), float(y))

    assert [at(col) for col in (10, 11, 12, 13, 14)] == [False, False, True, True, True]
    assert validity.valid_xy(-1.0, -1.0)  # unknown space beyond the grid
    closed = GridValidity(Costmap(cost, SPEC, unknown_traversable=False))
    x, y = SPEC.cell_to_world(10, 13)
    assert not closed.valid_xy(float(x), float(y))
    assert not closed.valid_xy(-1.0, -1.0)


def test_tree_states_and_edges_avoid_invalid_cells():
    occupancy = corridor(0, 200)
    occupancy[3:45, 100:106] = 100
    costmap = costmap_of(occupancy, inflate=3)
    validity = GridValidity(costmap)
    tree = ExplorationTree(np.array([[2.0, 1.5]]), (-1.0, 11.0, -1.0, 4.0), validity, 0.05, 1.0, 7)
    tree.grow(800, np.inf)
    parents, children = tree.edges()
    assert len(children) > 300
    assert all(validity.valid_xy(x, y) for x, y in children)  # every vertex is a valid state
    # edges are checked every cell: at most a corner of one cell is cut, never a wall crossed
    steps = int(np.ceil(np.hypot(*(children - parents).T).max() / 0.025)) + 1
    fractions = np.linspace(0.0, 1.0, steps)[None, :, None]
    points = parents[:, None, :] + fractions * (children - parents)[:, None, :]
    invalid = np.array([[not validity.valid_xy(x, y) for x, y in edge] for edge in points])
    runs = np.array([np.convolve(row, np.ones(4), mode="valid").max() for row in invalid])
    assert (runs < 4).all()  # never a tenth of a metre inside invalid cells
    # and the tree got past the wall through the gap
    assert (children[:, 0] > 6.0).any()


def test_trees_are_repeatable_for_a_seed():
    occupancy = corridor(40, 160)
    view = view_of(occupancy, [idle("a", 3.0), idle("b", 7.0)])

    def run(seed: int):
        strategy = RrtStarStrategy({**EXACT, "seed": seed})
        decisions = [strategy.decide(view) for _ in range(3)]
        return [d.candidate_points for d in decisions], decisions[-1].goals

    first_points, first_goals = run(4)
    again_points, again_goals = run(4)
    for a, b in zip(first_points, again_points, strict=True):
        np.testing.assert_array_equal(a, b)
    assert first_goals == again_goals
    validity = GridValidity(costmap_of(occupancy))
    bounds = (-1.0, 11.0, -1.0, 4.0)
    edges = []
    for seed in (3, 3, 9):
        tree = ExplorationTree(np.array([[5.0, 1.5]]), bounds, validity, 0.05, 1.0, seed)
        tree.grow(200, np.inf)
        edges.append(tree.edges()[1])
    np.testing.assert_array_equal(edges[0], edges[1])
    assert edges[0].shape != edges[2].shape or not np.array_equal(edges[0], edges[2])


def test_complete_only_after_the_map_check_finds_no_frontier():
    occupancy = corridor(0, 200)
    occupancy[:, [0, 1, 2, -3, -2, -1]] = 100  # a closed room: nothing left to explore
    strategy = RrtStarStrategy({**EXACT, "dry_decisions": 2})
    view = view_of(occupancy, [idle("a", 5.0)])
    first = strategy.decide(view)
    assert not first.complete and first.idle == ("a",)  # the trees may just have missed it
    second = strategy.decide(view)
    assert second.complete
    assert strategy.timings[-1].map_check


def test_the_map_check_sends_robots_to_frontiers_the_trees_missed():
    occupancy = corridor(0, 140)  # open at x = 7 m
    occupancy[:, :3] = 100
    # trees that never grow find nothing: the map check must still find the open end
    strategy = RrtStarStrategy({**EXACT, "iterations": 0, "dry_decisions": 1})
    decision = strategy.decide(view_of(occupancy, [idle("a", 2.0)]))
    assert not decision.complete
    assert decision.goals["a"].x > 6.8


def test_a_blacklisted_frontier_that_may_clear_keeps_exploration_open():
    occupancy = corridor(0, 140)
    occupancy[:, :3] = 100
    blacklist = GoalBlacklist(radius_m=1.5, ttl_s=30.0)
    blacklist.add(6.9, 1.5, now_s=0.0)  # covers the whole open end, for 30 s
    strategy = RrtStarStrategy({**EXACT, "dry_decisions": 1})
    decision = strategy.decide(view_of(occupancy, [idle("a", 2.0)], now=1.0, blacklist=blacklist))
    assert not decision.goals and not decision.complete


def test_a_robot_keeps_its_target_unless_another_is_clearly_better():
    occupancy = corridor(60, 140)
    strategy = RrtStarStrategy({**EXACT, "switch_margin_m": 2.0, "gain_weight": 0.0})
    current = Pose2D(3.025, 1.5, np.pi)
    robot = RobotSnapshot("a", Pose2D(5.4, 1.5, 0.0), current, needs_goal=False)
    decision = strategy.decide(view_of(occupancy, [robot]))
    assert "a" not in decision.goals or decision.goals["a"].x < 3.1
    robot = RobotSnapshot("a", Pose2D(6.8, 1.5, 0.0), current, needs_goal=False)
    assert strategy.decide(view_of(occupancy, [robot])).goals["a"].x > 6.9


def test_clusters_are_no_wider_than_their_diameter():
    points = np.column_stack((np.arange(0.0, 6.0, 0.05), np.full(120, 1.0)))
    clusters = cluster_candidates(points, SPEC, diameter_m=1.5)
    assert len(clusters) >= 4
    for label in range(len(clusters)):
        members = points[clusters.labels == label]
        assert np.ptp(members[:, 0]) <= 1.5
    # each goal is one of the candidates
    assert all((np.abs(points - goal).sum(axis=1) < 1e-9).any() for goal in clusters.goals_xy)


def test_unknown_options_are_refused():
    with pytest.raises(ValueError, match="unknown option 'budget'"):
        RrtStarStrategy({"budget": 5})
    with pytest.raises(ValueError, match="range_m"):
        RrtStarStrategy({"range_m": 0})


@pytest.mark.slow
def test_one_robot_explores_a_small_office_completely():
    from fleetd.assembly import build_exploration
    from fleetd.config import FleetConfig
    from fleetd.core.fleet.mission import MissionPhase
    from fleetd.plugins.manager import PluginManager

    plugins = PluginManager()
    plugins.load()
    config = FleetConfig().with_overrides(
        {
            "world.name": "office",
            "world.size_m": 10.0,
            "world.seed": 3,
            "run.max_sim_time_s": 900,
            "exploration.strategy": "rrtstar",
        }
    )
    setup = build_exploration(config, plugins)
    mission = setup.mission
    try:
        mission.run()
        assert mission.phase is MissionPhase.COMPLETE
        assert mission.coverage.latest >= 0.99
        assert setup.sim.collision_count() == 0
        timings = mission.strategy.timings
        assert len(timings) > 5
        assert np.median([t.total_ms for t in timings]) < 500.0
    finally:
        setup.close()


def test_a_frontier_a_robot_stood_on_without_revealing_it_is_given_up():
    occupancy = corridor(0, 140)
    occupancy[:, :3] = 100
    occupancy[:, 136:140] = 100
    occupancy[25:35, 136:140] = 0  # a 0.5 m gap at x = 7 m: a small frontier
    strategy = RrtStarStrategy({**EXACT, "dry_decisions": 1})
    goal = strategy.decide(view_of(occupancy, [idle("a", 2.0)])).goals["a"]
    # the robot got there and the map did not change: nothing left that it could reveal
    there = RobotSnapshot("a", Pose2D(goal.x, goal.y, 0.0), goal, needs_goal=False)
    decisions = [strategy.decide(view_of(occupancy, [there])) for _ in range(3)]
    assert decisions[-1].complete
