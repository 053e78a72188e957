"""Manual driving (teleop): velocity commands with a dead-man timeout, per robot.

A robot under manual control leaves exploration and task allocation. Each command holds for
its timeout of sim time and then drops to zero unless a new one arrives (the dead-man); a
robot that receives no command for ``release_after_s`` goes back to autonomy by itself, so a
vanished operator never parks a robot for good.
"""

from __future__ import annotations

from dataclasses import dataclass

RELEASE_AFTER_S = 30.0
"""Sim time without a command after which a robot returns to autonomy, s."""


@dataclass(slots=True)
class ManualCommand:
    """The latest command of one manually driven robot (m/s, rad/s, sim-time s)."""

    linear: float
    angular: float
    until_s: float
    last_command_s: float


class ManualControl:
    """The robots under manual control and their latest commands.

    Parameters
    ----------
    release_after_s : float
        Sim time without a command after which a robot is released, s.
    """

    def __init__(self, release_after_s: float = RELEASE_AFTER_S) -> None:
        self.release_after_s = release_after_s
        self._commands: dict[str, ManualCommand] = {}

    def __contains__(self, bot: object) -> bool:
        return bot in self._commands

    @property
    def robots(self) -> frozenset[str]:
        """Names of the robots under manual control."""
        return frozenset(self._commands)

    def command(
        self, bot: str, linear: float, angular: float, now_s: float, timeout_s: float
    ) -> ManualCommand:
        """Drive ``bot`` at (``linear``, ``angular``) for ``timeout_s`` from ``now_s``."""
        command = ManualCommand(linear, angular, now_s + timeout_s, now_s)
        self._commands[bot] = command
        return command

    def release(self, bot: str) -> bool:
        """Return ``bot`` to autonomy; False if it was not under manual control."""
        return self._commands.pop(bot, None) is not None

    def velocity(self, bot: str, now_s: float) -> tuple[float, float]:
        """The command to send ``bot`` now: its latest, or zero once that has timed out."""
        command = self._commands[bot]
        if now_s >= command.until_s:
            return 0.0, 0.0
        return command.linear, command.angular

    def expired(self, now_s: float) -> list[str]:
        """Release and return the robots that received no command for ``release_after_s``."""
        stale = [
            bot
            for bot, command in self._commands.items()
            if now_s - command.last_command_s >= self.release_after_s
        ]
        for bot in stale:
            del self._commands[bot]
        return stale
