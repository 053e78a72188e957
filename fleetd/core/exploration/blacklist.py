"""Goals that failed, remembered for a while so exploration does not pick them again at once."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(slots=True)
class GoalBlacklist:
    """Disks around failed goals, each expiring after ``ttl_s`` seconds of sim time.

    Attributes
    ----------
    radius_m : float
        A goal within this distance of a blacklisted point is blacklisted too, m.
    ttl_s : float
        Lifetime of an entry, s.
    """

    radius_m: float = 0.5
    ttl_s: float = 60.0
    _points: list[tuple[float, float, float]] = field(default_factory=list)

    def add(self, x: float, y: float, now_s: float) -> None:
        """Blacklist the neighbourhood of a world point (m) from ``now_s`` on."""
        self._points.append((x, y, now_s + self.ttl_s))

    def expire(self, now_s: float) -> None:
        """Drop the entries whose time is up."""
        self._points = [point for point in self._points if point[2] > now_s]

    def blocked(self, goals_xy: np.ndarray, now_s: float) -> np.ndarray:
        """Boolean (N,) mask of the goals (N, 2 world m) that fall in a live entry."""
        self.expire(now_s)
        goals_xy = np.asarray(goals_xy, dtype=np.float64).reshape(-1, 2)
        if not self._points:
            return np.zeros(len(goals_xy), dtype=bool)
        entries = np.array([(x, y) for x, y, _ in self._points])
        distance = np.hypot(
            goals_xy[:, None, 0] - entries[None, :, 0], goals_xy[:, None, 1] - entries[None, :, 1]
        )
        return (distance <= self.radius_m).any(axis=1)

    def __len__(self) -> int:
        return len(self._points)
