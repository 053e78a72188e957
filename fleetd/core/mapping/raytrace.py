"""Exact grid traversal of laser beams: which cells each beam crosses and ends in.

A beam from ``start`` to ``end`` visits exactly the cells an Amanatides-Woo traversal visits:
the start cell, then one new cell per vertical grid line crossed and one per horizontal grid
line crossed, ``1 + |d_col| + |d_row|`` cells in all. The visiting order does not matter for an
occupancy update, so each crossing is computed in closed form (x-line crossing ``i`` enters
column ``col0 + (i + 1) * step_x`` at the row the beam has at that line; likewise for y-lines),
independent of the others. Where a beam passes exactly through a cell corner it goes on
diagonally and visits the cell beyond the corner twice instead of one of the two cells it only
touches (a stepping traversal picks one of those).

A scan's update is one compiled (numba) pass (:func:`beam_codes`): the beams in the cells of a
window, clipped to it when one leaves it, the end cells of the returns, then every cell the
beams cross, into one code per cell. Per scan every cell is counted once (the code array is the
dedupe; the bench measures a boolean scratch mask against ``np.unique``), and a cell in which
some beam ended with a return is never also cleared by another beam of the same scan.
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
from fleetd.core.grid_kernels import cell_of

RETURN_NUDGE_M = 1e-4
"""How far past a measured return its end point is placed, m.

