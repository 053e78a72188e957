"""Absolute trajectory error of a pose estimate against ground truth (RMSE)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from fleetd.core.geometry import Pose2D, wrap_angle


@dataclass(slots=True)
class TrajectoryError:
    """Running ATE of one robot: the RMS of its estimated pose's error, sample by sample.

    Both poses are in the world frame; the estimate's frame is anchored at the robot's true
    start, so no alignment is needed (or wanted: it would hide the drift).
    """

    samples: int = 0
    _sum_squared_m: float = 0.0
    _sum_squared_rad: float = 0.0

    def record(self, estimate: Pose2D, truth: Pose2D) -> None:
        """Add one sample (estimate and truth at the same time)."""
        self.samples += 1
        self._sum_squared_m += (estimate.x - truth.x) ** 2 + (estimate.y - truth.y) ** 2
        self._sum_squared_rad += wrap_angle(estimate.theta - truth.theta) ** 2

    @property
    def rmse_m(self) -> float:
        """Position RMSE, m (0 before the first sample)."""
        return math.sqrt(self._sum_squared_m / self.samples) if self.samples else 0.0

    @property
    def rmse_deg(self) -> float:
        """Heading RMSE, degrees (0 before the first sample)."""
        if not self.samples:
            return 0.0
        return math.degrees(math.sqrt(self._sum_squared_rad / self.samples))
