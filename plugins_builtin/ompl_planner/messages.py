"""What travels between the planner and its solver process: one request, one reply."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

PLANNER_IDS = ("RRTstar", "InformedRRTstar", "PRMstar", "BITstar", "RRTConnect")
"""The OMPL geometric planners ``planner_id`` chooses between."""

STATE_SPACES = ("R2", "SE2", "dubins", "reeds_shepp")
"""``state_space`` values: the plane, the plane with heading, and two car-like curve spaces."""

CURVED_SPACES = ("dubins", "reeds_shepp")
"""State spaces whose motions are curves, not straight segments."""


@dataclass(frozen=True, slots=True)
class SolveRequest:
    """One planning problem, self-contained: the solver needs nothing else.

    Attributes
    ----------
    passable : (H, W) bool
        Cells a robot centre may occupy (the start cell always counts as passable).
    resolution : float, m/cell
    origin_x, origin_y : float, m
        Outer corner of cell ``[0, 0]``.
    start, goal : (float, float, float)
        ``(x, y, theta)`` in m, m, rad; headings matter only in SE2 spaces.
    planner_id, state_space : str
        One of :data:`PLANNER_IDS` and one of :data:`STATE_SPACES`.
    turning_radius_m : float, m
        Minimum turning radius of the curved spaces.
    range_m, goal_bias : float or None
        Planner settings (None: OMPL's default).
    solve_time_s : float, s
        Wall time ``solve()`` may take.
    max_iterations : int or None
        Stop after this many evaluations of the termination condition (about one per planner
        iteration): a limit that, unlike time, gives the same path on every machine.
    simplify : bool
        Shortcut and reduce the solution with OMPL's ``PathSimplifier``.
    seed : int
        OMPL's RNG seed (1 .. 2**32 - 1).
    """

    passable: np.ndarray
    resolution: float
    origin_x: float
    origin_y: float
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    planner_id: str
    state_space: str
    turning_radius_m: float
    range_m: float | None
    goal_bias: float | None
    solve_time_s: float
    max_iterations: int | None
    simplify: bool
    seed: int


@dataclass(frozen=True, slots=True)
class SolveReply:
    """The solver's answer.

    Attributes
    ----------
    outcome : str
        ``"exact"`` (a path reaching the goal), ``"approximate"`` (the closest it got, not a
        path to the goal), ``"none"``, or ``"error"`` (``message`` holds the traceback).
    path_xy : (N, 2) float64, m
        The exact solution, simplified and, in curved spaces, sampled along its curves;
        ``(0, 2)`` unless ``outcome == "exact"``.
    iterations : int
        Evaluations of the termination condition.
    solve_time_s : float, s
        Time spent in ``solve()`` and simplification.
    hit_iteration_limit : bool
        ``solve()`` stopped because ``max_iterations`` ran out.
    message : str
        OMPL's planner status, or the error.
    log : tuple of (str, str)
        OMPL's log messages, ``(level, text)`` with level ``"Error"``, ``"Warning"``,
        ``"Info"`` or ``"Debug"``, for the caller to hand to :mod:`logging`.
    """

    outcome: str
    path_xy: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    iterations: int = 0
    solve_time_s: float = 0.0
    hit_iteration_limit: bool = False
    message: str = ""
    log: tuple[tuple[str, str], ...] = ()