A simulated laser that hits a wall built on cell boundaries returns a point exactly on the
boundary, which ``floor`` assigns to the free cell in front of the wall for beams travelling
towards -x or -y. Pushing the point a tenth of a millimetre along the beam puts it in the
obstacle cell it touched; for surfaces off the cell boundaries it changes nothing measurable.
"""

_CORNER_NUDGE = 1e-9
"""Cells; see :func:`_segment_cells`."""

FREE_CODE = 1
"""In :func:`beam_codes`: a cell some beam passed through and no beam of the scan ended in."""
HIT_CODE = 2
"""In :func:`beam_codes`: a cell a returning beam ended in."""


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


@numba.njit(cache=True, nogil=True)
def _segment_cells(u0, v0, u1, v1, width, out, at):  # pragma: no cover - compiled
    """Write the flat indices of the cells one in-grid segment visits to ``out[at:]``.

    The start cell, then one "half" per axis whose grid lines the segment crosses: crossing
    ``k`` (1-based) of a half enters cell ``along0 + k * step`` at row/column
    ``floor(across at that line)``, in closed form. Returns the index after the last one
    written (``at + 1 + |d_col| + |d_row|``).
    """
    out[at] = np.int64(math.floor(v0) * width + math.floor(u0))
    at += 1
    # half 0 walks the x lines (along u, across v), half 1 the y lines (along v, across u)
    for half in range(2):
        along_stride = 1.0 if half == 0 else float(width)
        across_stride = float(width) if half == 0 else 1.0
        if half == 0:
            along0, along1, across0, across1 = u0, u1, v0, v1
        else:
            along0, along1, across0, across1 = v0, v1, u0, u1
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
    return at


@numba.njit(cache=True, nogil=True)
def _segment_cell_count(u0, v0, u1, v1):  # pragma: no cover - compiled
    """How many cells :func:`_segment_cells` writes for one segment."""
    return 1 + abs(int(math.floor(u1) - math.floor(u0))) + abs(int(math.floor(v1) - math.floor(v0)))


@numba.njit(
    "int64[:](float64[:], float64[:], float64[:], float64[:], int64)",
    cache=True,
    nogil=True,
)
def _visited_kernel(u0, v0, u1, v1, width):  # pragma: no cover - compiled
    total = 0
    for i in range(u0.size):
        total += _segment_cell_count(u0[i], v0[i], u1[i], v1[i])
    out = np.empty(total, dtype=np.int64)
    at = 0
    for i in range(u0.size):
        at = _segment_cells(u0[i], v0[i], u1[i], v1[i], width, out, at)
    return out


@numba.njit(cache=True, nogil=True)
def _clip_segment(u0, v0, u1, v1, width, height):  # pragma: no cover - compiled
    """Liang-Barsky clip of one segment (cell coordinates) to ``[0, width) x [0, height)``.

    Returns the clipped ``u0, v0, u1, v1``, whether a piece is kept, and whether the end
    point was not cut off.
    """
    # A hair inside the far edges so floor() of a clipped point stays a valid index.
    u_high = width * (1.0 - 1e-12)
    v_high = height * (1.0 - 1e-12)
    du, dv = u1 - u0, v1 - v0
    t0, t1 = 0.0, 1.0
    keep = True
    for axis in range(2):
        delta, low_gap, high_gap = (du, u0, u_high - u0) if axis == 0 else (dv, v0, v_high - v0)
        if delta == 0.0:
            if low_gap < 0.0 or high_gap < 0.0:
                keep = False
            continue
        t_low = -low_gap / delta
        t_high = high_gap / delta
        t0 = max(t0, min(t_low, t_high))
        t1 = min(t1, max(t_low, t_high))
    keep = keep and t0 <= t1
    return (
        min(max(u0 + t0 * du, 0.0), u_high),
        min(max(v0 + t0 * dv, 0.0), v_high),
        min(max(u0 + t1 * du, 0.0), u_high),
        min(max(v0 + t1 * dv, 0.0), v_high),
        keep,
        keep and t1 >= 1.0,
    )


@numba.njit(cache=True, nogil=True)
def _window_segments(
    start_xy, end_xy, origin_x, origin_y, resolution, row0, col0, height, width
):  # pragma: no cover - compiled
    """Segments in the cell coordinates of a ``height x width`` window at ``(row0, col0)``,
    clipped to it unless every one lies inside: ``u0, v0, u1, v1, kept, end_kept``."""
    n = end_xy.shape[0]
    u0, v0 = np.empty(n), np.empty(n)
    u1, v1 = np.empty(n), np.empty(n)
    inside = True
    for i in range(n):
        u0[i] = (start_xy[i, 0] - origin_x) / resolution - col0
        v0[i] = (start_xy[i, 1] - origin_y) / resolution - row0
        u1[i] = (end_xy[i, 0] - origin_x) / resolution - col0
        v1[i] = (end_xy[i, 1] - origin_y) / resolution - row0
        for u in (u0[i], u1[i]):
            if not (u >= 0.0 and math.floor(u) < width):
                inside = False
        for v in (v0[i], v1[i]):
            if not (v >= 0.0 and math.floor(v) < height):
                inside = False
    kept = np.ones(n, dtype=np.bool_)
    end_kept = np.ones(n, dtype=np.bool_)
    if not inside:
        for i in range(n):
            u0[i], v0[i], u1[i], v1[i], kept[i], end_kept[i] = _clip_segment(
                u0[i], v0[i], u1[i], v1[i], width, height
            )
    return u0, v0, u1, v1, kept, end_kept


@numba.njit(cache=True, nogil=True)
def codes_kernel(
    start_xy, end_xy, hit, origin_x, origin_y, resolution, row0, col0, height, width
):  # pragma: no cover - compiled
    """:func:`beam_codes` over a ``height x width`` window at ``(row0, col0)``, flat.

    The compiled core, for kernels that trace a scan and use its codes in one call:
    ``start_xy``, ``end_xy`` (N, 2) float64 C-contiguous, ``hit`` (N,) bool; returns
    (height * width,) uint8.
    """
    u0, v0, u1, v1, kept, end_kept = _window_segments(
        start_xy, end_xy, origin_x, origin_y, resolution, row0, col0, height, width
    )
    codes = np.zeros(height * width, dtype=np.uint8)
    longest = 0
    for i in range(end_xy.shape[0]):
        if not kept[i]:
            continue
        longest = max(longest, _segment_cell_count(u0[i], v0[i], u1[i], v1[i]))
        if end_kept[i] and hit[i]:
            codes[np.int64(math.floor(v1[i]) * width + math.floor(u1[i]))] = HIT_CODE
    cells = np.empty(longest, dtype=np.int64)
    for i in range(end_xy.shape[0]):
        if not kept[i]:
            continue
        count = _segment_cells(u0[i], v0[i], u1[i], v1[i], width, cells, 0)
        for k in range(count):
            if codes[cells[k]] == 0:
                codes[cells[k]] = FREE_CODE
    return codes


@numba.njit(cache=True, nogil=True)
def covering_codes(
    start_xy, end_xy, hit, origin_x, origin_y, resolution, grid_height, grid_width
):  # pragma: no cover - compiled
    """:func:`codes_kernel` over the window the segments cover, for kernels that use the codes.

    The window is the smallest block holding every start and end cell, clipped to the
    ``grid_height x grid_width`` grid (:meth:`CellWindow.covering`).

    Returns
    -------
    codes : (height * width,) uint8
        Empty when the window is (no segment, or none inside the grid).
    row0, col0, height, width : int
        The window.
    """
    row_low, col_low, row_high, col_high = grid_height, grid_width, -1, -1
    for i in range(end_xy.shape[0]):
        for xy in (start_xy, end_xy):
            row, col = cell_of(xy[i, 0], xy[i, 1], origin_x, origin_y, resolution)
            row_low, row_high = min(row_low, row), max(row_high, row)
            col_low, col_high = min(col_low, col), max(col_high, col)
    row0, col0 = max(row_low, 0), max(col_low, 0)
    height = max(min(row_high + 1, grid_height) - row0, 0)
    width = max(min(col_high + 1, grid_width) - col0, 0)
    if height == 0 or width == 0:
        return np.zeros(0, dtype=np.uint8), row0, col0, 0, 0
    codes = codes_kernel(
        start_xy, end_xy, hit, origin_x, origin_y, resolution, row0, col0, height, width
    )
    return codes, row0, col0, height, width


def _visited_flat(
    u0: np.ndarray, v0: np.ndarray, u1: np.ndarray, v1: np.ndarray, width: int
) -> np.ndarray:
    """Flat indices ``row * width + col`` of every cell each segment visits (with repeats).

    Coordinates are in cells (``(x - origin_x) / resolution`` etc.) and must lie inside the
    grid. Each segment contributes ``1 + |d_col| + |d_row|`` cells (see :func:`_segment_cells`).

    Returns
    -------
    (M,) int64
        The cells of segment 0, then those of segment 1, and so on.
    """
    as_cells = [np.ascontiguousarray(a, dtype=np.float64) for a in (u0, v0, u1, v1)]
    return _visited_kernel(*as_cells, int(width))


def _segments_xy(start_xy: np.ndarray, end_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(N, 2)`` C-contiguous float64 starts (broadcast) and ends, as the kernels take them."""
    end_xy = np.ascontiguousarray(end_xy, dtype=np.float64).reshape(-1, 2)
    start_xy = np.asarray(start_xy, dtype=np.float64)
    start_xy = np.ascontiguousarray(np.broadcast_to(start_xy, end_xy.shape))
    return start_xy, end_xy


