"""PlanStatus codes, PlanResult invariants and PlanningError."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from fleetd.core.planning.result import PlanningError, PlanResult, PlanStatus, polyline_length

FAILURES = [status for status in PlanStatus if status is not PlanStatus.NONE]


def test_codes_follow_nav2_compute_path_to_pose() -> None:
    assert {status.name: int(status) for status in PlanStatus} == {
        "NONE": 0,
        "UNKNOWN": 300,
        "INVALID_PLANNER": 301,
        "TF_ERROR": 302,
        "START_OUTSIDE_MAP": 303,
        "GOAL_OUTSIDE_MAP": 304,
        "START_OCCUPIED": 305,
        "GOAL_OCCUPIED": 306,
        "TIMEOUT": 307,
        "NO_VALID_PATH": 308,
        "CANCELLED": 309,
    }


@pytest.mark.parametrize("status", FAILURES, ids=lambda status: status.name)
def test_every_failure_code_carries_its_message(status: PlanStatus) -> None:
    result = PlanResult.failure(status, f"because of {status.name.lower()}", expansions=3)
    assert not result.ok and result.status is status
    assert result.path_xy.shape == (0, 2) and math.isinf(result.cost) and result.length_m == 0.0
    assert result.expansions == 3
    with pytest.raises(PlanningError) as caught:
        result.raise_for_status()
    assert caught.value.status is status
    assert caught.value.message == f"because of {status.name.lower()}"
    assert str(caught.value) == f"{status.name} ({int(status)}): because of {status.name.lower()}"


def test_success_is_ok_and_read_only() -> None:
    path = np.array([[0.0, 0.0], [3.0, 4.0]])
    result = PlanResult(PlanStatus.NONE, path, 5.0, 6.0, 0.01, "fine")
    assert result.ok and result.raise_for_status() is result
    path[1] = (9.0, 9.0)  # the result holds its own copy
    assert result.path_xy[1].tolist() == [3.0, 4.0]
    with pytest.raises(ValueError, match="read-only"):
        result.path_xy[0, 0] = 1.0
    with pytest.raises(AttributeError):
        result.cost = 1.0  # type: ignore[misc]


def test_status_accepts_plain_codes() -> None:
    result = PlanResult(308, np.empty((0, 2)), 0.0, math.inf, 0.0, "x")  # type: ignore[arg-type]
    assert result.status is PlanStatus.NO_VALID_PATH


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"status": PlanStatus.NONE, "path_xy": np.empty((0, 2))}, "non-empty"),
        ({"status": PlanStatus.TIMEOUT, "path_xy": np.zeros((2, 2))}, "must have an empty"),
        ({"status": PlanStatus.NONE, "path_xy": np.zeros((3, 3))}, r"shape \(N, 2\)"),
    ],
)
def test_inconsistent_results_are_rejected(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        PlanResult(length_m=0.0, cost=0.0, planning_time_s=0.0, message="", **kwargs)


def test_failure_and_error_refuse_success() -> None:
    with pytest.raises(ValueError, match="NONE"):
        PlanResult.failure(PlanStatus.NONE, "no")
    with pytest.raises(ValueError, match="NONE"):
        PlanningError(PlanStatus.NONE, "no")


def test_polyline_length() -> None:
    assert polyline_length(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]])) == pytest.approx(6.0)
    assert polyline_length(np.empty((0, 2))) == 0.0


def test_value_types_import_without_numba_or_plugins() -> None:
    code = (
        "import sys, fleetd.core.planning as p;"
        "from fleetd.core.planning import PlanResult, Planner, check_endpoints;"
        "bad = {'numba', 'pluggy', 'pybullet', 'ompl', 'textual', 'aiosqlite'} & set(sys.modules);"
        "assert not bad, bad;"
        "import fleetd.core.planning.distance_field;"
        "bad = {'pluggy', 'pybullet', 'ompl', 'textual', 'aiosqlite'} & set(sys.modules);"
        "assert not bad, bad;"
        "assert 'numba' in sys.modules and p.astar is not None"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
