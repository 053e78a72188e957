"""The `hungarian` allocator: minimum total cost with scipy's linear_sum_assignment.

Non-square matrices are padded as the design report prescribes: dummy targets cost 0 when
robots outnumber targets, dummy robots cost ``dummy_cost`` (1e6) when targets outnumber robots.
Unreachable pairs carry a cost larger than any padding and are dropped from the result.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from fleetd.core.allocation.matrix import validated_cost
from fleetd.core.allocation.protocol import Assignment
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options

_OPTIONS = ("dummy_cost",)


class HungarianAllocator:
    """Optimal assignment (Kuhn-Munkres) of robots to targets."""

    name = "hungarian"
    exclusive = True

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = checked_options("hungarian", options, _OPTIONS)
        self.dummy_cost = float(options.get("dummy_cost", 1e6))

    def assign(self, cost: np.ndarray) -> list[Assignment]:
        """Return the minimum-total-cost assignment, unreachable pairs excluded."""
        matrix = validated_cost(cost)
        robots, targets = matrix.shape
        if robots == 0 or targets == 0:
            return []
        finite = np.isfinite(matrix)
        if not finite.any():
            return []
        unreachable = max(self.dummy_cost, float(matrix[finite].max())) * 10.0 + 1.0
        size = max(robots, targets)
        padded = np.full((size, size), 0.0 if robots > targets else self.dummy_cost)
        padded[:robots, :targets] = np.where(finite, matrix, unreachable)
        rows, cols = linear_sum_assignment(padded)
        keep = (rows < robots) & (cols < targets)
        rows, cols = rows[keep], cols[keep]
        reachable = finite[rows, cols]
        return [
            Assignment(int(row), int(col), float(matrix[row, col]))
            for row, col in zip(rows[reachable], cols[reachable], strict=True)
        ]


@hookimpl
def fleetd_register_allocators(register):
    """Register the `hungarian` allocator."""
    register("hungarian", HungarianAllocator)
