"""Build and solve one OMPL problem from a :class:`SolveRequest` (the only module importing ompl).

Validity: a state is valid when its cell is passable. Motions are checked exactly, not by
sampling: a straight motion is valid when :func:`segment_clear_cells` (the grid traversal of
:mod:`fleetd.core.planning.line_of_sight`) finds every cell it crosses passable, including both
cells beside any grid vertex it passes through, so no motion cuts a wall corner whatever the
cell size. Curved motions (Dubins, Reeds-Shepp) are sampled every quarter cell along the curve
and the chords between samples checked the same way (a chord strays at most
``(resolution / 4)**2 / (8 * turning_radius)`` from the curve, under a millimetre for a 5 cm
cell and a 0.1 m radius).

OMPL's RNG can be seeded once per process, before it draws its first number; a solver process
forked fresh for every request (see :mod:`.worker`) therefore gives the same path for the same
request and seed, as long as the iteration limit, not the clock, ends ``solve()``.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import time
import traceback
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from fleetd.core.planning.line_of_sight import polyline_clear_cells, segment_clear_cells

from .messages import CURVED_SPACES, SolveReply, SolveRequest

if TYPE_CHECKING:
    from collections.abc import Callable, Iterator

_PLANNERS: dict[str, Callable[[Any], Any]] = {
    "RRTstar": og.RRTstar,
    "InformedRRTstar": og.InformedRRTstar,
    "PRMstar": og.PRMstar,
    "BITstar": og.BITstar,
    "RRTConnect": og.RRTConnect,
}
_LOG_LEVELS = ("Error", "Warning", "Info", "Debug")
_CURVE_SAMPLES_PER_CELL = 4
_seeded_in_process: int | None = None


class _ValidityChecker(ob.StateValidityChecker):
    """Valid where the cell under the state's position is passable."""

    def __init__(self, si: Any, request: SolveRequest, planar: bool) -> None:
        super().__init__(si)
        self._passable = request.passable.tobytes()
        self._height, self._width = request.passable.shape
        self._scale = 1.0 / request.resolution
        self._origin = (request.origin_x, request.origin_y)
        self._planar = planar

    def isValid(self, state: Any) -> bool:  # OMPL's name
        x, y = (state[0], state[1]) if self._planar else (state.getX(), state.getY())
        col = math.floor((x - self._origin[0]) * self._scale)
        row = math.floor((y - self._origin[1]) * self._scale)
        if not (0 <= row < self._height and 0 <= col < self._width):
            return False
        return self._passable[row * self._width + col] != 0


class _MotionValidator(ob.MotionValidator):
    """Exact grid line-of-sight for straight motions, chord checks along curved ones."""

    def __init__(self, si: Any, space: Any, request: SolveRequest) -> None:
        super().__init__(si)
        self._space = space
        self._passable = request.passable
        self._scale = 1.0 / request.resolution
        self._origin = (request.origin_x, request.origin_y)
        self._planar = request.state_space == "R2"
        self._curved = request.state_space in CURVED_SPACES
        self._step = request.resolution / _CURVE_SAMPLES_PER_CELL

    def checkMotion(self, first: Any, second: Any) -> bool:  # OMPL's name
        (ox, oy), scale = self._origin, self._scale
        if not self._curved:
            a = (first[0], first[1]) if self._planar else (first.getX(), first.getY())
            b = (second[0], second[1]) if self._planar else (second.getX(), second.getY())
            return segment_clear_cells(
                self._passable, (a[0] - ox) * scale, (a[1] - oy) * scale,
                (b[0] - ox) * scale, (b[1] - oy) * scale,
            )  # fmt: skip
        count = max(1, math.ceil(self._space.distance(first, second) / self._step))
        points_uv = np.empty((count + 1, 2))
        between = self._space.allocState()
        for index in range(count + 1):
            self._space.interpolate(first, second, index / count, between)
            points_uv[index] = ((between.getX() - ox) * scale, (between.getY() - oy) * scale)
        return polyline_clear_cells(self._passable, points_uv)


def solve(request: SolveRequest) -> SolveReply:
    """Solve ``request`` with OMPL in this process, forwarding OMPL's log into the reply.

    Seeds OMPL's RNG with ``request.seed`` if nothing in this process has drawn from it yet
    (always so in a freshly forked solver); otherwise later requests continue the stream of
    the first seed, and plans are reproducible per process run rather than per request.
    """
    global _seeded_in_process
    if _seeded_in_process is None:
        ou.RNG.setSeed(request.seed)
        _seeded_in_process = request.seed
    with _captured_log() as log:
        try:
            reply = _solve(request)
        except Exception:  # returned, not raised: the planner reports it as a status
            reply = SolveReply("error", message=traceback.format_exc())
    return SolveReply(
        reply.outcome, reply.path_xy, reply.iterations, reply.solve_time_s,
        reply.hit_iteration_limit, reply.message, tuple(log),
    )  # fmt: skip


