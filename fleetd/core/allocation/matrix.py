"""Cost-matrix checks shared by the allocators."""

from __future__ import annotations

import numpy as np

from fleetd.core.allocation.protocol import Assignment


def validated_cost(cost: np.ndarray) -> np.ndarray:
    """Return ``cost`` as a (R, T) float64 array; NaN or -inf entries are an error.

    Raises
    ------
    ValueError
        When the matrix is not 2-D or holds NaN or negative infinity.
    """
    matrix = np.asarray(cost, dtype=np.float64)
    if matrix.ndim != 2:
        raise ValueError(f"cost matrix must be 2-D (robots x targets), got shape {matrix.shape}")
    if np.isnan(matrix).any() or np.isneginf(matrix).any():
        raise ValueError("cost matrix holds NaN or -inf; use +inf for unreachable pairs")
    return matrix


def total_cost(assignments: list[Assignment]) -> float:
    """Sum of the costs of a list of assignments."""
    return float(sum(assignment.cost for assignment in assignments))
