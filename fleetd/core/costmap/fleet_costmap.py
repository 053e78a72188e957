"""Costmaps for a fleet: one inflated static layer shared by all robots, local layers per robot.

Inflating the merged map is the expensive part of a costmap update, and it is the same for every
robot, so :class:`StaticCostmap` does it once per map update. Each :class:`RobotCostmap` then adds
what only that robot knows -- its LiDAR obstacle marks and the other robots around it -- inflated in
a window around the robot, as Nav2's local costmap does.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.costmap.static_layer import StaticLayer
from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap,
)
from fleetd.core.grid_kernels import cell_of

if TYPE_CHECKING:
    from fleetd.core.costmap.filters import CostmapFilters
    from fleetd.core.costmap.inflation_layer import InflationLayer
    from fleetd.core.costmap.obstacle_layer import ObstacleLayer
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec


class StaticCostmap:
    """The merged map as a costmap: static layer, then inflation.

    Parameters
    ----------
    static_layer : StaticLayer
        Map values to costs.
    inflation_layer : InflationLayer
        Nav2 inflation.
    unknown_traversable : bool
        Whether planners may cross unknown space.
    unknown_cost : int
        Planner cost of an unknown cell when traversable.
    """

    def __init__(
        self,
        static_layer: StaticLayer,
        inflation_layer: InflationLayer,
        *,
        unknown_traversable: bool = True,
        unknown_cost: int = 30,
    ) -> None:
        self.static_layer = static_layer
        self.inflation_layer = inflation_layer
        self.unknown_traversable = unknown_traversable
        self.unknown_cost = unknown_cost
        self.costmap: Costmap | None = None
        self.min_extent: GridSpec | None = None
        """When set, every update covers at least this area (unknown where the map is not):
        robots serving tasks without exploring first may be sent beyond the map so far."""
        self.filters: CostmapFilters | None = None
        """Keepout zones and lanes applied after inflation (planning and allocation see them)."""
        self._inflated: Costmap | None = None
        self._exempting: dict[frozenset[int], Costmap] = {}

    def fresh(self) -> StaticCostmap:
        """An empty static costmap with the same settings (for another map)."""
        layer = self.static_layer
        return StaticCostmap(
            StaticLayer(
                layer.lethal_threshold,
                track_unknown_space=layer.track_unknown_space,
                trinary=layer.trinary,
                unknown_value=layer.unknown_value,
            ),
            self.inflation_layer,
            unknown_traversable=self.unknown_traversable,
            unknown_cost=self.unknown_cost,
        )

    def update_from_map(self, occupancy: np.ndarray, spec: GridSpec) -> Costmap:
        """Rebuild from a new map; ``occupancy`` is (H, W) int8 OccupancyGrid values."""
        if self.min_extent is not None:
            occupancy, spec = pad_to_cover(occupancy, spec, self.min_extent)
        self.static_layer.set_map(occupancy, spec)
        assert self.static_layer.cost is not None
        cost = self.inflation_layer.inflate(self.static_layer.cost, spec.resolution)
        cost.flags.writeable = False
        self._inflated = Costmap(cost, spec, self.unknown_traversable, self.unknown_cost)
        self._exempting = {}
        self.costmap = self._filtered(frozenset())
        return self.costmap

    def exempting(self, zones: frozenset[int]) -> Costmap | None:
        """The costmap with these keepout zones open, for robots inside them (None: no map)."""
        if self._inflated is None:
            return None
        if not zones:
            return self.costmap
        if zones not in self._exempting:
            self._exempting[zones] = self._filtered(zones)
        return self._exempting[zones]

    def _filtered(self, exempt: frozenset[int]) -> Costmap:
        inflated = self._inflated
        assert inflated is not None
        if self.filters is None or not self.filters.active:
            return inflated
        cost = self.filters.apply(inflated.cost, inflated.spec, exempt)
        cost.flags.writeable = False
        return Costmap(cost, inflated.spec, self.unknown_traversable, self.unknown_cost)


def pad_to_cover(
    occupancy: np.ndarray, spec: GridSpec, extent: GridSpec
) -> tuple[np.ndarray, GridSpec]:
    """Grow a map with unknown cells, on its own grid, until it covers ``extent``.

    Parameters
    ----------
    occupancy : (H, W) int8
        OccupancyGrid values.
    spec : GridSpec
        Their geometry.
    extent : GridSpec
        The area to cover (only its bounds matter).

    Returns
    -------
    ((H', W') int8, GridSpec)
        The padded map and its geometry (cell ``[0, 0]`` moves; cells keep their places).
    """
    res = spec.resolution
    x_min, x_max, y_min, y_max = spec.extent
    want_x_min, want_x_max, want_y_min, want_y_max = extent.extent
    left = max(0, math.ceil((x_min - want_x_min) / res - 1e-9))
    right = max(0, math.ceil((want_x_max - x_max) / res - 1e-9))
    below = max(0, math.ceil((y_min - want_y_min) / res - 1e-9))
    above = max(0, math.ceil((want_y_max - y_max) / res - 1e-9))
    if not (left or right or below or above):
        return occupancy, spec
    padded = np.pad(occupancy, ((below, above), (left, right)), constant_values=-1)
    grown = type(spec)(
        res,
        spec.origin_x - left * res,
        spec.origin_y - below * res,
        spec.width + left + right,
        spec.height + below + above,
    )
    return padded, grown


class RobotCostmap:
    """One robot's costmap: the shared static costmap plus its local obstacles.

    Parameters
    ----------
    obstacle_layer : ObstacleLayer
        The robot's LiDAR marks (re-aligned to the static map's geometry on every update).
    inflation_layer : InflationLayer
        Inflation of the local marks (the same parameters as the static map's).
    robot_radius_m : float
        Footprint radius of the other robots, m.
    robot_margin_m : float
        Extra radius marked around another robot, so that a path past it leaves room for
        control error and both bodies, m.
    window_m : float
        Half-size of the local window around the robot, m.
    """

    def __init__(
        self,
        obstacle_layer: ObstacleLayer,
        inflation_layer: InflationLayer,
        *,
        robot_radius_m: float = 0.105,
        robot_margin_m: float = 0.1,
        window_m: float = 3.2,
    ) -> None:
        self.obstacle_layer = obstacle_layer
        self.inflation_layer = inflation_layer
        self.robot_radius_m = robot_radius_m
        self.robot_margin_m = robot_margin_m
        self.window_m = window_m

    def update_from_scan(
        self,
        pose: Pose2D,
        ranges: np.ndarray,
        angles: np.ndarray,
        range_min: float,
        range_max: float,
        stamp_s: float = 0.0,
        static: Costmap | None = None,
    ) -> None:
        """Mark and clear the robot's obstacle layer with one scan (working-frame pose).

        With the ``static`` costmap given, the layer keeps only what the map does not already
        hold: marks on cells the map calls inscribed or lethal are dropped, and when the scan
        has nothing new to mark and the layer no marks within reach, the (costly) ray-tracing
        pass is skipped -- in a static world the layer then costs almost nothing.
        """
        if static is not None:
            self.obstacle_layer.resize_to(static.spec)
            novel = novel_returns(static, pose, ranges, angles, range_max)
            if not novel.any() and not self._marks_within_reach(pose):
                return
        layer = self.obstacle_layer
        layer.update(pose, ranges, angles, range_min, range_max, stamp_s)
        if static is not None:
            rows, cols = _window(layer.spec, (pose.x, pose.y), layer.obstacle_max_range_m)
            mapped = static.cost[rows, cols]
            mapped = (mapped >= INSCRIBED_INFLATED_OBSTACLE) & (mapped != NO_INFORMATION)
            window = layer.cost[rows, cols]
            window[mapped & (window == LETHAL_OBSTACLE)] = FREE_SPACE

    def _marks_within_reach(self, pose: Pose2D) -> bool:
        layer = self.obstacle_layer
        rows, cols = _window(layer.spec, (pose.x, pose.y), layer.raytrace_max_range_m)
        return bool((layer.cost[rows, cols] == LETHAL_OBSTACLE).any())

    def clear_obstacles(self) -> None:
        """Forget every LiDAR mark (Nav2's clear-costmap recovery)."""
        self.obstacle_layer.clear()

    def compose(
        self, static: Costmap, robot_xy: tuple[float, float], others_xy: list[tuple[float, float]]
    ) -> Costmap:
        """The robot's costmap now: ``static`` with local marks and other robots inflated in.

        Parameters
        ----------
        static : Costmap
            The shared static costmap.
        robot_xy : (float, float)
            This robot's position in the shared frame, m.
        others_xy : list of (float, float)
            Positions of the other robots in the shared frame, m.
        """
        spec = static.spec
        self.obstacle_layer.resize_to(spec)
        rows, cols = _window(spec, robot_xy, self.window_m)
        if rows.stop <= rows.start or cols.stop <= cols.start:
            return static
        seeds = self.obstacle_layer.cost[rows, cols] == LETHAL_OBSTACLE
        self._mark_robots(seeds, spec, rows, cols, others_xy)
        if not seeds.any():
            return static
        local = np.where(seeds, LETHAL_OBSTACLE, 0).astype(np.uint8)
        inflated = self.inflation_layer.inflated_cost(local, spec.resolution)
        cost = static.cost.copy()
        window = cost[rows, cols]
        unknown = window == NO_INFORMATION
        merged = np.maximum(window, inflated)
        # Nav2's rule: an unknown cell takes an inflated cost only when it is inscribed or lethal
        np.copyto(merged, inflated, where=unknown & (inflated >= INSCRIBED_INFLATED_OBSTACLE))
        cost[rows, cols] = merged
        cost.flags.writeable = False
        return Costmap(cost, spec, static.unknown_traversable, static.unknown_cost)

    def _mark_robots(
        self,
        seeds: np.ndarray,
        spec: GridSpec,
        rows: slice,
        cols: slice,
        others_xy: list[tuple[float, float]],
    ) -> None:
        """Set the footprint cells of the other robots inside the window."""
        if not others_xy:
            return
        radius = self.robot_radius_m + self.robot_margin_m
        _mark_discs_kernel(
            seeds,
            rows.start,
            cols.start,
            float(spec.origin_x),
            float(spec.origin_y),
            float(spec.resolution),
            np.asarray(others_xy, dtype=np.float64).reshape(-1, 2),
            float(radius),
            int(np.ceil(radius / spec.resolution)) + 1,
        )


@numba.njit(cache=True, nogil=True)
def _mark_discs_kernel(
    seeds, row0, col0, origin_x, origin_y, resolution, centres, radius, reach
):  # pragma: no cover - compiled
    """Set the cells of ``seeds`` (a window at ``(row0, col0)``) whose centre lies within
    ``radius`` of one of ``centres``; ``reach`` bounds the cells looked at round each."""
    height, width = seeds.shape
    for k in range(centres.shape[0]):
        centre_x, centre_y = centres[k, 0], centres[k, 1]
        centre_row, centre_col = cell_of(centre_x, centre_y, origin_x, origin_y, resolution)
        for row in range(max(row0, centre_row - reach), min(row0 + height, centre_row + reach + 1)):
            y = origin_y + (row + 0.5) * resolution
            for col in range(
                max(col0, centre_col - reach), min(col0 + width, centre_col + reach + 1)
            ):
                x = origin_x + (col + 0.5) * resolution
                if math.hypot(x - centre_x, y - centre_y) <= radius:
                    seeds[row - row0, col - col0] = True


def _window(spec: GridSpec, centre_xy: tuple[float, float], half_m: float) -> tuple[slice, slice]:
    """Rows and columns of the square of half-size ``half_m`` around a point, clipped."""
    half = math.ceil(half_m / spec.resolution)
    row, col = spec.world_to_cell(centre_xy[0], centre_xy[1])
    row, col = int(row), int(col)
    return (
        slice(max(0, row - half), min(spec.height, row + half + 1)),
        slice(max(0, col - half), min(spec.width, col + half + 1)),
    )


def novel_returns(
    static: Costmap, pose: Pose2D, ranges: np.ndarray, angles: np.ndarray, range_max: float
) -> np.ndarray:
    """(N,) bool: beams whose return lands where the static costmap sees no obstacle.

    Parameters
    ----------
    static : Costmap
        The map-derived costmap; a return on one of its inscribed or lethal cells is a wall
        the map already holds.
    pose : Pose2D
        Where the scan was taken, in ``static``'s frame.
    ranges, angles : (N,) float
        The scan (m, rad in the robot frame).
    range_max : float
        Sensor range, m: beams at or beyond it returned nothing.
    """
    heading = np.asarray(angles, dtype=np.float64) + pose.theta
    spec = static.spec
    return _novel_kernel(
        np.ascontiguousarray(ranges, dtype=np.float64),
        np.cos(heading),
        np.sin(heading),
        float(pose.x),
        float(pose.y),
        float(range_max),
        static.cost,
        float(spec.origin_x),
        float(spec.origin_y),
        float(spec.resolution),
    )


@numba.njit(cache=True, nogil=True)
def _novel_kernel(
    ranges, cos_heading, sin_heading, x0, y0, range_max, cost, origin_x, origin_y, resolution
):  # pragma: no cover - compiled
    """:func:`novel_returns` per beam: a return off the grid or on a cell below inscribed
    cost (or unknown) is novel."""
    height, width = cost.shape
    novel = np.zeros(ranges.size, dtype=np.bool_)
    for i in range(ranges.size):
        distance = ranges[i]
        if not (math.isfinite(distance) and distance < range_max):
            continue
        x = x0 + distance * cos_heading[i]
        y = y0 + distance * sin_heading[i]
        row, col = cell_of(x, y, origin_x, origin_y, resolution)
        if 0 <= row < height and 0 <= col < width:
            value = cost[row, col]
            if value >= INSCRIBED_INFLATED_OBSTACLE and value != NO_INFORMATION:
                continue
        novel[i] = True
    return novel
