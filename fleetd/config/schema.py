"""The fleetd.toml schema: one frozen dataclass per section, FleetConfig at the root.

Every key has a default, so an empty file (or no file) is a valid configuration. To add a key,
add a ``setting()`` field to its section; loading, validation, overrides and listings follow.
"""

from __future__ import annotations

import math

# Mapping and Any are evaluated at runtime by typing.get_type_hints: not TYPE_CHECKING imports.
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from fleetd.config.errors import ConfigError
from fleetd.config.fields import build, merge_overrides, setting, to_mapping, toml_literal
from fleetd.config.frozen import FrozenMapping

_EMPTY_OPTIONS: Mapping[str, Any] = FrozenMapping()


@dataclass(frozen=True, slots=True)
class WorldConfig:
    """[world]: the ground-truth map the simulation is built from."""

    name: str = setting(
        "office",
        "built-in world (office, maze, warehouse, cave) or a path to a map_server YAML file",
    )
    size_m: float = setting(
        0.0, "side of a generated square world, m; 0 = the world's default size", min=0.0, max=500.0
    )
    seed: int = setting(0, "seed of the procedural world generator", min=0)
    resolution: float = setting(0.05, "ground-truth grid resolution, m/cell", min=0.005, max=1.0)


@dataclass(frozen=True, slots=True)
class SimConfig:
    """[sim]: PyBullet physics and the simulated 2-D lidar."""

    physics_hz: float = setting(60.0, "physics step rate, Hz", min=1.0, max=2000.0)
    control_hz: float = setting(10.0, "velocity command rate, Hz", min=0.1, max=2000.0)
    lidar_hz: float = setting(5.0, "lidar scan rate, Hz", min=0.1, max=2000.0)
    lidar_beams: int = setting(360, "beams per lidar scan", min=4, max=8192)
    lidar_phases: int = setting(
        0,
        "the robots' lidars sweep in this many staggered groups (robot i in group i mod N), "
        "spreading sensing over the control periods; 0 = one group per control period of a "
        "lidar period (control_hz / lidar_hz)",
        min=0,
        max=64,
    )
    lidar_range_min: float = setting(0.12, "shortest valid lidar range, m", min=0.0, max=100.0)
    lidar_range_max: float = setting(3.5, "longest lidar range, m", min=0.01, max=100.0)
    lidar_noise_std: float = setting(
        0.01, "standard deviation of Gaussian range noise, m", min=0.0, max=1.0
    )
    seed: int = setting(0, "seed of the simulation's noise generators", min=0)
    realtime: bool = setting(
        False, "pace the simulation to wall-clock time (false = as fast as possible)"
    )
    execution: str = setting(
        "process",
        "process: physics in its own process, one control period ahead of the fleet (two "
        "cores; commands reach the wheels one control period after they are computed); "
        "inline: the same latency in one process (identical runs, for debugging); "
        "lockstep: one process, no command latency",
        choices=("process", "inline", "lockstep"),
    )


@dataclass(frozen=True, slots=True)
class OdometryConfig:
    """[odometry]: errors of the simulated wheel odometry (all 0 = perfect odometry).

    The defaults drift visibly within minutes, like a real base: about 1 % in distance, 2 %
    in rotation, a random walk of a few degrees per 10 m and a short wheel slip every minute.
    They matter only where poses come from the wheels (``mapping.pose_source`` odometry or
    plicp).
    """

    translation_scale_error: float = setting(
        0.01,
        "systematic: reported distance is (1 + this) times the distance driven",
        min=-0.5,
        max=0.5,
    )
    rotation_scale_error: float = setting(
        0.02,
        "systematic: reported rotation is (1 + this) times the angle turned",
        min=-0.5,
        max=0.5,
    )
    translation_variance_per_m: float = setting(
        2e-4, "random: variance of the distance error per metre driven, m^2/m", min=0.0, max=1.0
    )
    rotation_variance_per_rad: float = setting(
        5e-4,
        "random: variance of the heading error per radian turned, rad^2/rad",
        min=0.0,
        max=1.0,
    )
    rotation_variance_per_m: float = setting(
        3e-4, "random: variance of the heading error per metre driven, rad^2/m", min=0.0, max=1.0
    )
    slip_rate_hz: float = setting(
        1.0 / 60.0, "mean rate of wheel-slip events per robot, 1/s", min=0.0, max=100.0
    )
    slip_duration_s: float = setting(0.3, "duration of one wheel slip, s", min=0.0, max=60.0)
    slip_fraction: float = setting(
        0.3,
        "extra rotation a slipping wheel reports, as a fraction of what it rolled",
        min=0.0,
        max=10.0,
    )


