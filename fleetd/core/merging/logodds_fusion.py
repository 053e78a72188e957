"""Log-odds fusion of robot maps with known frames (eqs. 4-6 of the design report)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from fleetd.core.merging.maps import MergedMap
from fleetd.core.merging.warp import covering_spec, fuse_warped, plan_warp, transformed_bounds

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.core.geometry import Pose2D
    from fleetd.core.merging.maps import RobotMap


def fuse_log_odds(
    maps: Sequence[RobotMap],
    *,
    l_min: float = -2.0,
    l_max: float = 3.5,
) -> MergedMap:
    """Sum the log-odds of every map with a known frame, per shared-frame cell, clamped.

    Summing log-odds is the product of odds of eq. 5; eq. 4 turns it back into a probability.

    Parameters
    ----------
    maps : sequence of RobotMap
        Maps whose ``frame_in_world`` is set; others are skipped. All share one resolution.
    l_min, l_max : float
        Clamping bounds of the fused log-odds.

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
    log_odds, observed = fuse_warped(
        [plan_warp(m.spec, frames[m.name], spec) for m in placed],
        [(m.log_odds, m.observed) for m in placed],
        spec.shape,
        l_min,
        l_max,
    )
    return MergedMap(
        log_odds=log_odds,
        observed=observed,
        spec=spec,
        frames=frames,
        scores={m.name: 1.0 for m in placed},
    )
