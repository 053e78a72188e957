"""Traversal-distance fields in world coordinates: one field prices every goal for one robot."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.planning.gridsearch import descend_field, dijkstra_field

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.grid import GridSpec


@dataclass(frozen=True, slots=True)
class DistanceField:
    """Cost of the cheapest path from the nearest source to every cell of a costmap.

    Build one with :meth:`compute`. Costs follow :mod:`fleetd.core.planning.gridsearch`; with
    ``cost_weight = 0`` they are geodesic metres through passable cells.

    Attributes
    ----------
    distance : (H, W) float64
        Path cost from the nearest source (m when ``cost_weight == 0``), ``inf`` where
        unreachable or beyond ``max_cost``. Read-only.
    cost : (H, W) uint8
        The planning cost the field was computed on. Read-only.
    spec : GridSpec
        Geometry of both grids.
    sources_xy : (K, 2) float64, m
        The source positions. Read-only.
    cost_weight : float
        The cost weight used.
    """

    distance: np.ndarray
    cost: np.ndarray
    spec: GridSpec
    sources_xy: np.ndarray
    cost_weight: float

    @classmethod
    def compute(
        cls,
        costmap: Costmap,
        sources_xy: np.ndarray,
        *,
        cost_weight: float = 0.0,
        max_cost: float = math.inf,
    ) -> DistanceField:
        """Run a multi-source Dijkstra over ``costmap``.

        Parameters
        ----------
        costmap : Costmap
            Unknown space is resolved by :meth:`Costmap.planning_cost`.
        sources_xy : (K, 2) float, m
            Source positions (e.g. robot positions); each must lie on the map. A source may sit
            in inflated or occupied cost: its own cell is never charged.
        cost_weight : float
            Weight of cell cost against distance (>= 0).
        max_cost : float
            Stop once every cell within this cost is final; farther cells stay ``inf``.

        Raises
        ------
        ValueError
            If a source is outside the map or the arrays are malformed.
        """
        spec = costmap.spec
        sources = np.array(sources_xy, dtype=np.float64).reshape(-1, 2)
        if len(sources) == 0:
            raise ValueError("sources_xy must hold at least one (x, y) position")
        rows, cols, inside = _cells_of(spec, sources)
        if not inside.all():
            k = int(np.flatnonzero(~inside)[0])
            x_min, x_max, y_min, y_max = spec.extent
            raise ValueError(
                f"source {k} at (x={sources[k, 0]:.3f}, y={sources[k, 1]:.3f}) is outside the "
                f"map (x {x_min:.3f}..{x_max:.3f} m, y {y_min:.3f}..{y_max:.3f} m)"
            )
        cost = costmap.planning_cost()
        distance = dijkstra_field(
            cost, np.column_stack([rows, cols]), spec.resolution, cost_weight, max_cost
        )
        for array in (distance, cost, sources):
            array.setflags(write=False)
        return cls(distance, cost, spec, sources, float(cost_weight))

    def at(self, points_xy: np.ndarray) -> np.ndarray:
        """Field value at the cells containing world points.

        Parameters
        ----------
        points_xy : (N, 2) float, m
            Query positions.

        Returns
        -------
        (N,) float64
            Path cost from the nearest source; ``inf`` outside the map or where unreachable.
        """
        points = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
        rows, cols, inside = _cells_of(self.spec, points)
        values = np.full(len(points), np.inf)
        values[inside] = self.distance[rows[inside], cols[inside]]
        return values

    def path_to(self, x: float, y: float) -> np.ndarray:
        """The cheapest path from the nearest source to a world point, without a new search.

        Parameters
        ----------
        x, y : float
            Goal position, m.

        Returns
        -------
        (N, 2) float64, m
            Source position, the centres of the cells between, then ``(x, y)``; ``(0, 2)``
            when the point is off the map or unreachable.
        """
        if not (math.isfinite(x) and math.isfinite(y) and self.spec.contains_point(x, y)):
            return np.empty((0, 2))
        row, col = self.spec.world_to_cell(x, y)
        cells = descend_field(self.distance, (int(row), int(col)), self.cost)
        if len(cells) == 0:
            return np.empty((0, 2))
        path_x, path_y = self.spec.cell_to_world(cells[:, 0], cells[:, 1])
        path = np.column_stack([path_x, path_y])
        src_rows, src_cols = self.spec.world_to_cell(self.sources_xy[:, 0], self.sources_xy[:, 1])
        at_first = np.flatnonzero((src_rows == cells[0, 0]) & (src_cols == cells[0, 1]))
        if len(path) == 1:
            path = np.vstack([path, path])
        if len(at_first):
            path[0] = self.sources_xy[at_first[0]]
        path[-1] = (x, y)
        return path


def _cells_of(spec: GridSpec, points_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rows, cols, inside)`` for (N, 2) world points; non-finite points are outside."""
    finite = np.isfinite(points_xy).all(axis=1)
    rows = np.full(len(points_xy), -1, dtype=np.int64)
    cols = np.full(len(points_xy), -1, dtype=np.int64)
    rows[finite], cols[finite] = spec.world_to_cell(points_xy[finite, 0], points_xy[finite, 1])
    return rows, cols, finite & spec.contains(rows, cols)
