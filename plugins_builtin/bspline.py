"""The `bspline` path smoother: a clamped cubic B-spline over the planned path (eq. 1-2).

The design report's curve ``C(t) = sum_i N_i,r(t) P_i`` takes its control points ``P_i`` from
the planner's path, resampled every ``control_spacing_m``; the basis ``N_i,r`` (de Boor-Cox) is
scipy's :class:`~scipy.interpolate.BSpline`, with chord-length knots so the curve parameter
follows arc length. A cubic B-spline stays inside the convex hull of each four consecutive
control points, so it cuts the grid path's corners by a bounded amount. Where that would bring
the robot centre into inscribed or lethal cost, control points are added there from the raw
path (halving the spacing, up to the raw path's own sampling), which pulls the curve back onto
it; a curve that still clips gives way to the raw path.

Curvature: a wider control spacing gives a smoother curve. The spacings ``2x``, ``1.5x`` and
``1x control_spacing_m`` are tried in turn and the first whose curve is clear of obstacles and
no more curved than ``max_curvature`` is kept; when none is, the curve of the finest spacing is
repaired as above and its curvature reported.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.interpolate import BSpline

from fleetd.core.navigation.path import cumulative_length, resample_polyline
from fleetd.core.planning.smoothing import SmoothResult, blocked_samples, curvature
from fleetd.plugins.markers import hookimpl
from fleetd.plugins.options import checked_options

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap

_DEFAULTS: dict[str, float] = {
    "control_spacing_m": 0.25,
    "sample_spacing_m": 0.025,
    "max_curvature": 4.0,
}
_SPACING_FACTORS = (2.0, 1.5, 1.0)
_REPAIR_ROUNDS = 5
_DEGREE = 3


def _spline_through(controls: np.ndarray) -> BSpline:
    """Clamped B-spline (degree <= 3) with chord-length averaged knots over ``controls``."""
    degree = min(_DEGREE, len(controls) - 1)
    chord = cumulative_length(controls)
    u = chord / chord[-1]
    interior = [u[j : j + degree].mean() for j in range(1, len(controls) - degree)]
    knots = np.concatenate((np.zeros(degree + 1), interior, np.ones(degree + 1)))
    return BSpline(knots, controls, degree)


class BSplineSmoother:
    """Path smoother ``bspline``.

    Parameters
    ----------
    options : Mapping[str, Any], optional
        Plugin options (``[plugins.bspline]``):

        ``control_spacing_m`` : float, default 0.25
            Distance between control points taken from the raw path, m.
        ``sample_spacing_m`` : float, default 0.025
            Spacing of the returned path's points and of the obstacle checks, m.
        ``max_curvature`` : float, default 4.0
            Curvature bound the smoothest acceptable curve must keep, 1/m (4.0: radius 0.25 m).

    Raises
    ------
    ValueError
        On an unknown option key or a value that is not a positive number.
    """

    name = "bspline"

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = checked_options("bspline", options, _DEFAULTS)
        settings = {**_DEFAULTS, **options}
        for key, value in settings.items():
            if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
                raise ValueError(f"bspline: {key} must be a positive number, got {value!r}")
        self.control_spacing_m = float(settings["control_spacing_m"])
        self.sample_spacing_m = float(settings["sample_spacing_m"])
        self.max_curvature = float(settings["max_curvature"])

    def smooth(self, path_xy: np.ndarray, costmap: Costmap) -> SmoothResult:
        """Smooth a planned ``(N, 2)`` world path (m) on ``costmap``; both ends are kept."""
        raw = np.asarray(path_xy, dtype=np.float64)
        dense = resample_polyline(raw, self.sample_spacing_m)
        if len(raw) < 3 or len(dense) < 4:
            return SmoothResult(raw, 0.0, 0.0, "too short to smooth")
        # a curve sample is clipping when blocked where the raw path at the same arc is not
        # (a start inside inflation must not veto smoothing the whole path)
        raw_blocked = blocked_samples(dense, costmap)
        step_samples = self.control_spacing_m / self.sample_spacing_m
        chosen = None
        for factor in _SPACING_FACTORS:
            stride = max(1, round(step_samples * factor))
            keep = _uniform_controls(len(dense), stride)
            points, kappa, clipping = self._evaluate(dense, keep, raw_blocked, costmap)
            if not clipping.any() and kappa.max(initial=0.0) <= self.max_curvature:
                return SmoothResult(
                    points, 0.0, float(kappa.max(initial=0.0)), f"control spacing x{factor}"
                )
            chosen = (stride, keep, points, kappa, clipping)
        assert chosen is not None
        if not chosen[-1].any():
            tightest = float(chosen[-2].max(initial=0.0))
            return SmoothResult(
                chosen[2],
                0.0,
                tightest,
                f"tightest turn {tightest:.1f} 1/m exceeds max_curvature {self.max_curvature}: "
                "no room for a wider curve",
            )
        return self._repair(dense, raw_blocked, costmap, *chosen)

    def _evaluate(
        self, dense: np.ndarray, keep: np.ndarray, raw_blocked: np.ndarray, costmap: Costmap
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Curve samples, their curvature (1/m) and which of them clip, for control subset."""
        spline = _spline_through(dense[keep])
        u = np.linspace(0.0, 1.0, len(dense))
        points = spline(u)
        if spline.k < 2:  # two control points: a straight segment
            kappa = np.zeros(len(u))
        else:
            kappa = curvature(spline.derivative(1)(u), spline.derivative(2)(u))
        clipping = blocked_samples(points, costmap) & ~_near(raw_blocked, 2)
        return points, kappa, clipping

    def _repair(
        self,
        dense: np.ndarray,
        raw_blocked: np.ndarray,
        costmap: Costmap,
        stride: int,
        keep: np.ndarray,
        points: np.ndarray,
        kappa: np.ndarray,
        clipping: np.ndarray,
    ) -> SmoothResult:
        """Add raw-path control points around clipping samples, halving their spacing."""
        pulled = np.zeros(len(dense), dtype=bool)
        for _ in range(_REPAIR_ROUNDS):
            if not clipping.any():
                break
            stride = max(1, stride // 2)
            window = _near(clipping, 2 * stride + 2)
            pulled |= window
            extra = np.flatnonzero(window)[::stride]
            keep = np.union1d(keep, extra)
            points, kappa, clipping = self._evaluate(dense, keep, raw_blocked, costmap)
        if clipping.any():
            return SmoothResult(
                dense, 1.0, 0.0, "every smoothing clipped an obstacle: the raw path is kept"
            )
        free = ~pulled
        fraction = float(pulled.mean())
        return SmoothResult(
            points,
            fraction,
            float(kappa[free].max(initial=0.0)),
            f"pulled back to the raw path on {100 * fraction:.0f} % of its length",
        )


def _uniform_controls(count: int, stride: int) -> np.ndarray:
    """Indices ``0, stride, 2*stride, ...`` ending at ``count - 1``.

    A last regular index closer than half a stride to the end is moved onto it: two nearly
    coincident control points would bend the curve into a hook there.
    """
    indices = np.arange(0, count, stride)
    if len(indices) > 1 and count - 1 - indices[-1] < stride / 2:
        indices[-1] = count - 1
        return indices
    return np.append(indices, count - 1) if indices[-1] != count - 1 else indices


def _near(mask: np.ndarray, radius: int) -> np.ndarray:
    """``mask`` dilated by ``radius`` samples along the path."""
    if radius <= 0 or not mask.any():
        return mask.copy()
    # "full" then centred: mode="same" returns the kernel's length when it is the longer one
    dilated = np.convolve(mask, np.ones(2 * radius + 1), mode="full")
    return dilated[radius : radius + len(mask)] > 0


@hookimpl
def fleetd_register_smoothers(register):
    """Register the `bspline` smoother."""
    register("bspline", BSplineSmoother)
