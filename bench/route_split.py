"""A hindsight reference for a fleet's exploration time: one robot's route divided among N.

A single robot that explored a world to 99 % coverage drove a route of length ``L`` in ``T99``
seconds, at a mean speed ``v = L / T99`` that includes its turns and waits. Knowing that route,
``N`` robots leaving the same start could share it: robot ``k`` drives the shortest path
(geodesic, through the ground-truth free cells) to the point where its piece begins, then
follows the route to where the next piece begins. Each point of the route is passed by some
robot, so the fleet sees at least what the single robot saw (the world is static and the
LiDAR sees all round). The makespan of the best such division, divided by ``v``, is the
reference ``split(N)`` in seconds.

It is not a bound. A fleet can beat it: a route planned for one robot turns back out of dead
ends, and a piece of it may carry such a return trip that the robot driving the piece does not
need. And it flatters the fleet: it ignores the robots' meetings in doors and corridors. It
answers the question a lower bound like ``max(sweep, travel)`` is too loose for: how well does a
fleet divide the work of one robot? ``T99(N) / split(N)`` near 1 is as good as sharing the
single robot's route perfectly.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from lower_bound import geodesic_distance_m

from fleetd.core.grid import GridSpec


@dataclass(frozen=True, slots=True)
class RouteSplit:
    """The single robot's route and the makespans of dividing it among fleets.

    Attributes
    ----------
    length_m : float
        Length ``L`` of the route up to T99, m.
    speed_mps : float
        ``L / T99``: the single robot's mean speed, turns and waits included, m/s.
    makespan_s : dict of int to float
        Fleet size ``N`` -> ``split(N)``, s.
    """

    length_m: float
    speed_mps: float
    makespan_s: dict[int, float]


def split_makespan_m(arc_m: np.ndarray, approach_m: np.ndarray, robots: int) -> float:
    """Smallest makespan (m) of ``robots`` robots that share a route from its start.

    Robot 0 starts the route at its start. Every other robot drives ``approach_m[i]`` to the
    route point ``i`` and follows the route from there; the pieces must leave no gap. For a
    makespan ``M`` the best next piece is the one that reaches furthest, ``arc + M - approach``
    over the points already reached, so greedy pieces decide whether ``M`` suffices and a
    bisection finds the smallest ``M`` (to 1e-6 of the route length).

    Parameters
    ----------
    arc_m : (P,) float
        Distance along the route of each point, m, non-decreasing from 0.
    approach_m : (P,) float
        Shortest distance from the start to each point, m (0 at the first point).
    robots : int
        Fleet size, >= 1.

    Returns
    -------
    float
        The makespan, m: the route length for one robot, at least ``length / robots``.
    """
    arc_m = np.asarray(arc_m, dtype=np.float64)
    approach_m = np.asarray(approach_m, dtype=np.float64)
    if arc_m.shape != approach_m.shape or arc_m.ndim != 1 or arc_m.size == 0:
        raise ValueError(
            f"arc_m and approach_m must be equal 1-d arrays, got {arc_m.shape} and "
            f"{approach_m.shape}"
        )
    if robots < 1:
        raise ValueError(f"robots must be >= 1, got {robots}")
    if np.any(np.diff(arc_m) < 0.0) or arc_m[0] != 0.0:
        raise ValueError("arc_m must start at 0 and never decrease")
    length = float(arc_m[-1])
    if robots == 1 or length == 0.0:
        return length
    # the furthest piece end reachable from the first i points, for any makespan, is
    # max(arc - approach) + M: a running maximum makes each greedy step one lookup
    best_offset = np.maximum.accumulate(arc_m - approach_m)

    def reach(makespan: float) -> float:
        end = makespan
        for _ in range(robots - 1):
            reached = int(np.searchsorted(arc_m, end, side="right"))
            end = max(end, float(best_offset[reached - 1]) + makespan)
            if end >= length:
                break
        return end

    low, high = length / robots, length
    while high - low > 1e-6 * length:
        middle = 0.5 * (low + high)
        if reach(middle) >= length:
            high = middle
        else:
            low = middle
    return high


def route_split(
    track_xy: np.ndarray,
    t99_s: float,
    free: np.ndarray,
    spec: GridSpec,
    robots: list[int],
) -> RouteSplit:
    """Divide a single robot's route among fleets of each size in ``robots``.

    Parameters
    ----------
    track_xy : (P, 2) float
        The robot's true positions (m) from its start up to its T99, in time order.
    t99_s : float
        Sim time (s) the route took, > 0.
    free : (H, W) bool
        Ground-truth free cells of the world.
    spec : GridSpec
        Geometry of ``free``.
    robots : list of int
        Fleet sizes, >= 1 each.

    Returns
    -------
    RouteSplit
        The route's length and mean speed, and ``split(N)`` (s) for every ``N``. A point off
        the geodesic field (a sample in a cell the grid calls occupied) is approached in a
        straight line, which can only make the reference faster.
    """
    track_xy = np.asarray(track_xy, dtype=np.float64).reshape(-1, 2)
    if len(track_xy) < 2:
        raise ValueError(f"track_xy must hold at least 2 points, got {len(track_xy)}")
    if not t99_s > 0.0:
        raise ValueError(f"t99_s must be > 0 s, got {t99_s}")
    steps = np.hypot(*np.diff(track_xy, axis=0).T)
    arc_m = np.concatenate(([0.0], np.cumsum(steps)))
    start = (float(track_xy[0, 0]), float(track_xy[0, 1]))
    geodesic = geodesic_distance_m(free, spec, [start])
    rows, cols = spec.world_to_cell(track_xy[:, 0], track_xy[:, 1])
    rows = np.clip(np.asarray(rows), 0, spec.shape[0] - 1)
    cols = np.clip(np.asarray(cols), 0, spec.shape[1] - 1)
    straight = np.hypot(*(track_xy - track_xy[0]).T)
    on_route = geodesic[rows, cols]
    approach_m = np.where(np.isfinite(on_route), on_route, straight)
    approach_m[0] = 0.0
    length = float(arc_m[-1])
    speed = length / t99_s
    makespan = {
        count: (split_makespan_m(arc_m, approach_m, count) / speed if speed > 0.0 else 0.0)
        for count in robots
    }
    return RouteSplit(length_m=length, speed_mps=speed, makespan_s=makespan)
