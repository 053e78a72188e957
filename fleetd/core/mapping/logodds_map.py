"""A growing log-odds occupancy grid built from laser scans (one robot, its map frame)."""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.grid import GridSpec
from fleetd.core.mapping.raytrace import FREE_CODE, covering_codes, scan_rays

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D

logger = logging.getLogger(__name__)


@numba.njit(cache=True, nogil=True)
def _integrate_rays(
    log_odds,
    observed,
    origin_x,
    origin_y,
    resolution,
    sensor_xy,
    end_xy,
    hit,
    l_free,
    l_occ,
    l_min,
    l_max,
):  # pragma: no cover - compiled
    """Trace one scan's beams and fold their codes into the grid, in the scan's window.

    The window is the smallest block holding the sensor's cell and every end cell, clipped to
    the grid; :func:`covering_codes` gives each of its cells a code. Coded cells get
    ``l_free`` (free) or ``l_occ`` (hit), clamped to ``[l_min, l_max]``, and are marked
    observed. Cells without a code are not touched.
    """
    start_xy = np.empty(end_xy.shape)
    start_xy[:, 0] = sensor_xy[0]
    start_xy[:, 1] = sensor_xy[1]
    codes, row0, col0, window_height, window_width = covering_codes(
        start_xy, end_xy, hit, origin_x, origin_y, resolution, *log_odds.shape
    )
    for row in range(window_height):
        for col in range(window_width):
            code = codes[row * window_width + col]
            if code == 0:
                continue
            step = l_free if code == FREE_CODE else l_occ
            value = log_odds[row0 + row, col0 + col] + step
            log_odds[row0 + row, col0 + col] = min(max(value, l_min), l_max)
            observed[row0 + row, col0 + col] = True


