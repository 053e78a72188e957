"""End to end: a robot in real PyBullet explores a small unknown office until its map is done."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.exploration.occupancy import known_free, known_occupied
from fleetd.core.fleet.mission import MissionPhase
from fleetd.core.metrics.summary import summarize
from fleetd.plugins.manager import PluginManager

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def plugins() -> PluginManager:
    manager = PluginManager()
    manager.load()
    return manager


def test_one_robot_explores_a_small_office_completely(plugins):
    config = FleetConfig().with_overrides(
        {"world.name": "office", "world.size_m": 10.0, "world.seed": 3, "run.max_sim_time_s": 900}
    )
    setup = build_exploration(config, plugins)
    mission = setup.mission
    world = setup.world
    clearance_m = ndimage.distance_transform_edt(world.free_mask()) * world.spec.resolution
    try:
        closest_m = np.inf
        while not mission.done:
            mission.step()
            pose = setup.sim.true_pose("bot0")
            row, col = world.spec.world_to_cell(pose.x, pose.y)
            closest_m = min(closest_m, clearance_m[row, col])
        # the robot centre never came closer to a wall than its body allows
        assert closest_m >= 0.09
        assert mission.phase is MissionPhase.COMPLETE
        assert mission.coverage.latest >= 0.99
        # coverage really rose over time, and the log agrees with the final value
        values = np.array(mission.coverage.values)
        assert values[0] < 0.5 and values[-1] >= 0.99
        assert mission.coverage.time_to(0.99) is not None
        assert setup.sim.collision_count() == 0
        assert setup.agents[0].path_length_m > 5.0

        # the merged map agrees with the ground truth where it has an opinion
        merged = mission.merged
        occupancy = merged.occupancy()
        rows, cols = np.nonzero(occupancy >= 0)
        x, y = merged.spec.cell_to_world(rows, cols)
        truth_rows, truth_cols = setup.world.spec.world_to_cell(x, y)
        inside = setup.world.spec.contains(truth_rows, truth_cols)
        truth = setup.world.occupancy[truth_rows[inside], truth_cols[inside]]
        mapped = occupancy[rows[inside], cols[inside]]
        free_ok = (known_free(mapped) & (truth == 0)).sum()
        occupied_ok = (known_occupied(mapped) & (truth == 100)).sum()
        classified = (known_free(mapped) | known_occupied(mapped)).sum()
        assert (free_ok + occupied_ok) / classified >= 0.97
    finally:
        setup.close()


def test_three_robots_share_the_work_without_colliding(plugins):
    config = FleetConfig().with_overrides(
        {
            "world.name": "office",
            "world.size_m": 12.0,
            "world.seed": 5,
            "robots.count": 3,
            "robots.start_mode": "close",
            "run.max_sim_time_s": 900,
        }
    )
    setup = build_exploration(config, plugins)
    mission = setup.mission
    try:
        mission.run()
        assert mission.phase is MissionPhase.COMPLETE
        assert mission.coverage.latest >= 0.99
        assert setup.sim.collision_count() == 0
        summary = summarize(mission, wall_time_s=1.0)
        # every robot explored a real share of the office, and the fused map is the union
        assert min(summary.robot_coverage) > 0.15
        assert max(summary.robot_coverage) < 0.95, summary.robot_coverage  # nobody did it alone
        assert summary.overlap_rate < 1.5
        assert all(length > 3.0 for length in summary.path_length_m)
        assert set(mission.merged.frames) == {"bot0", "bot1", "bot2"}
        # every goal given ended reached, replaced or failed, or is still being driven to
        driving = sum(goal is not None for goal in mission.goals.values())
        ended = summary.goals_reached + summary.goals_replaced + summary.goals_failed
        assert ended + driving == summary.goals_assigned
        assert summary.goals_replaced > 0  # frontiers recede while the robots drive to them
    finally:
        setup.close()


def test_a_slanted_start_room_doorway_is_still_a_frontier(plugins):
    """Seed 3 of the 25 m office starts two robots in a room whose doorway they first see at a
    slant: a frontier of fewer than 15 cells. With a 15-cell minimum the mission wrongly ended
    at 28 s with 5.6 % coverage; the default (8) must keep exploring. (The scenario is the one
    of length-only gains, as when it was found: with the area gain the robots' first moves
    differ and they see the doorway straighter. Since the LiDAR meets the robots' bodies in
    closed form their trajectories differ slightly and the 15-cell run no longer ends early:
    the size rule itself is tested on a hand-made doorway in test_exploration_frontiers.)"""
    config = FleetConfig().with_overrides(
        {
            "world.size_m": 25.0,
            "world.seed": 3,
            "sim.seed": 3,
            # the trajectories of when it was found: no command latency, synchronous lidars
            "sim.execution": "lockstep",
            "sim.lidar_phases": 1,
            "robots.count": 2,
            "robots.start_mode": "close",
            "run.max_sim_time_s": 60.0,
            "plugins.frontier.area_gain_weight": 0.0,
            # and the robots' first choices of then: a plain-sum assignment without claims
            "plugins.frontier.assignment_exponent": 1.0,
            "plugins.frontier.claim_discount": 0.0,
        }
    )
    setup = build_exploration(config, plugins)
    try:
        setup.mission.run()
        ended_early = setup.mission.phase is MissionPhase.COMPLETE
        coverage = setup.mission.coverage.latest
    finally:
        setup.close()
    assert not ended_early and coverage > 0.07  # still rising at 60 s


def test_a_robot_not_merged_yet_decides_on_its_map_after_the_map_grew(plugins):
    """With the `overlap` merger a robot explores on its own map until the merger places it.
    Its map grows at any scan that reaches past it, its costmap at map updates; a decision in
    between met a costmap smaller than the map, and the mission stopped with a broadcast error
    (`fleetd explore --world maze --robots 8 --merger overlap`)."""
    config = FleetConfig().with_overrides(
        {"robots.count": 2, "merging.merger": "overlap", "run.max_sim_time_s": 30.0},
        source="test",
    )
    setup = build_exploration(config, plugins)
    try:
        mission = setup.mission
        mission.settings = replace(mission.settings, map_update_period_s=60.0)
        mission.run_for(2.0)
        agent = mission.agent("bot1")
        assert agent.solo is not None and agent.solo.static.costmap is not None
        spec = agent.mapper.spec
        agent.mapper.ensure_contains(
            spec.origin_x - 1.0, spec.origin_x, spec.origin_y, spec.origin_y
        )
        assert agent.mapper.spec.shape != agent.solo.static.costmap.spec.shape
        agent.solo.last_decision_s = -1e9  # the next control period decides, before a map update
        mission.step()
        assert agent.solo.last_decision_s == mission.backend.time_s
        assert agent.solo.static.costmap.spec == agent.mapper.spec
        assert mission.goals["bot1"] is not None
    finally:
        setup.close()


def test_robots_not_placed_yet_explore_while_the_fleet_serves(plugins):
    """Serving from the start (`fleetd serve` without --explore-first) with the `overlap`
    merger: tasks are in the anchor's frame, so a robot not placed yet can take none; it maps
    on its own, or it would never overlap the others' map enough to be placed."""
    config = FleetConfig().with_overrides(
        {
            "world.name": "office",
            "world.size_m": 10.0,
            "world.seed": 3,
            "robots.count": 3,
            "merging.merger": "overlap",
        },
        source="test",
    )
    setup = build_exploration(config, plugins, explore=False, serve_tasks=True)
    try:
        mission = setup.mission
        mission.run_for(30.0)
        assert mission.phase is MissionPhase.SERVING
        for name in ("bot1", "bot2"):
            agent = mission.agent(name)
            assert not agent.merged
            assert agent.path_length_m > 3.0
            assert agent.solo is not None and agent.solo.last_decision_s > 0.0
        assert mission.agent("bot0").path_length_m < 0.5  # no task: the anchor stays put
    finally:
        setup.close()


def test_eight_robots_with_unknown_start_poses_merge_every_map_accurately(plugins):
    """`fleetd explore --robots 8 --merger overlap --seed 7`: every robot's map is placed,
    the map completed and every placement close to the truth. Before wall faces counted in
    the overlap score, four robots here were placed on the far faces of walls and ended up to
    0.50 m and 1.9 deg off."""
    config = FleetConfig().with_overrides(
        {
            "robots.count": 8,
            "merging.merger": "overlap",
            "world.seed": 7,
            "sim.seed": 7,
            "run.max_sim_time_s": 600.0,
        },
        source="test",
    )
    setup = build_exploration(config, plugins)
    try:
        mission = setup.mission
        mission.run()
        summary = summarize(mission, 1.0)
    finally:
        setup.close()
    assert mission.phase is MissionPhase.COMPLETE and summary.coverage >= 0.99
    assert summary.collisions == 0
    assert None not in summary.merge_rotation_error_deg
    assert max(summary.merge_rotation_error_deg) < 1.0, summary.merge_rotation_error_deg
    assert max(summary.merge_translation_error_m) < 0.25, summary.merge_translation_error_m
