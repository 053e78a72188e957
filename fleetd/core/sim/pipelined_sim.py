"""The simulation in a process of its own, one control period ahead of the fleet.

PyBullet holds the GIL while it steps and casts rays, so in one process physics and the fleet's
work (mapping, merging, planning, control) take turns on one core. Here a child process owns
the :class:`PyBulletSim` and steps it while the fleet works on the previous state: the two
run on two cores.

The price is one control period of command latency, as on a real robot whose commands cross a
bus: the command computed from the state at ``t_k`` drives the wheels from ``t_k+1`` (the child
is already simulating ``[t_k, t_k+1]`` with the command before it). :class:`DelayedCommands`
gives an in-process simulation the very same latency, so both produce identical runs for a
seed.
"""

from __future__ import annotations

import math
import multiprocessing
import pickle
import signal
import time
import traceback
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from fleetd.core.geometry import Pose2D
from fleetd.core.sim.messages import LaserScan, Odometry
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings

if TYPE_CHECKING:
    from multiprocessing.connection import Connection

    from fleetd.core.world.occupancy_map import OccupancyMap

_JOIN_TIMEOUT_S = 5.0


@dataclass(frozen=True, slots=True)
class _RobotState:
    odom_pose: tuple[float, float, float]
    odom_twist: tuple[float, float]
    true_pose: tuple[float, float, float]
    scan_stamp_s: float | None
    ranges: np.ndarray | None


@dataclass(frozen=True, slots=True)
class _Snapshot:
    """What the fleet may read of the world at one instant."""

    time_s: float
    collisions: int
    robots: tuple[_RobotState, ...]
    obstacles: tuple[tuple[float, float, float], ...]
    cpu_s: float = 0.0
    """CPU time the simulation process has used so far, s."""


class SimProcessError(RuntimeError):
    """The simulation process failed; the message carries its traceback."""


# -- child ----------------------------------------------------------------------------------


def _serve(
    connection: Connection, parent_end: Connection, world: OccupancyMap, settings: SimSettings
) -> None:
    """The child's loop: build the simulation, answer requests until ``close``."""
    # a forked child holds a copy of the parent's end too: without closing it, the pipe
    # would never report end-of-file when the parent dies, and the child would live on
    parent_end.close()
    # Ctrl-C reaches the whole process group: the parent decides when the child stops
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        # one thread for the rays: the fleet works on the other core meanwhile
        sim = PyBulletSim(world, replace(settings, ray_threads=1))
    except Exception:  # reported to the parent, which raises it
        connection.send(("error", traceback.format_exc()))
        return
    connection.send(("ok", sim.wall_body_count))
    stamps: dict[str, float] = {}
    try:
        while True:
            request = connection.recv()
            kind = request[0]
            if kind == "close":
                connection.send(("ok", None))
                return
            try:
                reply = _handle(sim, request, stamps)
            except Exception:  # reported to the parent, which raises it
                connection.send(("error", traceback.format_exc()))
                continue
            connection.send(("ok", reply))
    except (EOFError, BrokenPipeError, KeyboardInterrupt):
        return  # the parent is gone
    finally:
        sim.close()


def _handle(sim: PyBulletSim, request: tuple[Any, ...], stamps: dict[str, float]) -> Any:
    kind = request[0]
    if kind == "step":
        _, duration_s, commands, stuck = request
        for name, flag in stuck.items():
            sim.stick(name, flag)
        for name, (linear, angular) in commands.items():
            sim.command_velocity(name, linear, angular)
        sim.step(duration_s)
        return _snapshot(sim, stamps)
    if kind == "add_robot":
        sim.add_robot(request[1], Pose2D(*request[2]))
        return None
    if kind == "add_obstacle":
        return sim.add_obstacle(*request[1:])
    if kind == "snapshot":
        return _snapshot(sim, stamps)
    raise ValueError(f"unknown request {kind!r}")


def _snapshot(sim: PyBulletSim, stamps: dict[str, float]) -> _Snapshot:
    """The state after a step; a scan travels only when it is new."""
    robots = []
    for name in sim.robot_names():
        odometry = sim.odometry(name)
        scan = sim.latest_scan(name)
        fresh = scan is not None and scan.stamp_s > stamps.get(name, -math.inf)
        if fresh and scan is not None:
            stamps[name] = scan.stamp_s
        robots.append(
            _RobotState(
                odom_pose=_xyt(odometry.pose),
                odom_twist=(odometry.linear, odometry.angular),
                true_pose=_xyt(sim.true_pose(name)),
                scan_stamp_s=scan.stamp_s if fresh and scan is not None else None,
                ranges=scan.ranges if fresh and scan is not None else None,
            )
        )
    return _Snapshot(
        sim.time_s,
        sim.collision_count(),
        tuple(robots),
        tuple(_xyt(pose) for pose in sim.obstacle_poses()),
        time.process_time(),
    )


def _xyt(pose: Pose2D) -> tuple[float, float, float]:
    return (pose.x, pose.y, pose.theta)


