"""Navigation in real PyBullet: the robot reaches goals, refuses bad ones, never hangs."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.layered import LayeredCostmap
from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.navigator import GoalOptions, Navigator, NavigatorSettings
from fleetd.core.navigation.recovery import RecoveryKind, RecoverySettings
from fleetd.core.navigation.result import FollowErrorCode, NavStatus
from fleetd.core.planning.result import PlanStatus
from fleetd.core.sim.pybullet_sim import PyBulletSim
from fleetd.core.world.occupancy_map import OccupancyMap
from plugins_builtin.astar import AStarPlanner

RES = 0.05
CONTROL_DT = 0.1


def two_rooms() -> OccupancyMap:
    """Two 3 m rooms joined by a 1 m door, 0.2 m walls; 7 m x 4 m overall."""
    width, height = round(7.0 / RES), round(4.0 / RES)
    solid = np.zeros((height, width), dtype=bool)
    solid[:4, :] = solid[-4:, :] = solid[:, :4] = solid[:, -4:] = True
    mid = width // 2
    solid[:, mid - 2 : mid + 2] = True
    door = slice(height // 2 - 10, height // 2 + 10)
    solid[door, mid - 2 : mid + 2] = False
    return OccupancyMap.from_solid(solid, GridSpec(RES, -3.5, -2.0, width, height))


def drive(
    sim: PyBulletSim, navigator: Navigator, costmap, goal: Pose2D, limit_s: float
) -> NavStatus:
    navigator.start(goal, sim.time_s, sim.true_pose("bot0"))
    while navigator.active and sim.time_s < limit_s:
        pose = sim.true_pose("bot0")
        linear, angular = navigator.update(sim.time_s, pose, costmap, CONTROL_DT)
        sim.command_velocity("bot0", linear, angular)
        sim.step(CONTROL_DT)
    sim.command_velocity("bot0", 0.0, 0.0)
    return navigator.status


@pytest.fixture
def world_and_costmap():
    world = two_rooms()
    layered = LayeredCostmap(world.spec, inflation_layer=InflationLayer(0.105, 0.45, 3.0))
    layered.update_from_map(world.occupancy, world.spec)
    return world, layered.costmap()


def test_robot_drives_through_the_door_to_the_goal(world_and_costmap):
    world, costmap = world_and_costmap
    with PyBulletSim(world) as sim:
        sim.add_robot("bot0", Pose2D(-2.3, -1.0, 0.0))
        navigator = Navigator(AStarPlanner({}))
        goal = Pose2D(2.4, 1.0, 0.0)
        status = drive(sim, navigator, costmap, goal, limit_s=90.0)
        assert status is NavStatus.SUCCEEDED, navigator.last_result
        assert sim.true_pose("bot0").distance_to(goal) <= 0.2
        assert sim.collision_count() == 0
        result = navigator.last_result
        assert result.error_code == 0
        # the door forces a detour; the driven distance is near the planned one
        assert 4.8 < result.distance_m < 7.5
        assert result.duration_s < 60.0


def test_goal_inside_a_wall_fails_at_once_with_goal_occupied(world_and_costmap):
    world, costmap = world_and_costmap
    with PyBulletSim(world) as sim:
        sim.add_robot("bot0", Pose2D(-2.3, -1.0, 0.0))
        navigator = Navigator(AStarPlanner({}))
        status = drive(sim, navigator, costmap, Pose2D(0.0, 1.5, 0.0), limit_s=5.0)
        assert status is NavStatus.FAILED
        assert navigator.last_result.error_code == PlanStatus.GOAL_OCCUPIED
        assert "goal" in navigator.last_result.message.lower()
        assert sim.time_s < 1.0


def test_goal_near_a_wall_ahead_is_reached(world_and_costmap):
    # 0.2 m from the wall's face: the goal cell is passable, but the arc the controller checks
    # (at least 0.3 m ahead) runs into the wall's inscribed cost before the robot arrives
    world, costmap = world_and_costmap
    goal = Pose2D(-0.3, 1.0, 0.0)
    row, col = costmap.spec.world_to_cell(goal.x, goal.y)
    assert costmap.cost[row, col] < 253
    with PyBulletSim(world) as sim:
        sim.add_robot("bot0", Pose2D(-2.3, 1.0, 0.0))
        navigator = Navigator(AStarPlanner({}))
        status = drive(sim, navigator, costmap, goal, limit_s=40.0)
        assert status is NavStatus.SUCCEEDED, navigator.last_result
        assert sim.true_pose("bot0").distance_to(goal) <= 0.2
        assert sim.collision_count() == 0
        assert navigator.recoveries_total == 0


def _with_blob(costmap, x: float, y: float, radius_m: float):
    """The costmap with a lethal disc at (x, y): something the map does not hold."""
    rows, cols = np.indices(costmap.cost.shape)
    centre_x, centre_y = costmap.spec.cell_to_world(rows, cols)
    cost = costmap.cost.copy()
    cost[np.hypot(centre_x - x, centre_y - y) <= radius_m] = 254
    return dataclasses.replace(costmap, cost=cost)


@pytest.mark.parametrize(
    ("map_known", "max_recoveries"),
    [(True, None), (False, None), (True, 0)],
    ids=["waits", "no-map", "no-recoveries"],
)
def test_goal_occupied_by_what_the_map_lacks_is_retried(
    world_and_costmap, map_known, max_recoveries
):
    # an obstacle stands on the goal for the first 6 s; the map has room there
    world, costmap = world_and_costmap
    goal = Pose2D(1.5, 1.0, 0.0)
    blocked = _with_blob(costmap, goal.x, goal.y, 0.35)
    with PyBulletSim(world) as sim:
        sim.add_robot("bot0", Pose2D(-2.3, -1.0, 0.0))
        navigator = Navigator(AStarPlanner({}))
        if map_known:
            navigator.map_costmap = lambda: costmap
        options = GoalOptions(max_recoveries=max_recoveries)
        navigator.start(goal, sim.time_s, sim.true_pose("bot0"), options)
        while navigator.active and sim.time_s < 60.0:
            now = sim.time_s
            current = blocked if now < 6.0 else costmap
            linear, angular = navigator.update(now, sim.true_pose("bot0"), current, CONTROL_DT)
            sim.command_velocity("bot0", linear, angular)
            sim.step(CONTROL_DT)
        assert navigator.goal_free_on_map() is map_known
        if map_known and max_recoveries is None:
            assert navigator.status is NavStatus.SUCCEEDED, navigator.last_result
            assert sim.true_pose("bot0").distance_to(goal) <= 0.2
        else:
            # nothing tells a wall from a passing obstacle, or the goal (a frontier's) is
            # not worth waiting for: it fails at once, as before
            assert navigator.status is NavStatus.FAILED
            assert navigator.last_result.error_code == PlanStatus.GOAL_OCCUPIED
            assert sim.time_s < 1.0


def _walled_in(world: OccupancyMap) -> OccupancyMap:
    """The two rooms with a block the robot's map lacks, across its way to x = -0.5 m."""
    blocked = np.array(world.occupancy)
    rows, cols = world.spec.world_to_cell(np.array([-1.2]), np.array([-1.0]))
    blocked[rows[0] - 12 : rows[0] + 12, cols[0] - 2 : cols[0] + 2] = 100
    return OccupancyMap(blocked, world.spec)


