"""The global-planner Protocol and the endpoint checks every planner shares."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Protocol, runtime_checkable

from fleetd.core.costmap.values import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)
from fleetd.core.planning.result import PlanResult, PlanStatus

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.geometry import Pose2D


@runtime_checkable
class Planner(Protocol):
    """A global planner: costmap, start and goal in, a :class:`PlanResult` out.

    Every planner plugin is built by a factory taking one options mapping and reports failures
    as :class:`PlanResult` statuses, never by raising; it starts with :func:`check_endpoints`.
    """

    name: str

    def plan(
        self, costmap: Costmap, start: Pose2D, goal: Pose2D, *, timeout_s: float = 1.0
    ) -> PlanResult:
        """Plan from ``start`` to ``goal`` (world poses, m) within ``timeout_s`` seconds."""
        ...


def check_endpoints(costmap: Costmap, start: Pose2D, goal: Pose2D) -> PlanResult | None:
    """Reject start and goal poses no planner can use, as Nav2 planners do.

    Checks, in order: start inside the map, goal inside the map, start not occupied, goal not
    occupied. Unknown cells are resolved as :meth:`Costmap.planning_cost` does.

    Start and goal are held to different limits. A start is occupied only at
    ``LETHAL_OBSTACLE`` (254): a robot whose centre has drifted into inflated or even
    inscribed cost (253) must still be able to plan its way out, as Nav2's Smac 2D planner
    allows; the search never charges the cell it starts from. A goal must be traversable
    (< ``INSCRIBED_INFLATED_OBSTACLE``, 253), since the robot has to stop there.

    Parameters
    ----------
    costmap : Costmap
        The costmap to plan on.
    start, goal : Pose2D
        World poses, m (headings are not checked).

    Returns
    -------
    PlanResult or None
        A failed result (``START_OUTSIDE_MAP``, ``GOAL_OUTSIDE_MAP``, ``START_OCCUPIED`` or
        ``GOAL_OCCUPIED``) whose message names the pose, cell and cost; ``None`` when both
        endpoints are usable.

    Raises
    ------
    ValueError
        If ``costmap.cost`` does not match ``costmap.spec``.
    """
    if costmap.cost.shape != costmap.spec.shape:
        raise ValueError(
            f"costmap.cost has shape {costmap.cost.shape} but its spec says "
            f"{costmap.spec.shape} (height, width)"
        )
    for what, pose, status in (
        ("start", start, PlanStatus.START_OUTSIDE_MAP),
        ("goal", goal, PlanStatus.GOAL_OUTSIDE_MAP),
    ):
        problem = _outside_map(costmap, pose)
        if problem:
            return PlanResult.failure(status, f"{what} pose {_xy(pose)} {problem}")
    for what, pose, status, limit in (
        ("start", start, PlanStatus.START_OCCUPIED, LETHAL_OBSTACLE),
        ("goal", goal, PlanStatus.GOAL_OCCUPIED, INSCRIBED_INFLATED_OBSTACLE),
    ):
        row, col = costmap.spec.world_to_cell(pose.x, pose.y)
        raw = int(costmap.cost[row, col])
        resolved = _resolved_cost(costmap, raw)
        if resolved >= limit:
            return PlanResult.failure(
                status,
                f"{what} pose {_xy(pose)} is in cell (row {row}, col {col}) with cost "
                f"{_describe_cost(costmap, raw)}; a {what} needs cost < {limit}",
            )
    return None


def _outside_map(costmap: Costmap, pose: Pose2D) -> str:
    """Why ``pose`` is not on the map, or ``""`` when it is."""
    if not (math.isfinite(pose.x) and math.isfinite(pose.y)):
        return "is not a finite position"
    spec = costmap.spec
    row, col = spec.world_to_cell(pose.x, pose.y)
    if spec.contains(row, col):
        return ""
    x_min, x_max, y_min, y_max = spec.extent
    return (
        f"is outside the map: cell (row {row}, col {col}) is not in the "
        f"{spec.height}x{spec.width} grid covering x {x_min:.3f}..{x_max:.3f} m, "
        f"y {y_min:.3f}..{y_max:.3f} m"
    )


def _resolved_cost(costmap: Costmap, raw: int) -> int:
    """One cell's planning cost, resolved exactly as :meth:`Costmap.planning_cost` does."""
    if raw != NO_INFORMATION:
        return raw
    return costmap.unknown_cost if costmap.unknown_traversable else LETHAL_OBSTACLE


def _describe_cost(costmap: Costmap, raw: int) -> str:
    if raw == NO_INFORMATION and not costmap.unknown_traversable:
        return f"{raw} (unknown space, which this costmap does not let planners cross)"
    if raw == NO_INFORMATION:
        return f"{raw} (unknown space, charged unknown_cost={costmap.unknown_cost})"
    if raw == LETHAL_OBSTACLE:
        return f"{raw} (lethal obstacle)"
    if raw == INSCRIBED_INFLATED_OBSTACLE:
        return f"{raw} (inscribed inflated: the robot would touch an obstacle)"
    return str(raw)


def _xy(pose: Pose2D) -> str:
    return f"(x={pose.x:.3f}, y={pose.y:.3f})"
