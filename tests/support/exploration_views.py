"""Hand-made exploration views: a 10 m x 3 m corridor known between two columns."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap,
)
from fleetd.core.exploration.blacklist import GoalBlacklist
from fleetd.core.exploration.protocol import ExplorationView, RobotSnapshot
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from plugins_builtin.hungarian import HungarianAllocator

SPEC = GridSpec(0.05, 0.0, 0.0, 200, 60)  # 10 m x 3 m corridor


def corridor(known_from: int, known_to: int) -> np.ndarray:
    """Known free between two columns, unknown beyond both ends (walled at the grid edge)."""
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[:, known_from:known_to] = 0
    occupancy[:3, known_from:known_to] = 100
    occupancy[-3:, known_from:known_to] = 100
    occupancy[:, [0, -1]] = np.where(occupancy[:, [0, -1]] == 0, 100, occupancy[:, [0, -1]])
    return occupancy


def costmap_of(occupancy: np.ndarray, inflate: int = 0) -> Costmap:
    """Lethal on occupied cells, inscribed ``inflate`` cells around them, unknown elsewhere."""
    cost = np.where(occupancy < 0, NO_INFORMATION, FREE_SPACE).astype(np.uint8)
    occupied = occupancy >= 65
    if inflate:
        near = ndimage.binary_dilation(occupied, iterations=inflate)
        cost[near & ~occupied & (occupancy >= 0)] = INSCRIBED_INFLATED_OBSTACLE
    cost[occupied] = LETHAL_OBSTACLE
    return Costmap(cost, SPEC)


def view_of(occupancy, robots, now=0.0, blacklist=None, inflate=0) -> ExplorationView:
    """The view a strategy gets of ``occupancy`` (on ``SPEC``), with a hungarian allocator."""
    return ExplorationView(
        now_s=now,
        occupancy=occupancy,
        spec=SPEC,
        costmap=costmap_of(occupancy, inflate),
        robots=tuple(robots),
        allocator=HungarianAllocator({}),
        blacklist=blacklist or GoalBlacklist(),
    )


def idle(name, x, y=1.5):
    """A robot at (x, y) that needs a goal."""
    return RobotSnapshot(name, Pose2D(x, y, 0.0), None, needs_goal=True)
