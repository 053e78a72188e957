"""Wiring: turn a validated config and the loaded plugins into a running exploration mission."""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.costmap.filters import CostmapFilters, SpeedZone
from fleetd.core.costmap.fleet_costmap import RobotCostmap, StaticCostmap
from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.obstacle_layer import ObstacleLayer
from fleetd.core.costmap.static_layer import StaticLayer
from fleetd.core.exploration.blacklist import GoalBlacklist
from fleetd.core.fleet.agent import RobotAgent
from fleetd.core.fleet.mission import FleetMission, MissionSettings
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.localization.pose_source import make_pose_source
from fleetd.core.mapping.logodds_map import LogOddsMap
from fleetd.core.merging.warp import covering_spec, transformed_bounds
from fleetd.core.metrics.coverage import CoverageReference
from fleetd.core.metrics.map_agreement import MapAgreementReference
from fleetd.core.navigation.collision_monitor import CollisionMonitorSettings
from fleetd.core.navigation.controller import ControllerSettings, RegulatedPurePursuit
from fleetd.core.navigation.navigator import Navigator, NavigatorSettings
from fleetd.core.navigation.recovery import RecoverySettings
from fleetd.core.navigation.round_bodies import RoundBodySettings
from fleetd.core.planning.gridsearch import warm_up
from fleetd.core.sim.diffdrive import DiffDriveGeometry
from fleetd.core.sim.lidar import LidarSpec
from fleetd.core.sim.odometry_noise import OdometryNoise
from fleetd.core.sim.patrol import patrol_routes
from fleetd.core.sim.pipelined_sim import DelayedCommands, PipelinedSim
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings
from fleetd.core.world.catalog import resolve_world
from fleetd.core.world.reachability import reachable_free_mask
from fleetd.core.world.starts import choose_start_poses
from fleetd.services.task_service import ScheduledFault, ServiceSettings, TaskService

if TYPE_CHECKING:
    from fleetd.config import FleetConfig
    from fleetd.core.world.occupancy_map import OccupancyMap
    from fleetd.plugins.manager import PluginManager
    from fleetd.store.queue import TaskStore

logger = logging.getLogger(__name__)

FleetSim = PipelinedSim | DelayedCommands | PyBulletSim
"""The simulations ``sim.execution`` chooses between (same methods, same readings)."""

_START_SEED_STREAM = 1
# Frontier goals are approximate: one that turns out to touch an obstacle moves this far.
_EXPLORATION_GOAL_RELAX_M = 0.4


@dataclass(slots=True)
class ExplorationSetup:
    """Everything an exploration run owns; close it to release the physics client."""

    config: FleetConfig
    world: OccupancyMap
    sim: FleetSim
    agents: list[RobotAgent]
    mission: FleetMission
    starts: list[Pose2D]
    bounds: GridSpec
    """The world's extent in the shared map frame: where task goals may lie."""

    def close(self) -> None:
        """Release the simulation."""
        self.sim.close()


def load_world(config: FleetConfig) -> OccupancyMap:
    """The ground-truth world named by ``[world]``."""
    world = config.world
    return resolve_world(
        world.name, size_m=world.size_m or None, seed=world.seed, resolution=world.resolution
    )


def start_poses(config: FleetConfig, world: OccupancyMap) -> list[Pose2D]:
    """Start poses from ``[robots]``: given in the config, or chosen on free cells."""
    robots = config.robots
    if robots.start_mode == "given":
        return [Pose2D(*triple) for triple in robots.starts[: robots.count]]
    mode = "spread" if robots.start_mode == "auto" else robots.start_mode
    rng = np.random.default_rng([config.sim.seed, _START_SEED_STREAM])
    return choose_start_poses(
        world.free_mask(),
        world.spec,
        robots.count,
        mode=mode,
        clearance_m=robots.start_clearance_m,
        rng=rng,
    )