def _window_arguments(
    spec: GridSpec, window: CellWindow
) -> tuple[float, float, float, int, int, int, int]:
    """The grid geometry and window every segment kernel takes after the segments."""
    return (
        float(spec.origin_x),
        float(spec.origin_y),
        float(spec.resolution),
        window.row0,
        window.col0,
        window.height,
        window.width,
    )


def _local_segments(
    spec: GridSpec, window: CellWindow, start_xy: np.ndarray, end_xy: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Segments in window-local cell coordinates, clipped to the window when needed.

    Returns ``u0, v0, u1, v1`` of the segments that keep a piece, and the
    per-input-segment masks ``kept`` and ``end_kept`` (the end point was not cut off).
    """
    u0, v0, u1, v1, kept, end_kept = _window_segments(
        *_segments_xy(start_xy, end_xy), *_window_arguments(spec, window)
    )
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


def beam_codes(
    spec: GridSpec,
    start_xy: np.ndarray,
    end_xy: np.ndarray,
    hit: np.ndarray,
    *,
    window: CellWindow | None = None,
) -> np.ndarray:
    """Free and hit cells of one scan as one code per cell of a window of the grid.

    One compiled pass: beams are expressed in the window's cells, clipped to it when some
    leaves it, the end cells of returns are marked, then the cells every beam visits.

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
    (h, w) uint8
        ``window.shape`` codes: :data:`HIT_CODE` where a returning beam ended,
        :data:`FREE_CODE` where a beam passed (or a beam without a return ended) and none
        ended with a return, 0 elsewhere.
    """
    if window is None:
        window = CellWindow(0, 0, spec.height, spec.width)
    if window.height * window.width == 0 or len(end_xy) == 0:
        return np.zeros(window.shape, dtype=np.uint8)
    start, end = _segments_xy(start_xy, end_xy)
    codes = codes_kernel(
        start, end, np.ascontiguousarray(hit, dtype=np.bool_), *_window_arguments(spec, window)
    )
    return codes.reshape(window.shape)


def beam_masks(
    spec: GridSpec,
    start_xy: np.ndarray,
    end_xy: np.ndarray,
    hit: np.ndarray,
    *,
    window: CellWindow | None = None,
) -> BeamMasks:
    """Free and hit cells of one scan as boolean masks over a window of the grid.

    Parameters are as for :func:`beam_codes`.

    Returns
    -------
    BeamMasks
        ``free`` and ``hit`` masks of shape ``window.shape``, disjoint.
    """
    codes = beam_codes(spec, start_xy, end_xy, hit, window=window)
    return BeamMasks(codes == FREE_CODE, codes == HIT_CODE)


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
    ``dedupe`` selects ``"mask"`` (a code per grid cell) or ``"unique"`` (``np.unique``);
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
