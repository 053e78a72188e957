"""Robot-centre validity of world points on a costmap, fast enough for a sampling planner."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap


class GridValidity:
    """Whether a robot centre may be at a world point: lethal and inscribed cells are invalid.

    Unknown cells are valid when the costmap lets planners through unknown space (exploration
    needs it); so is the unknown space beyond the grid's edge. A sampling planner calls it once
    per state, tens of thousands of times per second, so it reads a flat list of Python bools
    with float arithmetic rather than indexing numpy.

    Parameters
    ----------
    costmap : Costmap
        The costmap to read (see :meth:`update`).
    """

    def __init__(self, costmap: Costmap) -> None:
        self.update(costmap)

    def update(self, costmap: Costmap) -> None:
        """Read a new costmap; whoever holds this checker sees the new map at once."""
        spec = costmap.spec
        self._valid: list[bool] = costmap.passable().ravel().tolist()
        self._width, self._height = spec.width, spec.height
        self._origin_x, self._origin_y = spec.origin_x, spec.origin_y
        self._per_m = 1.0 / spec.resolution
        self._outside = bool(costmap.unknown_traversable)

    def valid_xy(self, x: float, y: float) -> bool:
        """Whether a robot centre may be at the world point ``(x, y)``, m."""
        dx = (x - self._origin_x) * self._per_m
        dy = (y - self._origin_y) * self._per_m
        if 0.0 <= dx < self._width and 0.0 <= dy < self._height:
            return self._valid[int(dy) * self._width + int(dx)]
        return self._outside

    def __call__(self, state: Any) -> bool:
        """A planner's state validity check; ``state[0], state[1]`` are x and y, m (inlined:
        one Python call fewer per state)."""
        dx = (state[0] - self._origin_x) * self._per_m
        dy = (state[1] - self._origin_y) * self._per_m
        if 0.0 <= dx < self._width and 0.0 <= dy < self._height:
            return self._valid[int(dy) * self._width + int(dx)]
        return self._outside
