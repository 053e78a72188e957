"""Coverage of the ground truth by a map, and the time series that yields T90 and T99."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec


class CoverageReference:
    """The ground-truth cells that count for coverage, and how to score a map against them.

    Parameters
    ----------
    reachable_free : (H, W) bool
        Ground-truth free cells a robot can observe (the denominator).
    spec : GridSpec
        Geometry of the ground truth, in the shared (world) frame.
    """

    def __init__(self, reachable_free: np.ndarray, spec: GridSpec) -> None:
        rows, cols = np.nonzero(reachable_free)
        self.cell_count = len(rows)
        if self.cell_count == 0:
            raise ValueError("the coverage reference holds no reachable free cell")
        self._x, self._y = spec.cell_to_world(rows, cols)

    def coverage(self, observed: np.ndarray, spec: GridSpec, frame: Pose2D | None = None) -> float:
        """Fraction of reference cells that a map has observed.

        Parameters
        ----------
        observed : (h, w) bool
            Known cells of a map.
        spec : GridSpec
            Geometry of ``observed``.
        frame : Pose2D, optional
            Pose of the map's frame in the world frame (a robot's own map); identity if omitted.
        """
        x, y = self._x, self._y
        if frame is not None:
            local = frame.inverse().transform_points(np.column_stack((x, y)))
            x, y = local[:, 0], local[:, 1]
        rows, cols = spec.world_to_cell(x, y)
        inside = spec.contains(rows, cols)
        known = np.zeros(self.cell_count, dtype=bool)
        known[inside] = observed[rows[inside], cols[inside]]
        return float(known.mean())


@dataclass(slots=True)
class CoverageLog:
    """Coverage samples over sim time."""

    times_s: list[float] = field(default_factory=list)
    values: list[float] = field(default_factory=list)

    def record(self, time_s: float, coverage: float) -> None:
        """Append one sample."""
        self.times_s.append(time_s)
        self.values.append(coverage)

    @property
    def latest(self) -> float:
        """The newest coverage, 0 before any sample."""
        return self.values[-1] if self.values else 0.0

    def time_to(self, fraction: float) -> float | None:
        """First sim time (s) at which coverage reached ``fraction``, or None."""
        for time_s, value in zip(self.times_s, self.values, strict=True):
            if value >= fraction:
                return time_s
        return None

    def to_csv(self) -> str:
        """``sim_time_s,coverage`` lines with a header."""
        rows = ["sim_time_s,coverage"]
        rows += [f"{t:.3f},{v:.6f}" for t, v in zip(self.times_s, self.values, strict=True)]
        return "\n".join(rows) + "\n"
