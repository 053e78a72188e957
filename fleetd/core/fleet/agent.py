"""One robot's onboard stack: pose source, log-odds map, costmap and navigator."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from fleetd.core.geometry import Pose2D
from fleetd.core.merging.maps import RobotMap

if TYPE_CHECKING:
    from fleetd.core.costmap.layered import LayeredCostmap
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.localization.pose_source import PoseSource
    from fleetd.core.mapping.logodds_map import LogOddsMap
    from fleetd.core.navigation.navigator import Navigator
    from fleetd.core.sim.backend import RobotBackend
    from fleetd.core.sim.messages import LaserScan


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
    costmap : LayeredCostmap
        The robot's costmap in the shared frame (merged static map + its own obstacle layer).
    navigator : Navigator
        Its NavigateToPose executor.
    """

    name: str
    start_in_world: Pose2D
    known_start: bool
    pose_source: PoseSource
    mapper: LogOddsMap
    costmap: LayeredCostmap
    navigator: Navigator
    frame_in_shared: Pose2D | None = None
    map_pose: Pose2D = field(default_factory=lambda: Pose2D(0.0, 0.0, 0.0))
    last_scan_stamp_s: float = -1.0
    scans_integrated: int = 0
    path_length_m: float = 0.0
    _last_true_pose: Pose2D | None = None
    _costmap_snapshot: Costmap | None = None

    def __post_init__(self) -> None:
        if self.known_start and self.frame_in_shared is None:
            self.frame_in_shared = self.start_in_world

    @property
    def shared_pose(self) -> Pose2D | None:
        """Pose in the shared frame, or None while the robot's frame is not yet known."""
        if self.frame_in_shared is None:
            return None
        return self.frame_in_shared.compose(self.map_pose)

    def sense(self, backend: RobotBackend) -> bool:
        """Update the pose estimate; integrate a new scan into the map and obstacle layer.

        Returns True when a new scan was integrated.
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
        self._integrate(scan)
        return True

    def _integrate(self, scan: LaserScan) -> None:
        self.last_scan_stamp_s = scan.stamp_s
        self.mapper.integrate_scan(
            self.map_pose, scan.ranges, scan.angles, scan.range_min, scan.range_max
        )
        self.scans_integrated += 1
        shared = self.shared_pose
        if shared is not None:
            self.costmap.update_from_scan(
                shared,
                scan.ranges,
                scan.angles,
                scan.range_min,
                scan.range_max,
                stamp_s=scan.stamp_s,
            )

    def robot_map(self) -> RobotMap:
        """The robot's map as mergers receive it."""
        return RobotMap(
            name=self.name,
            log_odds=self.mapper.log_odds,
            observed=self.mapper.observed,
            spec=self.mapper.spec,
            frame_in_world=self.start_in_world if self.known_start else None,
        )

    def refresh_costmap(self) -> Costmap:
        """Rebuild the costmap snapshot from the layers (the costmap update cycle)."""
        self._costmap_snapshot = self.costmap.costmap()
        return self._costmap_snapshot

    def current_costmap(self) -> Costmap:
        """The costmap snapshot this robot plans and drives on."""
        return self._costmap_snapshot or self.refresh_costmap()
