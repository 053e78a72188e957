"""The layered costmap: static map, laser obstacles and inflation combined as Nav2 does."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.obstacle_layer import ObstacleLayer
from fleetd.core.costmap.static_layer import CostmapError, StaticLayer
from fleetd.core.costmap.values import MAX_NON_OBSTACLE, NO_INFORMATION, Costmap

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec

logger = logging.getLogger(__name__)

__all__ = ["CostmapError", "LayeredCostmap"]


class LayeredCostmap:
    """A static layer, an obstacle layer and an inflation layer over one grid.

    The master grid is built as Nav2 builds it: the static layer's costs, then the obstacle
    layer merged with ``updateWithMax`` (an obstacle-layer cell that is not
    ``NO_INFORMATION`` replaces a master cell that is unknown or cheaper, so a mark in unknown
    space is lethal and a laser-cleared cell the map still calls unknown becomes free), then
    inflation. The finished :class:`Costmap` is cached until an input changes.

    Parameters
    ----------
    spec : GridSpec
        Initial geometry (replaced by the spec of each map passed to :meth:`update_from_map`).
    static_layer, obstacle_layer, inflation_layer : optional
        The layers; default-configured ones when omitted. A given obstacle layer is
        re-aligned to ``spec``.
    unknown_traversable : bool
        Passed on to the :class:`Costmap` (exploration plans through unknown space).
    unknown_cost : int
        Cost 0..252 planners charge for unknown cells when they are traversable.
    """

    def __init__(
        self,
        spec: GridSpec,
        *,
        static_layer: StaticLayer | None = None,
        obstacle_layer: ObstacleLayer | None = None,
        inflation_layer: InflationLayer | None = None,
        unknown_traversable: bool = True,
        unknown_cost: int = 30,
    ) -> None:
        if not 0 <= unknown_cost <= MAX_NON_OBSTACLE:
            raise CostmapError(
                f"unknown_cost must be in 0..{MAX_NON_OBSTACLE}, got {unknown_cost!r}"
            )
        self._spec = spec
        self.static_layer = static_layer if static_layer is not None else StaticLayer()
        self.obstacle_layer = obstacle_layer if obstacle_layer is not None else ObstacleLayer(spec)
        self.obstacle_layer.resize_to(spec)
        self.inflation_layer = inflation_layer if inflation_layer is not None else InflationLayer()
        self.unknown_traversable = bool(unknown_traversable)
        self.unknown_cost = int(unknown_cost)
        self._cached: Costmap | None = None

    @property
    def spec(self) -> GridSpec:
        """Current geometry of every layer."""
        return self._spec

    def update_from_map(self, occupancy: np.ndarray, spec: GridSpec) -> None:
        """Take a new occupancy map; re-align the obstacle layer if the geometry changed.

        Parameters
        ----------
        occupancy : (H, W) int8
            OccupancyGrid values (-1 unknown, 0..100), ``(H, W) == spec.shape``.
        spec : GridSpec
            Its geometry: the same resolution as before, origin moved by whole cells.

        Raises
        ------
        CostmapError
            If the shape does not match ``spec`` or ``spec`` is not cell-aligned with the
            current geometry.
        """
        if spec != self._spec:
            self.obstacle_layer.resize_to(spec)
            logger.debug("costmap re-aligned to %dx%d cells", spec.width, spec.height)
            self._spec = spec
        self.static_layer.set_map(occupancy, spec)
        self._cached = None

    def update_from_scan(
        self,
        pose: Pose2D,
        ranges: np.ndarray,
        angles: np.ndarray,
        range_min: float,
        range_max: float,
        stamp_s: float = 0.0,
    ) -> None:
        """Mark and clear laser obstacles; see :meth:`ObstacleLayer.update`."""
        self.obstacle_layer.update(pose, ranges, angles, range_min, range_max, stamp_s)
        self._cached = None

    def clear_obstacles(self) -> None:
        """Forget the obstacle layer's contents (Nav2's clear-costmap recovery)."""
        self.obstacle_layer.clear()
        self._cached = None

    def master(self) -> np.ndarray:
        """Return the ``(H, W) uint8`` master grid before inflation (a new array)."""
        static_cost = self.static_layer.cost
        if static_cost is None or self.static_layer.spec != self._spec:
            master = np.full(self._spec.shape, self.static_layer.default_cost, dtype=np.uint8)
        else:
            master = static_cost.copy()
        layer_cost = self.obstacle_layer.cost
        replaces = (master == NO_INFORMATION) | (master < layer_cost)
        replaces &= layer_cost != NO_INFORMATION
        np.copyto(master, layer_cost, where=replaces)
        return master

    def costmap(self) -> Costmap:
        """Return the finished costmap (static max obstacles, then inflation), cached.

        The returned cost array is read-only: it is shared until the next update.
        """
        if self._cached is None:
            cost = self.inflation_layer.inflate(self.master(), self._spec.resolution)
            cost.flags.writeable = False
            self._cached = Costmap(cost, self._spec, self.unknown_traversable, self.unknown_cost)
        return self._cached
