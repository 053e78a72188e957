"""Moving obstacles: seeded patrol routes through free space, and motion along them."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage
from scipy.spatial.distance import cdist

from fleetd.core.costmap.values import Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.navigation.path import cumulative_length, resample_polyline
from fleetd.core.planning.distance_field import DistanceField

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.core.world.occupancy_map import OccupancyMap

_MIN_ROUTE_M = 3.0
_MAX_ROUTE_M = 12.0
_TRIES = 200


def patrol_routes(
    world: OccupancyMap,
    count: int,
    radius_m: float,
    rng: np.random.Generator,
    keep_clear_xy: Sequence[tuple[float, float]] = (),
    keep_clear_m: float = 1.0,
) -> list[np.ndarray]:
    """Routes for ``count`` moving obstacles: geodesic paths between two random free places.

    Parameters
    ----------
    world : OccupancyMap
        Ground truth.
    count : int
        Number of routes.
    radius_m : float
        Obstacle radius; routes keep this plus 0.1 m from walls, m.
    rng : numpy.random.Generator
        Source of every random choice (seeded from config).
    keep_clear_xy : list of (float, float)
        Places (robot starts) a route must not begin or end within ``keep_clear_m`` of.
    keep_clear_m : float
        See above, m.

    Returns
    -------
    list of (N, 2) float64, m
        World-frame polylines, sampled every 0.1 m, each 3 to 12 m long. Fewer than ``count``
        when the free space has no room for more.
    """
    spec = world.spec
    clearance = ndimage.distance_transform_edt(world.free_mask()) * spec.resolution
    roomy = clearance > radius_m + 0.1
    rows, cols = np.nonzero(roomy)
    if len(rows) == 0 or count <= 0:
        return []
    cost = np.where(roomy, 0, 254).astype(np.uint8)
    costmap = Costmap(cost, spec, unknown_traversable=False)
    x, y = spec.cell_to_world(rows, cols)
    places = np.column_stack((x, y))
    if keep_clear_xy:
        clear = np.asarray(keep_clear_xy, dtype=np.float64).reshape(-1, 2)
        places = places[cdist(places, clear).min(axis=1) > keep_clear_m]
    routes: list[np.ndarray] = []
    for _ in range(_TRIES):
        if len(routes) == count or len(places) < 2:
            break
        start = places[rng.integers(len(places))]
        field = DistanceField.compute(costmap, start[None, :])
        distance = field.at(places)
        fits = np.flatnonzero((distance >= _MIN_ROUTE_M) & (distance <= _MAX_ROUTE_M))
        if len(fits) == 0:
            continue
        end = places[fits[rng.integers(len(fits))]]
        path = field.path_to(float(end[0]), float(end[1]))
        if len(path) >= 2:
            routes.append(resample_polyline(path, 0.1))
    return routes


class Patrol:
    """Back-and-forth motion along a route at constant speed, pausing when told to.

    Parameters
    ----------
    route_xy : (N, 2) float64, m
        The route (N >= 2).
    speed_mps : float
        Travel speed, m/s.
    """

    def __init__(self, route_xy: np.ndarray, speed_mps: float) -> None:
        route = np.asarray(route_xy, dtype=np.float64)
        if len(route) < 2:
            raise ValueError(f"a patrol route needs at least 2 points, got {len(route)}")
        if not speed_mps > 0.0:
            raise ValueError(f"patrol speed must be > 0 m/s, got {speed_mps}")
        self.route = route
        self.speed_mps = speed_mps
        self._arc = cumulative_length(route)
        self._s = 0.0
        self._direction = 1.0

    @property
    def length_m(self) -> float:
        """Route length, m."""
        return float(self._arc[-1])

    @property
    def pose(self) -> Pose2D:
        """Where the obstacle is, heading along its direction of travel."""
        x = float(np.interp(self._s, self._arc, self.route[:, 0]))
        y = float(np.interp(self._s, self._arc, self.route[:, 1]))
        segment = int(np.clip(np.searchsorted(self._arc, self._s), 1, len(self.route) - 1))
        d_x, d_y = self.route[segment] - self.route[segment - 1]
        heading = math.atan2(d_y, d_x) + (0.0 if self._direction > 0 else math.pi)
        return Pose2D(x, y, heading)

    def advance(self, dt_s: float, blocked: bool = False) -> Pose2D:
        """Move ``dt_s`` seconds along the route (not at all when ``blocked``); turn at the ends."""
        if not blocked:
            self._s += self._direction * self.speed_mps * dt_s
            if self._s >= self.length_m:
                self._s, self._direction = 2.0 * self.length_m - self._s, -1.0
            elif self._s <= 0.0:
                self._s, self._direction = -self._s, 1.0
            self._s = min(max(self._s, 0.0), self.length_m)
        return self.pose