class LogOddsMap:
    """A growing log-odds occupancy grid in one robot's map frame.

    Inverse sensor model per scan: every cell a beam passes through before its end gets
    ``l_free`` once; the end cell of a beam with a return gets ``l_occ`` (and is not cleared by
    any other beam of that scan); a beam without a return clears up to ``range_max`` and marks
    nothing. Log-odds stay clamped to ``[l_min, l_max]`` so the map can change its mind.

    Parameters
    ----------
    resolution : float, m/cell
        Cell edge length.
    l_occ, l_free : float
        Log-odds increments for a hit (> 0) and a pass-through (< 0).
    l_min, l_max : float
        Clamping bounds, ``l_min < 0 < l_max``.
    initial_size_m : float, m
        Edge of the initial square grid.
    grow_step_m : float, m
        The map grows in chunks of this size (rounded to whole cells) on each side that needs it.
    center : (float, float), m
        World point at the centre of the initial grid.

    Attributes
    ----------
    spec : GridSpec
        Current geometry; replaced (origin moved by whole cells) when the map grows.
    log_odds : (H, W) float32
        Log-odds of occupancy, 0 where nothing was observed.
    observed : (H, W) bool
        Cells touched by any beam.
    """

    def __init__(
        self,
        resolution: float = 0.05,
        *,
        l_occ: float = 0.85,
        l_free: float = -0.4,
        l_min: float = -2.0,
        l_max: float = 3.5,
        initial_size_m: float = 8.0,
        grow_step_m: float = 4.0,
        center: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        if not resolution > 0.0:
            raise ValueError(f"resolution must be > 0 m/cell, got {resolution!r}")
        if not (l_occ > 0.0 and l_free < 0.0):
            raise ValueError(f"need l_occ > 0 and l_free < 0, got l_occ={l_occ}, l_free={l_free}")
        if not l_min < 0.0 < l_max:
            raise ValueError(f"need l_min < 0 < l_max, got l_min={l_min}, l_max={l_max}")
        if not (initial_size_m > 0.0 and grow_step_m > 0.0):
            raise ValueError(
                f"initial_size_m and grow_step_m must be > 0 m, got {initial_size_m}, {grow_step_m}"
            )
        self.l_occ = float(l_occ)
        self.l_free = float(l_free)
        self.l_min = float(l_min)
        self.l_max = float(l_max)
        self._grow_cells = max(1, round(grow_step_m / resolution))
        size_cells = max(1, math.ceil(initial_size_m / resolution - 1e-9))
        # Origins are kept as whole-cell offsets from a fixed anchor so growth never drifts.
        self._anchor = (
            center[0] - 0.5 * size_cells * resolution,
            center[1] - 0.5 * size_cells * resolution,
        )
        self._origin_cells = (0, 0)
        self.spec = GridSpec(resolution, self._anchor[0], self._anchor[1], size_cells, size_cells)
        self.log_odds = np.zeros(self.spec.shape, dtype=np.float32)
        self.observed = np.zeros(self.spec.shape, dtype=bool)

    def integrate_scan(
        self,
        pose: Pose2D,
        ranges: np.ndarray,
        angles: np.ndarray,
        range_min: float,
        range_max: float,
    ) -> None:
        """Fold one laser scan into the map, growing it first if the beams leave it.

        Parameters
        ----------
        pose : Pose2D
            Robot (and sensor) pose in this map's frame.
        ranges : (N,) float, m
            Ranges; ``inf``/``nan``/``>= range_max`` mean no return, ``< range_min`` is ignored.
        angles : (N,) float, rad
            Beam angles in the robot frame.
        range_min, range_max : float, m
            Sensor limits.

        Raises
        ------
        ScanError
            If the scan arrays or limits are malformed.
        """
        rays = scan_rays(pose, ranges, angles, range_min, range_max)
        if rays.hit.size == 0:
            return
        end_xy = rays.points(np.where(rays.hit, rays.return_lengths_m, rays.range_max))
        sensor_x, sensor_y = (float(v) for v in rays.origin_xy)
        self.ensure_contains(
            min(float(end_xy[:, 0].min()), sensor_x),
            max(float(end_xy[:, 0].max()), sensor_x),
            min(float(end_xy[:, 1].min()), sensor_y),
            max(float(end_xy[:, 1].max()), sensor_y),
        )
        spec = self.spec
        # float32 like the grid, so that a step and a clamp round as the grid's own values
        l_free, l_occ, l_min, l_max = np.float32([self.l_free, self.l_occ, self.l_min, self.l_max])
        _integrate_rays(
            self.log_odds, self.observed, float(spec.origin_x), float(spec.origin_y),
            float(spec.resolution), rays.origin_xy, end_xy, rays.hit,
            l_free, l_occ, l_min, l_max,
        )  # fmt: skip

    def ensure_contains(self, x_min: float, x_max: float, y_min: float, y_max: float) -> None:
        """Grow the grid (in ``grow_step_m`` chunks) until it holds the world box (m).

        Existing contents are kept exactly; the origin moves by whole cells.
        """
        spec = self.spec
        rows, cols = spec.world_to_cell(np.array([x_min, x_max]), np.array([y_min, y_max]))
        pad_bottom = self._chunks(-int(rows[0]))
        pad_top = self._chunks(int(rows[1]) - (spec.height - 1))
        pad_left = self._chunks(-int(cols[0]))
        pad_right = self._chunks(int(cols[1]) - (spec.width - 1))
        if not (pad_bottom or pad_top or pad_left or pad_right):
            return
        height = spec.height + pad_bottom + pad_top
        width = spec.width + pad_left + pad_right
        origin_col = self._origin_cells[0] - pad_left
        origin_row = self._origin_cells[1] - pad_bottom
        self._origin_cells = (origin_col, origin_row)
        new_spec = GridSpec(
            spec.resolution,
            self._anchor[0] + origin_col * spec.resolution,
            self._anchor[1] + origin_row * spec.resolution,
            width,
            height,
        )
        inner = (
            slice(pad_bottom, pad_bottom + spec.height),
            slice(pad_left, pad_left + spec.width),
        )
        log_odds = np.zeros(new_spec.shape, dtype=np.float32)
        log_odds[inner] = self.log_odds
        observed = np.zeros(new_spec.shape, dtype=bool)
        observed[inner] = self.observed
        self.spec, self.log_odds, self.observed = new_spec, log_odds, observed
        logger.debug(
            "log-odds map grew to %dx%d cells (origin %.3f, %.3f m)",
            width,
            height,
            new_spec.origin_x,
            new_spec.origin_y,
        )

    def _chunks(self, missing_cells: int) -> int:
        """Cells to pad on one side: ``missing_cells`` rounded up to whole grow chunks."""
        if missing_cells <= 0:
            return 0
        return -(-missing_cells // self._grow_cells) * self._grow_cells

    def probability(self) -> np.ndarray:
        """Return ``(H, W) float32`` p(occupied), 0.5 where nothing was observed."""
        p = 1.0 / (1.0 + np.exp(-self.log_odds))
        p[~self.observed] = 0.5
        return p

    def occupancy(self) -> np.ndarray:
        """Return ``(H, W) int8`` OccupancyGrid values: -1 unobserved, else round(100 p)."""
        occupancy = np.rint(100.0 * self.probability()).astype(np.int8)
        occupancy[~self.observed] = -1
        return occupancy

    def known_fraction(self) -> float:
        """Fraction of the grid's cells that any beam has touched, in [0, 1]."""
        return float(self.observed.mean())
