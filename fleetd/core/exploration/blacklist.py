"""Goals that failed, remembered for a while so exploration does not pick them again at once."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class _Entry:
    x: float
    y: float
    expires_s: float
    failures: int


@dataclass(slots=True)
class GoalBlacklist:
    """Disks around failed goals; each expires ``ttl_s`` after its last failure.

    A place that failed ``max_failures`` times stays blacklisted for good, so exploration can
    end when only such places are left.

    Attributes
    ----------
    radius_m : float
        A goal within this distance of an entry is blacklisted too, m.
    ttl_s : float
        Lifetime of an entry after its latest failure, s.
    max_failures : int
        Failures after which an entry never expires.
    """

    radius_m: float = 0.5
    ttl_s: float = 30.0
    max_failures: int = 3
    _entries: list[_Entry] = field(default_factory=list)

    def add(self, x: float, y: float, now_s: float) -> None:
        """Record a failed goal at a world point (m)."""
        for entry in self._entries:
            if math.hypot(entry.x - x, entry.y - y) <= self.radius_m:
                entry.failures += 1
                entry.expires_s = self._expiry(now_s, entry.failures)
                return
        self._entries.append(_Entry(x, y, self._expiry(now_s, 1), 1))

    def snapshot(self) -> GoalBlacklist:
        """A copy that later failures do not change (for a decision taken in the background)."""
        entries = [_Entry(e.x, e.y, e.expires_s, e.failures) for e in self._entries]
        return GoalBlacklist(self.radius_m, self.ttl_s, self.max_failures, entries)

    def _expiry(self, now_s: float, failures: int) -> float:
        return math.inf if failures >= self.max_failures else now_s + self.ttl_s

    def blocked(self, goals_xy: np.ndarray, now_s: float) -> np.ndarray:
        """Boolean (N,) mask of the goals (N, 2 world m) that fall in a live entry."""
        return self._covered(goals_xy, now_s, permanent_only=False)

    def abandoned(self, goals_xy: np.ndarray) -> np.ndarray:
        """Boolean (N,) mask of the goals that fall in a permanent entry."""
        return self._covered(goals_xy, 0.0, permanent_only=True)

    def _covered(self, goals_xy: np.ndarray, now_s: float, *, permanent_only: bool) -> np.ndarray:
        goals_xy = np.asarray(goals_xy, dtype=np.float64).reshape(-1, 2)
        # expired entries are kept (inactive) so that a place's failures keep counting
        entries = [
            e
            for e in self._entries
            if math.isinf(e.expires_s) or (not permanent_only and e.expires_s > now_s)
        ]
        if not entries:
            return np.zeros(len(goals_xy), dtype=bool)
        centres = np.array([(entry.x, entry.y) for entry in entries])
        distance = np.hypot(
            goals_xy[:, None, 0] - centres[None, :, 0], goals_xy[:, None, 1] - centres[None, :, 1]
        )
        return (distance <= self.radius_m).any(axis=1)

    def __len__(self) -> int:
        """Number of places that ever failed."""
        return len(self._entries)