@dataclass(frozen=True, slots=True)
class ObstaclesConfig:
    """[obstacles]: moving obstacles that patrol seeded routes through the world."""

    count: int = setting(0, "number of moving obstacles", min=0, max=64)
    radius_m: float = setting(0.15, "radius of each (cylindrical) obstacle, m", min=0.05, max=2.0)
    speed_mps: float = setting(0.2, "travel speed along its route, m/s", min=0.01, max=5.0)
    stop_distance_m: float = setting(
        0.5, "an obstacle waits while a robot is this close ahead of it, m", min=0.0, max=10.0
    )
    seed: int = setting(0, "seed of the obstacles' routes", min=0)


@dataclass(frozen=True, slots=True)
class RobotsConfig:
    """[robots]: how many robots, where they start and how fast they may go."""

    count: int = setting(1, "number of robots", min=1, max=16)
    start_mode: str = setting(
        "auto",
        "how start poses are chosen: auto, spread (far apart), close (clustered) or given (starts)",
        choices=("auto", "spread", "close", "given"),
    )
    starts: tuple[tuple[float, float, float], ...] = setting(
        (), "start poses [x m, y m, theta rad], one per robot, used when start_mode = 'given'"
    )
    radius_m: float = setting(0.105, "robot footprint radius, m", min=0.01, max=2.0)
    max_linear_speed: float = setting(0.22, "top forward speed, m/s", min=0.01, max=5.0)
    max_angular_speed: float = setting(2.84, "top turn rate, rad/s", min=0.01, max=20.0)
    start_clearance_m: float = setting(
        0.35, "minimum distance from a start pose to the nearest obstacle, m", min=0.0, max=5.0
    )


@dataclass(frozen=True, slots=True)
class MappingConfig:
    """[mapping]: each robot's log-odds occupancy map."""

    resolution: float = setting(0.05, "map resolution, m/cell", min=0.005, max=1.0)
    pose_source: str = setting(
        "ground_truth",
        "where the mapping pose comes from: ground_truth, odometry or plicp (scan matching)",
        choices=("ground_truth", "odometry", "plicp"),
    )
    l_occ: float = setting(
        0.85, "log-odds added to a cell a beam ends in (> 0)", min=-20.0, max=20.0
    )
    l_free: float = setting(
        -0.4, "log-odds added to a cell a beam passes through (< 0)", min=-20.0, max=20.0
    )
    l_min: float = setting(-2.0, "lower clamp of a cell's log-odds (< 0)", min=-50.0, max=50.0)
    l_max: float = setting(3.5, "upper clamp of a cell's log-odds (> 0)", min=-50.0, max=50.0)


@dataclass(frozen=True, slots=True)
class CostmapConfig:
    """[costmap]: Nav2-style obstacle and inflation layers."""

    inscribed_radius_m: float = setting(
        0.145,
        "radius inside which cost is INSCRIBED (253), m: the robot's 0.105 m plus half the"
        " diagonal of a 0.05 m cell (an obstacle cell's corner lies that far from its centre)"
        " and 0.005 m padding",
        min=0.0,
        max=5.0,
    )
    inflation_radius_m: float = setting(
        0.55, "distance from obstacles beyond which cost is 0, m", min=0.0, max=10.0
    )
    cost_scaling_factor: float = setting(
        3.0, "exponential decay rate of inflated cost, 1/m", min=0.0, max=100.0
    )
    unknown_traversable: bool = setting(True, "whether planners may route through unknown space")
    unknown_cost: int = setting(
        30,
        "cost (0..252) planners charge for an unknown cell when it is traversable",
        min=0,
        max=252,
    )
    obstacle_max_range_m: float = setting(
        2.5, "lidar hits farther than this are not marked as obstacles, m", min=0.0, max=100.0
    )
    raytrace_max_range_m: float = setting(
        3.0, "beams clear obstacle marks up to this range, m", min=0.0, max=100.0
    )
    obstacle_mark_ttl_s: float = setting(
        10.0,
        "an obstacle mark not re-observed for this long is cleared, s (0 = marks never expire)",
        min=0.0,
        max=86400.0,
    )


