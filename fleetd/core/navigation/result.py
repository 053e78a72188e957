"""Outcome of a navigation goal: Nav2-style status and error codes."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntEnum


class NavStatus(Enum):
    """Lifecycle of one navigation goal (action goal states)."""

    IDLE = "idle"
    ACTIVE = "active"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELED = "canceled"


class FollowErrorCode(IntEnum):
    """Nav2 FollowPath error codes, for failures raised while driving."""

    NONE = 0
    UNKNOWN = 100
    INVALID_PATH = 103
    PATIENCE_EXCEEDED = 104
    FAILED_TO_MAKE_PROGRESS = 105
    NO_VALID_CONTROL = 106


@dataclass(frozen=True, slots=True)
class NavResult:
    """What a finished navigation goal reports (NavigateToPose result + feedback totals).

    Attributes
    ----------
    status : NavStatus
        SUCCEEDED, FAILED or CANCELED.
    error_code : int
        0 on success; a ComputePathToPose code (3xx) when planning failed, a FollowPath code
        (1xx) when driving failed, as Nav2 reports the failing node's code.
    error_name : str
        The symbolic name of ``error_code``.
    message : str
        Why, for people.
    duration_s : float
        Sim time from goal acceptance to the end, s.
    distance_m : float
        Distance driven for this goal, m.
    recoveries : int
        Recovery behaviours run.
    replans : int
        Successful plans computed (the first included).
    """

    status: NavStatus
    error_code: int
    error_name: str
    message: str
    duration_s: float
    distance_m: float
    recoveries: int
    replans: int

    @property
    def succeeded(self) -> bool:
        """True when the goal was reached."""
        return self.status is NavStatus.SUCCEEDED
