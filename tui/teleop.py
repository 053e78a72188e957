"""Manual driving: which robot the arrow keys drive, and the velocity each key asks for.

The terminal reports key presses (repeated while a key is held) but no releases, so every
press sends one ``teleop`` whose velocity holds for :data:`DEAD_MAN_TIMEOUT_S` of sim time:
when the keys stop, the daemon's dead-man stops the robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

FORWARD_MPS = 0.22
"""Speed of the up (and, backwards, the down) arrow, m/s."""
TURN_RADPS = 1.5
"""Turn rate of the left (counter-clockwise, +) and right arrows, rad/s."""
DEAD_MAN_TIMEOUT_S = 0.5
"""How long one key press keeps the robot moving, s of sim time."""


@dataclass(frozen=True, slots=True)
class DriveCommand:
    """A velocity for the robot: forward m/s, counter-clockwise rad/s."""

    linear_mps: float
    angular_radps: float


DRIVE_KEYS: dict[str, DriveCommand] = {
    "up": DriveCommand(FORWARD_MPS, 0.0),
    "down": DriveCommand(-FORWARD_MPS, 0.0),
    "left": DriveCommand(0.0, TURN_RADPS),
    "right": DriveCommand(0.0, -TURN_RADPS),
    "space": DriveCommand(0.0, 0.0),
}
"""The command of each driving key (space stops)."""

STOP = DRIVE_KEYS["space"]


@dataclass(frozen=True, slots=True)
class TeleopState:
    """Whether the user drives a robot, and which: ``bot`` None means autonomy for all."""

    bot: str | None = None

    @property
    def active(self) -> bool:
        """Whether the arrow keys drive a robot."""
        return self.bot is not None


def teleop_params(bot: str, command: DriveCommand) -> dict[str, Any]:
    """The params of the ``teleop`` call that sends ``command`` to ``bot``."""
    return {
        "bot": bot,
        "linear": command.linear_mps,
        "angular": command.angular_radps,
        "timeout_s": DEAD_MAN_TIMEOUT_S,
    }
