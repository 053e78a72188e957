"""check_endpoints: the start/goal failure codes every planner shares."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.costmap.values import Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.planning.protocol import check_endpoints
from fleetd.core.planning.result import PlanStatus

SPEC = GridSpec(resolution=0.1, origin_x=-1.0, origin_y=2.0, width=20, height=10)


def costmap(**cells: int) -> Costmap:
    """A free 10x20 map (x -1..1 m, y 2..3 m) with cells set by name ``r<row>c<col>``."""
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    for name, value in cells.items():
        row, col = (int(part) for part in name[1:].split("c"))
        cost[row, col] = value
    return Costmap(cost=cost, spec=SPEC)


def at(row: int, col: int) -> Pose2D:
    x, y = SPEC.cell_to_world(row, col)
    return Pose2D(float(x), float(y))


def test_usable_endpoints_pass() -> None:
    assert check_endpoints(costmap(), at(0, 0), at(9, 19)) is None


@pytest.mark.parametrize(
    ("start", "goal", "status", "needles"),
    [
        (
            Pose2D(-1.5, 2.5),
            at(0, 0),
            PlanStatus.START_OUTSIDE_MAP,
            ["start pose (x=-1.500", "col -5"],
        ),
        (at(0, 0), Pose2D(0.0, 3.0), PlanStatus.GOAL_OUTSIDE_MAP, ["goal pose", "row 10", "10x20"]),
        (Pose2D(math.nan, 2.5), at(0, 0), PlanStatus.START_OUTSIDE_MAP, ["not a finite position"]),
    ],
)
def test_outside_the_map(start, goal, status, needles) -> None:
    result = check_endpoints(costmap(), start, goal)
    assert result is not None and result.status is status and not result.ok
    for needle in needles:
        assert needle in result.message


def test_start_outside_wins_over_goal_outside() -> None:
    result = check_endpoints(costmap(), Pose2D(9.0, 9.0), Pose2D(-9.0, -9.0))
    assert result is not None and result.status is PlanStatus.START_OUTSIDE_MAP


def test_start_occupied_only_when_lethal() -> None:
    # A robot whose centre drifted into inscribed cost may still plan out.
    assert check_endpoints(costmap(r3c4=253), at(3, 4), at(0, 0)) is None
    result = check_endpoints(costmap(r3c4=254), at(3, 4), at(0, 0))
    assert result is not None and result.status is PlanStatus.START_OCCUPIED
    assert "cell (row 3, col 4) with cost 254 (lethal obstacle)" in result.message
    assert "needs cost < 254" in result.message


def test_goal_occupied_from_inscribed_up() -> None:
    assert check_endpoints(costmap(r5c5=252), at(0, 0), at(5, 5)) is None
    result = check_endpoints(costmap(r5c5=253), at(0, 0), at(5, 5))
    assert result is not None and result.status is PlanStatus.GOAL_OCCUPIED
    assert "cost 253 (inscribed inflated" in result.message and "needs cost < 253" in result.message


def test_unknown_cells_follow_the_costmap_setting() -> None:
    lenient = costmap(r1c1=255, r2c2=255)
    assert check_endpoints(lenient, at(1, 1), at(2, 2)) is None
    strict = Costmap(cost=lenient.cost, spec=SPEC, unknown_traversable=False)
    result = check_endpoints(strict, at(1, 1), at(2, 2))
    assert result is not None and result.status is PlanStatus.START_OCCUPIED
    assert "unknown space" in result.message
    result = check_endpoints(strict, at(0, 0), at(2, 2))
    assert result is not None and result.status is PlanStatus.GOAL_OCCUPIED
    expensive = Costmap(cost=lenient.cost, spec=SPEC, unknown_cost=253)
    result = check_endpoints(expensive, at(0, 0), at(2, 2))
    assert result is not None and result.status is PlanStatus.GOAL_OCCUPIED


def test_mismatched_costmap_is_a_programming_error() -> None:
    broken = Costmap(cost=np.zeros((3, 3), dtype=np.uint8), spec=SPEC)
    with pytest.raises(ValueError, match=r"shape \(3, 3\).*\(10, 20\)"):
        check_endpoints(broken, at(0, 0), at(1, 1))