# -- parent ---------------------------------------------------------------------------------


class PipelinedSim:
    """A :class:`PyBulletSim` in a child process, stepped one control period ahead.

    Implements :class:`fleetd.core.sim.backend.RobotBackend` and the simulation's extras
    (robots, obstacles, faults). Robots and obstacles are added before the first
    :meth:`step`. Reads (scans, odometry, poses, collisions) come from the state the last
    step returned, without a round trip; commands and faults travel with the next step.

    Parameters
    ----------
    world : OccupancyMap
        Ground truth.
    settings : SimSettings, optional
        Rates, sensor and drive parameters.

    Raises
    ------
    SimProcessError
        When the simulation cannot be built in the child.
    """

    def __init__(self, world: OccupancyMap, settings: SimSettings | None = None) -> None:
        self.settings = settings or SimSettings()
        # fork: the child needs no re-import of the caller's main module (scripts without a
        # __main__ guard work) and starts in milliseconds; it only ever runs PyBullet
        if multiprocessing.current_process().daemon:
            raise SimProcessError(
                "the simulation cannot run in its own process from a daemonic process (a "
                'multiprocessing pool worker): use sim.execution = "inline" there'
            )
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
        self._connection, child = context.Pipe()
        self._process = context.Process(
            target=_serve,
            args=(child, self._connection, world, self.settings),
            name="fleetd-sim",
            daemon=True,
        )
        self._process.start()
        child.close()
        self._in_flight = False
        self._started = False
        self._closed = False
        try:
            self.wall_body_count = self._receive()
        except SimProcessError:
            self._connection.close()
            self._process.join(_JOIN_TIMEOUT_S)
            self._closed = True
            raise
        self._names: list[str] = []
        self._starts: dict[str, Pose2D] = {}
        self._commands: dict[str, tuple[float, float]] = {}
        self._stuck: dict[str, bool] = {}
        self._angles = self.settings.lidar.angles()
        self._scans: dict[str, LaserScan] = {}
        self._snapshot = _Snapshot(0.0, 0, (), ())

    # -- construction -----------------------------------------------------------------------

    def add_robot(self, name: str, pose: Pose2D) -> None:
        """Spawn a robot at a world pose (before the first step)."""
        self._before_start("add_robot")
        if name in self._starts:
            raise ValueError(f"a robot named {name!r} already exists")
        self._request(("add_robot", name, _xyt(pose)))
        self._names.append(name)
        self._starts[name] = pose
        self._snapshot = self._request(("snapshot",))
        self._absorb_scans()

    def add_obstacle(
        self,
        route_xy: np.ndarray,
        radius_m: float = 0.15,
        speed_mps: float = 0.2,
        stop_distance_m: float = 0.5,
    ) -> str:
        """Add a moving obstacle (see :meth:`PyBulletSim.add_obstacle`; before the first step)."""
        self._before_start("add_obstacle")
        name = self._request(
            ("add_obstacle", np.asarray(route_xy, dtype=np.float64), radius_m, speed_mps,
             stop_distance_m)
        )  # fmt: skip
        self._snapshot = self._request(("snapshot",))
        return name

    # -- RobotBackend -----------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Sim time of the state the fleet sees, s."""
        return self._snapshot.time_s

    @property
    def process_cpu_s(self) -> float:
        """CPU time (user + system, s) the simulation process had used when it produced the
        state the fleet sees: building the world, spawning, stepping, sensing."""
        return self._snapshot.cpu_s

    def robot_names(self) -> list[str]:
        """Namespaces of the robots, in spawn order."""
        return list(self._names)

    def command_velocity(self, name: str, linear: float, angular: float) -> None:
        """Set a robot's twist; it reaches the wheels one control period later."""
        self._index(name)
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise ValueError(f"{name}: velocity command must be finite, got ({linear}, {angular})")
        self._commands[name] = self.settings.drive.clamp_twist(linear, angular)

    def step(self, duration_s: float) -> None:
        """Take the state the child finished and start it on the next period.

        The commands given since the previous call drive the period that starts now.
        """
        if not self._in_flight:
            # the first period runs with the robots at rest: no command is a period old yet
            self._send(("step", duration_s, {}, {}))
            self._in_flight = True
            self._started = True
        self._snapshot = self._receive()
        self._in_flight = False
        self._absorb_scans()
        self._send(("step", duration_s, self._commands, self._stuck))
        self._in_flight = True
        self._commands = {}
        self._stuck = {}

    def latest_scan(self, name: str) -> LaserScan | None:
        """The newest scan of one robot, or None before its first sweep."""
        self._index(name)
        return self._scans.get(name)

    def odometry(self, name: str) -> Odometry:
        """Wheel odometry of one robot in its odom frame."""
        state = self._snapshot.robots[self._index(name)]
        return Odometry(self.time_s, Pose2D(*state.odom_pose), *state.odom_twist)

    def true_pose(self, name: str) -> Pose2D:
        """Ground-truth world pose of one robot."""
        return Pose2D(*self._snapshot.robots[self._index(name)].true_pose)

    def start_pose(self, name: str) -> Pose2D:
        """The world pose a robot was spawned at."""
        self._index(name)
        return self._starts[name]

    def collision_count(self) -> int:
        """Contact events so far between a robot and a wall or another robot."""
        return self._snapshot.collisions

    def obstacle_poses(self) -> list[Pose2D]:
        """Where the moving obstacles are, in spawn order."""
        return [Pose2D(*pose) for pose in self._snapshot.obstacles]

    def stick(self, name: str, stuck: bool = True) -> None:
        """Fault injection: lock (or free) a robot's wheels from the next period on."""
        self._index(name)
        self._stuck[name] = stuck

    def close(self) -> None:
        """Stop the child process; the instance is unusable afterwards."""
        if self._closed:
            return
        self._closed = True
        connection = self._connection
        try:
            # a step interrupted (Ctrl-C) may leave its reply unread, or half read: wait a
            # little for a clean goodbye, then make sure the child is gone
            if self._in_flight and connection.poll(_JOIN_TIMEOUT_S):
                connection.recv()
            connection.send(("close",))
            if connection.poll(_JOIN_TIMEOUT_S):
                connection.recv()
        except (EOFError, OSError, pickle.UnpicklingError):
            pass
        connection.close()
        self._process.join(_JOIN_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()

    def __enter__(self) -> PipelinedSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------

    def _index(self, name: str) -> int:
        try:
            return self._names.index(name)
        except ValueError:
            raise KeyError(f"no robot named {name!r}; robots: {self._names}") from None

    def _before_start(self, what: str) -> None:
        if self._started:
            raise RuntimeError(f"{what}: robots and obstacles are added before the first step")

    def _absorb_scans(self) -> None:
        lidar = self.settings.lidar
        for name, state in zip(self._names, self._snapshot.robots, strict=True):
            if state.scan_stamp_s is not None and state.ranges is not None:
                self._scans[name] = LaserScan(
                    state.scan_stamp_s, self._angles, state.ranges, lidar.range_min_m,
                    lidar.range_max_m,
                )  # fmt: skip

    def _request(self, message: tuple[Any, ...]) -> Any:
        self._send(message)
        return self._receive()

    def _send(self, message: tuple[Any, ...]) -> None:
        if self._closed:
            raise SimProcessError("the simulation process is closed")
        try:
            self._connection.send(message)
        except (BrokenPipeError, OSError) as error:
            raise self._died() from error

    def _receive(self) -> Any:
        try:
            status, payload = self._connection.recv()
        except (EOFError, OSError) as error:
            raise self._died() from error
        if status == "error":
            raise SimProcessError(f"the simulation process failed:\n{payload}")
        return payload

    def _died(self) -> SimProcessError:
        self._process.join(_JOIN_TIMEOUT_S)
        return SimProcessError(
            f"the simulation process exited unexpectedly (exit code {self._process.exitcode})"
        )


class DelayedCommands:
    """An in-process simulation with the command latency of :class:`PipelinedSim`.

    Commands given during one period drive the next one, exactly as in the pipelined
    process, so the two produce the same run for a seed.
    """

    def __init__(self, sim: PyBulletSim) -> None:
        self.sim = sim
        self._pending: dict[str, tuple[float, float]] = {}
        self._ready: dict[str, tuple[float, float]] = {}
        self._pending_stuck: dict[str, bool] = {}
        self._ready_stuck: dict[str, bool] = {}

    def __getattr__(self, name: str) -> Any:
        return getattr(self.sim, name)

    @property
    def time_s(self) -> float:
        """Sim time, s."""
        return self.sim.time_s

    def command_velocity(self, name: str, linear: float, angular: float) -> None:
        """Set a robot's twist; it reaches the wheels one control period later."""
        if not (math.isfinite(linear) and math.isfinite(angular)):
            raise ValueError(f"{name}: velocity command must be finite, got ({linear}, {angular})")
        names = self.sim.robot_names()
        if name not in names:
            raise KeyError(f"no robot named {name!r}; robots: {names}")
        self._pending[name] = self.sim.settings.drive.clamp_twist(linear, angular)

    def stick(self, name: str, stuck: bool = True) -> None:
        """Fault injection: lock (or free) a robot's wheels from the next period on."""
        self._pending_stuck[name] = stuck

    def step(self, duration_s: float) -> None:
        """Apply the previous period's commands, then advance."""
        for name, flag in self._ready_stuck.items():
            self.sim.stick(name, flag)
        for name, (linear, angular) in self._ready.items():
            self.sim.command_velocity(name, linear, angular)
        self._ready, self._pending = self._pending, {}
        self._ready_stuck, self._pending_stuck = self._pending_stuck, {}
        self.sim.step(duration_s)

    def close(self) -> None:
        """Release the simulation."""
        self.sim.close()
