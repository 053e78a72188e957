"""The `ompl` global planner: OMPL's sampling-based planners on the costmap, in a solver process.

The plugin is a package of four modules: this one (options, endpoint and reachability checks,
result codes, the hook), :mod:`.messages` (the request and reply), :mod:`.solver` (the only
module that imports ``ompl``) and :mod:`.worker` (the process that runs it: OMPL's ``solve()``
holds the GIL, so it must not run in the daemon's process).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import ndimage

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE
from fleetd.core.planning.line_of_sight import polyline_clear
from fleetd.core.planning.protocol import check_endpoints
from fleetd.core.planning.result import PlanResult, PlanStatus, polyline_length
from fleetd.plugins.markers import hookimpl
from fleetd.plugins.options import checked_options

from . import worker
from .messages import CURVED_SPACES, PLANNER_IDS, STATE_SPACES, SolveReply, SolveRequest

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec

__all__ = ["PLANNER_IDS", "STATE_SPACES", "OmplPlanner", "fleetd_register_planners"]

logger = logging.getLogger(__name__)

_DEFAULTS: dict[str, Any] = {
    "planner_id": "RRTstar",
    "time_budget_s": 0.5,
    "range_m": None,
    "goal_bias": None,
    "state_space": "R2",
    "turning_radius_m": 0.3,
    "simplify": True,
    "max_iterations": None,
    "seed": 0,
    "clearance_cost": 128,
    "execution": "process",
}
_RANGED = ("RRTstar", "InformedRRTstar", "RRTConnect")
_GOAL_BIASED = ("RRTstar", "InformedRRTstar")
_LOG_LEVELS = {"Error": logging.ERROR, "Warning": logging.WARNING}
_MIN_SOLVE_S = 1e-3
_END_TOLERANCE_M = 1e-6


class OmplPlanner:
    """Global planner ``ompl``: an OMPL geometric planner, minimising path length.

    Parameters
    ----------
    options : Mapping[str, Any], optional
        Plugin options (``[plugins.ompl]``):

        ``planner_id`` : str, default "RRTstar"
            One of RRTstar, InformedRRTstar, PRMstar, BITstar, RRTConnect.
        ``time_budget_s`` : float, default 0.5
            How long ``solve()`` runs, s. The optimising planners (all but RRTConnect, which
            stops at its first path) use all of it; a call's ``timeout_s`` caps it.
        ``range_m`` : float, default OMPL's (a fifth of the map's diagonal)
            Longest motion added in one step, m (RRTstar, InformedRRTstar, RRTConnect).
        ``goal_bias`` : float in [0, 1], default OMPL's 0.05
            Fraction of samples drawn at the goal (RRTstar, InformedRRTstar).
        ``state_space`` : str, default "R2"
            "R2" (position), "SE2" (position and heading, straight motions), "dubins" or
            "reeds_shepp" (car-like curves from the start heading to the goal heading).
        ``turning_radius_m`` : float, default 0.3
            Minimum turning radius of "dubins" and "reeds_shepp", m.
        ``simplify`` : bool, default True
            Shortcut and reduce the path with OMPL's ``PathSimplifier``.
        ``max_iterations`` : int, default None
            Also stop ``solve()`` after this many iterations: unlike the clock this gives
            the same path for the same request and ``seed`` on any machine.
        ``seed`` : int >= 0, default 0
            Seeds OMPL's RNG afresh for every request (see :mod:`.worker`).
        ``clearance_cost`` : int in 1..253, default 128
            Plan through cells of cost below this when that still connects start and goal
            (keeping about 0.33 m from walls with the default inflation), else through every
            cell below 253. The planners minimise length only, so without it paths hug walls;
            253 turns it off.
        ``execution`` : str, default "process"
            "process" solves in the shared solver process; "inline" in the calling thread,
            which then holds the GIL for the whole solve (for scripts and tests; a daemonic
            process solves inline whatever this says, as it cannot have children).

    Raises
    ------
    ValueError
        On an unknown option key, an out-of-range value, or an option the chosen planner or
        state space does not use.

    Notes
    -----
    Creating a planner starts nothing; the solver process starts on the first :meth:`plan`.
    Validity is checked against the costmap exactly (see :mod:`.solver`): the path never
    enters a cell of cost >= 253 nor passes between two diagonally touching such cells.
    """

    name = "ompl"

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        given = checked_options("ompl", options, _DEFAULTS)
        settings = {**_DEFAULTS, **given}
        self.planner_id: str = _choice(settings, "planner_id", PLANNER_IDS)
        self.state_space: str = _choice(settings, "state_space", STATE_SPACES)
        self.execution: str = _choice(settings, "execution", ("process", "inline"))
        self.time_budget_s: float = _positive(settings, "time_budget_s")
        self.range_m: float | None = (
            None if settings["range_m"] is None else _positive(settings, "range_m")
        )
        self.goal_bias: float | None = settings["goal_bias"]
        if self.goal_bias is not None:
            bias = self.goal_bias
            if not _is_number(bias) or not 0.0 <= bias <= 1.0:
                raise ValueError(f"ompl: goal_bias must be a number in [0, 1], got {bias!r}")
            self.goal_bias = float(bias)
        self.turning_radius_m: float = _positive(settings, "turning_radius_m")
        self.simplify: bool = settings["simplify"]
        if not isinstance(self.simplify, bool):
            raise ValueError(f"ompl: simplify must be true or false, got {self.simplify!r}")
        self.max_iterations: int | None = settings["max_iterations"]
        if self.max_iterations is not None:
            self.max_iterations = _integer(settings, "max_iterations", 1)
        self.seed: int = _integer(settings, "seed", 0)
        self.clearance_cost: int = _integer(settings, "clearance_cost", 1)
        if self.clearance_cost > INSCRIBED_INFLATED_OBSTACLE:
            raise ValueError(
                f"ompl: clearance_cost must be an integer in 1..253, got {self.clearance_cost}"
            )
        self._refuse_unused(given)

    def _refuse_unused(self, given: Mapping[str, Any]) -> None:
        if given.get("range_m") is not None and self.planner_id not in _RANGED:
            raise ValueError(
                f"ompl: range_m does not apply to planner_id={self.planner_id!r}; "
                f"it applies to {', '.join(_RANGED)}"
            )
        if given.get("goal_bias") is not None and self.planner_id not in _GOAL_BIASED:
            raise ValueError(
                f"ompl: goal_bias does not apply to planner_id={self.planner_id!r}; "
                f"it applies to {', '.join(_GOAL_BIASED)}"
            )
        if self.max_iterations is not None and self.planner_id == "PRMstar":
            raise ValueError(
                "ompl: max_iterations does not apply to planner_id='PRMstar' (it checks for "
                "solutions in a second thread, which cannot call back into Python); "
                f"it applies to {', '.join(p for p in PLANNER_IDS if p != 'PRMstar')}"
            )
        if "turning_radius_m" in given and self.state_space not in CURVED_SPACES:
            raise ValueError(
                f"ompl: turning_radius_m does not apply to state_space={self.state_space!r}; "
                f"it applies to {', '.join(CURVED_SPACES)}"
            )

    def __repr__(self) -> str:
        return (
            f"OmplPlanner(planner_id={self.planner_id!r}, state_space={self.state_space!r}, "
            f"time_budget_s={self.time_budget_s}, seed={self.seed})"
        )

    def plan(
        self, costmap: Costmap, start: Pose2D, goal: Pose2D, *, timeout_s: float = 1.0
    ) -> PlanResult:
        """Plan from ``start`` to ``goal`` on ``costmap``.

        Parameters
        ----------
        costmap : Costmap
            Unknown cells are resolved by :meth:`Costmap.planning_cost`.
        start, goal : Pose2D
            World poses, m and rad (headings are used by the SE2 state spaces only).
        timeout_s : float
            Wall-time budget, s (> 0; may be ``inf``); caps ``time_budget_s``.

        Returns
        -------
        PlanResult
            On success ``path_xy`` runs from the exact start to the exact goal position and
            ``cost`` is its length, m. Failures, with ``astar``'s codes: the endpoint codes of
            :func:`check_endpoints`; ``START_OCCUPIED`` also when no neighbour of the start
            cell can be entered; ``NO_VALID_PATH`` when the goal cell cannot be reached from
            the start cell on the grid, or when OMPL found no exact path within
            ``time_budget_s`` or ``max_iterations`` (an approximate path is a failure);
            ``TIMEOUT`` when the call's ``timeout_s``, shorter than ``time_budget_s``, ran out
            first; ``UNKNOWN`` when the solver failed.
        """
        if not timeout_s > 0:
            raise ValueError(f"ompl: timeout_s must be > 0 s, got {timeout_s}")
        t0 = time.perf_counter()
        rejected = check_endpoints(costmap, start, goal)
        if rejected is not None:
            return replace(rejected, planning_time_s=time.perf_counter() - t0)
        spec = costmap.spec
        start_rc, goal_rc = _cell_of(spec, start), _cell_of(spec, goal)
        passable, unreachable = self._passable(costmap, start_rc, goal_rc)
        ends_xy = np.array([[start.x, start.y], [goal.x, goal.y]])
        if self.state_space not in CURVED_SPACES and polyline_clear(passable, spec, ends_xy):
            return self._success(ends_xy, start_rc, goal_rc, t0, "straight line")
        if unreachable is not None:
            status, message = unreachable
            return PlanResult.failure(status, message, planning_time_s=time.perf_counter() - t0)

        remaining_s = timeout_s - (time.perf_counter() - t0)
        solve_time_s = min(self.time_budget_s, remaining_s)
        if solve_time_s < _MIN_SOLVE_S:
            return self._timeout(start_rc, goal_rc, timeout_s, t0, "before OMPL could start")
        request = SolveRequest(
            passable=passable,
            resolution=spec.resolution,
            origin_x=spec.origin_x,
            origin_y=spec.origin_y,
            start=(start.x, start.y, start.theta),
            goal=(goal.x, goal.y, goal.theta),
            planner_id=self.planner_id,
            state_space=self.state_space,
            turning_radius_m=self.turning_radius_m,
            range_m=self.range_m,
            goal_bias=self.goal_bias,
            solve_time_s=solve_time_s,
            max_iterations=self.max_iterations,
            simplify=self.simplify,
            seed=_ompl_seed(self.seed),
        )
        if self.execution == "inline":
            from . import solver  # ompl loads here, only when this process solves itself

            reply = solver.solve(request)
        else:
            reply = worker.solve(request)
        _forward_log(reply)
        capped = solve_time_s < self.time_budget_s
        return self._result(reply, passable, spec, start, goal, timeout_s if capped else None, t0)

    def _passable(
        self, costmap: Costmap, start_rc: tuple[int, int], goal_rc: tuple[int, int]
    ) -> tuple[np.ndarray, tuple[PlanStatus, str] | None]:
        """The cells to plan through, and the failure when the goal cannot be reached."""
        cost = costmap.planning_cost()
        passable = cost < INSCRIBED_INFLATED_OBSTACLE
        # as for astar, the start cell is never entered, so its own cost does not count
        passable[start_rc] = True
        unreachable = _unreachable(passable, start_rc, goal_rc)
        if unreachable is not None or self.clearance_cost >= INSCRIBED_INFLATED_OBSTACLE:
            return passable, unreachable
        roomy = passable & (cost < self.clearance_cost)
        roomy[start_rc] = roomy[goal_rc] = True
        if _unreachable(roomy, start_rc, goal_rc) is None:
            return roomy, None
        return passable, None

    def _result(
        self,
        reply: SolveReply,
        passable: np.ndarray,
        spec: GridSpec,
        start: Pose2D,
        goal: Pose2D,
        capping_timeout_s: float | None,
        t0: float,
    ) -> PlanResult:
        """The PlanResult of a reply; ``capping_timeout_s`` is the call's timeout when it cut
        the solve short of ``time_budget_s``."""
        start_rc, goal_rc = _cell_of(spec, start), _cell_of(spec, goal)
        what = f"{self.planner_id} in {self.state_space}"
        if reply.outcome == "error":
            logger.warning("ompl: %s failed: %s", what, reply.message)
            last_line = reply.message.strip().splitlines()[-1] if reply.message.strip() else ""
            return PlanResult.failure(
                PlanStatus.UNKNOWN,
                f"{what} failed from cell {start_rc} to cell {goal_rc}: {last_line}",
                planning_time_s=time.perf_counter() - t0,
            )
        if reply.outcome == "exact":
            path_xy = np.array(reply.path_xy, dtype=np.float64)
            tolerance = _END_TOLERANCE_M
            ends_ok = (
                len(path_xy) >= 2
                and np.hypot(*(path_xy[0] - (start.x, start.y))) <= tolerance
                and np.hypot(*(path_xy[-1] - (goal.x, goal.y))) <= tolerance
            )
            if ends_ok:
                path_xy[0], path_xy[-1] = (start.x, start.y), (goal.x, goal.y)
            if ends_ok and polyline_clear(passable, spec, path_xy):
                return self._success(path_xy, start_rc, goal_rc, t0, _effort(what, reply))
            logger.warning("ompl: %s returned a path that fails the costmap check", what)
            return PlanResult.failure(
                PlanStatus.UNKNOWN,
                f"{what} returned a path from cell {start_rc} to cell {goal_rc} that leaves "
                "the passable cells or misses an endpoint",
                planning_time_s=time.perf_counter() - t0,
            )
        found = "only an approximate path" if reply.outcome == "approximate" else "no path"
        if capping_timeout_s is not None and not reply.hit_iteration_limit:
            return self._timeout(
                start_rc, goal_rc, capping_timeout_s, t0, f"{_effort(what, reply)} found {found}"
            )
        limit = (
            f"max_iterations={self.max_iterations}"
            if reply.hit_iteration_limit
            else f"time_budget_s={self.time_budget_s:g} s"
        )
        return PlanResult.failure(
            PlanStatus.NO_VALID_PATH,
            f"{what} found {found} from cell {start_rc} to cell {goal_rc} within {limit} "
            f"({_effort(what, reply)}), though the cells are connected on the grid",
            planning_time_s=time.perf_counter() - t0,
        )

    def _success(
        self,
        path_xy: np.ndarray,
        start_rc: tuple[int, int],
        goal_rc: tuple[int, int],
        t0: float,
        how: str,
    ) -> PlanResult:
        length_m = polyline_length(path_xy)
        elapsed = time.perf_counter() - t0
        logger.debug(
            "ompl: %s: %d points, %.2f m in %.1f ms", how, len(path_xy), length_m, 1e3 * elapsed
        )
        return PlanResult(
            status=PlanStatus.NONE,
            path_xy=path_xy,
            length_m=length_m,
            cost=length_m,
            planning_time_s=elapsed,
            message=(
                f"path of {len(path_xy)} points ({length_m:.2f} m) from cell {start_rc} to "
                f"cell {goal_rc} ({how})"
            ),
        )

    def _timeout(
        self,
        start_rc: tuple[int, int],
        goal_rc: tuple[int, int],
        timeout_s: float,
        t0: float,
        detail: str,
    ) -> PlanResult:
        elapsed = time.perf_counter() - t0
        return PlanResult.failure(
            PlanStatus.TIMEOUT,
            f"no path from cell {start_rc} to cell {goal_rc} within timeout_s={timeout_s:g} s "
            f"({detail}; {elapsed:.3f} s)",
            planning_time_s=elapsed,
        )


def _unreachable(
    passable: np.ndarray, start_rc: tuple[int, int], goal_rc: tuple[int, int]
) -> tuple[PlanStatus, str] | None:
    """The failure ``astar`` would report when the goal cell is not reachable, else None.

    With ``astar``'s corner rule (a diagonal step needs both cells beside it passable), cells
    reachable from the start are exactly its 4-connected component; OMPL's motions obey the
    same rule, so sampling cannot find a path the grid does not have.
    """
    labels, _ = ndimage.label(passable)
    component = labels[start_rc]
    if labels[goal_rc] == component:
        return None
    if np.count_nonzero(labels == component) == 1:
        return PlanStatus.START_OCCUPIED, (
            f"start cell {start_rc} has no passable neighbour to move into "
            f"(every neighbour has cost >= 253 or is a corner cut)"
        )
    return PlanStatus.NO_VALID_PATH, (
        f"goal cell {goal_rc} cannot be reached from start cell {start_rc} through cells "
        f"with cost < 253"
    )


def _effort(what: str, reply: SolveReply) -> str:
    counted = f", {reply.iterations} iterations" if reply.iterations else ""
    return f"{what}, {reply.solve_time_s:.3f} s in solve(){counted}"


def _forward_log(reply: SolveReply) -> None:
    for level, text in reply.log:
        logger.log(_LOG_LEVELS.get(level, logging.DEBUG), "OMPL %s: %s", level.lower(), text)


def _ompl_seed(seed: int) -> int:
    """OMPL ignores seed 0 and takes 32 bits: map every int >= 0 onto 1 .. 2**32 - 1."""
    return seed % (2**32 - 1) + 1


def _cell_of(spec: GridSpec, pose: Pose2D) -> tuple[int, int]:
    row, col = spec.world_to_cell(pose.x, pose.y)
    return int(row), int(col)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _positive(settings: Mapping[str, Any], key: str) -> float:
    value = settings[key]
    if not _is_number(value) or value <= 0:
        raise ValueError(f"ompl: {key} must be a number > 0, got {value!r}")
    return float(value)


def _integer(settings: Mapping[str, Any], key: str, minimum: int) -> int:
    value = settings[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"ompl: {key} must be an integer >= {minimum}, got {value!r}")
    return value


def _choice(settings: Mapping[str, Any], key: str, choices: tuple[str, ...]) -> str:
    value = settings[key]
    if value not in choices:
        raise ValueError(f"ompl: {key} must be one of {', '.join(choices)}; got {value!r}")
    return str(value)


@hookimpl
def fleetd_register_planners(
    register: Callable[[str, Callable[[Mapping[str, Any]], OmplPlanner]], None],
) -> None:
    """Register the ``ompl`` planner; its factory takes the plugin options mapping."""
    register("ompl", OmplPlanner)
