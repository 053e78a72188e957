"""One owner per place: the claims that steer other robots away from a robot's goal."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.exploration.claims import exclusive_claims


def test_of_two_goals_close_together_only_the_robot_nearer_its_goal_claims():
    goals = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert exclusive_claims(goals, np.array([5.0, 2.0]), 2.5).tolist() == [False, True]
    assert exclusive_claims(goals, np.array([2.0, 5.0]), 2.5).tolist() == [True, False]


def test_goals_further_apart_than_the_radius_all_claim():
    goals = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    assert exclusive_claims(goals, np.array([4.0, 1.0, 9.0]), 2.5).all()


def test_a_shared_goal_has_one_owner_and_ties_go_to_the_first_robot():
    goals = np.array([[2.0, 2.0], [2.0, 2.0], [2.0, 2.0]])
    assert exclusive_claims(goals, np.array([3.0, 3.0, 1.0]), 0.5).tolist() == [
        False,
        False,
        True,
    ]
    assert exclusive_claims(goals, np.ones(3), 0.5).tolist() == [True, False, False]


def test_suppression_is_by_kept_goals_only():
    # b loses to a, so c (near b, far from a) keeps its claim
    goals = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]])
    kept = exclusive_claims(goals, np.array([1.0, 2.0, 3.0]), 2.5)
    assert kept.tolist() == [True, False, True]


def test_an_unreachable_goal_claims_last_and_empty_input_is_empty():
    goals = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert exclusive_claims(goals, np.array([np.inf, 7.0]), 2.5).tolist() == [False, True]
    assert exclusive_claims(np.zeros((0, 2)), np.zeros(0), 2.5).shape == (0,)


def test_mismatched_lengths_are_an_error():
    with pytest.raises(ValueError, match="2 goals but 1"):
        exclusive_claims(np.zeros((2, 2)), np.zeros(1), 1.0)
