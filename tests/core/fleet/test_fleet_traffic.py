"""Two robots meeting head-on in real PyBullet: they pass or give way, never collide or deadlock."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.assembly import build_agent, build_static_costmap
from fleetd.config import FleetConfig
from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE, LETHAL_OBSTACLE
from fleetd.core.fleet.traffic import TrafficManager
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.sim.pybullet_sim import PyBulletSim
from fleetd.core.world.occupancy_map import OccupancyMap
from fleetd.plugins.manager import PluginManager

RES = 0.05
DT = 0.1


def corridor_between_rooms(corridor_width_m: float) -> OccupancyMap:
    """Two 2.5 m rooms joined by a 3 m corridor of the given width (0.2 m walls)."""
    width, height = round(9.0 / RES), round(3.0 / RES)
    solid = np.ones((height, width), dtype=bool)
    solid[4:-4, 4:54] = False  # west room, 2.5 m wide
    solid[4:-4, -54:-4] = False  # east room
    half = round(corridor_width_m / RES / 2)
    solid[height // 2 - half : height // 2 + half, 54:-54] = False
    return OccupancyMap.from_solid(solid, GridSpec(RES, -4.5, -1.5, width, height))


@pytest.fixture(scope="module")
def plugins() -> PluginManager:
    manager = PluginManager()
    manager.load()
    return manager


def drive_pair(world: OccupancyMap, plugins: PluginManager, limit_s: float = 150.0):
    config = FleetConfig()
    starts = {"bot0": Pose2D(-3.2, 0.0, 0.0), "bot1": Pose2D(3.2, 0.0, np.pi)}
    goals = {"bot0": Pose2D(3.4, 0.6, 0.0), "bot1": Pose2D(-3.4, -0.6, 0.0)}
    static = build_static_costmap(config).update_from_map(world.occupancy, world.spec)
    traffic = TrafficManager()
    closest = np.inf
    with PyBulletSim(world) as sim:
        agents = []
        for name, start in starts.items():
            sim.add_robot(name, start)
            agents.append(build_agent(config, plugins, name, start, known_start=True))
        sim.step(0.5)
        for agent in agents:
            agent.sense(sim, [])
            agent.navigator.start(goals[agent.name], sim.time_s, agent.working_pose)
        while sim.time_s < limit_s and (
            any(a.navigator.active for a in agents) or traffic.yielding
        ):
            for agent in agents:
                others = [(o.working_pose.x, o.working_pose.y) for o in agents if o is not agent]
                agent.sense(sim, others)
                agent.refresh_costmap(static, others)
            traffic.update(sim.time_s, agents)
            for agent in agents:
                linear, angular = agent.navigator.update(
                    sim.time_s, agent.working_pose, agent.current_costmap(), DT
                )
                sim.command_velocity(agent.name, linear, angular)
            sim.step(DT)
            a, b = (sim.true_pose(name) for name in starts)
            closest = min(closest, a.distance_to(b))
        reached = {
            agent.name: sim.true_pose(agent.name).distance_to(goals[agent.name]) < 0.25
            for agent in agents
        }
        return reached, sim.collision_count(), closest, traffic.give_ways, sim.time_s


@pytest.mark.slow
@pytest.mark.parametrize("width_m", [1.2, 0.8])
def test_head_on_meeting_in_a_corridor_resolves_without_contact(plugins, width_m):
    reached, collisions, closest, give_ways, time_s = drive_pair(
        corridor_between_rooms(width_m), plugins
    )
    assert reached == {"bot0": True, "bot1": True}, (give_ways, time_s)
    assert collisions == 0
    assert closest > 0.25  # bodies (0.1 m radius each) never touched
    if width_m < 0.9:
        assert give_ways >= 1  # too narrow to pass: someone had to give way


def drive_pair_unplaced(
    world: OccupancyMap,
    plugins: PluginManager,
    starts: dict[str, Pose2D],
    goals_own_frame: dict[str, Pose2D],
    limit_s: float = 120.0,
):
    """Both robots drive on their own maps, in their own frames, not knowing where the other
    is (unknown start poses, maps not merged): each maps the other's body like a wall."""
    config = FleetConfig()
    closest = np.inf
    with PyBulletSim(world) as sim:
        agents, statics = [], {}
        for name, start in starts.items():
            sim.add_robot(name, start)
            agents.append(build_agent(config, plugins, name, start, known_start=False))
            statics[name] = build_static_costmap(config)
        sim.step(0.5)
        for agent in agents:
            agent.sense(sim, [])
            agent.navigator.start(goals_own_frame[agent.name], sim.time_s, agent.working_pose)
        while sim.time_s < limit_s and any(a.navigator.active for a in agents):
            for agent in agents:
                agent.sense(sim, [])
                if round(sim.time_s / DT) % 10 == 0 or agent.static_costmap is None:
                    static = statics[agent.name]
                    static.update_from_map(agent.mapper.occupancy(), agent.mapper.spec)
                agent.refresh_costmap(statics[agent.name].costmap, [])
            for agent in agents:
                linear, angular = agent.navigator.update(
                    sim.time_s, agent.working_pose, agent.current_costmap(), DT
                )
                sim.command_velocity(agent.name, *agent.guard(linear, angular))
            sim.step(DT)
            a, b = (sim.true_pose(name) for name in starts)
            closest = min(closest, a.distance_to(b))
        reached = {
            agent.name: agent.working_pose.distance_to(goals_own_frame[agent.name]) < 0.25
            for agent in agents
        }
        return reached, sim.collision_count(), closest, sim.time_s


