"""One robot's onboard stack: pose source, log-odds map, costmap and navigator."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.costmap.fleet_costmap import novel_returns
from fleetd.core.geometry import Pose2D
from fleetd.core.merging.maps import RobotMap
from fleetd.core.metrics.trajectory import TrajectoryError
from fleetd.core.navigation.collision_monitor import (
    CollisionMonitorSettings,
    limit_twist,
    points_in_body_frame,
)
from fleetd.core.navigation.round_bodies import (
    RoundBodySettings,
    body_centres,
    round_body_returns,
)

if TYPE_CHECKING:
    from fleetd.core.costmap.filters import CostmapFilters
    from fleetd.core.costmap.fleet_costmap import RobotCostmap
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.fleet.solo import SoloExploration
    from fleetd.core.localization.pose_source import PoseSource
    from fleetd.core.mapping.logodds_map import LogOddsMap
    from fleetd.core.navigation.navigator import Navigator
    from fleetd.core.sim.backend import RobotBackend
    from fleetd.core.sim.messages import LaserScan

_IGNORED_RANGE = 0.0
"""A range below every range_min: mapping and the obstacle layer skip the beam."""


def mask_robot_returns(
    scan: LaserScan, pose: Pose2D, others_xy: list[tuple[float, float]], radius_m: float
) -> np.ndarray:
    """Ranges with the beams that end on another robot's body dropped.

    Robots know each other's positions, so their bodies are kept out of the maps (they would
    leave ghosts behind) and are put into the costmaps from their poses instead.

    Parameters
    ----------
    scan : LaserScan
        The sweep.
    pose : Pose2D
        Where it was taken, in the frame of ``others_xy``.
    others_xy : list of (float, float)
        Centres of the other robots, m.
    radius_m : float
        Distance from a robot's centre within which a return counts as that robot, m.

    Returns
    -------
    (N,) float64
        A copy of ``scan.ranges`` with those beams set below ``range_min`` (ignored).
    """
    ranges = scan.ranges.copy()
    if not others_xy:
        return ranges
    heading = scan.angles + pose.theta
    on_robot = _on_robot_kernel(
        ranges,
        np.cos(heading),
        np.sin(heading),
        float(pose.x),
        float(pose.y),
        np.asarray(others_xy, dtype=np.float64).reshape(-1, 2),
        float(radius_m),
    )
    ranges[on_robot] = _IGNORED_RANGE
    return ranges


@numba.njit(cache=True, nogil=True)
def _on_robot_kernel(
    ranges, cos_heading, sin_heading, x0, y0, centres, radius
):  # pragma: no cover - compiled
    """Per beam: whether its return lies within ``radius`` of one of the ``centres``."""
    on_robot = np.zeros(ranges.size, dtype=np.bool_)
    for i in range(ranges.size):
        if not math.isfinite(ranges[i]):
            continue
        x = x0 + ranges[i] * cos_heading[i]
        y = y0 + ranges[i] * sin_heading[i]
        for k in range(centres.shape[0]):
            if math.hypot(x - centres[k, 0], y - centres[k, 1]) <= radius:
                on_robot[i] = True
                break
    return on_robot


@dataclass(slots=True)
class RobotAgent:
    """The per-robot state a mission drives.

    Attributes
    ----------
    name : str
        Namespace (``bot0`` ...).
    start_in_world : Pose2D
        Where the robot started; its map frame's pose in the shared frame when starts are known.
    known_start : bool
        Whether mergers may use ``start_in_world`` (known start poses).
    pose_source : PoseSource
        Pose estimate in the robot's map frame.
    mapper : LogOddsMap
        The robot's own map.
    costmap : RobotCostmap
        Its local layers over a static costmap, in its working frame (shared once merged).
    navigator : Navigator
        Its NavigateToPose executor.
    body_radius_m : float
        Returns this close to another robot's centre are that robot, m.
    collision_monitor : CollisionMonitorSettings or None
        Slow every command that would bring the body too close to a laser return (None: off).
    filters : CostmapFilters or None
        Speed zones cap the commanded speed where the robot is.
    round_bodies : RoundBodySettings
        Which arcs of a sweep the collision monitor takes for a robot, mapped or not.
    """

    name: str
    start_in_world: Pose2D
    known_start: bool
    pose_source: PoseSource
    mapper: LogOddsMap
    costmap: RobotCostmap
    navigator: Navigator
    body_radius_m: float = 0.16
    collision_monitor: CollisionMonitorSettings | None = None
    filters: CostmapFilters | None = None
    round_bodies: RoundBodySettings = field(default_factory=RoundBodySettings)
    frame_in_shared: Pose2D | None = None
    map_pose: Pose2D = field(default_factory=lambda: Pose2D(0.0, 0.0, 0.0))
    last_scan_stamp_s: float = -1.0
    scans_integrated: int = 0
    path_length_m: float = 0.0
    _last_true_pose: Pose2D | None = None
    static_costmap: Costmap | None = None
    _costmap_snapshot: Costmap | None = None
    solo: SoloExploration | None = None
    _scan_points_map: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    _scan_returns_map: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    _body_sightings: list[tuple[float, np.ndarray]] = field(default_factory=list)
    _body_centres: list[tuple[float, np.ndarray]] = field(default_factory=list)
    trajectory_error: TrajectoryError = field(default_factory=TrajectoryError)

    def __post_init__(self) -> None:
        if self.known_start and self.frame_in_shared is None:
            self.frame_in_shared = self.start_in_world
        self.navigator.clear_obstacles = self.costmap.clear_obstacles
        self.navigator.map_costmap = lambda: self.static_costmap

    @property
    def shared_pose(self) -> Pose2D | None:
        """Pose in the shared frame, or None while the robot's frame is not yet known."""
        if self.frame_in_shared is None:
            return None
        return self.frame_in_shared.compose(self.map_pose)

    @property
    def merged(self) -> bool:
        """True once the robot's map frame is placed in the shared frame."""
        return self.frame_in_shared is not None

    @property
    def working_pose(self) -> Pose2D:
        """Pose in the frame the robot navigates in: shared once merged, its own map before."""
        shared = self.shared_pose
        return self.map_pose if shared is None else shared

    @property
    def start_in_working_frame(self) -> Pose2D:
        """The robot's start pose in the frame it navigates in."""
        return self.frame_in_shared or Pose2D(0.0, 0.0, 0.0)

    def adopt_shared_frame(self, frame: Pose2D, now_s: float) -> None:
        """Switch from the robot's own map to the shared frame (its map was merged).

        Its goal and obstacle marks were in the old frame: the goal is canceled and the marks
        are dropped.
        """
        self.frame_in_shared = frame
        self.navigator.cancel(now_s, "map merged: goal was in the robot's own frame")
        self.costmap.clear_obstacles()
        self._costmap_snapshot = None
        self.static_costmap = None
        self.solo = None

    def relocate(self, frame: Pose2D) -> None:
        """The merger moved the robot's map in the shared frame (a placement corrected).

        Its goal, in the shared frame, stands and is planned for again from the new pose; its
        obstacle marks were placed with the old frame and are dropped.
        """
        self.frame_in_shared = frame
        self.costmap.clear_obstacles()
        self._costmap_snapshot = None
        self.navigator.replan()

    def sense(self, backend: RobotBackend, others_xy: list[tuple[float, float]]) -> bool:
        """Update the pose estimate; integrate a new scan into the map and obstacle layer.

        Parameters
        ----------
        backend : RobotBackend
            The robots.
        others_xy : list of (float, float)
            Shared-frame positions of the other robots (their returns are not mapped).

        Returns
        -------
        bool
            True when a new scan was integrated.
        """
        scan = backend.latest_scan(self.name)
        fresh = scan is not None and scan.stamp_s > self.last_scan_stamp_s
        self.map_pose = self.pose_source.estimate(backend, self.name, scan if fresh else None)
        true_pose = backend.true_pose(self.name)
        if self._last_true_pose is not None:
            self.path_length_m += self._last_true_pose.distance_to(true_pose)
        self._last_true_pose = true_pose
        if not fresh or scan is None:
            return False
        self.trajectory_error.record(self.start_in_world.compose(self.map_pose), true_pose)
        self._integrate(scan, others_xy)
        return True

    def _integrate(self, scan: LaserScan, others_xy: list[tuple[float, float]]) -> None:
        self.last_scan_stamp_s = scan.stamp_s
        pose = self.working_pose
        self._scan_returns_map = scan.endpoints(self.map_pose)
        self._scan_points_map = self._watched_returns(scan, pose, self._scan_returns_map)
        ranges = scan.ranges
        if self.merged:
            ranges = mask_robot_returns(scan, pose, others_xy, self.body_radius_m)
        self.mapper.integrate_scan(
            self.map_pose, ranges, scan.angles, scan.range_min, scan.range_max
        )
        self.pose_source.mapped(self.map_pose, ranges, scan)
        self.scans_integrated += 1
        self.costmap.update_from_scan(
            pose,
            ranges,
            scan.angles,
            scan.range_min,
            scan.range_max,
            stamp_s=scan.stamp_s,
            static=self.static_costmap,
        )

    def _watched_returns(
        self, scan: LaserScan, working_pose: Pose2D, points: np.ndarray
    ) -> np.ndarray:
        """``(M, 2)`` map-frame returns for the collision monitor: those the static costmap
        does not explain, and those on round bodies standing free seen in the last
        ``round_bodies.hold_s``.

        Walls the map holds are the costmap's to keep the robot from (the planner may take it
        closer to them than the monitor's margin); what the monitor watches is the rest: other
        robots, obstacles that moved, walls not mapped yet. A robot whose position is not
        known (its map or this one not merged yet) enters the map like a wall; its round
        outline still gives it away, in most sweeps: a sighting is held through the sweeps
        that miss it. ``points`` are the scan's returns in the map frame.
        """
        if self.collision_monitor is None:
            return points  # nothing watches them
        returned = np.isfinite(scan.ranges)
        on_body = round_body_returns(
            scan.ranges, scan.angles, scan.range_min, scan.range_max, self.round_bodies
        )[returned]
        held_since = scan.stamp_s - self.round_bodies.hold_s
        self._body_sightings = [
            (stamp, seen) for stamp, seen in self._body_sightings if stamp > held_since
        ]
        self._body_centres = [
            (stamp, centres) for stamp, centres in self._body_centres if stamp > held_since
        ]
        if on_body.any():
            self._body_sightings.append((scan.stamp_s, points[on_body]))
            sensor = (self.map_pose.x, self.map_pose.y)
            radius = self.collision_monitor.footprint_radius_m
            self._body_centres.append((scan.stamp_s, body_centres(points, on_body, sensor, radius)))
        if self.static_costmap is None:
            novel = ~on_body
        else:
            novel = (
                novel_returns(
                    self.static_costmap, working_pose, scan.ranges, scan.angles, scan.range_max
                )[returned]
                & ~on_body
            )
        return np.concatenate([points[novel], *(seen for _, seen in self._body_sightings)])

    def guard(
        self, linear: float, angular: float, *, every_return: bool = False
    ) -> tuple[float, float]:
        """A command as the wheels may take it: capped in speed zones, slowed by the collision
        monitor when on.

        The latest scan's watched returns (with ``every_return``, all its returns: a person
        driving by hand has no plan that keeps off mapped walls) are carried to the current
        pose (they were kept in the map frame), so the robot's own motion since the sweep is
        accounted for.
        """
        if self.filters is not None and self.filters.speed_zones and self.merged:
            pose = self.working_pose
            limit = self.filters.speed_limit_at(pose.x, pose.y)
            if limit is not None:
                linear = min(max(linear, -limit), limit)
        if self.collision_monitor is None:
            return linear, angular
        watched = self._scan_returns_map if every_return else self._scan_points_map
        points = points_in_body_frame(watched, self.map_pose)
        return limit_twist(linear, angular, points, self.collision_monitor)

    def robot_map(self) -> RobotMap:
        """The robot's map as mergers receive it."""
        return RobotMap(
            name=self.name,
            log_odds=self.mapper.log_odds,
            observed=self.mapper.observed,
            spec=self.mapper.spec,
            frame_in_world=self.start_in_world if self.known_start else None,
        )

    def refresh_costmap(self, static: Costmap, others_xy: list[tuple[float, float]]) -> Costmap:
        """Compose the robot's costmap: a static costmap of its working frame, its own marks,
        and the other robots (shared-frame positions; ignored until the robot is merged).

        Round bodies sighted in the last ``round_bodies.hold_s`` are put in like the robots
        it knows of: a robot whose position it does not know would otherwise be only its
        outline's marks, and plans would pass it closer than the collision monitor allows,
        which then holds the robot back for good.
        """
        pose = self.working_pose
        others = list(others_xy) if self.merged else []
        if self._body_centres:
            centres = np.concatenate([centres for _, centres in self._body_centres])
            if self.frame_in_shared is not None:
                centres = self.frame_in_shared.transform_points(centres)
            others.extend((float(x), float(y)) for x, y in centres)
        self.static_costmap = static
        self._costmap_snapshot = self.costmap.compose(static, (pose.x, pose.y), others)
        return self._costmap_snapshot

    def current_costmap(self) -> Costmap | None:
        """The costmap this robot plans and drives on (None before the first map)."""
        return self._costmap_snapshot
