"""The `greedy` allocator: repeatedly take the cheapest remaining (robot, target) pair."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from fleetd.core.allocation.matrix import validated_cost
from fleetd.core.allocation.protocol import Assignment
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options


class GreedyAllocator:
    """Cheapest-pair-first assignment; O(R*T log(R*T))."""

    name = "greedy"
    exclusive = True

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        checked_options("greedy", options, ())

    def assign(self, cost: np.ndarray) -> list[Assignment]:
        """Return the greedy assignment, unreachable pairs excluded."""
        matrix = validated_cost(cost)
        if matrix.size == 0:
            return []
        order = np.argsort(matrix, axis=None, kind="stable")
        rows, cols = np.unravel_index(order, matrix.shape)
        robot_free = np.ones(matrix.shape[0], dtype=bool)
        target_free = np.ones(matrix.shape[1], dtype=bool)
        assignments: list[Assignment] = []
        limit = min(matrix.shape)
        for row, col in zip(rows, cols, strict=True):
            value = matrix[row, col]
            if not np.isfinite(value) or len(assignments) == limit:
                break
            if robot_free[row] and target_free[col]:
                robot_free[row] = target_free[col] = False
                assignments.append(Assignment(int(row), int(col), float(value)))
        return assignments


@hookimpl
def fleetd_register_allocators(register):
    """Register the `greedy` allocator."""
    register("greedy", GreedyAllocator)
