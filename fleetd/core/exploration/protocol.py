"""The exploration-strategy contract and the snapshot of the fleet a strategy decides on."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

if TYPE_CHECKING:
    import numpy as np

    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.exploration.blacklist import GoalBlacklist
    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec


@dataclass(frozen=True, slots=True)
class RobotSnapshot:
    """One robot as exploration sees it, in the shared frame.

    Attributes
    ----------
    name : str
        Namespace.
    pose : Pose2D
        Current pose, m and rad.
    goal : Pose2D or None
        The exploration goal it is driving to, if any.
    needs_goal : bool
        True when it is idle and available for exploration.
    """

    name: str
    pose: Pose2D
    goal: Pose2D | None
    needs_goal: bool


@dataclass(frozen=True, slots=True)
class ExplorationView:
    """Everything a strategy may read to choose goals.

    Attributes
    ----------
    now_s : float
        Sim time, s.
    occupancy : (H, W) int8
        The merged map (OccupancyGrid values).
    spec : GridSpec
        Geometry of ``occupancy`` and ``costmap``.
    costmap : Costmap
        The merged costmap.
    robots : tuple of RobotSnapshot
        Robots taking part in exploration.
    allocator : Allocator
        Assigns robots to goals from a cost matrix.
    blacklist : GoalBlacklist
        Goals that failed recently.
    sensor_range_m : float
        LiDAR range, m (for information-gain estimates).
    """

    now_s: float
    occupancy: np.ndarray
    spec: GridSpec
    costmap: Costmap
    robots: tuple[RobotSnapshot, ...]
    allocator: Allocator
    blacklist: GoalBlacklist
    sensor_range_m: float = 3.5


@dataclass(frozen=True, slots=True)
class ExplorationDecision:
    """A strategy's answer.

    Attributes
    ----------
    goals : dict of str to Pose2D
        New goals, only for robots whose goal changes.
    idle : tuple of str
        Robots left without a reachable goal.
    complete : bool
        True when no robot can reach any goal: exploration is over.
    candidates : int
        Number of candidate goals considered (frontier clusters, tree detections).
    candidate_points : (K, 2) float64 world m, optional
        The candidates' positions, for display.
    """

    goals: dict[str, Pose2D] = field(default_factory=dict)
    idle: tuple[str, ...] = ()
    complete: bool = False
    candidates: int = 0
    candidate_points: np.ndarray | None = None


class ExplorationStrategy(Protocol):
    """Chooses where robots go next to reveal unknown space."""

    name: str

    def decide(self, view: ExplorationView) -> ExplorationDecision:
        """Return new goals for the robots that need one (and reassignments)."""
        ...
