"""A lower bound on the time a fleet needs to observe every reachable free cell of a world.

Two things limit how fast ``N`` robots with a sensor of range ``r`` driving at most ``v`` can
map an area ``A`` (the coverage reference cells):

* sweep: at the start the fleet sees at most ``N * pi * r**2``; afterwards a robot observes at
  most a strip of width ``2 r`` per metre driven, so the rest takes at least
  ``(A - N * pi * r**2) / (N * 2 r * v)``;
* travel: a cell is observed only once some robot is within ``r`` of it, so the cell farthest
  (geodesically, through free space) from its nearest start needs at least
  ``(d_max - r) / v``.

Both terms are clipped at 0 and the bound is their maximum. Geodesic distances come from the
8-connected Dijkstra field of :func:`fleetd.core.planning.gridsearch.dijkstra_field` (cost weight
0, metres) over the ground-truth free cells, from every start at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fleetd.core.costmap.values import FREE_SPACE, LETHAL_OBSTACLE
from fleetd.core.grid import GridSpec
from fleetd.core.planning.gridsearch import dijkstra_field


@dataclass(frozen=True, slots=True)
class LowerBound:
    """The exploration time lower bound of one fleet configuration.

    Attributes
    ----------
    robots : int
        Fleet size ``N``.
    area_m2 : float
        Area of the coverage reference cells ``A``, m^2.
    farthest_m : float
        Largest geodesic distance (m) from a reference cell to its nearest start.
    sweep_s : float
        ``max(0, (A - N pi r^2) / (N 2 r v))``, s.
    travel_s : float
        ``max(0, (farthest_m - r) / v)``, s.
    unreached_cells : int
        Reference cells the Dijkstra field does not reach (joined to the rest only through a
        diagonal corner, which the search does not cut); they are left out of ``farthest_m``,
        which keeps the bound a lower bound.
    """

    robots: int
    area_m2: float
    farthest_m: float
    sweep_s: float
    travel_s: float
    unreached_cells: int

    @property
    def bound_s(self) -> float:
        """``max(sweep_s, travel_s)``, s."""
        return max(self.sweep_s, self.travel_s)


def sweep_time_s(area_m2: float, robots: int, sensor_range_m: float, speed_mps: float) -> float:
    """Time (s) ``robots`` sensors of range ``sensor_range_m`` need to sweep ``area_m2``.

    ``max(0, (A - N pi r^2) / (N 2 r v))``: the first scans see a disc each, then every robot
    adds at most a ``2 r`` wide strip per metre driven.
    """
    _check_fleet(robots, sensor_range_m, speed_mps)
    if area_m2 < 0.0:
        raise ValueError(f"area_m2 must be >= 0 m^2, got {area_m2}")
    unseen_m2 = area_m2 - robots * math.pi * sensor_range_m**2
    return max(0.0, unseen_m2 / (robots * 2.0 * sensor_range_m * speed_mps))


def travel_time_s(farthest_m: float, sensor_range_m: float, speed_mps: float) -> float:
    """Time (s) to come within ``sensor_range_m`` of a cell ``farthest_m`` away: ``(d - r) / v``."""
    _check_fleet(1, sensor_range_m, speed_mps)
    if not farthest_m >= 0.0:
        raise ValueError(f"farthest_m must be a distance >= 0 m, got {farthest_m}")
    return max(0.0, (farthest_m - sensor_range_m) / speed_mps)


def geodesic_distance_m(
    free: np.ndarray, spec: GridSpec, starts_xy: list[tuple[float, float]]
) -> np.ndarray:
    """Geodesic distance (m) through free cells from the nearest start to every cell.

    Parameters
    ----------
    free : (H, W) bool
        Ground-truth free cells.
    spec : GridSpec
        Geometry of ``free``.
    starts_xy : list of (float, float)
        Start positions, m (at least one, inside the grid).

    Returns
    -------
    (H, W) float64
        Metres along 8-connected moves between free cells (no corner cutting); 0 at the start
        cells, ``inf`` on non-free cells and free cells no start reaches.
    """
    free = np.asarray(free, dtype=bool)
    if free.shape != spec.shape:
        raise ValueError(f"free has shape {free.shape} but spec.shape is {spec.shape}")
    starts = np.asarray(starts_xy, dtype=np.float64).reshape(-1, 2)
    if len(starts) == 0:
        raise ValueError("starts_xy must hold at least one (x, y) start, got none")
    rows, cols = spec.world_to_cell(starts[:, 0], starts[:, 1])
    sources_rc = np.column_stack((rows, cols)).astype(np.int64)
    cost = np.where(free, FREE_SPACE, LETHAL_OBSTACLE).astype(np.uint8)
    distance_m = dijkstra_field(cost, sources_rc, spec.resolution, cost_weight=0.0)
    # a start cell is a source whatever its class; it is no free space to observe unless free
    distance_m[~free] = np.inf
    return distance_m


def exploration_lower_bound(
    free: np.ndarray,
    reference: np.ndarray,
    spec: GridSpec,
    starts_xy: list[tuple[float, float]],
    *,
    sensor_range_m: float,
    speed_mps: float,
) -> LowerBound:
    """The sweep and travel lower bounds for a fleet starting at ``starts_xy``.

    Parameters
    ----------
    free : (H, W) bool
        Ground-truth free cells (the space geodesic distances run through).
    reference : (H, W) bool
        The cells that count for coverage
        (:func:`fleetd.core.world.reachability.reachable_free_mask`); ``A`` is their area.
    spec : GridSpec
        Geometry of both grids.
    starts_xy : list of (float, float)
        One start position per robot, m; ``N = len(starts_xy)``.
    sensor_range_m : float
        Sensor range ``r``, m (> 0).
    speed_mps : float
        Top linear speed ``v``, m/s (> 0).

    Returns
    -------
    LowerBound
    """
    reference = np.asarray(reference, dtype=bool)
    if reference.shape != spec.shape:
        raise ValueError(f"reference has shape {reference.shape} but spec.shape is {spec.shape}")
    if not reference.any():
        raise ValueError("the reference holds no cell: nothing to explore")
    robots = len(starts_xy)
    _check_fleet(robots, sensor_range_m, speed_mps)
    area_m2 = float(np.count_nonzero(reference)) * spec.resolution**2
    distance_m = geodesic_distance_m(free, spec, starts_xy)[reference]
    reached = np.isfinite(distance_m)
    farthest_m = float(distance_m[reached].max()) if reached.any() else 0.0
    return LowerBound(
        robots=robots,
        area_m2=area_m2,
        farthest_m=farthest_m,
        sweep_s=sweep_time_s(area_m2, robots, sensor_range_m, speed_mps),
        travel_s=travel_time_s(farthest_m, sensor_range_m, speed_mps),
        unreached_cells=int(np.count_nonzero(~reached)),
    )


def _check_fleet(robots: int, sensor_range_m: float, speed_mps: float) -> None:
    if robots < 1:
        raise ValueError(f"robots must be >= 1, got {robots}")
    if not sensor_range_m > 0.0:
        raise ValueError(f"sensor_range_m must be > 0 m, got {sensor_range_m}")
    if not speed_mps > 0.0:
        raise ValueError(f"speed_mps must be > 0 m/s, got {speed_mps}")
