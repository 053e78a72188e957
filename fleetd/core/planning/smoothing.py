"""The path-smoother Protocol, its result, and the costmap check every smoother shares."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from fleetd.core.costmap.values import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap


@dataclass(frozen=True, slots=True)
class SmoothResult:
    """A smoothed path and how much of it had to stay as planned.

    Attributes
    ----------
    path_xy : (N, 2) float64, m
        The path to follow, from the raw path's start to its end. Stored read-only.
    raw_fraction : float
        Share of the path length where smoothing would have clipped an obstacle and the raw
        path (or one pulled back to it) was kept, in [0, 1].
    max_curvature : float
        Largest curvature along ``path_xy``'s smoothed parts, 1/m.
    message : str
        What was done, for logs.
    """

    path_xy: np.ndarray
    raw_fraction: float
    max_curvature: float
    message: str

    def __post_init__(self) -> None:
        path = np.array(self.path_xy, dtype=np.float64)
        path.flags.writeable = False
        object.__setattr__(self, "path_xy", path)


@runtime_checkable
class PathSmoother(Protocol):
    """A path smoother: a planner's path and the costmap in, a :class:`SmoothResult` out.

    Every smoother plugin is built by a factory taking one options mapping. It keeps both ends
    of the path, never returns a path that crosses a cell :func:`blocked_samples` flags when
    the raw path did not, and falls back to the raw path rather than fail.
    """

    name: str

    def smooth(self, path_xy: np.ndarray, costmap: Costmap) -> SmoothResult:
        """Smooth a ``(N, 2)`` world path (m) planned on ``costmap``."""
        ...


def blocked_samples(points_xy: np.ndarray, costmap: Costmap) -> np.ndarray:
    """Which points of a path a robot centre must not occupy.

    Parameters
    ----------
    points_xy : (N, 2) float64, m
        World points.
    costmap : Costmap
        The costmap the path is for.

    Returns
    -------
    (N,) bool
        True outside the map and where the planning cost (unknown cells resolved as planners
        resolve them) is INSCRIBED_INFLATED_OBSTACLE or worse.
    """
    row, col = costmap.spec.world_to_cell(points_xy[:, 0], points_xy[:, 1])
    inside = costmap.spec.contains(row, col)
    blocked = ~inside
    cost = costmap.cost[row[inside], col[inside]].astype(np.int32)
    unknown = cost == NO_INFORMATION
    cost[unknown] = costmap.unknown_cost if costmap.unknown_traversable else LETHAL_OBSTACLE
    blocked[inside] = cost >= INSCRIBED_INFLATED_OBSTACLE
    return blocked


def curvature(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Curvature of a planar curve from its derivatives.

    Parameters
    ----------
    first, second : (N, 2) float64
        First and second derivatives of (x, y) with respect to any parameter.

    Returns
    -------
    (N,) float64, 1/m
        ``|x'y'' - y'x''| / (x'^2 + y'^2)^1.5``; ``inf`` where the speed is zero.
    """
    cross = np.abs(first[:, 0] * second[:, 1] - first[:, 1] * second[:, 0])
    speed_cubed = np.hypot(first[:, 0], first[:, 1]) ** 3
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(speed_cubed > 1e-12, cross / speed_cubed, np.inf)
