"""Which robots' goals claim the space around them, so other robots are steered elsewhere.

A coordinated strategy discounts the gain of frontiers near another robot's goal. If the claims
were mutual, two robots with goals close together (or sharing one frontier) would each discount
the other's goal, both would leave it at the next decision, find it unclaimed at the one after
and come back: a two-decision oscillation (25 m office, seed 3, 4 robots: one robot switched
goals 12 times in 50 s near T99). So a place has one owner: among goals closer than the claim
radius only the robot nearest its own goal keeps its claim, and a robot whose goal left the
frontiers claims nothing.
"""

from __future__ import annotations

import numpy as np


def exclusive_claims(goals_xy: np.ndarray, to_go_m: np.ndarray, radius_m: float) -> np.ndarray:
    """Mask of the goals that keep their claim: one owner per ``radius_m`` neighbourhood.

    Goals are taken nearest-robot first (``to_go_m`` ascending, ties by index); a goal within
    ``radius_m`` of a goal already kept loses its claim (greedy non-maximum suppression).

    Parameters
    ----------
    goals_xy : (K, 2) float64
        The claimants' goals, world m.
    to_go_m : (K,) float64
        Each claimant's traversable distance to its goal, m (``inf``: unreachable, claims last).
    radius_m : float
        Goals closer than this share one place, m.

    Returns
    -------
    (K,) bool
        True where the goal keeps its claim.
    """
    goals_xy = np.asarray(goals_xy, dtype=np.float64).reshape(-1, 2)
    to_go_m = np.asarray(to_go_m, dtype=np.float64).reshape(-1)
    if len(goals_xy) != len(to_go_m):
        raise ValueError(f"{len(goals_xy)} goals but {len(to_go_m)} distances to go")
    gaps = np.hypot(*(goals_xy[:, None, :] - goals_xy[None, :, :]).transpose(2, 0, 1))
    near = gaps <= radius_m
    kept = np.zeros(len(goals_xy), dtype=bool)
    # K is the number of robots: a loop over claimants, not over cells
    for index in np.argsort(to_go_m, kind="stable"):
        kept[index] = not (near[index] & kept).any()
    return kept
