"""Relaxing exploration goals that land on obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE, Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.goal_relax import nearest_passable

SPEC = GridSpec(0.05, 0.0, 0.0, 40, 40)


def test_free_goal_is_kept_and_blocked_goal_moves_to_the_nearest_free_cell():
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[:, 20:24] = INSCRIBED_INFLATED_OBSTACLE
    cost[:, 21:23] = LETHAL_OBSTACLE
    costmap = Costmap(cost, SPEC)
    goal = Pose2D(0.5, 0.5, 1.0)
    assert nearest_passable(costmap, goal, 0.4) is goal
    moved = nearest_passable(costmap, Pose2D(1.1, 1.01, 1.0), 0.4)
    assert moved is not None and moved.theta == 1.0
    assert moved.x == pytest.approx(0.975) and moved.y == pytest.approx(1.025)
    assert nearest_passable(costmap, Pose2D(1.1, 1.0, 0.0), 0.05) is None
    assert nearest_passable(costmap, Pose2D(-1.0, 1.0, 0.0), 0.4) is None
