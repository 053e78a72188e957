"""The ``plicp`` pose source: odometry corrected by scan-to-map PLICP at every scan.

Between scans the pose is odometry carried through the last correction (the REP-105
``map -> odom`` transform). At each scan the odometry prediction seeds PLICP against the
robot's point map (:class:`PointMap`: the returns of earlier scans at their corrected poses,
averaged per voxel), with normals fitted to them; the scan then joins the point map, without
the returns on other robots (:meth:`PlicpPoseSource.mapped`). A match
that fails its quality check is retried from a correlative search around the prediction
(PLICP alone often fails from a poor guess); if that fails too, odometry stands for that scan
and the fallback is counted.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.grid import GridSpec
from fleetd.core.localization.correlative import LikelihoodField, SearchWindow, correlative_search
from fleetd.core.localization.plicp import IcpResult, IcpSettings, ReferenceCloud, plicp
from fleetd.core.localization.point_map import PointMap

if TYPE_CHECKING:
    from fleetd.core.mapping.logodds_map import LogOddsMap
    from fleetd.core.sim.backend import RobotBackend
    from fleetd.core.sim.messages import LaserScan


RECENT_MATCHES = 5000
"""Timings and iteration counts kept per robot (a long-running daemon must not grow)."""


@dataclass(frozen=True, slots=True)
class ScanMatchSettings:
    """How the ``plicp`` pose source matches scans to the map.

    Attributes
    ----------
    icp : IcpSettings
        PLICP iteration and acceptance.
    search_angle_step_rad : float
        Rotation step of the correlative search tried when PLICP from odometry is not
        accepted; it searches the whole correction gate.
    occupied_log_odds : float
        Grid cells above this log-odds are walls for the correlative search.
    voxel_m : float
        Voxel edge of the point map, m.
    min_reference_points : int
        With fewer point-map points in range, the map is too young to match against: the scan
        is mapped at the odometry pose (counted as ``bootstrap``).
    max_correction_m, max_correction_rad : float
        An accepted match farther than this from the prediction is not believed: odometry
        does not drift that much between two scans, and in a corridor a wrong match slides
        along it (aliasing).
    correction_growth_m, correction_growth_rad : float
        The gate widens by this much for every scan in a row that fell back to odometry
        (the prediction's error grows while no match corrects it).
    """

    icp: IcpSettings = field(default_factory=IcpSettings)
    search_angle_step_rad: float = 0.0175
    occupied_log_odds: float = 0.4
    voxel_m: float = 0.025
    min_reference_points: int = 60
    max_correction_m: float = 0.15
    max_correction_rad: float = 0.2
    correction_growth_m: float = 0.05
    correction_growth_rad: float = 0.05


@dataclass(slots=True)
class ScanMatchStats:
    """Counters of a ``plicp`` pose source (reported in the run summary).

    Attributes
    ----------
    scans : int
        Scans seen.
    bootstrap : int
        Scans mapped at the odometry pose because the map held too little to match.
    accepted : int
        Scans whose match was accepted (first try or after the correlative search).
    searched : int
        Scans for which the correlative search ran.
    fallbacks : int
        Scans whose match failed: odometry was used.
    iterations : deque of int
        PLICP iterations of the latest matches (at most ``RECENT_MATCHES``).
    match_s : deque of float
        Wall time of the latest matches (PLICP, and the search when it ran), s.
    """

    scans: int = 0
    bootstrap: int = 0
    accepted: int = 0
    searched: int = 0
    fallbacks: int = 0
    iterations: deque[int] = field(default_factory=lambda: deque(maxlen=RECENT_MATCHES))
    match_s: deque[float] = field(default_factory=lambda: deque(maxlen=RECENT_MATCHES))


class PlicpPoseSource:
    """Odometry corrected by scan-to-map PLICP (see the module docstring).

    Parameters
    ----------
    mapper : LogOddsMap
        The robot's own grid map, for the correlative search; the caller integrates each
        scan into it (and hands it to :meth:`mapped`) after :meth:`estimate` returned its
        pose.
    settings : ScanMatchSettings, optional
        Matching parameters.
    """

    name = "plicp"

    def __init__(self, mapper: LogOddsMap, settings: ScanMatchSettings | None = None) -> None:
        self.mapper = mapper
        self.settings = settings or ScanMatchSettings()
        self.stats = ScanMatchStats()
        self.points = PointMap(self.settings.voxel_m)
        self._map_from_odom = Pose2D(0.0, 0.0, 0.0)
        self._fallback_streak = 0

    def estimate(self, backend: RobotBackend, robot: str, scan: LaserScan | None) -> Pose2D:
        """The pose in the map frame; corrected by a scan match when ``scan`` is new."""
        odom = backend.odometry(robot).pose
        predicted = self._map_from_odom.compose(odom)
        if scan is None:
            return predicted
        pose = self.correct(predicted, scan)
        self._map_from_odom = pose.compose(odom.inverse())
        return pose

    def correct(self, predicted: Pose2D, scan: LaserScan) -> Pose2D:
        """Match one scan to the map from the predicted pose; the pose to map it at."""
        stats = self.stats
        stats.scans += 1
        points = _scan_points(scan)
        settings = self.settings
        gate = self._gate()
        reach = scan.range_max + 2.0 * gate.half_width_m
        nearby = self.points.near(predicted.x, predicted.y, reach)
        if len(points) < settings.icp.min_inliers or len(nearby) < settings.min_reference_points:
            stats.bootstrap += 1
            return predicted
        started = time.perf_counter()
        reference = ReferenceCloud.from_points(nearby)
        result = plicp(points, reference, predicted, settings.icp)
        stats.iterations.append(result.iterations)
        if not self._believable(result, predicted, gate):
            stats.searched += 1
            occupied, spec = self._local_occupied(predicted, reach)
            field_ = LikelihoodField.from_occupied(occupied, spec)
            guess, _ = correlative_search(points, field_, predicted, gate)
            result = plicp(points, reference, guess, settings.icp)
            stats.iterations.append(result.iterations)
        stats.match_s.append(time.perf_counter() - started)
        if not self._believable(result, predicted, gate):
            stats.fallbacks += 1
            self._fallback_streak += 1
            return predicted
        stats.accepted += 1
        self._fallback_streak = 0
        return result.pose

    def mapped(self, pose: Pose2D, ranges: np.ndarray, scan: LaserScan) -> None:
        """Add the scan's returns (other robots' dropped) to the point map at ``pose``."""
        self.points.add(pose.transform_points(_points(ranges, scan)))

    def _gate(self) -> SearchWindow:
        """The corrections believable now: the correlative search's window too."""
        settings = self.settings
        streak = self._fallback_streak
        return SearchWindow(
            settings.max_correction_m + streak * settings.correction_growth_m,
            settings.max_correction_rad + streak * settings.correction_growth_rad,
            settings.search_angle_step_rad,
        )

    @staticmethod
    def _believable(result: IcpResult, predicted: Pose2D, gate: SearchWindow) -> bool:
        return (
            result.accepted
            and abs(result.pose.x - predicted.x) <= gate.half_width_m
            and abs(result.pose.y - predicted.y) <= gate.half_width_m
            and abs(wrap_angle(result.pose.theta - predicted.theta)) <= gate.half_angle_rad
        )

    def _local_occupied(self, centre: Pose2D, reach_m: float) -> tuple[np.ndarray, GridSpec]:
        """The map's occupied cells within ``reach_m`` (a square) of ``centre``, and their spec."""
        spec = self.mapper.spec
        (row_low, row_high), (col_low, col_high) = spec.world_to_cell(
            np.array([centre.x - reach_m, centre.x + reach_m]),
            np.array([centre.y - reach_m, centre.y + reach_m]),
        )
        row_low, col_low = max(0, int(row_low)), max(0, int(col_low))
        row_high = min(spec.height, int(row_high) + 1)
        col_high = min(spec.width, int(col_high) + 1)
        if row_low >= row_high or col_low >= col_high:
            return np.zeros((0, 0), dtype=bool), spec
        window = self.mapper.log_odds[row_low:row_high, col_low:col_high]
        local_spec = GridSpec(
            spec.resolution,
            spec.origin_x + col_low * spec.resolution,
            spec.origin_y + row_low * spec.resolution,
            col_high - col_low,
            row_high - row_low,
        )
        return window > self.settings.occupied_log_odds, local_spec


def _scan_points(scan: LaserScan) -> np.ndarray:
    """``(N, 2)`` returns of a scan in its own frame (beams with a valid range)."""
    return _points(scan.ranges, scan)


def _points(ranges: np.ndarray, scan: LaserScan) -> np.ndarray:
    """``(N, 2)`` scan-frame returns of ``ranges`` (the beams of ``scan``) with a valid range."""
    valid = np.isfinite(ranges) & (ranges >= scan.range_min) & (ranges < scan.range_max)
    angles = scan.angles[valid]
    return np.column_stack((ranges[valid] * np.cos(angles), ranges[valid] * np.sin(angles)))