@dataclass(frozen=True, slots=True)
class FiltersConfig:
    """[filters]: costmap filters in the shared map frame (m): keepout, speed zones, lanes."""

    keepout: tuple[tuple[tuple[float, float], ...], ...] = setting(
        (), "polygons robots must not enter, e.g. [[[0, 0], [1, 0], [1, 1]]]"
    )
    speed_zones: tuple[tuple[tuple[float, float], ...], ...] = setting(
        (), "polygons with a speed limit each (speed_limits_mps)"
    )
    speed_limits_mps: tuple[float, ...] = setting(
        (), "top speed in each of speed_zones, m/s (same count)"
    )
    lanes: tuple[tuple[tuple[float, float], ...], ...] = setting(
        (), "polylines planners favour, e.g. [[[0, 0], [5, 0]]]"
    )
    lane_width_m: float = setting(0.8, "width of every lane, m", min=0.05, max=20.0)
    off_lane_cost: int = setting(
        60, "lowest cost (0..252) of a traversable cell off the lanes", min=0, max=252
    )


@dataclass(frozen=True, slots=True)
class PlanningConfig:
    """[planning]: the global path planner."""

    planner: str = setting("astar", "name of the installed planner plugin")
    smoother: str = setting(
        "bspline", "name of the installed path smoother plugin; empty for unsmoothed paths"
    )
    timeout_s: float = setting(1.0, "planning time budget per request, s", min=0.001, max=600.0)
    replan_period_s: float = setting(
        2.0, "interval between replans of an active goal, s", min=0.1, max=3600.0
    )


@dataclass(frozen=True, slots=True)
class ControllerConfig:
    """[controller]: the regulated pure-pursuit path follower."""

    lookahead_m: float = setting(0.45, "nominal lookahead distance, m", min=0.01, max=10.0)
    min_lookahead_m: float = setting(0.25, "smallest lookahead distance, m", min=0.01, max=10.0)
    max_lookahead_m: float = setting(0.9, "largest lookahead distance, m", min=0.01, max=10.0)
    goal_tolerance_m: float = setting(
        0.15, "distance at which a goal counts as reached, m", min=0.01, max=5.0
    )
    approach_slow_radius_m: float = setting(
        0.4, "distance to the goal where the robot starts slowing down, m", min=0.0, max=10.0
    )
    obstacle_slow_cost: int = setting(
        120, "costmap cost (0..252) above which the robot slows near obstacles", min=0, max=252
    )
    collision_check_distance_m: float = setting(
        0.6, "how far ahead along the path collisions are checked, m", min=0.0, max=10.0
    )
    rotate_to_heading_threshold_rad: float = setting(
        0.8, "heading error above which the robot turns in place first, rad", min=0.0, max=math.pi
    )


@dataclass(frozen=True, slots=True)
class NavigationConfig:
    """[navigation]: progress checking and recovery of a navigation goal."""

    progress_timeout_s: float = setting(
        12.0, "time allowed without progress before recovery, s", min=0.1, max=3600.0
    )
    progress_min_distance_m: float = setting(
        0.1, "distance the robot must travel to count as progress, m", min=0.0, max=10.0
    )
    max_replans: int = setting(
        8, "consecutive failed replans before a recovery behaviour runs", min=0, max=1000
    )
    max_recoveries: int = setting(
        4,
        "recoveries (clear costmap, spin, back up, wait, in turn) before a goal fails",
        min=0,
        max=100,
    )
    recovery_wait_s: float = setting(3.0, "standstill of the wait recovery, s", min=0.0, max=600.0)
    collision_monitor: bool = setting(
        True, "slow commands that would bring the body too close to a laser return"
    )
    collision_margin_m: float = setting(
        0.05, "clearance the collision monitor keeps between body and returns, m", min=0.0, max=1.0
    )
    collision_time_s: float = setting(
        1.0, "the monitor keeps a predicted contact at least this far ahead, s", min=0.1, max=10.0
    )


@dataclass(frozen=True, slots=True)
class ExplorationConfig:
    """[exploration]: frontier selection."""

    strategy: str = setting("frontier", "name of the installed exploration strategy plugin")
    blacklist_radius_m: float = setting(
        0.5, "radius around an unreachable goal where no new goal is chosen, m", min=0.0, max=10.0
    )
    blacklist_ttl_s: float = setting(
        30.0,
        "how long a failed goal stays blacklisted after its latest failure, s",
        min=0.0,
        max=86400.0,
    )
    blacklist_max_failures: int = setting(
        3, "failures after which a goal's place is given up for good", min=1, max=1000
    )
    decision_latency_s: float = setting(
        0.5,
        "sim time from the state an exploration decision is taken on to its effect, s: the "
        "strategy runs in the background while the robots drive, and runs stay reproducible "
        "whatever the machine's speed; 0: each decision is taken and applied within one control "
        "period, holding the fleet meanwhile",
        min=0.0,
        max=10.0,
    )
    return_to_start: bool = setting(False, "send robots back to their start when exploration ends")
    until_coverage: float = setting(
        1.0, "stop exploring once this fraction of reachable free space is mapped", min=0.0, max=1.0
    )


