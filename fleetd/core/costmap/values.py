"""Nav2 costmap_2d cost values and the Costmap value object every planner reads."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fleetd.core.grid import GridSpec

FREE_SPACE = 0
"""No cost: the robot's footprint is clear of every obstacle."""
INSCRIBED_INFLATED_OBSTACLE = 253
"""The robot's centre here puts its inscribed circle on an obstacle: never traversable."""
LETHAL_OBSTACLE = 254
"""An obstacle cell."""
NO_INFORMATION = 255
"""Unknown space."""
MAX_NON_OBSTACLE = 252
"""The highest cost a traversable cell can have."""


@dataclass(frozen=True, slots=True)
class Costmap:
    """A finished costmap, read by planners, controllers and exploration.

    Attributes
    ----------
    cost : (H, W) uint8
        Nav2 cost values: 0 free .. 252 traversable, 253 inscribed, 254 lethal, 255 unknown.
    spec : GridSpec
        Geometry of ``cost``.
    unknown_traversable : bool
        Whether planners may route through ``NO_INFORMATION`` cells (exploration needs it).
    unknown_cost : int
        The cost (0..252) a planner charges for an unknown cell when ``unknown_traversable``.
    """

    cost: np.ndarray
    spec: GridSpec
    unknown_traversable: bool = True
    unknown_cost: int = 30

    def planning_cost(self) -> np.ndarray:
        """Return the per-cell cost a planner uses, with unknown cells resolved.

        Returns
        -------
        (H, W) uint8
            As ``cost``, but ``NO_INFORMATION`` cells become ``unknown_cost`` when unknown space
            is traversable and ``LETHAL_OBSTACLE`` otherwise.
        """
        resolved = self.cost.copy()
        unknown = resolved == NO_INFORMATION
        resolved[unknown] = self.unknown_cost if self.unknown_traversable else LETHAL_OBSTACLE
        return resolved

    def passable(self) -> np.ndarray:
        """Boolean (H, W) mask of the cells a robot centre may occupy."""
        return self.planning_cost() < INSCRIBED_INFLATED_OBSTACLE
