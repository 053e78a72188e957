"""The `frontier` strategy on hand-made maps: assignment, hysteresis, coordination, completion."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.values import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION, Costmap
from fleetd.core.exploration.blacklist import GoalBlacklist
from fleetd.core.exploration.frontiers import detect_frontiers
from fleetd.core.exploration.protocol import ExplorationView, RobotSnapshot
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from plugins_builtin.frontier import FrontierStrategy
from plugins_builtin.hungarian import HungarianAllocator
from tests.support.exploration_views import SPEC, corridor, idle, view_of


def test_two_robots_take_the_two_ends_of_the_corridor():
    occupancy = corridor(60, 140)  # known 3..7 m; frontiers at x=3 and x=7
    decision = FrontierStrategy({}).decide(view_of(occupancy, [idle("a", 3.5), idle("b", 6.5)]))
    assert not decision.complete
    assert decision.goals["a"].x < 3.2 and decision.goals["b"].x > 6.8
    for goal in decision.goals.values():
        row, col = SPEC.world_to_cell(goal.x, goal.y)
        assert occupancy[row, col] == 0


def test_a_robot_keeps_its_frontier_unless_another_is_clearly_better():
    occupancy = corridor(60, 140)
    strategy = FrontierStrategy({"switch_margin_m": 2.0})
    # at x = 5.4 the right frontier is 0.8 m nearer, less than the margin: keep the left one
    current = Pose2D(3.0, 1.5, np.pi)
    robot = RobotSnapshot("a", Pose2D(5.4, 1.5, 0.0), current, needs_goal=False)
    decision = strategy.decide(view_of(occupancy, [robot]))
    assert "a" not in decision.goals  # goal unchanged
    # at x = 6.8 the right frontier is 3.6 m nearer: switch
    robot = RobotSnapshot("a", Pose2D(6.8, 1.5, 0.0), current, needs_goal=False)
    assert strategy.decide(view_of(occupancy, [robot])).goals["a"].x > 6.8


def test_more_robots_than_frontiers_share_them_two_robots_at_most():
    occupancy = corridor(0, 140)  # only the right end is open
    decision = FrontierStrategy({"max_rounds": 2}).decide(
        view_of(occupancy, [idle("a", 1.0), idle("b", 5.0), idle("c", 6.0)])
    )
    # the nearest robot takes it; of those left out, the next nearest follows it there
    assert set(decision.goals) == {"b", "c"}
    assert decision.goals["b"].distance_to(decision.goals["c"]) < 0.1
    assert set(decision.idle) == {"a"}


def test_with_enough_rounds_no_robot_that_reaches_a_frontier_waits_idle():
    occupancy = corridor(0, 140)
    robots = [idle("a", 1.0), idle("b", 5.0), idle("c", 6.0)]
    decision = FrontierStrategy({"max_rounds": 3}).decide(view_of(occupancy, robots))
    assert set(decision.goals) == {"a", "b", "c"} and decision.idle == ()
    assert max(goal.x for goal in decision.goals.values()) - 0.1 < decision.goals["a"].x


def test_a_long_frontier_is_split_so_two_robots_take_two_parts_of_it():
    spec = GridSpec(0.05, 0.0, 0.0, 200, 200)  # a 10 m square, known up to x = 4 m
    occupancy = np.full(spec.shape, -1, dtype=np.int8)
    occupancy[:, :80] = 0
    occupancy[:3, :80] = occupancy[-3:, :80] = occupancy[:, :3] = 100  # walls on three sides
    cost = np.where(occupancy < 0, NO_INFORMATION, FREE_SPACE).astype(np.uint8)
    cost[occupancy >= 65] = LETHAL_OBSTACLE
    robots = (idle("a", 1.0, 2.5), idle("b", 1.0, 7.5))
    view = ExplorationView(
        now_s=0.0,
        occupancy=occupancy,
        spec=spec,
        costmap=Costmap(cost, spec),
        robots=robots,
        allocator=HungarianAllocator({}),
        blacklist=GoalBlacklist(),
    )
    decision = FrontierStrategy({"max_frontier_length_m": 4.0}).decide(view)
    # one 10 m frontier at x = 4 m becomes three parts; each robot heads for the part facing it
    assert decision.candidates == 3
    assert decision.goals["a"].y < 4.0 < 6.0 < decision.goals["b"].y
    whole = FrontierStrategy({"max_frontier_length_m": 0.0}).decide(view)
    assert whole.candidates == 1


def test_blacklisted_frontiers_wait_then_return_and_are_given_up_after_repeated_failures():
    occupancy = corridor(0, 140)
    blacklist = GoalBlacklist(radius_m=0.6, ttl_s=30.0, max_failures=3)
    strategy = FrontierStrategy({})
    goal = strategy.decide(view_of(occupancy, [idle("a", 1.0)])).goals["a"]
    blacklist.add(goal.x, goal.y, now_s=0.0)
    waiting = strategy.decide(view_of(occupancy, [idle("a", 1.0)], 1.0, blacklist))
    assert not waiting.complete and waiting.goals == {} and waiting.idle == ("a",)
    # after the entry expires the frontier is back
    later = strategy.decide(view_of(occupancy, [idle("a", 1.0)], 31.0, blacklist))
    assert later.goals["a"].distance_to(goal) < 0.6
    blacklist.add(goal.x, goal.y, now_s=31.0)
    blacklist.add(goal.x, goal.y, now_s=32.0)
    given_up = strategy.decide(view_of(occupancy, [idle("a", 1.0)], 1000.0, blacklist))
    assert given_up.complete


def test_unreachable_frontiers_end_exploration():
    walled = corridor(0, 140)
    walled[:, 100:104] = 100  # a wall between the robot and the frontier
    assert FrontierStrategy({}).decide(view_of(walled, [idle("a", 1.0)])).complete


def test_closed_map_is_complete():
    occupancy = corridor(0, 200)
    assert FrontierStrategy({}).decide(view_of(occupancy, [idle("a", 1.0)])).complete


@pytest.mark.parametrize("options", [{"nope": 1}, {"gain_weight": -1.0}, {"gain_weight": "x"}])
def test_bad_options_name_the_option(options):
    with pytest.raises(ValueError, match=next(iter(options))):
        FrontierStrategy(options)


def test_area_gain_prefers_the_frontier_onto_more_unknown_space():
    # known 3..7 m; beyond x = 7 m the corridor is closed 0.5 m on (a pocket), beyond x = 3 m
    # it stays unknown: a robot a little nearer the pocket still heads for the open side
    occupancy = corridor(60, 140)
    occupancy[:, 150:] = 100
    robot = idle("a", 5.4)
    by_length = FrontierStrategy({"area_gain_weight": 0.0}).decide(view_of(occupancy, [robot]))
    by_area = FrontierStrategy({"area_gain_weight": 0.6}).decide(view_of(occupancy, [robot]))
    assert by_length.goals["a"].x > 6.8
    assert by_area.goals["a"].x < 3.2


def test_area_gain_is_discounted_where_another_robot_is_already_going():
    occupancy = corridor(60, 140)
    going_left = RobotSnapshot("a", Pose2D(3.5, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0), False)
    strategy = FrontierStrategy({"area_gain_weight": 0.6, "gain_weight": 0.0})
    view = view_of(occupancy, [going_left, idle("b", 4.6)])
    frontiers = detect_frontiers(view.occupancy, SPEC, view.costmap.passable(), min_cells=8)
    left = int(np.argmin([frontier.goal_xy[0] for frontier in frontiers]))
    gains = strategy._area_gains(view, frontiers, {0: (3.0, 1.5)})
    assert gains[1, left] < 0.5 * gains[0, left]  # b sees little left where a is going
    assert strategy.decide(view).goals.get("b", Pose2D(0.0, 0.0)).x > 6.8


def test_a_shared_place_is_claimed_by_the_robot_nearer_it_only():
    # a and b both head for the left end (b was sent after a); if each discounted the other's
    # goal both would leave it at the next decision and come back at the one after
    occupancy = corridor(60, 140)
    near = RobotSnapshot("a", Pose2D(3.6, 1.5, 0.0), Pose2D(3.0, 1.5, 0.0), False)
    behind = RobotSnapshot("b", Pose2D(5.5, 1.5, 0.0), Pose2D(3.1, 1.5, 0.0), False)
    lost = RobotSnapshot("c", Pose2D(5.0, 1.0, 0.0), Pose2D(5.0, 2.0, 0.0), False)
    strategy = FrontierStrategy({})
    view = view_of(occupancy, [behind, near, lost])
    frontiers = detect_frontiers(view.occupancy, SPEC, view.costmap.passable(), min_cells=8)
    current = strategy._current_frontiers(view.robots, frontiers)
    distance = strategy._distance_matrix(view, frontiers)
    assert set(current) == {0, 1}  # c's goal is on no frontier
    assert strategy._claims(view, current, distance) == {1: (3.0, 1.5)}
    left = int(np.argmin([frontier.goal_xy[0] for frontier in frontiers]))
    points = np.array([frontier.goal_xy for frontier in frontiers])
    gains = strategy._gains(view, frontiers, points, strategy._claims(view, current, distance))
    assert gains[1, left] > gains[0, left]  # a keeps the whole gain of the place it owns


def test_assignment_exponent_keeps_any_robot_from_a_far_goal_while_another_gets_a_near_one():
    # minimum sum (1 + 8 = 9) leaves b a goal 8 away; the sum of squares (36 + 16 < 1 + 64)
    # takes the balanced assignment, longest goal 6
    cost = np.array([[1.0, 6.0], [4.0, 8.0]])
    view = view_of(corridor(60, 140), [idle("a", 4.0), idle("b", 6.0)])
    frontiers = detect_frontiers(view.occupancy, SPEC, view.costmap.passable(), min_cells=8)
    by_sum = FrontierStrategy({"assignment_exponent": 1.0})._assign(view, cost, frontiers)
    by_squares = FrontierStrategy({"assignment_exponent": 2.0})._assign(view, cost, frontiers)
    assert {(a.robot, a.target) for a in by_sum} == {(0, 0), (1, 1)}
    assert {(a.robot, a.target) for a in by_squares} == {(0, 1), (1, 0)}
    assert {a.cost for a in by_squares} == {6.0, 4.0}  # reported in the strategy's units