@dataclass(frozen=True, slots=True)
class MergingConfig:
    """[merging]: combining the robots' maps."""

    merger: str = setting("logodds", "name of the installed map merger plugin")


@dataclass(frozen=True, slots=True)
class AllocationConfig:
    """[allocation]: assigning goals and tasks to robots."""

    allocator: str = setting("hungarian", "name of the installed task allocator plugin")


@dataclass(frozen=True, slots=True)
class TasksConfig:
    """[tasks]: the durable task queue and how tasks are served."""

    database: str = setting("", "SQLite file of the task queue; empty: tasks.db in run.state_dir")
    max_attempts: int = setting(
        3, "robot runs a task may fail (no progress, robot down) before it fails", min=1, max=100
    )
    allocation_period_s: float = setting(
        1.0, "sim time between allocation cycles while tasks are pending, s", min=0.1, max=600.0
    )
    unreachable_timeout_s: float = setting(
        60.0,
        "a pending task no robot can reach for this long, once exploration is over, fails, s",
        min=1.0,
        max=86400.0,
    )
    max_robot_failures: int = setting(
        2, "failed tasks in a row after which a robot is taken out of service", min=1, max=100
    )


@dataclass(frozen=True, slots=True)
class FaultsConfig:
    """[faults]: fault injection for tests and demos (sim time, s)."""

    stuck_bots: tuple[str, ...] = setting((), "robots whose wheels lock at faults.stuck_at_s")
    stuck_at_s: float = setting(0.0, "sim time the stuck_bots' wheels lock, s", min=0.0, max=1e7)
    disabled_bots: tuple[str, ...] = setting((), "robots that shut down at faults.disabled_at_s")
    disabled_at_s: float = setting(0.0, "sim time the disabled_bots shut down, s", min=0.0, max=1e7)


@dataclass(frozen=True, slots=True)
class RunConfig:
    """[run]: limits and outputs of one run."""

    max_sim_time_s: float = setting(
        1800.0, "simulated time after which the run stops, s", min=1.0, max=1e7
    )
    out_dir: str = setting("fleetd-out", "directory for maps, metrics and logs")
    state_dir: str = setting(
        "~/.local/state/fleetd", "directory for durable state (the task database, lock file)"
    )
    socket: str = setting(
        "",
        "control socket of fleetd run; empty: $XDG_RUNTIME_DIR/fleetd/fleetd.sock, else "
        "fleetd.sock in run.state_dir",
    )


