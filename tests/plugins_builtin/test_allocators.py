"""Allocator plugins: the contract every allocator keeps, and hungarian's optimality."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from fleetd.core.allocation.matrix import total_cost
from plugins_builtin.greedy import GreedyAllocator
from plugins_builtin.hungarian import HungarianAllocator
from plugins_builtin.nearest import NearestAllocator

ALLOCATORS = [HungarianAllocator, GreedyAllocator, NearestAllocator]


def brute_force_optimum(cost: np.ndarray) -> float:
    """Minimum total cost over every assignment of min(R, T) robots, unreachable pairs excluded."""
    robots, targets = cost.shape
    best = np.inf
    size = min(robots, targets)
    for rows in itertools.permutations(range(robots), size):
        for cols in itertools.combinations(range(targets), size):
            values = cost[list(rows), list(cols)]
            if np.isfinite(values).all():
                best = min(best, float(values.sum()))
    return best


@pytest.mark.parametrize("allocator_type", ALLOCATORS)
@pytest.mark.parametrize("shape", [(3, 3), (2, 5), (5, 2), (1, 4), (4, 1)])
def test_contract_one_target_per_robot_and_never_an_unreachable_pair(allocator_type, shape):
    rng = np.random.default_rng(sum(shape))
    allocator = allocator_type({})
    for _ in range(30):
        cost = rng.uniform(1.0, 50.0, size=shape)
        cost[rng.random(shape) < 0.3] = np.inf
        assignments = allocator.assign(cost)
        robots = [a.robot for a in assignments]
        targets = [a.target for a in assignments]
        assert len(set(robots)) == len(robots)
        assert all(np.isfinite(cost[a.robot, a.target]) for a in assignments)
        assert all(a.cost == cost[a.robot, a.target] for a in assignments)
        if allocator.exclusive:
            assert len(set(targets)) == len(targets)
            assert len(assignments) <= min(shape)


@pytest.mark.parametrize("allocator_type", ALLOCATORS)
def test_empty_and_all_unreachable_matrices(allocator_type):
    allocator = allocator_type({})
    assert allocator.assign(np.zeros((0, 3))) == []
    assert allocator.assign(np.zeros((3, 0))) == []
    assert allocator.assign(np.full((2, 2), np.inf)) == []


@pytest.mark.parametrize("allocator_type", ALLOCATORS)
def test_rejects_nan(allocator_type):
    with pytest.raises(ValueError, match="NaN"):
        allocator_type({}).assign(np.array([[1.0, np.nan]]))


def test_hungarian_matches_brute_force_and_is_never_worse_than_greedy():
    rng = np.random.default_rng(11)
    hungarian, greedy = HungarianAllocator({}), GreedyAllocator({})
    strictly_better = 0
    for trial in range(200):
        shape = (int(rng.integers(1, 5)), int(rng.integers(1, 5)))
        cost = rng.uniform(1.0, 20.0, size=shape)
        if trial % 2:
            cost[rng.random(shape) < 0.2] = np.inf
        optimum = brute_force_optimum(cost)
        got = hungarian.assign(cost)
        if np.isfinite(optimum) and len(got) == min(shape):
            assert total_cost(got) == pytest.approx(optimum)
        greedy_got = greedy.assign(cost)
        if len(greedy_got) == len(got):
            assert total_cost(got) <= total_cost(greedy_got) + 1e-9
            strictly_better += total_cost(got) < total_cost(greedy_got) - 1e-9
    assert strictly_better > 10  # the instances are hard enough to tell them apart


def test_hungarian_pads_with_the_reports_dummy_values():
    # robots outnumber targets: the extra robot stays unassigned, the cheapest pair wins
    cost = np.array([[5.0], [1.0], [3.0]])
    assert [(a.robot, a.target) for a in HungarianAllocator({}).assign(cost)] == [(1, 0)]
    # targets outnumber robots: the robot takes its cheapest target
    cost = np.array([[4.0, 2.0, 9.0]])
    assert [(a.robot, a.target) for a in HungarianAllocator({}).assign(cost)] == [(0, 1)]


def test_greedy_takes_the_cheapest_pair_first():
    cost = np.array([[1.0, 2.0], [1.5, 100.0]])
    pairs = {(a.robot, a.target) for a in GreedyAllocator({}).assign(cost)}
    assert pairs == {(0, 0), (1, 1)}
    optimal = {(a.robot, a.target) for a in HungarianAllocator({}).assign(cost)}
    assert optimal == {(0, 1), (1, 0)}


def test_unknown_options_are_rejected_by_name():
    with pytest.raises(ValueError, match="'bogus'"):
        HungarianAllocator({"bogus": 1})
    with pytest.raises(ValueError, match="'bogus'"):
        GreedyAllocator({"bogus": 1})


def test_nearest_sends_every_robot_to_its_own_cheapest_target_even_when_shared():
    cost = np.array([[1.0, 5.0], [2.0, 3.0], [np.inf, np.inf]])
    pairs = [(a.robot, a.target) for a in NearestAllocator({}).assign(cost)]
    assert pairs == [(0, 0), (1, 0)]