def sim_settings(config: FleetConfig) -> SimSettings:
    """PyBullet settings from ``[sim]`` and ``[robots]``."""
    sim, robots = config.sim, config.robots
    return SimSettings(
        physics_hz=sim.physics_hz,
        lidar=LidarSpec(
            beams=sim.lidar_beams,
            range_min_m=sim.lidar_range_min,
            range_max_m=sim.lidar_range_max,
            noise_std_m=sim.lidar_noise_std,
            rate_hz=sim.lidar_hz,
        ),
        drive=DiffDriveGeometry(
            max_linear_mps=robots.max_linear_speed, max_angular_radps=robots.max_angular_speed
        ),
        odometry_noise=OdometryNoise(**asdict(config.odometry)),
        # auto: one LiDAR group per control period of a LiDAR period, so each control period
        # senses a share of the fleet (and scans still land on control-period boundaries)
        lidar_phases=sim.lidar_phases or max(1, round(sim.control_hz / sim.lidar_hz)),
        seed=sim.seed,
    )


def add_obstacles(
    config: FleetConfig, world: OccupancyMap, sim: PyBulletSim, starts: list[Pose2D]
) -> None:
    """Spawn the moving obstacles of ``[obstacles]`` on seeded routes clear of the starts."""
    obstacles = config.obstacles
    if obstacles.count == 0:
        return
    routes = patrol_routes(
        world,
        obstacles.count,
        obstacles.radius_m,
        np.random.default_rng(obstacles.seed),
        keep_clear_xy=[(start.x, start.y) for start in starts],
    )
    if len(routes) < obstacles.count:
        logger.warning(
            "room for %d of %d moving obstacles in this world", len(routes), obstacles.count
        )
    for route in routes:
        sim.add_obstacle(route, obstacles.radius_m, obstacles.speed_mps, obstacles.stop_distance_m)


def build_filters(config: FleetConfig) -> CostmapFilters:
    """Keepout zones, speed zones and lanes of ``[filters]``."""
    filters = config.filters
    return CostmapFilters(
        keepout=filters.keepout,
        speed_zones=tuple(
            SpeedZone(polygon, speed)
            for polygon, speed in zip(filters.speed_zones, filters.speed_limits_mps, strict=True)
        ),
        lanes=filters.lanes,
        lane_width_m=filters.lane_width_m,
        off_lane_cost=filters.off_lane_cost,
    )


def build_inflation(config: FleetConfig) -> InflationLayer:
    """The inflation layer of ``[costmap]``."""
    costmap = config.costmap
    return InflationLayer(
        costmap.inscribed_radius_m, costmap.inflation_radius_m, costmap.cost_scaling_factor
    )


def build_static_costmap(config: FleetConfig) -> StaticCostmap:
    """The fleet's shared static costmap (merged map + inflation) from ``[costmap]``."""
    costmap = config.costmap
    return StaticCostmap(
        StaticLayer(),
        build_inflation(config),
        unknown_traversable=costmap.unknown_traversable,
        unknown_cost=costmap.unknown_cost,
    )


def build_robot_costmap(config: FleetConfig) -> RobotCostmap:
    """A robot's local costmap layers from ``[costmap]``."""
    costmap = config.costmap
    spec = GridSpec(config.mapping.resolution, 0.0, 0.0, 1, 1)
    return RobotCostmap(
        ObstacleLayer(
            spec,
            obstacle_max_range_m=costmap.obstacle_max_range_m,
            raytrace_max_range_m=costmap.raytrace_max_range_m,
            mark_ttl_s=costmap.obstacle_mark_ttl_s or None,
        ),
        build_inflation(config),
        robot_radius_m=config.robots.radius_m,
        window_m=costmap.obstacle_max_range_m + costmap.inflation_radius_m,
    )


