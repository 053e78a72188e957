"""The `nearest` allocator: every robot takes its own cheapest target (no coordination).

This is what explore_lite does on each robot independently: two robots may pick the same
frontier. It is the uncoordinated baseline the benchmarks compare `hungarian` and `greedy` with.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from fleetd.core.allocation.matrix import validated_cost
from fleetd.core.allocation.protocol import Assignment
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options


class NearestAllocator:
    """Each robot's row minimum; targets may be shared."""

    name = "nearest"
    exclusive = False
    """Targets are not exclusive: several robots may be sent to one target."""

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        checked_options("nearest", options, ())

    def assign(self, cost: np.ndarray) -> list[Assignment]:
        """Return, for every robot with a reachable target, its cheapest one."""
        matrix = validated_cost(cost)
        if matrix.size == 0:
            return []
        best = np.argmin(matrix, axis=1)
        values = matrix[np.arange(len(matrix)), best]
        return [
            Assignment(int(row), int(best[row]), float(values[row]))
            for row in np.flatnonzero(np.isfinite(values))
        ]


@hookimpl
def fleetd_register_allocators(register):
    """Register the `nearest` allocator."""
    register("nearest", NearestAllocator)
