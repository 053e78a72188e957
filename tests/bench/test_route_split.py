"""bench/route_split.py: one robot's route divided among N robots, and bench_explore's use of it."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from tests.support.bench_scripts import load_bench_script

split = load_bench_script("route_split.py")
bench = load_bench_script("bench_explore.py")


def star_route(spokes: int, length_m: float, step_m: float = 0.1) -> np.ndarray:
    """Out and back along ``spokes`` straight spokes from (0, 0), one after the other."""
    out = np.arange(0.0, length_m + step_m / 2, step_m)
    there_and_back = np.concatenate((out, out[::-1][1:]))
    points = []
    for index in range(spokes):
        angle = 2.0 * np.pi * index / spokes
        direction = np.array([np.cos(angle), np.sin(angle)])
        points.append(there_and_back[:, None] * direction)
        if index < spokes - 1:
            points[-1] = points[-1][:-1]  # the spokes meet at the start once
    return np.concatenate(points)


def arc_and_approach(route: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))))
    return arc, np.hypot(*route.T)  # in open space the shortest way is the straight line


def test_a_star_of_dead_ends_is_shared_one_spoke_per_robot():
    arc, approach = arc_and_approach(star_route(4, 10.0))
    assert arc[-1] == pytest.approx(80.0)
    makespans = [split.split_makespan_m(arc, approach, n) for n in (1, 2, 4)]
    assert makespans == pytest.approx([80.0, 40.0, 20.0], abs=1e-3)


def test_a_route_that_only_leads_away_cannot_be_shared():
    line = np.linspace(0.0, 30.0, 301)
    for robots in (1, 2, 4, 8):
        assert split.split_makespan_m(line, line, robots) == pytest.approx(30.0)


def test_out_and_back_along_one_corridor_splits_at_a_third():
    # robot 1 starts on the way back at 20 - x after x of approach and ends at 20 + M - 2x;
    # robot 0 must reach its start, M >= 20 - x: the best is x = 20 / 3, M = 40 / 3
    out = np.linspace(0.0, 10.0, 1001)
    route = np.column_stack((np.concatenate((out, out[::-1][1:])), np.zeros(2001)))
    arc, approach = arc_and_approach(route)
    assert split.split_makespan_m(arc, approach, 2) == pytest.approx(40.0 / 3.0, abs=0.02)


def test_more_robots_never_take_longer_and_never_beat_an_even_share():
    rng = np.random.default_rng(3)
    route = np.cumsum(rng.normal(0.0, 0.3, size=(400, 2)), axis=0)
    route -= route[0]
    arc, approach = arc_and_approach(route)
    makespans = [split.split_makespan_m(arc, approach, n) for n in range(1, 9)]
    assert makespans[0] == pytest.approx(arc[-1])
    assert all(b <= a + 1e-6 for a, b in pairwise(makespans))
    assert all(m >= arc[-1] / n - 1e-6 for n, m in enumerate(makespans, start=1))


@pytest.mark.parametrize(
    ("arc", "approach", "robots", "message"),
    [
        ([0.0, 1.0], [0.0], 2, "equal 1-d arrays"),
        ([0.0, 1.0], [0.0, 1.0], 0, "robots must be >= 1"),
        ([0.0, 2.0, 1.0], [0.0, 1.0, 1.0], 2, "never decrease"),
        ([1.0, 2.0], [0.0, 1.0], 2, "start at 0"),
    ],
)
def test_bad_routes_are_refused_by_name(arc, approach, robots, message):
    with pytest.raises(ValueError, match=message):
        split.split_makespan_m(np.array(arc), np.array(approach), robots)


def test_route_split_walks_around_walls_and_converts_with_the_robots_own_speed():
    # a 10 m x 4 m room with a wall from x = 5 up to y = 3: the route goes along the bottom,
    # round the wall's end and back along the top
    spec = GridSpec(resolution=0.05, width=200, height=80, origin_x=0.0, origin_y=0.0)
    free = np.ones(spec.shape, dtype=bool)
    free[:60, 98:102] = False  # rows are y: the wall spans y 0 .. 3 m at x ~ 5 m
    bottom = np.column_stack((np.linspace(0.5, 4.5, 81), np.full(81, 0.5)))
    up = np.column_stack((np.full(71, 4.5), np.linspace(0.5, 3.5, 71)))
    over = np.column_stack((np.linspace(4.5, 9.5, 101), np.full(101, 3.5)))
    down = np.column_stack((np.full(61, 9.5), np.linspace(3.5, 0.5, 61)))
    track = np.concatenate((bottom, up[1:], over[1:], down[1:]))
    length = float(np.hypot(*np.diff(track, axis=0).T).sum())
    found = split.route_split(track, 100.0, free, spec, [1, 2])
    assert found.length_m == pytest.approx(length)
    assert found.speed_mps == pytest.approx(length / 100.0)
    assert found.makespan_s[1] == pytest.approx(100.0)
    # the second robot's best start lies past the wall, a geodesic approach away: through the
    # wall it would be nearer, and the pair faster
    straight_arc, straight_approach = arc_and_approach(track - track[0])
    through_wall = split.split_makespan_m(straight_arc, straight_approach, 2) / found.speed_mps
    assert 50.0 < through_wall < found.makespan_s[2] < 100.0


def test_route_split_refuses_a_track_it_cannot_measure():
    spec = GridSpec(resolution=0.1, width=10, height=10, origin_x=0.0, origin_y=0.0)
    free = np.ones(spec.shape, dtype=bool)
    with pytest.raises(ValueError, match="at least 2 points"):
        split.route_split(np.array([[0.5, 0.5]]), 10.0, free, spec, [2])
    with pytest.raises(ValueError, match="t99_s must be > 0"):
        split.route_split(np.array([[0.5, 0.5], [0.6, 0.5]]), 0.0, free, spec, [2])


def test_a_one_robot_run_records_its_route_and_divides_it_among_the_fleets():
    row = bench.run_one(bench.RunSpec(0, 1, "hungarian", "office", 8.0, 900.0, 0.99, (2, 4)))
    assert row["t99_s"] is not None
    reference = row["route_split"]
    # the route of true positions is about as long as the odometry's path
    assert reference["length_m"] == pytest.approx(row["path_length_total_m"], rel=0.1)
    assert reference["speed_mps"] == pytest.approx(reference["length_m"] / row["t99_s"], rel=1e-3)
    two, four = reference["makespan_s"]["2"], reference["makespan_s"]["4"]
    assert row["t99_s"] / 4 <= four <= two < row["t99_s"]
    fleet = bench.run_one(bench.RunSpec(0, 2, "hungarian", "office", 8.0, 900.0, 0.99, (2,)))
    assert fleet["t99_s"] is not None and fleet["t99_s"] < row["t99_s"]
    assert fleet["route_split"] is None  # only a 1-robot run has a route to divide
