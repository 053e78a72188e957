"""The allocator contract every allocator plugin implements, and its result type."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np


@dataclass(frozen=True, slots=True)
class Assignment:
    """One robot assigned to one target.

    Attributes
    ----------
    robot : int
        Row of the cost matrix.
    target : int
        Column of the cost matrix.
    cost : float
        The matrix entry, in the caller's units (metres of traversable distance, typically).
    """

    robot: int
    target: int
    cost: float


class Allocator(Protocol):
    """Assigns robots (rows) to targets (columns) of a cost matrix.

    ``cost`` is (R, T) float64 with ``inf`` where a robot cannot reach a target. Every allocator
    returns at most one target per robot and never assigns an infinite pair; an ``exclusive``
    allocator also gives each target to at most one robot (all but the uncoordinated
    ``nearest`` baseline).
    """

    name: str
    exclusive: bool

    def assign(self, cost: np.ndarray) -> list[Assignment]:
        """Return the assignments for a cost matrix."""
        ...
