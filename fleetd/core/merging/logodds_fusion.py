"""Log-odds fusion of robot maps with known frames (eqs. 4-6 of the design report)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.merging.maps import MergedMap
from fleetd.core.merging.warp import covering_spec, transformed_bounds, warp_into

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.core.merging.maps import RobotMap


def fuse_log_odds(
    maps: Sequence[RobotMap], *, l_min: float = -2.0, l_max: float = 3.5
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
    resolution = resolutions.pop()
    spec = covering_spec(
        [transformed_bounds(m.spec, m.frame_in_world) for m in placed if m.frame_in_world],
        resolution,
    )
    log_odds = np.zeros(spec.shape, dtype=np.float32)
    observed = np.zeros(spec.shape, dtype=bool)
    for robot_map in placed:
        assert robot_map.frame_in_world is not None
        window, values = warp_into(
            robot_map.log_odds, robot_map.spec, robot_map.frame_in_world, spec, 0.0
        )
        log_odds[window] += values
        _, seen = warp_into(
            robot_map.observed, robot_map.spec, robot_map.frame_in_world, spec, False
        )
        observed[window] |= seen
    np.clip(log_odds, l_min, l_max, out=log_odds)
    return MergedMap(
        log_odds=log_odds,
        observed=observed,
        spec=spec,
        frames={m.name: m.frame_in_world for m in placed if m.frame_in_world is not None},
        scores={m.name: 1.0 for m in placed},
    )
