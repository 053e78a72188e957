"""End to end: exploring from drifting odometry, with and without PLICP scan matching."""

from __future__ import annotations

import time

import pytest

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.metrics.summary import ExplorationSummary, summarize
from fleetd.plugins.manager import PluginManager

pytestmark = pytest.mark.slow


def explore(pose_source: str) -> ExplorationSummary:
    plugins = PluginManager()
    plugins.load()
    config = FleetConfig().with_overrides(
        {
            "world.name": "office",
            "world.size_m": 10.0,
            "world.seed": 3,
            "robots.count": 2,
            "run.max_sim_time_s": 300,
            "mapping.pose_source": pose_source,
        }
    )
    setup = build_exploration(config, plugins)
    started = time.perf_counter()
    try:
        setup.mission.run()
        return summarize(setup.mission, time.perf_counter() - started)
    finally:
        setup.close()


def test_plicp_keeps_the_map_right_where_odometry_drifts():
    odometry = explore("odometry")
    plicp = explore("plicp")
    assert plicp.pose_source == "plicp" and odometry.pose_source == "odometry"
    assert len(plicp.ate_m) == len(plicp.ate_deg) == 2
    assert plicp.complete and plicp.coverage >= 0.99
    assert max(plicp.ate_m) < 0.15 and max(plicp.ate_deg) < 2.0
    # the default odometry errors drift by decimetres within minutes; PLICP removes most of it
    assert sum(plicp.ate_m) <= 0.2 * sum(odometry.ate_m)
    assert plicp.map_agreement is not None and odometry.map_agreement is not None
    assert plicp.map_agreement >= 0.95 > odometry.map_agreement
    matching = plicp.scan_matching
    assert matching["accepted"] >= 0.95 * matching["scans"]
    assert matching["accepted"] + matching["fallbacks"] + matching["bootstrap"] == matching["scans"]
    assert odometry.scan_matching == {}