@dataclass(frozen=True, slots=True)
class FleetConfig:
    """The whole fleetd configuration: one attribute per ``fleetd.toml`` section.

    Build it with :func:`fleetd.config.load_config` or :meth:`from_mapping`; the default
    instance is the configuration used when there is no file.
    """

    world: WorldConfig = field(default_factory=WorldConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    robots: RobotsConfig = field(default_factory=RobotsConfig)
    obstacles: ObstaclesConfig = field(default_factory=ObstaclesConfig)
    mapping: MappingConfig = field(default_factory=MappingConfig)
    costmap: CostmapConfig = field(default_factory=CostmapConfig)
    planning: PlanningConfig = field(default_factory=PlanningConfig)
    filters: FiltersConfig = field(default_factory=FiltersConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    exploration: ExplorationConfig = field(default_factory=ExplorationConfig)
    merging: MergingConfig = field(default_factory=MergingConfig)
    allocation: AllocationConfig = field(default_factory=AllocationConfig)
    tasks: TasksConfig = field(default_factory=TasksConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    run: RunConfig = field(default_factory=RunConfig)
    plugins: Mapping[str, Mapping[str, Any]] = field(
        default_factory=FrozenMapping,
        metadata={"help": "free-form [plugins.<name>] option tables, passed to plugin factories"},
    )

    def plugin_options(self, name: str) -> Mapping[str, Any]:
        """The read-only ``[plugins.<name>]`` table, empty when the file has none."""
        return self.plugins.get(name, _EMPTY_OPTIONS)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, source: str = "<overrides>") -> FleetConfig:
        """Validate parsed TOML data (nested tables) and build a FleetConfig.

        Raises
        ------
        ConfigError
            Naming ``source`` and the dotted key on the first problem found.
        """
        config: FleetConfig = build(cls, data, source=source)
        problems = _consistency_problems(config)
        if problems:
            key, message = problems[0]
            raise ConfigError(source, message, key=key)
        return config

    def with_overrides(
        self,
        overrides: Mapping[str, Any] | None = None,
        /,
        *,
        source: str = "<overrides>",
        **dotted: Any,
    ) -> FleetConfig:
        """Return a copy with dotted keys replaced, validated like a file.

        ``config.with_overrides({"robots.count": 4})`` or
        ``config.with_overrides(**{"robots.count": 4})``; errors name ``source``.
        """
        merged = dict(overrides or {})
        merged.update(dotted)
        if not merged:
            return self
        data = merge_overrides(to_mapping(self), merged, source=source)
        return type(self).from_mapping(data, source=source)


def _show(config: FleetConfig, dotted: str) -> str:
    """``"section.key = value"`` for a setting of ``config``."""
    section, name = dotted.split(".")
    return f"{dotted} = {toml_literal(getattr(getattr(config, section), name))}"


def _consistency_problems(config: FleetConfig) -> list[tuple[str, str]]:
    """``(dotted key, message)`` for every broken rule that spans several keys."""

    def show(dotted: str) -> str:
        return _show(config, dotted)

    mapping, sim, robots = config.mapping, config.sim, config.robots
    controller, costmap = config.controller, config.costmap
    lookahead_ok = (
        controller.min_lookahead_m <= controller.lookahead_m <= controller.max_lookahead_m
    )
    rules = [
        (
            mapping.l_min < 0.0 < mapping.l_max,
            "mapping.l_min",
            f"{show('mapping.l_min')} and {show('mapping.l_max')} must satisfy l_min < 0 < l_max",
        ),
        (
            mapping.l_free < 0.0 < mapping.l_occ,
            "mapping.l_free",
            f"{show('mapping.l_free')} and {show('mapping.l_occ')} must satisfy l_free < 0 < l_occ",
        ),
        (
            sim.lidar_range_min < sim.lidar_range_max,
            "sim.lidar_range_min",
            f"{show('sim.lidar_range_min')} must be less than {show('sim.lidar_range_max')}",
        ),
        (
            sim.control_hz <= sim.physics_hz,
            "sim.control_hz",
            f"{show('sim.control_hz')} must not exceed {show('sim.physics_hz')}",
        ),
        (
            sim.lidar_hz <= sim.physics_hz,
            "sim.lidar_hz",
            f"{show('sim.lidar_hz')} must not exceed {show('sim.physics_hz')}",
        ),
        (
            lookahead_ok,
            "controller.lookahead_m",
            f"{show('controller.lookahead_m')} must lie between "
            f"{show('controller.min_lookahead_m')} and {show('controller.max_lookahead_m')}",
        ),
        (
            costmap.inscribed_radius_m <= costmap.inflation_radius_m,
            "costmap.inscribed_radius_m",
            f"{show('costmap.inscribed_radius_m')} must not exceed "
            f"{show('costmap.inflation_radius_m')}",
        ),
        (
            robots.start_mode != "given" or len(robots.starts) >= robots.count,
            "robots.starts",
            'robots.start_mode = "given" needs a start pose per robot: robots.starts has '
            f"{len(robots.starts)}, but {show('robots.count')}",
        ),
    ]
    filters = config.filters
    rules.append(
        (
            len(filters.speed_limits_mps) == len(filters.speed_zones),
            "filters.speed_limits_mps",
            f"{show('filters.speed_limits_mps')} needs one speed per polygon of filters.speed_zones"
            f" ({len(filters.speed_zones)})",
        )
    )
    for key, least in (("filters.keepout", 3), ("filters.speed_zones", 3), ("filters.lanes", 2)):
        shapes = getattr(filters, key.split(".")[1])
        short = [index for index, shape in enumerate(shapes) if len(shape) < least]
        rules.append(
            (not short, key, f"{key}[{short[0] if short else 0}] needs at least {least} points")
        )
    rules.append(
        (
            all(speed > 0 for speed in filters.speed_limits_mps),
            "filters.speed_limits_mps",
            f"{show('filters.speed_limits_mps')}: every speed must be > 0 m/s",
        )
    )
    fleet = {f"bot{index}" for index in range(robots.count)}
    for key in ("faults.stuck_bots", "faults.disabled_bots"):
        unknown = [name for name in getattr(config.faults, key.split(".")[1]) if name not in fleet]
        rules.append(
            (
                not unknown,
                key,
                f"{show(key)} names {', '.join(map(repr, unknown))}, not in the fleet "
                f"(bot0..bot{robots.count - 1} with {show('robots.count')})",
            )
        )
    return [(key, message) for ok, key, message in rules if not ok]
