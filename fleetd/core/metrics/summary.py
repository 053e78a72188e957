"""The end-of-run summary of an exploration mission."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.fleet.mission import MissionPhase
from fleetd.core.geometry import wrap_angle
from fleetd.core.localization.scan_matching import PlicpPoseSource

if TYPE_CHECKING:
    from fleetd.core.fleet.mission import FleetMission


@dataclass(frozen=True, slots=True)
class ExplorationSummary:
    """What an exploration run reports (Explore-Bench metrics, sim time).

    Attributes
    ----------
    coverage : float
        Final fraction of reachable ground-truth free cells that the merged map knows.
    t90_s, t99_s : float or None
        Sim time to 90 % and 99 % coverage, s; None when not reached.
    sim_time_s, wall_time_s, real_time_factor : float
        Simulated and wall-clock duration, and their ratio.
    path_length_m : list of float
        Distance driven per robot, m (ground truth).
    collisions : int
        Contact events between a robot and a wall or another robot.
    robot_coverage : list of float
        Coverage of each robot's own map (ground-truth start poses).
    coverage_std : float
        Standard deviation of ``robot_coverage`` (how evenly the work was shared).
    overlap_rate : float
        How much of what the fleet mapped was mapped more than once (Explore-Bench), see
        :func:`overlap_rate`.
    merge_rotation_error_deg, merge_translation_error_m : list of float or None
        When the merger estimated the map frames: per robot, the error of its estimated frame
        against the true relative start pose (None while not merged); empty otherwise.
    pose_source : str
        Where the mapping poses came from (``ground_truth``, ``odometry``, ``plicp``).
    ate_m, ate_deg : list of float
        With estimated poses, each robot's absolute trajectory error (RMSE over its scans)
        in position (m) and heading (deg) against ground truth; empty with ground truth.
    map_agreement : float or None
        Fraction of the merged map's known cells classified correctly (free / occupied)
        against the ground truth (None without a ground truth or a map).
    scan_matching : dict
        With ``plicp``: scans, accepted, searched, fallbacks, bootstrap, median match time
        (ms) and iterations, summed over the robots; empty otherwise.
    complete : bool
        True when exploration ended because no reachable frontier was left (or the coverage
        target was met), False when it ran out of time.
    goals_assigned, goals_reached, goals_replaced, goals_failed : int
        Goals given to the robots, and how they ended (see ``MissionStats``).
    """

    coverage: float
    t90_s: float | None
    t99_s: float | None
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    path_length_m: list[float]
    collisions: int
    robot_coverage: list[float]
    coverage_std: float
    overlap_rate: float
    merge_rotation_error_deg: list[float | None]
    merge_translation_error_m: list[float | None]
    pose_source: str
    ate_m: list[float]
    ate_deg: list[float]
    map_agreement: float | None
    scan_matching: dict[str, float]
    complete: bool
    phase: str
    robots: int
    goals_assigned: int
    goals_reached: int
    goals_replaced: int
    goals_failed: int
    goal_failures: dict[str, int]


def overlap_rate(robot_coverage: list[float], coverage: float) -> float:
    """Share of the fleet's mapped area that was mapped more than once (Explore-Bench).

    ``sum(robot_coverage) / coverage - 1``: 0 when no two robots mapped the same cell, N - 1
    when all N mapped the same. Measured against what the fleet mapped, not the whole world,
    it means the same in a run that stopped early; on a complete map (``coverage`` 1) it is
    ``sum(robot_coverage) - 1``. 0 before anything is mapped.

    Parameters
    ----------
    robot_coverage : list of float
        Fraction of the world's free area each robot's own map covers.
    coverage : float
        Fraction the merged map covers, the union of the robots' maps.
    """
    if not robot_coverage or coverage <= 0.0:
        return 0.0
    return max(sum(robot_coverage) / coverage - 1.0, 0.0)


def summarize(mission: FleetMission, wall_time_s: float) -> ExplorationSummary:
    """Build the summary of a finished (or interrupted) mission."""
    sim_time = mission.backend.time_s
    stats = mission.stats
    robot_coverage = []
    if mission.reference is not None:
        robot_coverage = [
            mission.reference.coverage(
                agent.mapper.observed, agent.mapper.spec, agent.start_in_world
            )
            for agent in mission.agents
        ]
    rotation_errors, translation_errors = merge_errors(mission)
    pose_source = mission.agents[0].pose_source.name if mission.agents else "ground_truth"
    estimated = pose_source != "ground_truth"
    return ExplorationSummary(
        coverage=round(mission.coverage.latest, 6),
        t90_s=mission.coverage.time_to(0.90),
        t99_s=mission.coverage.time_to(0.99),
        sim_time_s=round(sim_time, 3),
        wall_time_s=round(wall_time_s, 3),
        real_time_factor=round(sim_time / wall_time_s, 3) if wall_time_s > 0 else 0.0,
        path_length_m=[round(agent.path_length_m, 3) for agent in mission.agents],
        collisions=mission.backend.collision_count(),
        robot_coverage=[round(value, 6) for value in robot_coverage],
        coverage_std=round(float(np.std(robot_coverage)), 6) if robot_coverage else 0.0,
        overlap_rate=round(overlap_rate(robot_coverage, mission.coverage.latest), 6),
        merge_rotation_error_deg=rotation_errors,
        merge_translation_error_m=translation_errors,
        pose_source=pose_source,
        ate_m=[round(a.trajectory_error.rmse_m, 4) for a in mission.agents] if estimated else [],
        ate_deg=[round(a.trajectory_error.rmse_deg, 3) for a in mission.agents]
        if estimated
        else [],
        map_agreement=map_agreement(mission),
        scan_matching=scan_matching_totals(mission),
        complete=mission.phase is MissionPhase.COMPLETE,
        phase=mission.phase.value,
        robots=len(mission.agents),
        goals_assigned=stats.goals_assigned,
        goals_reached=stats.goals_reached,
        goals_replaced=stats.goals_replaced,
        goals_failed=stats.goals_failed,
        goal_failures=dict(stats.failure_codes),
    )


def merge_errors(mission: FleetMission) -> tuple[list[float | None], list[float | None]]:
    """Rotation (deg) and translation (m) error of each estimated map frame, or empty lists.

    The shared frame is the first robot's map frame, so the truth for robot ``i`` is its start
    pose relative to the first robot's start.
    """
    if mission.shared_frame_in_world is None:
        return [], []
    anchor = mission.agents[0].start_in_world.inverse()
    rotations: list[float | None] = []
    translations: list[float | None] = []
    for agent in mission.agents:
        estimate = agent.frame_in_shared
        if estimate is None:
            rotations.append(None)
            translations.append(None)
            continue
        truth = anchor.compose(agent.start_in_world)
        rotations.append(round(abs(math.degrees(wrap_angle(estimate.theta - truth.theta))), 4))
        translations.append(round(estimate.distance_to(truth), 4))
    return rotations, translations


def map_agreement(mission: FleetMission) -> float | None:
    """Agreement of the merged map with the ground truth, or None when either is missing."""
    if mission.map_reference is None or mission.merged is None:
        return None
    value = mission.map_reference.agreement(
        mission.merged.occupancy(), mission.merged.spec, mission.shared_frame_in_world
    )
    return None if math.isnan(value) else round(value, 5)


def scan_matching_totals(mission: FleetMission) -> dict[str, float]:
    """The ``plicp`` pose sources' counters, summed over the robots (empty for others)."""
    stats = [
        source.stats
        for agent in mission.agents
        if isinstance(source := agent.pose_source, PlicpPoseSource)
    ]
    if not stats:
        return {}
    match_s = [value for item in stats for value in item.match_s]
    iterations = [value for item in stats for value in item.iterations]
    return {
        "scans": sum(item.scans for item in stats),
        "accepted": sum(item.accepted for item in stats),
        "searched": sum(item.searched for item in stats),
        "fallbacks": sum(item.fallbacks for item in stats),
        "bootstrap": sum(item.bootstrap for item in stats),
        "median_match_ms": round(1000.0 * float(np.median(match_s)), 3) if match_s else 0.0,
        "median_iterations": float(np.median(iterations)) if iterations else 0.0,
    }
