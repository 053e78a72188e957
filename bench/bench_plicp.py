"""Benchmark PLICP scan matching: time and iterations per 360-beam match, against plain ICP.

Run from the repository root: ``python bench/bench_plicp.py [--seconds 120] [--seed 0]``.

A robot explores the default office world in PyBullet with ground-truth mapping while its
scans and true poses are recorded. Each scan is then matched to a reference built the way the
``plicp`` pose source builds it (a voxel point map of the scans before it, at their true
poses, within reach) from a guess perturbed like drifting odometry (up to 8 cm and 3 deg).
PLICP (point-to-line, this project's matcher) is timed against a textbook point-to-point ICP
(closed-form SVD step, same k-d tree, same trimming and stopping rule) on the same pairs:
median time per match, iterations, and the error left against the truth.
Target: PLICP median match <= 20 ms on this machine.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.geometry import Pose2D, wrap_angle
from fleetd.core.localization.plicp import IcpSettings, ReferenceCloud, plicp
from fleetd.core.localization.point_map import PointMap
from fleetd.plugins.manager import PluginManager

TARGET_MS = 20.0
REACH_M = 4.4


def record(seconds: float, seed: int) -> list[tuple[np.ndarray, Pose2D]]:
    """Scans (scan-frame points) and true poses of one robot exploring the office world."""
    plugins = PluginManager()
    plugins.load()
    config = FleetConfig().with_overrides(
        {"robots.count": 1, "run.max_sim_time_s": seconds, "sim.seed": seed}
    )
    setup = build_exploration(config, plugins)
    mission, sim = setup.mission, setup.sim
    recorded, last_stamp = [], -1.0
    try:
        while not mission.done:
            mission.step()
            scan = sim.latest_scan("bot0")
            if scan is None or scan.stamp_s <= last_stamp:
                continue
            last_stamp = scan.stamp_s
            valid = np.isfinite(scan.ranges) & (scan.ranges >= scan.range_min)
            angles = scan.angles[valid]
            ranges = scan.ranges[valid]
            points = np.column_stack((ranges * np.cos(angles), ranges * np.sin(angles)))
            recorded.append((points, sim.true_pose("bot0")))
    finally:
        setup.close()
    return recorded


def icp_point_to_point(
    points: np.ndarray, reference: ReferenceCloud, initial: Pose2D, settings: IcpSettings
) -> tuple[Pose2D, int]:
    """Plain ICP: closest points, trimmed, closed-form rigid fit (SVD), same stopping rule."""
    x, y, theta = initial.x, initial.y, initial.theta
    iterations = 0
    for iterations in range(1, settings.max_iterations + 1):  # noqa: B007
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        moved = points @ np.array([[cos_t, sin_t], [-sin_t, cos_t]]) + (x, y)
        distance, index = reference.tree.query(
            moved, distance_upper_bound=settings.max_correspondence_m
        )
        matched = np.flatnonzero(np.isfinite(distance))
        if len(matched) < 3:
            break
        keep = max(3, int(settings.trim_fraction * len(matched)))
        matched = matched[np.argpartition(distance[matched], keep - 1)[:keep]]
        source, target = moved[matched], reference.points[index[matched]]
        source_mean, target_mean = source.mean(axis=0), target.mean(axis=0)
        covariance = (source - source_mean).T @ (target - target_mean)
        u, _, vt = np.linalg.svd(covariance)
        rotation = vt.T @ u.T
        if np.linalg.det(rotation) < 0:
            vt[1] *= -1
            rotation = vt.T @ u.T
        turn = math.atan2(rotation[1, 0], rotation[0, 0])
        shift = target_mean - rotation @ source_mean
        new_x, new_y = rotation @ (x, y) + shift
        step = math.hypot(new_x - x, new_y - y)
        x, y, theta = float(new_x), float(new_y), theta + turn
        if step < settings.translation_tolerance_m and abs(turn) < settings.rotation_tolerance_rad:
            break
    return Pose2D(x, y, wrap_angle(theta)), iterations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=120.0, help="sim time recorded")
    parser.add_argument("--seed", type=int, default=0, help="sim and perturbation seed")
    args = parser.parse_args()
    recorded = record(args.seconds, args.seed)
    rng = np.random.default_rng(args.seed)
    settings = IcpSettings()
    point_map = PointMap()
    rows = {"plicp": [], "icp": []}
    for index, (points, truth) in enumerate(recorded):
        if index >= 5:
            nearby = point_map.near(truth.x, truth.y, REACH_M)
            error = Pose2D(*rng.uniform(-0.06, 0.06, 2), rng.uniform(-0.05, 0.05))
            guess = truth.compose(error)
            started = time.perf_counter()
            reference = ReferenceCloud.from_points(nearby)
            result = plicp(points, reference, guess, settings)
            plicp_s = time.perf_counter() - started
            started = time.perf_counter()
            reference = ReferenceCloud.from_points(nearby)
            icp_pose, icp_iterations = icp_point_to_point(points, reference, guess, settings)
            icp_s = time.perf_counter() - started
            for name, pose, iterations, seconds in (
                ("plicp", result.pose, result.iterations, plicp_s),
                ("icp", icp_pose, icp_iterations, icp_s),
            ):
                rows[name].append(
                    (
                        seconds * 1000.0,
                        iterations,
                        pose.distance_to(truth),
                        abs(math.degrees(wrap_angle(pose.theta - truth.theta))),
                    )
                )
        point_map.add(truth.transform_points(points))
    print(f"{len(rows['plicp'])} matches of 360-beam scans (office world, {args.seconds:.0f} s)")
    print(
        f"{'matcher':8s} {'median ms':>10s} {'p90 ms':>8s} {'iters':>6s} {'err cm':>7s} "
        f"{'p95 cm':>7s} {'err deg':>8s}"
    )
    medians = {}
    for name, values in rows.items():
        ms, iterations, error_m, error_deg = (
            np.array(column) for column in zip(*values, strict=True)
        )
        medians[name] = (statistics.median(ms), statistics.median(iterations))
        print(
            f"{name:8s} {np.median(ms):10.2f} {np.percentile(ms, 90):8.2f} "
            f"{np.median(iterations):6.0f} {100 * np.median(error_m):7.2f} "
            f"{100 * np.percentile(error_m, 95):7.2f} {np.median(error_deg):8.3f}"
        )
    plicp_ms, plicp_iterations = medians["plicp"]
    icp_ms, icp_iterations = medians["icp"]
    ratio_ms, ratio_iterations = plicp_ms / icp_ms, plicp_iterations / icp_iterations
    print(f"plicp/icp: time {ratio_ms:.2f}, iterations {ratio_iterations:.2f}")
    verdict = "met" if plicp_ms <= TARGET_MS else "MISSED"
    print(f"target: median PLICP match <= {TARGET_MS:.0f} ms: {plicp_ms:.2f} ms ({verdict})")


if __name__ == "__main__":
    main()