@pytest.mark.parametrize("max_recoveries", [0, 4])
def test_unmapped_obstacle_ends_in_no_progress_after_the_recoveries(
    world_and_costmap, max_recoveries
):
    world, costmap = world_and_costmap
    with PyBulletSim(_walled_in(world)) as sim:
        sim.add_robot("bot0", Pose2D(-2.3, -1.0, 0.0))
        settings = NavigatorSettings(
            progress_timeout_s=5.0, recovery=RecoverySettings(max_recoveries=max_recoveries)
        )
        navigator = Navigator(AStarPlanner({}), settings=settings)
        cleared = []
        navigator.clear_obstacles = lambda: cleared.append(sim.time_s)
        seen = []
        navigator.start(Pose2D(-0.5, -1.0, 0.0), sim.time_s, sim.true_pose("bot0"))
        turned = 0.0
        while navigator.active and sim.time_s < 90.0:
            before = sim.true_pose("bot0")
            linear, angular = navigator.update(sim.time_s, before, costmap, CONTROL_DT)
            if navigator.recovering is not None and navigator.recovering not in seen:
                seen.append(navigator.recovering)
            sim.command_velocity("bot0", linear, angular)
            sim.step(CONTROL_DT)
            if navigator.recovering is RecoveryKind.SPIN:
                turned += abs(wrap_angle(sim.true_pose("bot0").theta - before.theta))
        result = navigator.last_result
        assert navigator.status is NavStatus.FAILED
        assert result.error_code == FollowErrorCode.FAILED_TO_MAKE_PROGRESS
        assert result.recoveries == max_recoveries
        if max_recoveries == 0:
            assert sim.time_s < 15.0
            assert not cleared and not seen
        else:
            # clear costmap (instant), then spin, back up and wait, as Nav2's tree orders them
            assert len(cleared) == 1
            assert seen == [RecoveryKind.SPIN, RecoveryKind.BACK_UP, RecoveryKind.WAIT]
            assert turned > 5.0  # most of a full turn
            assert "after 4 recovery(ies)" in result.message
            assert sim.time_s < 60.0


def test_replan_plans_again_from_where_the_robot_now_is(world_and_costmap):
    # the robot's map was placed elsewhere in the shared frame: its pose jumped 2 m
    _, costmap = world_and_costmap
    goal, before, after = Pose2D(2.0, 0.0, 0.0), Pose2D(-2.5, -1.0, 0.0), Pose2D(-2.5, 1.0, 0.0)
    for replanned in (False, True):
        navigator = Navigator(AStarPlanner({}))
        navigator.start(goal, 0.0, before)
        navigator.update(0.0, before, costmap, CONTROL_DT)
        assert np.hypot(*(navigator.controller.remaining_path[0] - (before.x, before.y))) < 0.2
        if replanned:
            navigator.replan()
        navigator.update(0.6, after, costmap, CONTROL_DT)
        start = navigator.controller.remaining_path[0]
        # without replan() the path of the old pose is followed until the next periodic replan
        assert bool(np.hypot(*(start - (after.x, after.y))) < 0.2) is replanned, start
        assert navigator.active
