"""ComputePathToPose for one robot of the fleet: plan on its costmap without driving."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.planning.result import PlanResult, PlanStatus

if TYPE_CHECKING:
    from collections.abc import Mapping

    from fleetd.core.fleet.agent import RobotAgent
    from fleetd.core.geometry import Pose2D
    from fleetd.core.planning.protocol import Planner


def _failure(status: PlanStatus, message: str) -> PlanResult:
    return PlanResult(status, np.zeros((0, 2)), 0.0, float("inf"), 0.0, message)


def compute_path_to_pose(
    agent: RobotAgent,
    goal: Pose2D,
    *,
    start: Pose2D | None = None,
    planner_id: str | None = None,
    planners: Mapping[str, Planner] | None = None,
    timeout_s: float = 1.0,
) -> PlanResult:
    """Plan a path for ``agent`` as Nav2's ComputePathToPose action does.

    Parameters
    ----------
    agent : RobotAgent
        The robot; its current costmap (shared frame once merged) is planned on.
    goal : Pose2D
        Goal pose in the robot's working frame, m.
    start : Pose2D, optional
        Start pose; the robot's current pose when omitted.
    planner_id : str, optional
        Name of an installed planner in ``planners``; the robot's own planner when omitted.
    planners : mapping of str to Planner, optional
        The planners ``planner_id`` may name.
    timeout_s : float
        Planning budget, s.

    Returns
    -------
    PlanResult
        The path with its Nav2 result code, message and planning time; ``INVALID_PLANNER``
        for an unknown ``planner_id`` (naming the installed ones), ``UNKNOWN`` before the robot
        has a costmap.
    """
    if planner_id is None:
        planner = agent.navigator.planner
    else:
        known = dict(planners or {})
        if planner_id not in known:
            names = ", ".join(sorted(known)) or "none"
            return _failure(
                PlanStatus.INVALID_PLANNER,
                f"planner {planner_id!r} is not installed; installed: {names}",
            )
        planner = known[planner_id]
    costmap = agent.current_costmap()
    if costmap is None:
        return _failure(PlanStatus.UNKNOWN, f"{agent.name} has no costmap yet (no scan so far)")
    return planner.plan(costmap, start or agent.working_pose, goal, timeout_s=timeout_s)
