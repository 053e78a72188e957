"""The inflation layer: Nav2's exponential cost decay around lethal cells (InflationLayer)."""

from __future__ import annotations

import math

import numba
import numpy as np
from scipy import ndimage

from fleetd.core.costmap.static_layer import CostmapError
from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)

_RADIUS_TOLERANCE = 1e-9
"""Relative slack on the inflation radius, so 0.55 m at 0.05 m/cell includes 11 cells."""


def bounded_squared_distance(seeds: np.ndarray, radius_cells: int) -> np.ndarray:
    """Exact squared Euclidean distance (cells^2) to the nearest seed, up to a radius.

    The separable exact transform (Meijster et al. phase 1 and 2), with phase 2 limited to
    rows within ``radius_cells``: a seed closer than ``radius_cells + 1`` lies in those rows,
    so every squared distance below ``(radius_cells + 1) ** 2`` is exact, and a returned value
    of at least that means the nearest seed is at least that far. For inflation radii of a
    few dozen cells this is several times faster than
    :func:`scipy.ndimage.distance_transform_edt` on the whole grid.

    Parameters
    ----------
    seeds : (H, W) bool
        Cells to measure from.
    radius_cells : int
        Largest distance (cells) that must be exact.

    Returns
    -------
    (H, W) uint16 (int32 for very large radii)
        Squared distance in cells^2, exact where below ``(radius_cells + 1) ** 2``.
    """
    height, width = seeds.shape
    cap = radius_cells + 1
    dtype = np.uint16 if 2 * cap * cap < np.iinfo(np.uint16).max else np.int32
    index_type = np.int16 if width + 2 * cap < np.iinfo(np.int16).max else np.int32
    cols = np.arange(width, dtype=index_type)
    # Phase 1: distance along the row to the nearest seed, from running last/next seed columns.
    last_seed = np.where(seeds, cols, index_type(-cap))
    np.maximum.accumulate(last_seed, axis=1, out=last_seed)
    next_seed_reversed = np.where(seeds[:, ::-1], cols[::-1], index_type(width + cap))
    np.minimum.accumulate(next_seed_reversed, axis=1, out=next_seed_reversed)
    row_distance = np.subtract(cols, last_seed, out=last_seed)
    np.minimum(row_distance, next_seed_reversed[:, ::-1] - cols, out=row_distance)
    np.minimum(row_distance, cap, out=row_distance)
    squared_row = np.square(row_distance).astype(dtype)
    # Phase 2: min over rows within the radius of (row offset)^2 + row distance^2.
    squared = squared_row.copy()
    candidate = np.empty_like(squared)
    for offset in range(1, min(radius_cells, height - 1) + 1):
        offset_sq = dtype(offset * offset)
        rows = height - offset
        np.add(squared_row[:rows], offset_sq, out=candidate[:rows])
        np.minimum(squared[offset:], candidate[:rows], out=squared[offset:])
        np.add(squared_row[offset:], offset_sq, out=candidate[:rows])
        np.minimum(squared[:rows], candidate[:rows], out=squared[:rows])
    return squared


@numba.njit(cache=True, nogil=True)
def _stamp_kernel(seeds, radius_cells, table):  # pragma: no cover - compiled
    height, width = seeds.shape
    out = np.zeros((height, width), dtype=np.uint8)
    top = table[0]
    for row in range(height):
        for col in range(width):
            if not seeds[row, col]:
                continue
            out[row, col] = top
            # the nearest seed of a cell outside the seeds has a non-seed 4-neighbour: a seed
            # surrounded by seeds is never nearest and need not be stamped
            if (
                row > 0
                and seeds[row - 1, col]
                and row + 1 < height
                and seeds[row + 1, col]
                and col > 0
                and seeds[row, col - 1]
                and col + 1 < width
                and seeds[row, col + 1]
            ):
                continue
            for d_row in range(-radius_cells, radius_cells + 1):
                r = row + d_row
                if r < 0 or r >= height:
                    continue
                for d_col in range(-radius_cells, radius_cells + 1):
                    c = col + d_col
                    if c < 0 or c >= width:
                        continue
                    value = table[d_row * d_row + d_col * d_col]
                    if value > out[r, c]:
                        out[r, c] = value
    return out


