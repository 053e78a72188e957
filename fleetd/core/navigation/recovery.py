"""Recovery behaviours a navigator runs in turn before it gives up a goal (Nav2's recoveries)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class RecoveryKind(Enum):
    """One recovery behaviour, named as in Nav2's behavior server."""

    CLEAR_COSTMAP = "clear_costmap"
    SPIN = "spin"
    BACK_UP = "back_up"
    WAIT = "wait"


DEFAULT_SEQUENCE = (
    RecoveryKind.CLEAR_COSTMAP,
    RecoveryKind.SPIN,
    RecoveryKind.BACK_UP,
    RecoveryKind.WAIT,
)
"""The order recoveries are tried in, as Nav2's default navigate-to-pose behaviour tree does."""


@dataclass(frozen=True, slots=True)
class RecoverySettings:
    """Which recoveries run, how often, and how far they move the robot.

    Attributes
    ----------
    sequence : tuple of RecoveryKind
        Tried in turn (and again from the start) on each recoverable failure of a goal.
    max_recoveries : int
        Recoveries allowed per goal; the next failure fails the goal with its error code.
    spin_speed_radps, spin_angle_rad : float
        In-place rotation rate and angle of ``SPIN`` (a full turn rescans every direction).
    backup_speed_mps, backup_distance_m : float
        Reverse speed and distance of ``BACK_UP``.
    wait_s : float
        Standstill of ``WAIT`` (a dynamic obstacle may move away).
    """

    sequence: tuple[RecoveryKind, ...] = DEFAULT_SEQUENCE
    max_recoveries: int = 4
    spin_speed_radps: float = 1.0
    spin_angle_rad: float = 2.0 * math.pi
    backup_speed_mps: float = 0.08
    backup_distance_m: float = 0.15
    wait_s: float = 3.0

    def __post_init__(self) -> None:
        if self.max_recoveries < 0:
            raise ValueError(f"max_recoveries must be >= 0, got {self.max_recoveries}")
        if self.max_recoveries and not self.sequence:
            raise ValueError("recoveries are allowed but the recovery sequence is empty")
        for name in ("spin_speed_radps", "spin_angle_rad", "backup_speed_mps", "backup_distance_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.wait_s < 0.0:
            raise ValueError(f"wait_s must be >= 0, got {self.wait_s}")


@dataclass(frozen=True, slots=True)
class RunningRecovery:
    """A timed recovery in progress: the command it holds and until when (sim time, s)."""

    kind: RecoveryKind
    until_s: float
    linear: float
    angular: float


def begin_recovery(kind: RecoveryKind, now_s: float, settings: RecoverySettings) -> RunningRecovery:
    """The timed motion of a recovery started at ``now_s`` (``CLEAR_COSTMAP`` takes no time)."""
    if kind is RecoveryKind.SPIN:
        duration = settings.spin_angle_rad / settings.spin_speed_radps
        return RunningRecovery(kind, now_s + duration, 0.0, settings.spin_speed_radps)
    if kind is RecoveryKind.BACK_UP:
        duration = settings.backup_distance_m / settings.backup_speed_mps
        return RunningRecovery(kind, now_s + duration, -settings.backup_speed_mps, 0.0)
    if kind is RecoveryKind.WAIT:
        return RunningRecovery(kind, now_s + settings.wait_s, 0.0, 0.0)
    return RunningRecovery(kind, now_s, 0.0, 0.0)