def build_navigator(config: FleetConfig, plugins: PluginManager) -> Navigator:
    """A navigator with the configured planner and smoother plugins and controller."""
    planner_name = config.planning.planner
    planner = plugins.planners.create(planner_name, config.plugin_options(planner_name))
    controller = config.controller
    max_linear = config.robots.max_linear_speed
    follower = RegulatedPurePursuit(
        ControllerSettings(
            max_linear_mps=max_linear,
            max_angular_radps=min(config.robots.max_angular_speed, 1.8),
            lookahead_time_s=controller.lookahead_m / max_linear,
            min_lookahead_m=controller.min_lookahead_m,
            max_lookahead_m=controller.max_lookahead_m,
            goal_tolerance_m=controller.goal_tolerance_m,
            approach_slow_radius_m=controller.approach_slow_radius_m,
            obstacle_slow_cost=controller.obstacle_slow_cost,
            collision_check_distance_m=controller.collision_check_distance_m,
            rotate_to_heading_threshold_rad=controller.rotate_to_heading_threshold_rad,
        )
    )
    navigation = config.navigation
    return Navigator(
        planner,
        follower,
        smoother=plugins.create_smoother(config),
        settings=NavigatorSettings(
            replan_period_s=config.planning.replan_period_s,
            progress_timeout_s=navigation.progress_timeout_s,
            progress_min_distance_m=navigation.progress_min_distance_m,
            max_planning_failures=navigation.max_replans,
            planner_timeout_s=config.planning.timeout_s,
            goal_relax_radius_m=_EXPLORATION_GOAL_RELAX_M,
            recovery=RecoverySettings(
                max_recoveries=navigation.max_recoveries, wait_s=navigation.recovery_wait_s
            ),
        ),
    )


def build_agent(
    config: FleetConfig, plugins: PluginManager, name: str, start: Pose2D, *, known_start: bool
) -> RobotAgent:
    """One robot's onboard stack."""
    mapping = config.mapping
    mapper = LogOddsMap(
        mapping.resolution,
        l_occ=mapping.l_occ,
        l_free=mapping.l_free,
        l_min=mapping.l_min,
        l_max=mapping.l_max,
    )
    return RobotAgent(
        name=name,
        start_in_world=start,
        known_start=known_start,
        pose_source=make_pose_source(mapping.pose_source, start, mapper),
        mapper=mapper,
        costmap=build_robot_costmap(config),
        body_radius_m=config.robots.radius_m + 0.05,
        navigator=build_navigator(config, plugins),
        collision_monitor=build_collision_monitor(config),
        round_bodies=build_round_bodies(config),
    )


def build_round_bodies(config: FleetConfig) -> RoundBodySettings:
    """Arcs the collision monitor takes for a robot: the fleet's footprint, give or take half
    (a circle fitted to a short noisy arc comes out small; round obstacles are a bit larger).
    """
    radius = config.robots.radius_m
    return RoundBodySettings(radius_min_m=0.5 * radius, radius_max_m=2.0 * radius)


def build_collision_monitor(config: FleetConfig) -> CollisionMonitorSettings | None:
    """The collision monitor's settings, or None when ``navigation.collision_monitor`` is off."""
    navigation = config.navigation
    if not navigation.collision_monitor:
        return None
    return CollisionMonitorSettings(
        footprint_radius_m=config.robots.radius_m,
        margin_m=navigation.collision_margin_m,
        time_before_collision_s=navigation.collision_time_s,
    )


def build_sim(config: FleetConfig, world: OccupancyMap) -> FleetSim:
    """The simulation ``sim.execution`` asks for (see :mod:`fleetd.core.sim.pipelined_sim`)."""
    settings = sim_settings(config)
    execution = config.sim.execution
    if execution == "process":
        return PipelinedSim(world, settings)
    sim = PyBulletSim(world, settings)
    return DelayedCommands(sim) if execution == "inline" else sim


