"""Log-odds fusion of robot maps with known frames (eqs. 4-6 of the design report)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.merging.maps import MergedMap
from fleetd.core.merging.warp import WarpPlan, covering_spec, plan_warp, transformed_bounds

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.core.geometry import Pose2D
    from fleetd.core.grid import GridSpec
    from fleetd.core.merging.maps import RobotMap

PlanCache = dict[str, tuple[tuple["GridSpec", "Pose2D", "GridSpec"], WarpPlan]]
"""Warp plans kept between merges, by robot name, with the geometry they were made for."""


def fuse_log_odds(
    maps: Sequence[RobotMap],
    *,
    l_min: float = -2.0,
    l_max: float = 3.5,
    plans: PlanCache | None = None,
) -> MergedMap:
    """Sum the log-odds of every map with a known frame, per shared-frame cell, clamped.

    Summing log-odds is the product of odds of eq. 5; eq. 4 turns it back into a probability.

    Parameters
    ----------
    maps : sequence of RobotMap
        Maps whose ``frame_in_world`` is set; others are skipped. All share one resolution.
    l_min, l_max : float
        Clamping bounds of the fused log-odds.
    plans : dict, optional
        A cache of warp plans, reused while a robot's map geometry, frame and the merged
        geometry stay the same (pass the same dict to every call).

    Raises
    ------
    ValueError
        When resolutions differ (resample explicitly first) or no map has a known frame.
    """
    placed = [robot_map for robot_map in maps if robot_map.frame_in_world is not None]
    if not placed:
        raise ValueError("no robot map has a known frame to merge")
    resolutions = {robot_map.spec.resolution for robot_map in placed}
    if len(resolutions) != 1:
        names = ", ".join(f"{m.name}={m.spec.resolution}" for m in placed)
        raise ValueError(f"robot maps have different resolutions ({names}); resample them first")
    frames: dict[str, Pose2D] = {m.name: m.frame_in_world for m in placed if m.frame_in_world}
    spec = covering_spec(
        [transformed_bounds(m.spec, frames[m.name]) for m in placed], resolutions.pop()
    )
    cache: PlanCache = {} if plans is None else plans
    log_odds = np.zeros(spec.shape, dtype=np.float32)
    observed = np.zeros(spec.shape, dtype=bool)
    for robot_map in placed:
        key = (robot_map.spec, frames[robot_map.name], spec)
        cached = cache.get(robot_map.name)
        if cached is None or cached[0] != key:
            cached = (key, plan_warp(robot_map.spec, frames[robot_map.name], spec))
            cache[robot_map.name] = cached
        plan = cached[1]
        plan.add_into(log_odds, observed, robot_map.log_odds, robot_map.observed)
    np.clip(log_odds, l_min, l_max, out=log_odds)
    return MergedMap(
        log_odds=log_odds,
        observed=observed,
        spec=spec,
        frames=frames,
        scores={m.name: 1.0 for m in placed},
    )
