"""Two robots meeting head-on in real PyBullet: they pass or give way, never collide or deadlock."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.assembly import build_agent, build_static_costmap
from fleetd.config import FleetConfig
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
