"""Exact grid traversal of laser beams: which cells each beam crosses and ends in.

A beam from ``start`` to ``end`` visits exactly the cells an Amanatides-Woo traversal visits:
the start cell, then one new cell per vertical grid line crossed and one per horizontal grid
line crossed, ``1 + |d_col| + |d_row|`` cells in all. The visiting order does not matter for an
occupancy update, so each crossing is computed in closed form (x-line crossing ``i`` enters
column ``col0 + (i + 1) * step_x`` at the row the beam has at that line; likewise for y-lines),
independent of the others, in one compiled (numba) pass over all beams; the clipping, windows
and masks around it are vectorised numpy. Where a beam passes
exactly through a cell corner it goes on diagonally and visits the cell beyond the corner twice
instead of one of the two cells it only touches (a stepping traversal picks one of those).

Per scan every cell is counted once (dedupe with a boolean scratch mask, which the bench
measures against ``np.unique``), and a cell in which some beam ended with a return is never
also cleared by another beam of the same scan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec


RETURN_NUDGE_M = 1e-4
"""How far past a measured return its end point is placed, m.

A simulated laser that hits a wall built on cell boundaries returns a point exactly on the
boundary, which ``floor`` assigns to the free cell in front of the wall for beams travelling
towards -x or -y. Pushing the point a tenth of a millimetre along the beam puts it in the
obstacle cell it touched; for surfaces off the cell boundaries it changes nothing measurable.
"""

_CORNER_NUDGE = 1e-9
"""Cells; see :func:`_visited_flat`."""


class ScanError(ValueError):
    """A laser scan whose arrays or limits do not describe a valid scan."""


@dataclass(frozen=True, slots=True)
class ScanRays:
    """The usable beams of one scan, in the map frame.

    Attributes
    ----------
    origin_xy : (2,) float64, m
        Sensor position (the robot centre) in the map frame.
    directions_xy : (N, 2) float64
        Unit direction of each beam in the map frame.
    ranges_m : (N,) float64, m
        Measured range of each beam; ``inf`` for beams without a return.
    hit : (N,) bool
        True where the beam returned (``range_min <= range < range_max``).
    range_max : float, m
        The sensor's maximum range, up to which no-return beams show free space.
    """

    origin_xy: np.ndarray
    directions_xy: np.ndarray
    ranges_m: np.ndarray
    hit: np.ndarray
    range_max: float

    @property
    def return_lengths_m(self) -> np.ndarray:
        """``(N,) float64`` distance (m) to each return's end point (``inf`` without a return).

        The measured range plus :data:`RETURN_NUDGE_M`, so the end point lies inside the
        obstacle cell the beam touched.
        """
        return self.ranges_m + RETURN_NUDGE_M

    def points(self, lengths_m: np.ndarray, select: np.ndarray | None = None) -> np.ndarray:
        """Map-frame points at given distances along the beams.

        Parameters
        ----------
        lengths_m : (N,) or (K,) float, m
            Distance along each (selected) beam.
        select : (N,) bool, optional
            Beams to use; ``lengths_m`` then holds one value per selected beam.

        Returns
        -------
        (N, 2) or (K, 2) float64, m
        """
        directions = self.directions_xy if select is None else self.directions_xy[select]
        return self.origin_xy + directions * np.asarray(lengths_m, dtype=np.float64)[:, None]


def scan_rays(
    pose: Pose2D,
    ranges: np.ndarray,
    angles: np.ndarray,
    range_min: float,
    range_max: float,
) -> ScanRays:
    """Validate a scan and express its usable beams in the map frame.

    Parameters
    ----------
    pose : Pose2D
        Robot (and sensor) pose in the map frame.
    ranges : (N,) float, m
        Measured ranges. ``inf``, ``nan`` and values ``>= range_max`` mean "no return";
        values below ``range_min`` (including ``-inf``) are discarded.
    angles : (N,) float, rad
        Beam angles in the robot frame, CCW, 0 along the robot's x axis.
    range_min, range_max : float, m
        Sensor limits, ``0 <= range_min < range_max < inf``.

    Returns
    -------
    ScanRays
        The beams that carry information (hits and no-returns).

    Raises
    ------
    ScanError
        If the arrays are not 1-D of equal length, the angles or the pose are not finite, or
        the limits are not as above.
    """
    ranges = np.asarray(ranges, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    if ranges.ndim != 1 or angles.shape != ranges.shape:
        raise ScanError(
            f"ranges and angles must be 1-D arrays of equal length, got shapes "
            f"{ranges.shape} and {angles.shape}"
        )
    if not (math.isfinite(range_max) and 0.0 <= range_min < range_max):
        raise ScanError(
            f"scan limits must satisfy 0 <= range_min < range_max < inf, got "
            f"range_min={range_min!r}, range_max={range_max!r}"
        )
    if not np.isfinite(angles).all():
        raise ScanError("scan angles must all be finite")
    if not (math.isfinite(pose.x) and math.isfinite(pose.y) and math.isfinite(pose.theta)):
        raise ScanError(f"the scan pose must be finite, got {pose}")
    no_return = np.isnan(ranges) | (ranges >= range_max)
    usable = no_return | (ranges >= range_min)
    hit = usable & ~no_return
    world_angles = angles[usable] + pose.theta
    directions = np.stack((np.cos(world_angles), np.sin(world_angles)), axis=1)
    return ScanRays(
        origin_xy=np.array([pose.x, pose.y], dtype=np.float64),
        directions_xy=directions,
        ranges_m=np.where(hit, ranges, np.inf)[usable],
        hit=hit[usable],
        range_max=float(range_max),
    )


@dataclass(frozen=True, slots=True)
class CellWindow:
    """A block of a grid: rows ``row0 .. row0 + height``, cols ``col0 .. col0 + width``."""

    row0: int
    col0: int
    height: int
    width: int

    @property
    def slices(self) -> tuple[slice, slice]:
        """``(row_slice, col_slice)`` selecting the window from a full grid array."""
        return (
            slice(self.row0, self.row0 + self.height),
            slice(self.col0, self.col0 + self.width),
        )

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)``."""
        return (self.height, self.width)

    @classmethod
    def covering(cls, rows: np.ndarray, cols: np.ndarray, spec: GridSpec) -> CellWindow:
        """The smallest window holding every ``(rows, cols)`` cell, clipped to ``spec``.

        An empty window (zero height or width) results when no cell lies inside ``spec``.
        """
        row0 = max(int(rows.min()), 0)
        col0 = max(int(cols.min()), 0)
        row1 = min(int(rows.max()) + 1, spec.height)
        col1 = min(int(cols.max()) + 1, spec.width)
        return cls(row0, col0, max(row1 - row0, 0), max(col1 - col0, 0))