def _solve(request: SolveRequest) -> SolveReply:
    space = _state_space(request)
    si = ob.SpaceInformation(space)
    # the checkers must outlive solve(): OMPL keeps only C++ pointers to them
    checker = _ValidityChecker(si, request, planar=request.state_space == "R2")
    validator = _MotionValidator(si, space, request)
    si.setStateValidityChecker(checker)
    si.setMotionValidator(validator)
    si.setup()
    start, goal = si.allocState(), si.allocState()
    _set_pose(start, request.start, request.state_space)
    _set_pose(goal, request.goal, request.state_space)
    problem = ob.ProblemDefinition(si)
    problem.setStartAndGoalStates(start, goal)
    problem.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    planner = _PLANNERS[request.planner_id](si)
    if request.range_m is not None:
        planner.setRange(request.range_m)
    if request.goal_bias is not None:
        planner.setGoalBias(request.goal_bias)
    planner.setProblemDefinition(problem)
    planner.setup()

    iterations = 0
    limit = request.max_iterations
    t0 = time.perf_counter()
    deadline = t0 + request.solve_time_s

    def finished() -> bool:
        nonlocal iterations
        iterations += 1
        return iterations >= limit or time.perf_counter() >= deadline  # type: ignore[operator]

    if limit is None:
        # OMPL's own timed condition: PRMstar evaluates it in a second thread, which would
        # wait for the GIL that solve() holds if the condition were Python
        status = planner.solve(request.solve_time_s)
    else:
        status = planner.solve(ob.PlannerTerminationCondition(finished))
    hit_limit = limit is not None and iterations >= limit
    if not problem.hasExactSolution():
        outcome = "approximate" if problem.hasApproximateSolution() else "none"
        return SolveReply(
            outcome,
            iterations=iterations,
            solve_time_s=time.perf_counter() - t0,
            hit_iteration_limit=hit_limit,
            message=str(status),
        )
    path = problem.getSolutionPath()
    if request.simplify:
        og.PathSimplifier(si).simplifyMax(path)
    if request.state_space in CURVED_SPACES:
        step = request.resolution / _CURVE_SAMPLES_PER_CELL
        path.interpolate(max(2, math.ceil(path.length() / step) + 1))
    xy_of = (lambda s: (s[0], s[1])) if request.state_space == "R2" else _se2_xy
    path_xy = np.array([xy_of(state) for state in path.getStates()], dtype=np.float64)
    return SolveReply(
        "exact",
        path_xy=path_xy,
        iterations=iterations,
        solve_time_s=time.perf_counter() - t0,
        hit_iteration_limit=hit_limit,
        message=str(status),
    )


def _state_space(request: SolveRequest) -> Any:
    height, width = request.passable.shape
    if request.state_space == "R2":
        space = ob.RealVectorStateSpace(2)
    elif request.state_space == "SE2":
        space = ob.SE2StateSpace()
    elif request.state_space == "dubins":
        space = ob.DubinsStateSpace(request.turning_radius_m)
    else:
        space = ob.ReedsSheppStateSpace(request.turning_radius_m)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, request.origin_x)
    bounds.setHigh(0, request.origin_x + width * request.resolution)
    bounds.setLow(1, request.origin_y)
    bounds.setHigh(1, request.origin_y + height * request.resolution)
    space.setBounds(bounds)
    return space


def _set_pose(state: Any, pose: tuple[float, float, float], state_space: str) -> None:
    if state_space == "R2":
        state[0], state[1] = pose[0], pose[1]
    else:
        state.setXY(pose[0], pose[1])
        state.setYaw(pose[2])


def _se2_xy(state: Any) -> tuple[float, float]:
    return (state.getX(), state.getY())


def log_path(pid: int) -> str:
    """Where the solver process ``pid`` writes OMPL's log while it solves."""
    return os.path.join(tempfile.gettempdir(), f"fleetd-ompl-{pid}.log")


@contextmanager
def _captured_log() -> Iterator[list[tuple[str, str]]]:
    """OMPL's console output, captured in a file for the duration and parsed into messages.

    The bindings cannot subclass ``OutputHandler`` from Python, so the messages go to an
    ``OutputHandlerFile``; outside this block OMPL logs nowhere (``noOutputHandler``).
    """
    path = log_path(os.getpid())
    messages: list[tuple[str, str]] = []
    handler = ou.OutputHandlerFile(path)
    ou.useOutputHandler(handler)
    ou.setLogLevel(ou.LOG_INFO)
    try:
        yield messages
    finally:
        # twice: OMPL remembers the replaced handler, which must not point at a freed one
        ou.noOutputHandler()
        ou.noOutputHandler()
        del handler
        try:
            with open(path, encoding="utf-8", errors="replace") as log_file:
                messages.extend(_parse_log(log_file.read()))
        finally:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)


def _parse_log(text: str) -> list[tuple[str, str]]:
    """``Info:    RRTstar: ...`` lines into ``("Info", "RRTstar: ...")``; other lines continue."""
    messages: list[tuple[str, str]] = []
    for line in text.splitlines():
        level, _, rest = line.partition(":")
        if level in _LOG_LEVELS:
            messages.append((level, rest.strip()))
        elif messages and line.strip():
            last_level, last_text = messages[-1]
            messages[-1] = (last_level, f"{last_text} ({line.strip()})")
    return messages


def warm_up() -> None:
    """Load the line-of-sight kernels (numba) so a forked solver does not compile them again."""
    passable = np.ones((2, 2), dtype=np.bool_)
    segment_clear_cells(passable, 0.5, 0.5, 1.5, 1.5)
    polyline_clear_cells(passable, np.array([[0.5, 0.5], [1.5, 0.5]]))
