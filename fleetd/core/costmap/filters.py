"""Costmap filters (Nav2's keepout and speed filters, and preferred lanes) from map-frame shapes.

Keepout zones are polygons robots must not enter: their cells become lethal for planners and
for allocation costs, except for a robot already inside one, which may drive out. Speed zones
are polygons with a top speed. Lanes are polylines with a width; when there are lanes, every
traversable cell off them costs at least ``off_lane_cost``, so planners favour the lanes.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from fleetd.core.costmap.values import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    MAX_NON_OBSTACLE,
)

if TYPE_CHECKING:
    from fleetd.core.grid import GridSpec


def polygon_mask(polygon_xy: np.ndarray, spec: GridSpec) -> np.ndarray:
    """Cells whose centres lie inside a polygon (even-odd rule).

    Parameters
    ----------
    polygon_xy : (V, 2) float64, m
        Vertices in the map frame, V >= 3 (closed implicitly).
    spec : GridSpec
        The grid.

    Returns
    -------
    (H, W) bool
    """
    polygon = np.asarray(polygon_xy, dtype=np.float64)
    mask = np.zeros(spec.shape, dtype=bool)
    row_lo, col_lo = spec.world_to_cell(polygon[:, 0].min(), polygon[:, 1].min())
    row_hi, col_hi = spec.world_to_cell(polygon[:, 0].max(), polygon[:, 1].max())
    row_lo, col_lo = max(int(row_lo), 0), max(int(col_lo), 0)
    row_hi, col_hi = min(int(row_hi), spec.height - 1), min(int(col_hi), spec.width - 1)
    if row_lo > row_hi or col_lo > col_hi:
        return mask
    rows, cols = np.mgrid[row_lo : row_hi + 1, col_lo : col_hi + 1]
    x, y = spec.cell_to_world(rows.ravel(), cols.ravel())
    inside = _inside(polygon, np.column_stack((x, y))).reshape(rows.shape)
    mask[row_lo : row_hi + 1, col_lo : col_hi + 1] = inside
    return mask


def polyline_mask(polyline_xy: np.ndarray, width_m: float, spec: GridSpec) -> np.ndarray:
    """Cells within ``width_m / 2`` of a polyline (m, map frame)."""
    line = np.asarray(polyline_xy, dtype=np.float64)
    marks = np.zeros(spec.shape, dtype=bool)
    step = 0.5 * spec.resolution
    for start, end in itertools.pairwise(line):
        count = max(2, math.ceil(math.dist(start, end) / step) + 1)
        points = np.linspace(start, end, count)
        rows, cols = spec.world_to_cell(points[:, 0], points[:, 1])
        inside = spec.contains(rows, cols)
        marks[rows[inside], cols[inside]] = True
    if not marks.any():
        return marks
    distance = ndimage.distance_transform_edt(~marks) * spec.resolution
    return distance <= 0.5 * width_m


EXEMPT_ZONE_COST = 200
"""Cost of the free cells of the keepout zone a robot is inside (traversable, but dear)."""


@dataclass(frozen=True, slots=True)
class SpeedZone:
    """A polygon (m, map frame) inside which robots drive no faster than ``max_speed_mps``."""

    polygon_xy: tuple[tuple[float, float], ...]
    max_speed_mps: float


@dataclass(frozen=True, slots=True)
class CostmapFilters:
    """Keepout zones, speed zones and preferred lanes, in the shared map frame.

    Attributes
    ----------
    keepout : tuple of polygons
        Each a tuple of (x, y) vertices, m.
    speed_zones : tuple of SpeedZone
        Speed limits by area.
    lanes : tuple of polylines
        Each a tuple of (x, y) points, m.
    lane_width_m : float
        Width of every lane, m.
    off_lane_cost : int
        Lowest cost (0..252) of a traversable cell off the lanes, when there are lanes.
    """

    keepout: tuple[tuple[tuple[float, float], ...], ...] = ()
    speed_zones: tuple[SpeedZone, ...] = ()
    lanes: tuple[tuple[tuple[float, float], ...], ...] = ()
    lane_width_m: float = 0.8
    off_lane_cost: int = 60
    _masks: dict[GridSpec, tuple[list[np.ndarray], np.ndarray]] = field(
        default_factory=dict, compare=False, repr=False
    )

    def __post_init__(self) -> None:
        for index, polygon in enumerate(self.keepout):
            if len(polygon) < 3:
                raise ValueError(f"keepout zone {index} needs at least 3 vertices")
        for index, zone in enumerate(self.speed_zones):
            if len(zone.polygon_xy) < 3 or not zone.max_speed_mps > 0.0:
                raise ValueError(f"speed zone {index} needs 3 vertices and a speed > 0")
        for index, lane in enumerate(self.lanes):
            if len(lane) < 2:
                raise ValueError(f"lane {index} needs at least 2 points")
        if not 0 <= self.off_lane_cost <= MAX_NON_OBSTACLE:
            raise ValueError(f"off_lane_cost must lie in [0, 252], got {self.off_lane_cost}")

    @property
    def active(self) -> bool:
        """True when any zone or lane is defined."""
        return bool(self.keepout or self.speed_zones or self.lanes)

    def masks(self, spec: GridSpec) -> tuple[list[np.ndarray], np.ndarray]:
        """Per keepout zone (H, W) bool masks, and the off-lane mask, on a grid (cached)."""
        cached = self._masks.get(spec)
        if cached is None:
            zones = [polygon_mask(np.array(polygon), spec) for polygon in self.keepout]
            on_lane = np.zeros(spec.shape, dtype=bool)
            for lane in self.lanes:
                on_lane |= polyline_mask(np.array(lane), self.lane_width_m, spec)
            off_lane = ~on_lane if self.lanes else np.zeros(spec.shape, dtype=bool)
            cached = (zones, off_lane)
            if len(self._masks) > 8:
                self._masks.clear()
            self._masks[spec] = cached
        return cached

    def apply(
        self, cost: np.ndarray, spec: GridSpec, exempt: frozenset[int] = frozenset()
    ) -> np.ndarray:
        """A copy of a (H, W) uint8 Nav2 cost grid with the keepout zones and lanes applied.

        ``exempt`` names keepout zones left open (a robot inside one may drive out); their
        traversable cells cost at least ``EXEMPT_ZONE_COST`` so that the way out is short.
        """
        if not (self.keepout or self.lanes):
            return cost
        zones, off_lane = self.masks(spec)
        filtered = cost.copy()
        traversable = filtered < INSCRIBED_INFLATED_OBSTACLE
        raise_to = off_lane & traversable & (filtered < self.off_lane_cost)
        filtered[raise_to] = self.off_lane_cost
        for index, zone in enumerate(zones):
            if index in exempt:
                leave = zone & traversable & (filtered < EXEMPT_ZONE_COST)
                filtered[leave] = EXEMPT_ZONE_COST
            else:
                filtered[zone] = LETHAL_OBSTACLE
        return filtered

    def zones_holding(self, points_xy: list[tuple[float, float]]) -> frozenset[int]:
        """The keepout zones that contain any of the points (robots inside, to exempt)."""
        zones = (self.keepout_at(x, y) for x, y in points_xy)
        return frozenset(zone for zone in zones if zone is not None)

    def keepout_at(self, x: float, y: float) -> int | None:
        """Index of the keepout zone containing (x, y), or None."""
        point = np.array([[x, y]])
        for index, polygon in enumerate(self.keepout):
            if _inside(np.array(polygon), point):
                return index
        return None

    def speed_limit_at(self, x: float, y: float) -> float | None:
        """The lowest speed limit (m/s) of the zones containing (x, y), or None."""
        point = np.array([[x, y]])
        limits = [
            zone.max_speed_mps
            for zone in self.speed_zones
            if _inside(np.array(zone.polygon_xy), point)
        ]
        return min(limits) if limits else None


def _inside(polygon: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon for (N, 2) points; (N,) bool."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), dtype=bool)
    for (x0, y0), (x1, y1) in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        crosses = (y0 > y) != (y1 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
        inside ^= crosses & (x < x_cross)
    return inside