def build_exploration(
    config: FleetConfig,
    plugins: PluginManager,
    *,
    explore: bool = True,
    serve_tasks: bool = False,
) -> ExplorationSetup:
    """Load the world, spawn the fleet and assemble the mission.

    ``explore`` starts by exploring (False: serve tasks at once); ``serve_tasks`` keeps the
    mission serving tasks once exploration is over instead of completing.
    """
    world = load_world(config)
    starts = start_poses(config, world)
    # Compile (or load from cache) the grid-search kernels now, not inside the first plan.
    logger.debug("grid-search kernels ready in %.2f s", warm_up())
    sim = build_sim(config, world)
    merger_name = config.merging.merger
    merger = plugins.mergers.create(merger_name, config.plugin_options(merger_name))
    # a merger that estimates the frames gets no start poses; the first robot anchors the frame
    known_starts = bool(getattr(merger, "uses_start_poses", True))
    filters = build_filters(config)
    agents = []
    for index, start in enumerate(starts):
        name = f"bot{index}"
        sim.add_robot(name, start)
        agent = build_agent(config, plugins, name, start, known_start=known_starts)
        agent.filters = filters
        agents.append(agent)
    add_obstacles(config, world, sim, starts)
    reference = CoverageReference(
        reachable_free_mask(
            world.free_mask(),
            world.spec,
            [(start.x, start.y) for start in starts],
            robot_radius_m=config.robots.radius_m,
            sensor_range_m=config.sim.lidar_range_max,
        ),
        world.spec,
    )
    # the shared frame is the world's with known start poses, else bot0's start pose
    shared_frame_in_world = None if known_starts else starts[0]
    bounds = world_bounds_in_shared_frame(world.spec, shared_frame_in_world)
    static_costmap = build_static_costmap(config)
    static_costmap.filters = filters
    if not explore:
        static_costmap.min_extent = bounds  # tasks may lie beyond the map built so far
    exploration = config.exploration
    strategy_name = config.exploration.strategy
    allocator_name = config.allocation.allocator
    mission = FleetMission(
        backend=sim,
        agents=agents,
        strategy=plugins.exploration_strategies.create(
            strategy_name, config.plugin_options(strategy_name)
        ),
        merger=merger,
        allocator=plugins.allocators.create(allocator_name, config.plugin_options(allocator_name)),
        static_costmap=static_costmap,
        settings=MissionSettings(
            control_hz=config.sim.control_hz,
            decision_latency_s=exploration.decision_latency_s,
            until_coverage=exploration.until_coverage,
            max_sim_time_s=config.run.max_sim_time_s,
            return_to_start=exploration.return_to_start and not serve_tasks,
            sensor_range_m=config.sim.lidar_range_max,
            explore=explore,
            serve_tasks=serve_tasks,
        ),
        reference=reference,
        map_reference=MapAgreementReference(
            world.occupied_mask() | world.unknown_mask(), world.spec
        ),
        shared_frame_in_world=shared_frame_in_world,
        blacklist=GoalBlacklist(
            exploration.blacklist_radius_m,
            exploration.blacklist_ttl_s,
            exploration.blacklist_max_failures,
        ),
    )
    logger.info(
        "world %s: %dx%d cells, %d wall boxes, %d robot(s)",
        config.world.name,
        world.spec.width,
        world.spec.height,
        sim.wall_body_count,
        len(agents),
    )
    return ExplorationSetup(config, world, sim, agents, mission, starts, bounds)


def world_bounds_in_shared_frame(world: GridSpec, frame_in_world: Pose2D | None) -> GridSpec:
    """The world's extent as a grid of the shared map frame (``frame_in_world`` None: the
    world's own frame), covering its rotated corners."""
    if frame_in_world is None:
        return world
    return covering_spec([transformed_bounds(world, frame_in_world.inverse())], world.resolution)


def build_task_service(
    config: FleetConfig,
    plugins: PluginManager,
    setup: ExplorationSetup,
    store: TaskStore,
    *,
    scheduled: list[ScheduledFault] | None = None,
    allocate_while_exploring: bool = True,
) -> TaskService:
    """The task service over a built fleet and an open queue (``[tasks]``, the planners)."""
    tasks = config.tasks
    return TaskService(
        setup.mission,
        store,
        plugins.create_allocator(config),
        setup.bounds,
        ServiceSettings(
            max_attempts=tasks.max_attempts,
            allocation_period_s=tasks.allocation_period_s,
            unreachable_timeout_s=tasks.unreachable_timeout_s,
            max_robot_failures=tasks.max_robot_failures,
            allocate_while_exploring=allocate_while_exploring,
        ),
        scheduled or [],
        setup.sim.stick,
        {
            name: plugins.planners.create(name, config.plugin_options(name))
            for name in plugins.planners.names()
        },
    )
