"""The obstacle layer: marks and clears laser returns in its own grid (Nav2 ObstacleLayer)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.costmap.static_layer import CostmapError
from fleetd.core.costmap.values import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION
from fleetd.core.grid_kernels import cell_of
from fleetd.core.mapping.raytrace import FREE_CODE, RETURN_NUDGE_M, covering_codes, scan_rays

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec


def overlap_slices(
    source: GridSpec, target: GridSpec
) -> tuple[tuple[slice, slice], tuple[slice, slice]] | None:
    """Index slices of the overlap of two cell-aligned grids, or None when they do not meet.

    Returns ``(source_slices, target_slices)`` so ``target_array[target_slices] =
    source_array[source_slices]`` copies the shared cells.

    Raises
    ------
    CostmapError
        If the resolutions differ or the origins are not a whole number of cells apart.
    """
    res = target.resolution
    if not math.isclose(source.resolution, res, rel_tol=1e-9):
        raise CostmapError(
            f"cannot re-align a {source.resolution} m/cell grid to {res} m/cell; the "
            f"resolution must stay the same"
        )
    shift = ((source.origin_x - target.origin_x) / res, (source.origin_y - target.origin_y) / res)
    col_shift, row_shift = round(shift[0]), round(shift[1])
    if abs(shift[0] - col_shift) > 1e-6 or abs(shift[1] - row_shift) > 1e-6:
        raise CostmapError(
            f"new grid origin ({target.origin_x}, {target.origin_y}) is not a whole number of "
            f"cells from ({source.origin_x}, {source.origin_y}) at {res} m/cell"
        )
    # Source cell (r, c) is target cell (r + row_shift, c + col_shift).
    row0 = max(0, -row_shift)
    row1 = min(source.height, target.height - row_shift)
    col0 = max(0, -col_shift)
    col1 = min(source.width, target.width - col_shift)
    if row1 <= row0 or col1 <= col0:
        return None
    return (
        (slice(row0, row1), slice(col0, col1)),
        (slice(row0 + row_shift, row1 + row_shift), slice(col0 + col_shift, col1 + col_shift)),
    )


@numba.njit(cache=True, nogil=True)
def _clear_and_mark(
    cost,
    marked_at_s,
    origin_x,
    origin_y,
    resolution,
    sensor_xy,
    directions_xy,
    ranges_m,
    hit,
    no_return_length_m,
    raytrace_min_m,
    raytrace_max_m,
    obstacle_min_m,
    obstacle_max_m,
    stamp_s,
):  # pragma: no cover - compiled
    """Clear, then mark, one scan's beams in the layer's grid (see :meth:`ObstacleLayer.update`).

    Each beam (``ranges_m`` inf without a return) clears from ``raytrace_min_m`` out to its
    return (:data:`RETURN_NUDGE_M` past the range) or ``no_return_length_m``, at most
    ``raytrace_max_m``; the clearing works in the window of the clearing segments' cells
    (:func:`covering_codes`, which never clears a returning beam's end cell). A return in
    ``[obstacle_min_m, obstacle_max_m)`` then marks its cell lethal at ``stamp_s``.
    """
    height, width = cost.shape
    count = ranges_m.shape[0]
    sensor_x, sensor_y = sensor_xy[0], sensor_xy[1]
    start_xy = np.empty((count, 2))
    end_xy = np.empty((count, 2))
    ends_at_return = np.empty(count, dtype=np.bool_)
    clearing = 0
    for i in range(count):
        returned_m = ranges_m[i] + RETURN_NUDGE_M
        clear_end = min(returned_m if hit[i] else no_return_length_m, raytrace_max_m)
        clear_start = min(raytrace_min_m, clear_end)
        if not clear_end > clear_start:
            continue
        start_xy[clearing, 0] = sensor_x + directions_xy[i, 0] * clear_start
        start_xy[clearing, 1] = sensor_y + directions_xy[i, 1] * clear_start
        end_xy[clearing, 0] = sensor_x + directions_xy[i, 0] * clear_end
        end_xy[clearing, 1] = sensor_y + directions_xy[i, 1] * clear_end
        # the return itself ends the clearing ray when it lies within clearing range
        ends_at_return[clearing] = hit[i] and returned_m <= raytrace_max_m
        clearing += 1
    codes, row0, col0, window_height, window_width = covering_codes(
        start_xy[:clearing], end_xy[:clearing], ends_at_return[:clearing],
        origin_x, origin_y, resolution, height, width,
    )  # fmt: skip
    for row in range(window_height):
        for col in range(window_width):
            if codes[row * window_width + col] == FREE_CODE:
                cost[row0 + row, col0 + col] = FREE_SPACE
    for i in range(count):
        if not (hit[i] and obstacle_min_m <= ranges_m[i] < obstacle_max_m):
            continue
        returned_m = ranges_m[i] + RETURN_NUDGE_M
        row, col = cell_of(
            sensor_x + directions_xy[i, 0] * returned_m,
            sensor_y + directions_xy[i, 1] * returned_m,
            origin_x,
            origin_y,
            resolution,
        )
        if 0 <= row < height and 0 <= col < width:
            cost[row, col] = LETHAL_OBSTACLE
            marked_at_s[row, col] = stamp_s


class ObstacleLayer:
    """Laser obstacles in a uint8 grid aligned with the costmap, with Nav2's marking/clearing.

    A return closer than ``obstacle_max_range_m`` (and not closer than
    ``obstacle_min_range_m``) marks its cell ``LETHAL_OBSTACLE``. Every beam clears
    (sets ``FREE_SPACE``) the cells it passes from ``raytrace_min_range_m`` out to its return
    or to ``raytrace_max_range_m``, whichever is nearer; beams without a return clear out to
    ``min(range_max, raytrace_max_range_m)`` when ``clear_on_no_return`` (Nav2's
    ``inf_is_valid``). Clearing runs before marking and never touches the end cell of a
    return, so a cell seen as an obstacle in a scan stays marked. Clearing only changes this
    layer's grid: it cannot erase an obstacle of the static map.

    With ``mark_ttl_s`` set, a mark not re-observed for that long reverts to the layer's
    default (unknown when ``track_unknown_space``, so the static map shows through again).

    Parameters
    ----------
    spec : GridSpec
        Geometry of the layer's grid.
    obstacle_max_range_m, obstacle_min_range_m : float, m
        Marking range limits.
    raytrace_max_range_m, raytrace_min_range_m : float, m
        Clearing range limits.
    mark_ttl_s : float or None, s
        Lifetime of a mark that is not re-observed; None keeps marks until cleared.
    track_unknown_space : bool
        Cells this layer has not seen are ``NO_INFORMATION`` (else ``FREE_SPACE``).
    clear_on_no_return : bool
        Whether beams without a return clear space.

    Attributes
    ----------
    spec : GridSpec
        Current geometry.
    cost : (H, W) uint8
        ``LETHAL_OBSTACLE`` marks, ``FREE_SPACE`` cleared cells, the default elsewhere.
    marked_at_s : (H, W) float64, s
        Stamp of the last scan that marked each cell (nan where never marked).
    """

    def __init__(
        self,
        spec: GridSpec,
        *,
        obstacle_max_range_m: float = 2.5,
        obstacle_min_range_m: float = 0.0,
        raytrace_max_range_m: float = 3.0,
        raytrace_min_range_m: float = 0.0,
        mark_ttl_s: float | None = None,
        track_unknown_space: bool = True,
        clear_on_no_return: bool = True,
    ) -> None:
        if not 0.0 <= obstacle_min_range_m < obstacle_max_range_m:
            raise CostmapError(
                f"need 0 <= obstacle_min_range_m < obstacle_max_range_m, got "
                f"{obstacle_min_range_m}, {obstacle_max_range_m}"
            )
        if not 0.0 <= raytrace_min_range_m < raytrace_max_range_m:
            raise CostmapError(
                f"need 0 <= raytrace_min_range_m < raytrace_max_range_m, got "
                f"{raytrace_min_range_m}, {raytrace_max_range_m}"
            )
        if mark_ttl_s is not None and not mark_ttl_s > 0.0:
            raise CostmapError(f"mark_ttl_s must be > 0 s or None, got {mark_ttl_s!r}")
        self.obstacle_max_range_m = float(obstacle_max_range_m)
        self.obstacle_min_range_m = float(obstacle_min_range_m)
        self.raytrace_max_range_m = float(raytrace_max_range_m)
        self.raytrace_min_range_m = float(raytrace_min_range_m)
        self.mark_ttl_s = mark_ttl_s
        self.default_cost = NO_INFORMATION if track_unknown_space else FREE_SPACE
        self.clear_on_no_return = bool(clear_on_no_return)
        self.spec = spec
        self.cost = np.full(spec.shape, self.default_cost, dtype=np.uint8)
        self.marked_at_s = np.full(spec.shape, np.nan)

    def clear(self) -> None:
        """Forget every mark and cleared cell (the clear-costmap recovery)."""
        self.cost.fill(self.default_cost)
        self.marked_at_s.fill(np.nan)

    def resize_to(self, spec: GridSpec) -> None:
        """Re-align to a new cell-aligned geometry, keeping contents where the grids overlap.

        Raises
        ------
        CostmapError
            If ``spec`` has another resolution or is not offset by whole cells.
        """
        if spec == self.spec:
            return
        cost = np.full(spec.shape, self.default_cost, dtype=np.uint8)
        marked_at_s = np.full(spec.shape, np.nan)
        overlap = overlap_slices(self.spec, spec)
        if overlap is not None:
            source, target = overlap
            cost[target] = self.cost[source]
            marked_at_s[target] = self.marked_at_s[source]
        self.spec, self.cost, self.marked_at_s = spec, cost, marked_at_s

    def expire(self, stamp_s: float, window: tuple[slice, slice] | None = None) -> None:
        """Drop marks older than ``mark_ttl_s`` at time ``stamp_s`` (no-op without a TTL).

        ``window`` limits the work to those rows and columns (the cells a scan can reach).
        """
        if self.mark_ttl_s is None:
            return
        rows, cols = window if window is not None else (slice(None), slice(None))
        marked_at_s = self.marked_at_s[rows, cols]
        with np.errstate(invalid="ignore"):
            expired = stamp_s - marked_at_s > self.mark_ttl_s
        self.cost[rows, cols][expired] = self.default_cost
        marked_at_s[expired] = np.nan

    def _reach(self, pose: Pose2D) -> tuple[slice, slice]:
        """Rows and columns within sensing reach of a pose."""
        reach = max(self.obstacle_max_range_m, self.raytrace_max_range_m)
        cells = int(np.ceil(reach / self.spec.resolution)) + 1
        row, col = self.spec.world_to_cell(pose.x, pose.y)
        return (
            slice(max(0, int(row) - cells), max(0, int(row) + cells + 1)),
            slice(max(0, int(col) - cells), max(0, int(col) + cells + 1)),
        )

    def update(
        self,
        pose: Pose2D,
        ranges: np.ndarray,
        angles: np.ndarray,
        range_min: float,
        range_max: float,
        stamp_s: float = 0.0,
    ) -> None:
        """Expire old marks within reach, then clear and mark with one laser scan.

        Parameters
        ----------
        pose : Pose2D
            Robot (and sensor) pose in the costmap frame.
        ranges : (N,) float, m
            Ranges; ``inf``/``nan``/``>= range_max`` mean no return, ``< range_min`` is ignored.
        angles : (N,) float, rad
            Beam angles in the robot frame.
        range_min, range_max : float, m
            Sensor limits.
        stamp_s : float, s
            Time of the scan, for mark expiry.

        Raises
        ------
        ScanError
            If the scan arrays or limits are malformed.
        """
        self.expire(stamp_s, self._reach(pose))
        rays = scan_rays(pose, ranges, angles, range_min, range_max)
        spec = self.spec
        _clear_and_mark(
            self.cost,
            self.marked_at_s,
            float(spec.origin_x),
            float(spec.origin_y),
            float(spec.resolution),
            rays.origin_xy,
            rays.directions_xy,
            rays.ranges_m,
            rays.hit,
            rays.range_max if self.clear_on_no_return else 0.0,
            self.raytrace_min_range_m,
            self.raytrace_max_range_m,
            self.obstacle_min_range_m,
            self.obstacle_max_range_m,
            float(stamp_s),
        )
