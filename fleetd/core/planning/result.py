"""The outcome of one global-planning request, with Nav2 ComputePathToPose error codes."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


class PlanStatus(IntEnum):
    """Nav2 ``nav2_msgs/action/ComputePathToPose`` error codes (Jazzy numbering).

    ``NONE`` is success; every other member is a failure a caller can branch on.
    """

    NONE = 0
    UNKNOWN = 300
    INVALID_PLANNER = 301
    TF_ERROR = 302
    START_OUTSIDE_MAP = 303
    GOAL_OUTSIDE_MAP = 304
    START_OCCUPIED = 305
    GOAL_OCCUPIED = 306
    TIMEOUT = 307
    NO_VALID_PATH = 308
    CANCELLED = 309


class PlanningError(RuntimeError):
    """A planning request failed; ``status`` holds the Nav2 error code.

    Parameters
    ----------
    status : PlanStatus
        The failure code (never ``PlanStatus.NONE``).
    message : str
        What was wrong, naming the pose, cell or limit involved.
    """

    def __init__(self, status: PlanStatus, message: str) -> None:
        status = PlanStatus(status)
        if status is PlanStatus.NONE:
            raise ValueError("PlanningError needs a failure status, got PlanStatus.NONE (success)")
        super().__init__(f"{status.name} ({int(status)}): {message}")
        self.status = status
        self.message = message


@dataclass(frozen=True, slots=True)
class PlanResult:
    """A global plan, or the reason there is none.

    Attributes
    ----------
    status : PlanStatus
        ``PlanStatus.NONE`` on success, otherwise the Nav2 failure code.
    path_xy : (N, 2) float64, m
        World positions from start to goal; ``(0, 2)`` on failure. Stored read-only.
    length_m : float
        Polyline length of ``path_xy``, m (0 on failure).
    cost : float
        The planner's path cost (for grid planners: metres weighted by cell cost; see
        :mod:`fleetd.core.planning.gridsearch`); ``inf`` on failure.
    planning_time_s : float
        Wall time spent planning, s.
    message : str
        Human-readable outcome: which pose or cell, and why.
    expansions : int
        Search nodes expanded (0 for planners that do not count them).
    """

    status: PlanStatus
    path_xy: np.ndarray
    length_m: float
    cost: float
    planning_time_s: float
    message: str
    expansions: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", PlanStatus(self.status))
        path_xy = np.array(self.path_xy, dtype=np.float64, copy=True)
        if path_xy.size == 0:
            path_xy = path_xy.reshape(0, 2)
        if path_xy.ndim != 2 or path_xy.shape[1] != 2:
            raise ValueError(f"PlanResult.path_xy must have shape (N, 2), got {path_xy.shape}")
        if self.status is PlanStatus.NONE and len(path_xy) == 0:
            raise ValueError("a successful PlanResult needs a non-empty path_xy")
        if self.status is not PlanStatus.NONE and len(path_xy) != 0:
            raise ValueError(
                f"a failed PlanResult ({self.status.name}) must have an empty path_xy, "
                f"got {len(path_xy)} points"
            )
        path_xy.setflags(write=False)
        object.__setattr__(self, "path_xy", path_xy)

    @property
    def ok(self) -> bool:
        """True when the plan succeeded (``status is PlanStatus.NONE``)."""
        return self.status is PlanStatus.NONE

    @classmethod
    def failure(
        cls,
        status: PlanStatus,
        message: str,
        *,
        planning_time_s: float = 0.0,
        expansions: int = 0,
    ) -> PlanResult:
        """Build a failed result with an empty path.

        Parameters
        ----------
        status : PlanStatus
            The failure code (not ``NONE``).
        message : str
            What was wrong.
        planning_time_s : float
            Wall time spent before failing, s.
        expansions : int
            Search nodes expanded before failing.
        """
        if PlanStatus(status) is PlanStatus.NONE:
            raise ValueError("PlanResult.failure needs a failure status, got PlanStatus.NONE")
        return cls(
            status=status,
            path_xy=np.empty((0, 2)),
            length_m=0.0,
            cost=float("inf"),
            planning_time_s=planning_time_s,
            message=message,
            expansions=expansions,
        )

    def raise_for_status(self) -> PlanResult:
        """Return ``self`` when ok; otherwise raise :class:`PlanningError` with this status."""
        if not self.ok:
            raise PlanningError(self.status, self.message)
        return self


def polyline_length(path_xy: np.ndarray) -> float:
    """Total length of a polyline.

    Parameters
    ----------
    path_xy : (N, 2) float array, m
        Vertices in order.

    Returns
    -------
    float
        Sum of segment lengths, m (0 for fewer than two vertices).
    """
    if len(path_xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(path_xy, axis=0).T).sum())