@dataclass(frozen=True, slots=True)
class BeamMasks:
    """Per-scan cell sets of a window, as boolean masks.

    Attributes
    ----------
    free : (h, w) bool
        Cells some beam passed through (or, for a beam without a return, ended in) and in
        which no beam of the scan ended with a return.
    hit : (h, w) bool
        End cells of the beams that returned.
    """

    free: np.ndarray
    hit: np.ndarray


@dataclass(frozen=True, slots=True)
class BeamCells:
    """Per-scan cell sets as unique flat indices ``row * spec.width + col`` (int64, ascending)."""

    free_flat: np.ndarray
    hit_flat: np.ndarray


def _clip_to_box(
    u0: np.ndarray, v0: np.ndarray, u1: np.ndarray, v1: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, ...]:
    """Liang-Barsky clip of segments (cell coordinates) to ``[0, width) x [0, height)``.

    Returns the clipped ``u0, v0, u1, v1``, the mask of segments that keep a piece, and the
    mask of kept segments whose end point was not cut off.
    """
    du, dv = u1 - u0, v1 - v0
    # A hair inside the far edges so floor() of a clipped point stays a valid index.
    u_high = width * (1.0 - 1e-12)
    v_high = height * (1.0 - 1e-12)
    t0 = np.zeros_like(u0)
    t1 = np.ones_like(u0)
    keep = np.ones(u0.shape, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for delta, low_gap, high_gap in ((du, u0, u_high - u0), (dv, v0, v_high - v0)):
            parallel = delta == 0.0
            keep &= ~(parallel & ((low_gap < 0.0) | (high_gap < 0.0)))
            t_low = -low_gap / delta
            t_high = high_gap / delta
            t_enter = np.where(parallel, -np.inf, np.minimum(t_low, t_high))
            t_exit = np.where(parallel, np.inf, np.maximum(t_low, t_high))
            np.maximum(t0, t_enter, out=t0)
            np.minimum(t1, t_exit, out=t1)
    keep &= t0 <= t1
    end_kept = keep & (t1 >= 1.0)
    return (
        np.clip(u0 + t0 * du, 0.0, u_high),
        np.clip(v0 + t0 * dv, 0.0, v_high),
        np.clip(u0 + t1 * du, 0.0, u_high),
        np.clip(v0 + t1 * dv, 0.0, v_high),
        keep,
        end_kept,
    )


@numba.njit(
    "int64[:](float64[:], float64[:], float64[:], float64[:], int64)",
    cache=True,
    nogil=True,
)
def _visited_kernel(u0, v0, u1, v1, width):  # pragma: no cover - compiled
    n = u0.size
    total = n
    for i in range(n):
        total += abs(int(math.floor(u1[i]) - math.floor(u0[i])))
        total += abs(int(math.floor(v1[i]) - math.floor(v0[i])))
    out = np.empty(total, dtype=np.int64)
    for i in range(n):
        out[i] = np.int64(math.floor(v0[i]) * width + math.floor(u0[i]))
    at = n
    # half 0 walks the x lines (along u, across v), half 1 the y lines (along v, across u)
    for half in range(2):
        along_stride = 1.0 if half == 0 else float(width)
        across_stride = float(width) if half == 0 else 1.0
        for i in range(n):
            if half == 0:
                along0, along1, across0, across1 = u0[i], u1[i], v0[i], v1[i]
            else:
                along0, along1, across0, across1 = v0[i], v1[i], u0[i], u1[i]
            cell0 = math.floor(along0)
            cell_delta = math.floor(along1) - cell0
            count = int(abs(cell_delta))
            if count == 0:
                continue
            step = 1.0 if cell_delta > 0.0 else -1.0
            slope = (across1 - across0) / (along1 - along0)
            rate = step * slope
            nudge = _CORNER_NUDGE * (1.0 if rate > 0.0 else (-1.0 if rate < 0.0 else 0.0))
            ahead = 1.0 if step > 0.0 else 0.0
            offset = across0 + (cell0 + ahead - step - along0) * slope + nudge
            low = min(math.floor(across0), math.floor(across1))
            high = max(math.floor(across0), math.floor(across1))
            along_step = step * along_stride
            base = cell0 * along_stride
            for k in range(1, count + 1):
                across = math.floor(offset + k * rate)
                across = min(max(across, low), high)
                out[at] = np.int64(across * across_stride + k * along_step + base)
                at += 1
    return out


def _visited_flat(
    u0: np.ndarray, v0: np.ndarray, u1: np.ndarray, v1: np.ndarray, width: int
) -> np.ndarray:
    """Flat indices ``row * width + col`` of every cell each segment visits (with repeats).

    Coordinates are in cells (``(x - origin_x) / resolution`` etc.) and must lie inside the
    grid. Each segment contributes its start cell, then one "half" per axis whose grid lines
    it crosses: crossing ``k`` (1-based) of a half enters cell ``along0 + k * step`` at
    row/column ``floor(across at that line)``, computed in closed form (no stepping state),
    so every crossing is independent of the others.

    Returns
    -------
    (M,) int64
        The start cells of all segments, then the x-line crossings, then the y-line ones.
    """
    as_cells = [np.ascontiguousarray(a, dtype=np.float64) for a in (u0, v0, u1, v1)]
    return _visited_kernel(*as_cells, int(width))


def _local_segments(
    spec: GridSpec, window: CellWindow, start_xy: np.ndarray, end_xy: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Segments in window-local cell coordinates, clipped to the window when needed.

    Returns ``u0, v0, u1, v1`` and the per-input-segment masks ``kept`` and ``end_kept``.
    """
    end_xy = np.asarray(end_xy, dtype=np.float64).reshape(-1, 2)
    start_xy = np.broadcast_to(np.asarray(start_xy, dtype=np.float64), end_xy.shape)
    res = spec.resolution
    u0 = (start_xy[:, 0] - spec.origin_x) / res - window.col0
    v0 = (start_xy[:, 1] - spec.origin_y) / res - window.row0
    u1 = (end_xy[:, 0] - spec.origin_x) / res - window.col0
    v1 = (end_xy[:, 1] - spec.origin_y) / res - window.row0
    inside = (
        min(u0.min(initial=0.0), u1.min(initial=0.0)) >= 0.0
        and min(v0.min(initial=0.0), v1.min(initial=0.0)) >= 0.0
        and max(np.floor(u0).max(initial=0.0), np.floor(u1).max(initial=0.0)) < window.width
        and max(np.floor(v0).max(initial=0.0), np.floor(v1).max(initial=0.0)) < window.height
    )
    if inside:
        everything = np.ones(u0.shape, dtype=bool)
        return u0, v0, u1, v1, everything, everything
    u0, v0, u1, v1, kept, end_kept = _clip_to_box(u0, v0, u1, v1, window.width, window.height)
    return u0[kept], v0[kept], u1[kept], v1[kept], kept, end_kept


def traverse(
    spec: GridSpec, start_xy: np.ndarray, end_xy: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every cell the segments visit inside ``spec``, with repeats (start and end cells included).

    Parameters
    ----------
    spec : GridSpec
        Grid geometry; segments are clipped to it.
    start_xy : (2,) or (N, 2) float, m
        Segment starts (broadcast against ``end_xy``).
    end_xy : (N, 2) float, m
        Segment ends.

    Returns
    -------
    rows, cols : (M,) int64
        Visited cells; an unclipped segment contributes ``1 + |d_col| + |d_row|`` of them.
    """
    window = CellWindow(0, 0, spec.height, spec.width)
    u0, v0, u1, v1, _, _ = _local_segments(spec, window, start_xy, end_xy)
    flat = _visited_flat(u0, v0, u1, v1, spec.width)
    return np.divmod(flat, spec.width)


def _end_flat(u1: np.ndarray, v1: np.ndarray, width: int) -> np.ndarray:
    """Flat indices of the cells holding the (in-grid) points ``(u1, v1)`` in cell units."""
    return (np.floor(v1) * width + np.floor(u1)).astype(np.int64)


def beam_masks(
    spec: GridSpec,
    start_xy: np.ndarray,
    end_xy: np.ndarray,
    hit: np.ndarray,
    *,
    window: CellWindow | None = None,
) -> BeamMasks:
    """Free and hit cells of one scan as boolean masks over a window of the grid.

    Parameters
    ----------
    spec : GridSpec
        Grid geometry.
    start_xy : (2,) or (N, 2) float, m
        Beam starts (the sensor position, or per-beam starts).
    end_xy : (N, 2) float, m
        Beam ends: the return point for hits, the end of the cleared stretch otherwise.
    hit : (N,) bool
        Whether the beam's end cell is an obstacle (marked, never cleared).
    window : CellWindow, optional
        Region of ``spec`` to work in; beams are clipped to it and a hit whose end falls
        outside is dropped. Default: the whole grid.

    Returns
    -------
    BeamMasks
        ``free`` and ``hit`` masks of shape ``window.shape``, disjoint.
    """
    if window is None:
        window = CellWindow(0, 0, spec.height, spec.width)
    size = window.height * window.width
    free = np.zeros(size, dtype=bool)
    hit_mask = np.zeros(size, dtype=bool)
    if size == 0 or len(end_xy) == 0:
        return BeamMasks(free.reshape(window.shape), hit_mask.reshape(window.shape))
    u0, v0, u1, v1, kept, end_kept = _local_segments(spec, window, start_xy, end_xy)
    free[_visited_flat(u0, v0, u1, v1, window.width)] = True
    hit_kept = (np.asarray(hit, dtype=bool) & end_kept)[kept]
    hit_mask[_end_flat(u1[hit_kept], v1[hit_kept], window.width)] = True
    free &= ~hit_mask
    return BeamMasks(free.reshape(window.shape), hit_mask.reshape(window.shape))


def beam_cells(
    spec: GridSpec,
    start_xy: np.ndarray,
    end_xy: np.ndarray,
    hit: np.ndarray,
    *,
    dedupe: str = "mask",
) -> BeamCells:
    """Free and hit cells of one scan as unique flat indices into ``spec``'s grid.

    Parameters are as for :func:`beam_masks`; cells outside ``spec`` are dropped.
    ``dedupe`` selects ``"mask"`` (boolean scratch grid) or ``"unique"`` (``np.unique``);
    both give identical results, the bench compares their speed.

    Returns
    -------
    BeamCells
        Disjoint, ascending ``free_flat`` and ``hit_flat`` (int64).
    """
    if dedupe == "mask":
        masks = beam_masks(spec, start_xy, end_xy, hit)
        return BeamCells(np.flatnonzero(masks.free), np.flatnonzero(masks.hit))
    if dedupe != "unique":
        raise ValueError(f"dedupe must be 'mask' or 'unique', got {dedupe!r}")
    window = CellWindow(0, 0, spec.height, spec.width)
    u0, v0, u1, v1, kept, end_kept = _local_segments(spec, window, start_xy, end_xy)
    hit_kept = (np.asarray(hit, dtype=bool) & end_kept)[kept]
    hit_flat = np.unique(_end_flat(u1[hit_kept], v1[hit_kept], spec.width))
    visited = np.unique(_visited_flat(u0, v0, u1, v1, spec.width))
    free_flat = visited[~np.isin(visited, hit_flat, assume_unique=True)]
    return BeamCells(free_flat, hit_flat)
