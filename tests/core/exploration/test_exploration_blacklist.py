"""The failed-goal blacklist: expiry, neighbourhoods, giving up."""

from __future__ import annotations

import numpy as np

from fleetd.core.exploration.blacklist import GoalBlacklist


def test_entries_cover_a_disk_expire_and_are_given_up_after_repeated_failures():
    blacklist = GoalBlacklist(radius_m=0.5, ttl_s=10.0, max_failures=3)
    goals = np.array([[0.0, 0.0], [0.4, 0.0], [0.6, 0.0]])
    blacklist.add(0.0, 0.0, now_s=0.0)
    assert blacklist.blocked(goals, 5.0).tolist() == [True, True, False]
    assert not blacklist.blocked(goals, 10.5).any()
    blacklist.add(0.1, 0.0, now_s=20.0)  # the same place fails again: one entry
    assert len(blacklist) == 1
    assert not blacklist.abandoned(goals).any()
    blacklist.add(0.0, 0.1, now_s=40.0)
    assert blacklist.abandoned(goals).tolist() == [True, True, False]
    assert blacklist.blocked(goals, 1e9).tolist() == [True, True, False]
