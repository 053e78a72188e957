"""Which failed task runs go back to the queue."""

from __future__ import annotations

import pytest

from fleetd.core.fleet.task_driving import ActiveTask, outcome_of
from fleetd.core.geometry import Pose2D
from fleetd.core.navigation.result import FollowErrorCode, NavResult, NavStatus
from fleetd.core.planning.result import PlanStatus

TASK = ActiveTask(task_id=7, goal=Pose2D(1.0, 2.0, 0.0), started_s=10.0, path_at_start_m=3.0)


def _failed(code: int) -> NavResult:
    return NavResult(NavStatus.FAILED, int(code), "X", "why", 5.0, 1.0, 0, 1)


@pytest.mark.parametrize(
    ("code", "free_on_map", "retryable", "at_fault"),
    [
        # a wall on the goal stays a wall; something the map lacks may move away, and standing
        # there is not the robot's fault
        (PlanStatus.GOAL_OCCUPIED, False, False, True),
        (PlanStatus.GOAL_OCCUPIED, True, True, False),
        # outside the map is outside, whatever the map says near it
        (PlanStatus.GOAL_OUTSIDE_MAP, True, False, True),
        (FollowErrorCode.FAILED_TO_MAKE_PROGRESS, False, True, True),
        (FollowErrorCode.FAILED_TO_MAKE_PROGRESS, True, True, True),
    ],
)
def test_only_goals_the_map_rules_out_fail_for_good(code, free_on_map, retryable, at_fault):
    outcome = outcome_of("bot0", TASK, _failed(code), 20.0, 4.5, goal_free_on_map=free_on_map)
    assert outcome.retryable is retryable
    assert outcome.robot_at_fault is at_fault
    assert (outcome.task_id, outcome.error_code, outcome.distance_m) == (7, int(code), 1.5)
    assert outcome.duration_s == 10.0


def test_a_success_is_never_retried():
    done = NavResult(NavStatus.SUCCEEDED, 0, "NONE", "goal reached", 5.0, 1.0, 0, 1)
    assert not outcome_of("bot0", TASK, done, 20.0, 4.5, goal_free_on_map=True).retryable
