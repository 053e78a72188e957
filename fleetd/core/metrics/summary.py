"""The end-of-run summary of an exploration mission."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.fleet.mission import MissionPhase
from fleetd.core.geometry import wrap_angle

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
        ``sum(robot_coverage) - 1``: how much was mapped more than once (Explore-Bench).
    merge_rotation_error_deg, merge_translation_error_m : list of float or None
        When the merger estimated the map frames: per robot, the error of its estimated frame
        against the true relative start pose (None while not merged); empty otherwise.
    complete : bool
        True when exploration ended because no reachable frontier was left (or the coverage
        target was met), False when it ran out of time.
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
    complete: bool
    phase: str
    robots: int
    goals_assigned: int
    goals_reached: int
    goals_failed: int
    goal_failures: dict[str, int]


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
        overlap_rate=round(sum(robot_coverage) - 1.0, 6) if robot_coverage else 0.0,
        merge_rotation_error_deg=rotation_errors,
        merge_translation_error_m=translation_errors,
        complete=mission.phase is MissionPhase.COMPLETE,
        phase=mission.phase.value,
        robots=len(mission.agents),
        goals_assigned=stats.goals_assigned,
        goals_reached=stats.goals_reached,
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
