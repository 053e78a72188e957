"""The PyBullet world: static walls from a ground-truth map, diff-drive robots, a batched LiDAR.

This is the only module that imports pybullet. Each instance owns its own physics client in
DIRECT mode, so several simulations can live in one process (tests do that).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from importlib import resources
from operator import itemgetter
from typing import TYPE_CHECKING

import numpy as np
import pybullet

from fleetd.core.geometry import Pose2D
from fleetd.core.sim.body_rays import BodyCylinder, scan_plane_sections, segment_body_fractions
from fleetd.core.sim.diffdrive import (
    DiffDriveGeometry,
    integrate_body_increments,
    wheel_encoder_step,
)
from fleetd.core.sim.lidar import LidarSpec, ranges_from_fractions, ray_segments
from fleetd.core.sim.messages import LaserScan, Odometry
from fleetd.core.sim.odometry_noise import OdometryNoise, OdometryNoiseModel
from fleetd.core.sim.patrol import Patrol
from fleetd.core.sim.wall_mesh import box_mesh
from fleetd.core.world.boxes import wall_boxes

if TYPE_CHECKING:
    from fleetd.core.world.occupancy_map import OccupancyMap

logger = logging.getLogger(__name__)

WALL_HEIGHT_M = 0.5
_AXLE_HEIGHT_M = 0.033
_WHEEL_JOINTS = (0, 1)
_CASTER_LINK = 2
_WHEEL_TORQUE_NM = 1.5
_RELEASE_M = 0.01
_STOP_MARGIN_M = 0.005
"""Added to the URDF body's radius in the obstacles' stop rule, m."""
_URDF = resources.files("fleetd.core.sim").joinpath("diffbot.urdf")
_BODY_ID = itemgetter(0)
"""A rayTestBatch result's hit body id (-1: no hit)."""
_HIT_FRACTION = itemgetter(2)
"""A rayTestBatch result's hit fraction along the ray."""
_RAY_TEST_GROUP = 1
"""Bullet's collision filter group of a ray test (DefaultFilter)."""
_ROBOT_FILTER_GROUP = 32
_ROBOT_FILTER_MASK = -1 ^ _RAY_TEST_GROUP
"""A robot's links touch every body (walls, floor, obstacles, robots) but no ray test: the
LiDAR meets the robots in :mod:`fleetd.core.sim.body_rays`. A dynamic body added later that
robots must touch takes a group other than DefaultFilter."""
_FLOOR_FILTER_GROUP = 2
_FLOOR_FILTER_MASK = -1 ^ _FLOOR_FILTER_GROUP ^ _RAY_TEST_GROUP
"""The floor is static (StaticFilter), touches every moving body and no ray test."""


@dataclass(frozen=True, slots=True)
class SimSettings:
    """Rates and sensors of a simulation run.

    Attributes
    ----------
    physics_hz : float
        Physics steps per simulated second.
    lidar : LidarSpec
        The LiDAR every robot carries.
    drive : DiffDriveGeometry
        Wheel geometry and speed limits of every robot.
    odometry_noise : OdometryNoise
        Errors of the wheel odometry (none by default).
    lidar_phases : int
        The robots' LiDARs sweep in this many staggered groups spread evenly over a LiDAR
        period (robot ``i`` in group ``i % lidar_phases``), as unsynchronised sensors do; the
        ray casting is spread over the physics steps too.
    seed : int
        Seed of every random choice the simulation makes (sensor and odometry noise).
    ray_threads : int
        Threads Bullet casts a LiDAR batch on (0: one per core). The readings do not depend
        on it; a simulation in a process of its own takes 1, leaving the other core to the
        fleet.
    """

    physics_hz: float = 60.0
    lidar: LidarSpec = field(default_factory=LidarSpec)
    drive: DiffDriveGeometry = field(default_factory=DiffDriveGeometry)
    odometry_noise: OdometryNoise = field(default_factory=OdometryNoise)
    lidar_phases: int = 1
    seed: int = 0
    ray_threads: int = 0


