"""The `astar` global planner: optimal 8-connected A* over the costmap grid.

Cost model and heuristic: :mod:`fleetd.core.planning.gridsearch`. The time limit is enforced
between chunks of expansions of the compiled search (numba code cannot read a clock), so a
plan may overrun ``timeout_s`` by one chunk, a few milliseconds.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from fleetd.core.planning.gridsearch import GridSearchResult, SearchStatus, astar
from fleetd.core.planning.protocol import check_endpoints
from fleetd.core.planning.result import PlanResult, PlanStatus, polyline_length
from fleetd.plugins.markers import hookimpl
from fleetd.plugins.options import checked_options

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec

logger = logging.getLogger(__name__)

_DEFAULTS: dict[str, Any] = {"cost_weight": 3.0, "max_expansions": None}


class AStarPlanner:
    """Global planner ``astar``: A* on the planning cost, returning world-frame paths.

    Parameters
    ----------
    options : Mapping[str, Any], optional
        Plugin options (``[plugins.astar]``):

        ``cost_weight`` : float, default 3.0
            How much a cell's cost (0..252) lengthens a step through it: a step costs
            ``length * (1 + cost_weight * cost / 252)``. 0 gives the shortest path.
        ``max_expansions`` : int, default H*W of each costmap
            Give up (``NO_VALID_PATH``) after this many search expansions.

    Raises
    ------
    ValueError
        On an unknown option key or an out-of-range value.
    """

    name = "astar"

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = checked_options("astar", options, _DEFAULTS)
        settings = {**_DEFAULTS, **options}
        cost_weight = settings["cost_weight"]
        if (
            isinstance(cost_weight, bool)
            or not isinstance(cost_weight, int | float)
            or not math.isfinite(cost_weight)
            or cost_weight < 0
        ):
            raise ValueError(f"astar: cost_weight must be a number >= 0, got {cost_weight!r}")
        max_expansions = settings["max_expansions"]
        if max_expansions is not None and (
            isinstance(max_expansions, bool)
            or not isinstance(max_expansions, int)
            or max_expansions < 1
        ):
            raise ValueError(
                f"astar: max_expansions must be an integer >= 1, got {max_expansions!r}"
            )
        self.cost_weight: float = float(cost_weight)
        self.max_expansions: int | None = max_expansions

    def __repr__(self) -> str:
        return f"AStarPlanner(cost_weight={self.cost_weight}, max_expansions={self.max_expansions})"

    def plan(
        self, costmap: Costmap, start: Pose2D, goal: Pose2D, *, timeout_s: float = 1.0
    ) -> PlanResult:
        """Plan from ``start`` to ``goal`` on ``costmap``.

        Parameters
        ----------
        costmap : Costmap
            Unknown cells are resolved by :meth:`Costmap.planning_cost`.
        start, goal : Pose2D
            World poses, m.
        timeout_s : float
            Wall-time budget, s (> 0; may be ``inf``).

        Returns
        -------
        PlanResult
            On success ``path_xy`` runs from the exact start position through the centres of
            the cells between to the exact goal position, and ``cost`` is the grid path cost.
            Failures: the endpoint codes of :func:`check_endpoints`; ``START_OCCUPIED`` also
            when no neighbour of the start cell can be entered; ``NO_VALID_PATH`` when the
            goal is unreachable or ``max_expansions`` ran out; ``TIMEOUT``.
        """
        if not timeout_s > 0:
            raise ValueError(f"astar: timeout_s must be > 0 s, got {timeout_s}")
        t0 = time.perf_counter()
        rejected = check_endpoints(costmap, start, goal)
        if rejected is not None:
            return replace(rejected, planning_time_s=time.perf_counter() - t0)
        spec = costmap.spec
        start_rc = _cell_of(spec, start)
        goal_rc = _cell_of(spec, goal)
        cost = costmap.planning_cost()
        remaining_s = timeout_s - (time.perf_counter() - t0)
        if remaining_s <= 0:
            search = GridSearchResult(np.empty((0, 2), np.int32), math.inf, 0, SearchStatus.TIMEOUT)
        else:
            search = astar(
                cost,
                start_rc,
                goal_rc,
                spec.resolution,
                self.cost_weight,
                self.max_expansions,
                timeout_s=remaining_s if math.isfinite(remaining_s) else None,
            )
        elapsed = time.perf_counter() - t0
        if search.status is SearchStatus.FOUND:
            path_x, path_y = spec.cell_to_world(search.path_rc[:, 0], search.path_rc[:, 1])
            path_xy = np.column_stack([path_x, path_y])
            if len(path_xy) == 1:
                path_xy = np.vstack([path_xy, path_xy])
            path_xy[0] = (start.x, start.y)
            path_xy[-1] = (goal.x, goal.y)
            length_m = polyline_length(path_xy)
            logger.debug(
                "astar: %d cells, %.2f m, %d expansions in %.1f ms",
                len(search.path_rc), length_m, search.expansions, 1e3 * elapsed,
            )  # fmt: skip
            return PlanResult(
                status=PlanStatus.NONE,
                path_xy=path_xy,
                length_m=length_m,
                cost=search.total_cost,
                planning_time_s=elapsed,
                message=(
                    f"path of {len(search.path_rc)} cells ({length_m:.2f} m) from cell "
                    f"{start_rc} to cell {goal_rc}"
                ),
                expansions=search.expansions,
            )
        limit = self.max_expansions if self.max_expansions is not None else cost.size
        status, message = self._failure(search, start_rc, goal_rc, timeout_s, limit, elapsed)
        logger.debug("astar: %s: %s", status.name, message)
        return PlanResult.failure(
            status, message, planning_time_s=elapsed, expansions=search.expansions
        )

    def _failure(
        self,
        search: GridSearchResult,
        start_rc: tuple[int, int],
        goal_rc: tuple[int, int],
        timeout_s: float,
        max_expansions: int,
        elapsed: float,
    ) -> tuple[PlanStatus, str]:
        if search.status is SearchStatus.TIMEOUT or (
            search.status is SearchStatus.EXPANSION_LIMIT and elapsed > timeout_s
        ):
            return PlanStatus.TIMEOUT, (
                f"no path from cell {start_rc} to cell {goal_rc} within timeout_s={timeout_s:g} s "
                f"({search.expansions} cells expanded in {elapsed:.3f} s)"
            )
        if search.status is SearchStatus.NO_PATH and search.expansions == 1:
            # As Nav2's Smac planner reads a one-iteration failure: nothing around the start
            # can be entered, so the robot is boxed in (e.g. its centre deep in inscribed
            # cost) and needs a recovery, not a new goal.
            return PlanStatus.START_OCCUPIED, (
                f"start cell {start_rc} has no passable neighbour to move into "
                f"(every neighbour has cost >= 253 or is a corner cut)"
            )
        if search.status is SearchStatus.EXPANSION_LIMIT:
            return PlanStatus.NO_VALID_PATH, (
                f"gave up after {search.expansions} expansions (max_expansions={max_expansions}) "
                f"without reaching goal cell {goal_rc} from cell {start_rc}"
            )
        return PlanStatus.NO_VALID_PATH, (
            f"goal cell {goal_rc} cannot be reached from start cell {start_rc} through cells "
            f"with cost < 253 ({search.expansions} reachable cells searched)"
        )


def _cell_of(spec: GridSpec, pose: Pose2D) -> tuple[int, int]:
    row, col = spec.world_to_cell(pose.x, pose.y)
    return int(row), int(col)


@hookimpl
def fleetd_register_planners(
    register: Callable[[str, Callable[[Mapping[str, Any]], AStarPlanner]], None],
) -> None:
    """Register the ``astar`` planner; its factory takes the plugin options mapping."""
    register("astar", AStarPlanner)