def stamp_inflation(seeds: np.ndarray, radius_cells: int, table: np.ndarray) -> np.ndarray:
    """Inflation costs by stamping a disk of costs around every seed on the seeds' edge.

    For sparse seeds (local obstacle marks, other robots) this beats a distance transform over
    the whole window. ``table`` must not increase with distance (Nav2's cost function does
    not), so the highest stamp a cell gets is the cost at its nearest seed: the result equals
    ``table[bounded_squared_distance(seeds, radius_cells)]``.

    Parameters
    ----------
    seeds : (H, W) bool
        Lethal cells.
    radius_cells : int
        Stamp radius, cells (the inflation radius).
    table : (>= 2 * radius_cells**2 + 1,) uint8
        Cost for every squared cell distance.

    Returns
    -------
    (H, W) uint8
    """
    return _stamp_kernel(
        np.ascontiguousarray(seeds, dtype=np.bool_),
        int(radius_cells),
        np.ascontiguousarray(table, dtype=np.uint8),
    )


_STAMP_MAX_SEED_FRACTION = 0.02
"""Below this fraction of seed cells, stamping is faster than the distance transform."""


class InflationLayer:
    """Inflate lethal cells of a master grid with Nav2's cost function.

    For a cell at distance ``d`` (m, cell centre to the nearest lethal cell centre):
    ``d == 0`` -> 254; ``d <= inscribed_radius_m`` -> 253;
    ``d <= inflation_radius_m`` -> ``int(252 * exp(-cost_scaling_factor * (d - inscribed)))``;
    farther -> 0. The result is merged into the master grid cell by cell with Nav2's rule:
    an unknown cell (255) takes the inflated cost only when it is ``>= 253`` (or ``> 0`` with
    ``inflate_unknown``), every other cell takes ``max(master, inflated)``.

    Nav2 itself reaches ``ceil(inflation_radius / resolution)`` cells, which for
    0.55 m / 0.05 m is 12 cells because of floating-point rounding; this layer stops at the
    radius as stated.

    Parameters
    ----------
    inscribed_radius_m : float, m
        Radius of the robot's inscribed circle.
    inflation_radius_m : float, m
        Distance out to which cost is added.
    cost_scaling_factor : float, 1/m
        Exponential decay rate beyond the inscribed radius.
    inflate_unknown : bool
        Let any non-zero inflated cost replace unknown cells.
    inflate_around_unknown : bool
        Also inflate around unknown cells, as if they were lethal (as in Nav2, the unknown
        cells themselves then become lethal: they are at distance 0 from a seed).
    method : {"bounded", "edt"}
        Distance computation: :func:`bounded_squared_distance` (default, faster) or
        :func:`scipy.ndimage.distance_transform_edt`. Both give identical costs.
    """

    def __init__(
        self,
        inscribed_radius_m: float = 0.105,
        inflation_radius_m: float = 0.55,
        cost_scaling_factor: float = 3.0,
        *,
        inflate_unknown: bool = False,
        inflate_around_unknown: bool = False,
        method: str = "bounded",
    ) -> None:
        if not 0.0 <= inscribed_radius_m <= inflation_radius_m:
            raise CostmapError(
                f"need 0 <= inscribed_radius_m <= inflation_radius_m, got "
                f"{inscribed_radius_m}, {inflation_radius_m}"
            )
        if not cost_scaling_factor >= 0.0:
            raise CostmapError(f"cost_scaling_factor must be >= 0, got {cost_scaling_factor!r}")
        if method not in ("bounded", "edt"):
            raise CostmapError(f"method must be 'bounded' or 'edt', got {method!r}")
        self.inscribed_radius_m = float(inscribed_radius_m)
        self.inflation_radius_m = float(inflation_radius_m)
        self.cost_scaling_factor = float(cost_scaling_factor)
        self.inflate_unknown = bool(inflate_unknown)
        self.inflate_around_unknown = bool(inflate_around_unknown)
        self.method = method
        self._tables: dict[float, tuple[int, np.ndarray]] = {}

    def cost_at_distance(self, distance_m: np.ndarray | float) -> np.ndarray:
        """Nav2's inflation cost (uint8) at distances (m) from the nearest lethal cell."""
        distance_m = np.asarray(distance_m, dtype=np.float64)
        decay = (LETHAL_OBSTACLE - 2) * np.exp(
            -self.cost_scaling_factor * (distance_m - self.inscribed_radius_m)
        )
        cost = np.where(
            distance_m <= self.inflation_radius_m * (1.0 + _RADIUS_TOLERANCE),
            decay.astype(np.int64),
            FREE_SPACE,
        )
        cost = np.where(distance_m <= self.inscribed_radius_m, INSCRIBED_INFLATED_OBSTACLE, cost)
        cost = np.where(distance_m == 0.0, LETHAL_OBSTACLE, cost)
        return cost.astype(np.uint8)

    def _radius_and_table(self, resolution: float) -> tuple[int, np.ndarray]:
        """Inflation radius in whole cells and the cost of every squared cell distance."""
        cached = self._tables.get(resolution)
        if cached is None:
            radius_cells = math.floor(
                self.inflation_radius_m / resolution * (1 + _RADIUS_TOLERANCE)
            )
            # Covers every value bounded_squared_distance can return for this radius.
            squared = np.arange(2 * (radius_cells + 1) ** 2 + 1)
            table = self.cost_at_distance(np.sqrt(squared) * resolution)
            cached = (radius_cells, table)
            self._tables[resolution] = cached
        return cached

    def inflated_cost(self, master: np.ndarray, resolution: float) -> np.ndarray:
        """Inflation costs alone: ``(H, W) uint8`` from the lethal cells of ``master``.

        Parameters
        ----------
        master : (H, W) uint8
            Nav2 costs; ``LETHAL_OBSTACLE`` cells (and unknown ones with
            ``inflate_around_unknown``) are inflated.
        resolution : float, m/cell
            Cell size.
        """
        seeds = master == LETHAL_OBSTACLE
        if self.inflate_around_unknown:
            seeds |= master == NO_INFORMATION
        if not seeds.any():
            return np.zeros(master.shape, dtype=np.uint8)
        radius_cells, table = self._radius_and_table(resolution)
        if self.method == "edt":
            distance_cells = ndimage.distance_transform_edt(~seeds)
            squared = np.rint(np.square(distance_cells))
            np.minimum(squared, table.size - 1, out=squared)
            return np.take(table, squared.astype(np.intp))
        if np.count_nonzero(seeds) <= _STAMP_MAX_SEED_FRACTION * seeds.size:
            return stamp_inflation(seeds, radius_cells, table)
        return np.take(table, bounded_squared_distance(seeds, radius_cells))

    def inflate(self, master: np.ndarray, resolution: float) -> np.ndarray:
        """Return ``master`` with inflation merged in by Nav2's rule (a new uint8 array)."""
        master = np.asarray(master, dtype=np.uint8)
        inflated = self.inflated_cost(master, resolution)
        unknown = master == NO_INFORMATION
        if self.inflate_unknown:
            takes_inflation = inflated > FREE_SPACE
        else:
            takes_inflation = inflated >= INSCRIBED_INFLATED_OBSTACLE
        merged = np.maximum(master, inflated)
        np.copyto(merged, inflated, where=unknown & takes_inflation)
        return merged