@pytest.mark.slow
def test_robots_that_cannot_place_each_other_do_not_touch(plugins):
    starts = {"bot0": Pose2D(-1.4, 0.0, 0.0), "bot1": Pose2D(1.4, 0.0, np.pi)}
    # 3 m ahead, right of the corridor's centre line: where the other robot started
    goals = {name: Pose2D(3.0, -0.25, 0.0) for name in starts}
    reached, collisions, closest, time_s = drive_pair_unplaced(
        corridor_between_rooms(1.2), plugins, starts, goals
    )
    assert reached == {"bot0": True, "bot1": True}, time_s
    assert collisions == 0
    assert closest > 0.24


def drive_at_a_standing_robot(plugins: PluginManager) -> tuple[int, float, bool]:
    """bot0 maps bot1, which stands still, then drives straight at it with the collision
    monitor on: (contacts, closest centre distance, whether bot1's body was on the map)."""
    config = FleetConfig()
    room = corridor_between_rooms(1.2)
    start = Pose2D(-3.2, 0.0, 0.0)
    with PyBulletSim(room) as sim:
        sim.add_robot("bot0", start)
        sim.add_robot("bot1", Pose2D(-2.4, 0.0, np.pi))
        agent = build_agent(config, plugins, "bot0", start, known_start=False)
        static = build_static_costmap(config)
        sim.step(0.5)
        for _ in range(10):  # two seconds of sweeps: bot1 is on bot0's map like a wall
            agent.sense(sim, [])
            sim.step(0.2)
        static.update_from_map(agent.mapper.occupancy(), agent.mapper.spec)
        agent.refresh_costmap(static.costmap, [])
        cell = static.costmap.spec.world_to_cell(np.array([0.7]), np.array([0.0]))  # its front
        mapped = bool(static.costmap.cost[cell[0][0], cell[1][0]] == LETHAL_OBSTACLE)
        closest = np.inf
        while sim.time_s < 8.0:
            agent.sense(sim, [])
            sim.command_velocity("bot0", *agent.guard(0.2, 0.0))
            sim.step(DT)
            closest = min(closest, sim.true_pose("bot0").distance_to(sim.true_pose("bot1")))
        return sim.collision_count(), closest, mapped


def test_a_robot_mapped_like_a_wall_still_stops_the_collision_monitor(plugins):
    contacts, closest, mapped = drive_at_a_standing_robot(plugins)
    assert mapped  # the map explains the returns on bot1: only its round outline gives it away
    assert contacts == 0
    assert 0.24 < closest < 0.4


def open_room() -> OccupancyMap:
    """A 3.6 m x 2.6 m room, 0.2 m walls."""
    width, height = round(4.0 / RES), round(3.0 / RES)
    solid = np.ones((height, width), dtype=bool)
    solid[4:-4, 4:-4] = False
    return OccupancyMap.from_solid(solid, GridSpec(RES, -2.0, -1.5, width, height))


@pytest.mark.slow
def test_robots_that_cannot_place_each_other_plan_round_each_other_not_into_a_standoff(plugins):
    # 0.27 m apart, each seeing the other 1 rad to its left, each sent 1.2 m ahead and 0.4 m to
    # its right: a path passing the other's outline as close as a wall's brings the bodies
    # within the collision monitor's margin, and the monitor would hold both back for good
    starts = {
        "bot0": Pose2D(0.0, 0.0, 0.0),
        "bot1": Pose2D(0.27 * np.cos(1.0), 0.27 * np.sin(1.0), np.pi),
    }
    goals = {name: Pose2D(1.2, -0.4, 0.0) for name in starts}
    reached, collisions, closest, time_s = drive_pair_unplaced(
        open_room(), plugins, starts, goals, limit_s=30.0
    )
    assert reached == {"bot0": True, "bot1": True}, time_s  # before: both held for good
    assert time_s < 20.0
    assert collisions == 0
    assert closest > 0.24


def test_a_round_body_in_sight_enters_the_costmap_like_a_robot_known_to_be_there(plugins):
    config = FleetConfig()
    start = Pose2D(-3.2, 0.0, 0.0)
    with PyBulletSim(corridor_between_rooms(1.2)) as sim:
        sim.add_robot("bot0", start)
        sim.add_robot("bot1", Pose2D(-2.4, 0.0, np.pi))  # 0.8 m ahead, its face at 0.695 m
        agent = build_agent(config, plugins, "bot0", start, known_start=False)
        static = build_static_costmap(config)
        sim.step(0.5)
        agent.sense(sim, [])
        static.update_from_map(agent.mapper.occupancy(), agent.mapper.spec)
        with_bodies = agent.refresh_costmap(static.costmap, [])
        outline_only = agent.costmap.compose(static.costmap, (0.0, 0.0), [])
        spec = with_bodies.spec

        def cost(costmap, x: float) -> int:
            row, col = spec.world_to_cell(x, 0.0)
            return int(costmap.cost[row, col])

        # 0.145 m short of bot1's face: a plan may pass there if bot1 is only its outline, and
        # the collision monitor (footprint + 0.05 m) would then stop the robot
        assert cost(outline_only, 0.55) < INSCRIBED_INFLATED_OBSTACLE
        assert cost(with_bodies, 0.55) >= INSCRIBED_INFLATED_OBSTACLE
        assert cost(with_bodies, 0.8) == LETHAL_OBSTACLE
        assert cost(with_bodies, 0.3) < INSCRIBED_INFLATED_OBSTACLE  # the robot is not walled in
