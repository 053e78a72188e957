"""Exploration state of a robot whose map is not merged yet: it explores its own map alone."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from fleetd.core.costmap.fleet_costmap import StaticCostmap
    from fleetd.core.exploration.blacklist import GoalBlacklist


@dataclass(slots=True)
class SoloExploration:
    """A robot's private exploration until a merger places its map in the shared frame.

    Attributes
    ----------
    static : StaticCostmap
        The robot's own map as a costmap (its own frame).
    blacklist : GoalBlacklist
        Failed goals, in its own frame.
    complete : bool
        True when its own map has no reachable frontier left.
    last_decision_s : float
        Sim time of its last strategy decision, s.
    """

    static: StaticCostmap
    blacklist: GoalBlacklist
    complete: bool = False
    last_decision_s: float = -1e9