@dataclass(slots=True)
class _Robot:
    body: int
    start: Pose2D
    row: int
    """This robot's row in the simulation's odometry arrays (spawn order)."""
    command: tuple[float, float] = (0.0, 0.0)
    scan: LaserScan | None = None
    stuck: bool = False
    lidar_phase: int = 0
    """Physics step within the LiDAR period at which this robot's LiDAR sweeps."""


@dataclass(slots=True)
class _Obstacle:
    body: int
    patrol: Patrol
    radius_m: float
    stop_distance_m: float


class PyBulletSim:
    """A simulated fleet in PyBullet; implements :class:`fleetd.core.sim.backend.RobotBackend`.

    Parameters
    ----------
    world : OccupancyMap
        Ground truth. Occupied and unknown cells become static walls (unknown space in a real
        map is space the robot cannot enter).
    settings : SimSettings
        Rates, sensor and drive parameters.
    """

    def __init__(self, world: OccupancyMap, settings: SimSettings | None = None) -> None:
        self.settings = settings or SimSettings()
        self._rng = np.random.default_rng(self.settings.seed)
        # a stream of its own, so that odometry noise leaves the LiDAR noise unchanged
        self._odometry_rng = np.random.default_rng([self.settings.seed, 1])
        self._odometry_noise: OdometryNoiseModel | None = None
        self._client = pybullet.connect(pybullet.DIRECT)
        self._dt = 1.0 / self.settings.physics_hz
        self._lidar_period_steps = max(
            1, round(self.settings.physics_hz / self.settings.lidar.rate_hz)
        )
        phases = max(1, min(self.settings.lidar_phases, self._lidar_period_steps))
        self._lidar_phase_steps = self._lidar_period_steps // phases
        self._lidar_phases = phases
        self._step_count = 0
        self._robots: dict[str, _Robot] = {}
        self._robot_bodies: set[int] = set()
        # wheel odometry, one row per robot in spawn order
        self._wheel_angles = np.zeros((0, 2))
        self._odom_xyt = np.zeros((0, 3))
        self._odom_twist = np.zeros((0, 2))
        self._obstacles: list[_Obstacle] = []
        self._touching: set[tuple[int, int]] = set()
        self._collisions = 0
        with resources.as_file(_URDF) as urdf_path:
            self._body = BodyCylinder.from_urdf(urdf_path)
        pybullet.setGravity(0.0, 0.0, -9.81, physicsClientId=self._client)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=self._dt, numSolverIterations=10, physicsClientId=self._client
        )
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=self._client)
        self._floor = pybullet.createMultiBody(0, plane, physicsClientId=self._client)
        # the level beams never reach the floor: testing them against it costs a sixth of a sweep
        pybullet.setCollisionFilterGroupMask(
            self._floor, -1, _FLOOR_FILTER_GROUP, _FLOOR_FILTER_MASK, physicsClientId=self._client
        )
        self.wall_body_count = self._build_walls(world)

    # -- construction -------------------------------------------------------------------------

    def _build_walls(self, world: OccupancyMap) -> int:
        solid = world.occupied_mask() | world.unknown_mask()
        # Surface-only boxes keep big unknown margins cheap; solid boxes are fewer for thin walls.
        boxes = min(
            wall_boxes(solid, surface_only=True), wall_boxes(solid, surface_only=False), key=len
        )
        if len(boxes) == 0:
            return 0
        # One static triangle mesh for all the walls: Bullet ray-casts a BVH of triangles about
        # twice as fast as the same walls as separate boxes, and the LiDAR is the hot path.
        vertices, indices = box_mesh(boxes, world.spec, WALL_HEIGHT_M)
        shape = pybullet.createCollisionShape(
            pybullet.GEOM_MESH,
            vertices=vertices.tolist(),
            indices=indices.tolist(),
            physicsClientId=self._client,
        )
        pybullet.createMultiBody(0, shape, physicsClientId=self._client)
        logger.debug("built %d wall boxes from %d solid cells", len(boxes), int(solid.sum()))
        return len(boxes)

    def add_robot(self, name: str, pose: Pose2D) -> None:
        """Spawn a robot at a world pose; ``name`` is its namespace (``bot0``, ...)."""
        if name in self._robots:
            raise ValueError(f"a robot named {name!r} already exists")
        with resources.as_file(_URDF) as urdf_path:
            body = pybullet.loadURDF(
                str(urdf_path),
                [pose.x, pose.y, _AXLE_HEIGHT_M + 0.001],
                pybullet.getQuaternionFromEuler([0.0, 0.0, pose.theta]),
                flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=self._client,
            )
        pybullet.changeDynamics(
            body,
            _CASTER_LINK,
            lateralFriction=0.0,
            rollingFriction=0.0,
            spinningFriction=0.0,
            physicsClientId=self._client,
        )
        for joint in _WHEEL_JOINTS:
            pybullet.changeDynamics(body, joint, lateralFriction=1.2, physicsClientId=self._client)
        for link in range(-1, pybullet.getNumJoints(body, physicsClientId=self._client)):
            pybullet.setCollisionFilterGroupMask(
                body, link, _ROBOT_FILTER_GROUP, _ROBOT_FILTER_MASK, physicsClientId=self._client
            )
        group = len(self._robots) % self._lidar_phases
        self._robots[name] = _Robot(
            body=body,
            start=pose,
            row=len(self._robots),
            lidar_phase=group * self._lidar_phase_steps,
        )
        self._robot_bodies.add(body)
        self._wheel_angles = np.vstack((self._wheel_angles, np.zeros((1, 2))))
        self._odom_xyt = np.vstack((self._odom_xyt, np.zeros((1, 3))))
        self._odom_twist = np.vstack((self._odom_twist, np.zeros((1, 2))))
        self._apply_command(self._robots[name])

    def add_obstacle(
        self,
        route_xy: np.ndarray,
        radius_m: float = 0.15,
        speed_mps: float = 0.2,
        stop_distance_m: float = 0.5,
    ) -> str:
        """Add a moving obstacle (a cylinder as tall as the walls) patrolling a route.

        It moves back and forth along ``route_xy`` (world frame, m) at ``speed_mps`` and, like a
        careful person or another vehicle, stops while a robot is less than
        ``stop_distance_m`` ahead of it; the robots must keep out of its way otherwise.
        Returns its name (``obstacle0`` ...).
        """
        patrol = Patrol(route_xy, speed_mps)
        pose = patrol.pose
        shape = pybullet.createCollisionShape(
            pybullet.GEOM_CYLINDER,
            radius=radius_m,
            height=WALL_HEIGHT_M,
            physicsClientId=self._client,
        )
        body = pybullet.createMultiBody(
            0,
            shape,
            basePosition=[pose.x, pose.y, 0.5 * WALL_HEIGHT_M],
            physicsClientId=self._client,
        )
        self._obstacles.append(_Obstacle(body, patrol, radius_m, stop_distance_m))
        return f"obstacle{len(self._obstacles) - 1}"

    def obstacle_poses(self) -> list[Pose2D]:
        """Where the moving obstacles are, in spawn order."""
        return [obstacle.patrol.pose for obstacle in self._obstacles]

    def close(self) -> None:
        """Disconnect the physics client; the instance is unusable afterwards."""
        if self._client >= 0:
            pybullet.disconnect(physicsClientId=self._client)
            self._client = -1

    def __enter__(self) -> PyBulletSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- RobotBackend ---------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Sim time, s."""
        return self._step_count * self._dt

    def robot_names(self) -> list[str]:
        """Namespaces of the robots, in spawn order."""
        return list(self._robots)

    def command_velocity(self, name: str, linear: float, angular: float) -> None:
        """Set the body twist of one robot (clipped to its limits); it holds until changed."""
        robot = self._robots[name]
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise ValueError(f"{name}: velocity command must be finite, got ({linear}, {angular})")
        robot.command = self.settings.drive.clamp_twist(linear, angular)
        self._apply_command(robot)

    def step(self, duration_s: float) -> None:
        """Advance physics by ``duration_s`` (rounded to whole physics steps)."""
        for _ in range(max(1, round(duration_s / self._dt))):
            if self._obstacles:
                self._move_obstacles()
            pybullet.stepSimulation(physicsClientId=self._client)
            self._step_count += 1
            self._update_odometry()
            self._count_contacts()
            phase = self._step_count % self._lidar_period_steps
            if phase % self._lidar_phase_steps == 0:
                self._sweep_lidar(phase)

    def latest_scan(self, name: str) -> LaserScan | None:
        """The newest scan of one robot, or None before its first sweep."""
        return self._robots[name].scan

    def odometry(self, name: str) -> Odometry:
        """Wheel odometry of one robot in its odom frame (identity at its spawn pose)."""
        row = self._robots[name].row
        x, y, theta = (float(value) for value in self._odom_xyt[row])
        linear, angular = (float(value) for value in self._odom_twist[row])
        return Odometry(self.time_s, Pose2D(x, y, theta), linear, angular)

    def true_pose(self, name: str) -> Pose2D:
        """Ground-truth world pose of one robot."""
        return _planar_pose(
            pybullet.getBasePositionAndOrientation(
                self._robots[name].body, physicsClientId=self._client
            )
        )

    def start_pose(self, name: str) -> Pose2D:
        """The world pose a robot was spawned at."""
        return self._robots[name].start

    def collision_count(self) -> int:
        """Contact events so far between a robot and a wall or another robot."""
        return self._collisions

    def stick(self, name: str, stuck: bool = True) -> None:
        """Fault injection: lock (or free) a robot's wheels, whatever it is commanded.

        A stuck robot still senses and is still commanded; it just does not move, as with a
        jammed drive or a wheel caught on something the LiDAR cannot see.
        """
        robot = self._robots[name]
        robot.stuck = stuck
        self._apply_command(robot)
        logger.info("fault: %s wheels %s", name, "locked" if stuck else "freed")

    # -- internals ------------------------------------------------------------------------------

    def _apply_command(self, robot: _Robot) -> None:
        command = (0.0, 0.0) if robot.stuck else robot.command
        left, right = self.settings.drive.wheel_speeds(*command)
        pybullet.setJointMotorControlArray(
            robot.body,
            list(_WHEEL_JOINTS),
            pybullet.VELOCITY_CONTROL,
            targetVelocities=[left, right],
            forces=[_WHEEL_TORQUE_NM, _WHEEL_TORQUE_NM],
            physicsClientId=self._client,
        )

    def _update_odometry(self) -> None:
        """Integrate every robot's wheel encoders (and their errors) over one physics step."""
        count = len(self._robots)
        if count == 0:
            return
        drive = self.settings.drive
        wheels = list(_WHEEL_JOINTS)
        # (N, 4): left angle and speed, right angle and speed
        encoders = np.array(
            [
                [value for state in states for value in state[:2]]
                for states in (
                    pybullet.getJointStates(robot.body, wheels, physicsClientId=self._client)
                    for robot in self._robots.values()
                )
            ]
        )
        distances, rotations = np.empty(count), np.empty(count)
        wheel_encoder_step(
            encoders,
            self._wheel_angles,
            drive.wheel_radius_m,
            drive.wheel_separation_m,
            distances,
            rotations,
            self._odom_twist,
        )
        noise = self.settings.odometry_noise
        if noise.enabled:
            if self._odometry_noise is None or self._odometry_noise.count != count:
                self._odometry_noise = OdometryNoiseModel(
                    noise, count, drive.wheel_separation_m, self._odometry_rng
                )
            distances, rotations = self._odometry_noise.corrupt(distances, rotations, self._dt)
        integrate_body_increments(self._odom_xyt, distances, rotations)

    def _count_contacts(self) -> None:
        """Count a collision event when a robot starts touching a wall or another robot.

        Bullet reports pairs within its contact margin too: a pair starts touching at a contact
        distance <= 0 and stops only once it is ``_RELEASE_M`` apart, so one bump counts once.
        """
        touching: set[tuple[int, int]] = set()
        near: set[tuple[int, int]] = set()
        for contact in pybullet.getContactPoints(physicsClientId=self._client):
            body_a, body_b = contact[1], contact[2]
            if self._floor in (body_a, body_b):
                continue
            if body_a not in self._robot_bodies and body_b not in self._robot_bodies:
                continue
            pair = (min(body_a, body_b), max(body_a, body_b))
            if contact[8] <= 0.0:
                touching.add(pair)
            if contact[8] <= _RELEASE_M:
                near.add(pair)
        started = touching - self._touching
        self._collisions += len(started)
        for pair in sorted(started):
            logger.info(
                "collision at sim time %.2f s: %s touched %s",
                self.time_s,
                self._body_name(pair[0]),
                self._body_name(pair[1]),
            )
        self._touching = touching | (self._touching & near)

    def _body_name(self, body: int) -> str:
        """A robot's or obstacle's name, or ``"a wall"`` for any other body."""
        for name, robot in self._robots.items():
            if robot.body == body:
                return name
        for index, obstacle in enumerate(self._obstacles):
            if obstacle.body == body:
                return f"obstacle{index}"
        return "a wall"

    def _move_obstacles(self) -> None:
        """Advance every obstacle one physics step, unless a robot is just ahead of it."""
        robots = np.array([(pose.x, pose.y) for pose in map(self.true_pose, self._robots)])
        robots = robots.reshape(-1, 2)
        body_radius = self._body.radius_m + _STOP_MARGIN_M
        for obstacle in self._obstacles:
            pose = obstacle.patrol.pose
            offset = robots - (pose.x, pose.y)
            distance = np.hypot(offset[:, 0], offset[:, 1])
            gap = distance - body_radius - obstacle.radius_m
            heading = np.array([math.cos(pose.theta), math.sin(pose.theta)])
            ahead = offset @ heading > 0.3 * distance
            blocked = bool(np.any((gap < obstacle.stop_distance_m) & ahead))
            moved = obstacle.patrol.advance(self._dt, blocked)
            pybullet.resetBasePositionAndOrientation(
                obstacle.body,
                [moved.x, moved.y, 0.5 * WALL_HEIGHT_M],
                pybullet.getQuaternionFromEuler([0.0, 0.0, moved.theta]),
                physicsClientId=self._client,
            )

    def _sweep_lidar(self, phase: int) -> None:
        robots = list(self._robots.values())
        sensing = [index for index, robot in enumerate(robots) if robot.lidar_phase == phase]
        if not sensing:
            return
        states = [
            pybullet.getBasePositionAndOrientation(robot.body, physicsClientId=self._client)
            for robot in robots
        ]
        poses = [_planar_pose(states[index]) for index in sensing]
        lidar = self.settings.lidar
        starts, ends = ray_segments(lidar, poses)
        # the walls and obstacles: the robots are hidden from ray tests (their filter mask)
        results = pybullet.rayTestBatch(
            starts, ends, numThreads=self.settings.ray_threads, physicsClientId=self._client
        )
        # itemgetter keeps the per-ray loop in C (generator expressions took a fifth of a sweep)
        hit = np.fromiter(map(_BODY_ID, results), dtype=np.int64, count=len(results)) >= 0
        fraction = np.fromiter(map(_HIT_FRACTION, results), dtype=np.float64, count=len(results))
        fraction[~hit] = np.inf
        # the robots' bodies, each beam skipping its own robot
        centres, crossed = scan_plane_sections(
            np.array([state[0] for state in states]),
            np.array([state[1] for state in states]),
            self._body,
            lidar.mount_height_m,
        )
        owners = np.repeat(sensing, lidar.beams)
        bodies = segment_body_fractions(
            starts, ends, owners, centres, self._body.radius_m, present=crossed
        )
        fraction = np.minimum(fraction, bodies)
        ranges = ranges_from_fractions(lidar, fraction, np.isfinite(fraction), self._rng)
        ranges = ranges.reshape(len(sensing), -1)
        angles = lidar.angles()
        for row, index in enumerate(sensing):
            robots[index].scan = LaserScan(
                self.time_s, angles, ranges[row], lidar.range_min_m, lidar.range_max_m
            )


def _planar_pose(state: tuple[tuple[float, ...], tuple[float, ...]]) -> Pose2D:
    """The (x, y, yaw) of a ``getBasePositionAndOrientation`` result."""
    position, orientation = state
    return Pose2D(position[0], position[1], pybullet.getEulerFromQuaternion(orientation)[2])
