"""The simulation in its own process: same run as in one process, clear failures, clean close."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.geometry import Pose2D
from fleetd.core.sim.lidar import LidarSpec
from fleetd.core.sim.pipelined_sim import DelayedCommands, PipelinedSim, SimProcessError
from fleetd.core.sim.pybullet_sim import PyBulletSim, SimSettings
from fleetd.plugins.manager import PluginManager
from tests.core.sim.test_sim_pybullet import box_room

SETTINGS = SimSettings(lidar=LidarSpec(noise_std_m=0.01), seed=4)
ROOT = Path(__file__).resolve().parents[3]


def drive(sim, periods: int = 30) -> list[tuple]:
    """Spin-and-go commands computed from what the robots read; what they read, per period."""
    readings = []
    for _ in range(periods):
        for name in sim.robot_names():
            odom = sim.odometry(name)
            sim.command_velocity(name, 0.2, 1.0 if odom.pose.y < 0.2 else -0.5)
        sim.step(0.1)
        for name in sim.robot_names():
            scan = sim.latest_scan(name)
            readings.append(
                (
                    sim.time_s,
                    sim.true_pose(name),
                    sim.odometry(name).pose,
                    None if scan is None else (scan.stamp_s, scan.ranges.tobytes()),
                )
            )
    return readings


def test_the_process_runs_exactly_the_in_process_simulation_with_the_same_latency():
    with PipelinedSim(box_room(), SETTINGS) as piped:
        piped.add_robot("bot0", Pose2D(-1.0, -1.0, 0.0))
        piped.add_robot("bot1", Pose2D(1.0, 1.0, 3.0))
        remote = drive(piped)
    inline = DelayedCommands(PyBulletSim(box_room(), SETTINGS))
    try:
        inline.add_robot("bot0", Pose2D(-1.0, -1.0, 0.0))
        inline.add_robot("bot1", Pose2D(1.0, 1.0, 3.0))
        local = drive(inline)
    finally:
        inline.close()
    assert remote == local
    moved = remote[-1][1].distance_to(Pose2D(1.0, 1.0, 3.0))
    assert moved > 0.3


def test_commands_reach_the_wheels_one_control_period_late():
    with PipelinedSim(box_room(), SETTINGS) as sim:
        sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
        sim.command_velocity("bot0", 0.2, 0.0)
        sim.step(0.1)  # this period still runs with the robot at rest
        assert sim.odometry("bot0").linear == pytest.approx(0.0, abs=0.01)
        sim.step(0.1)
        assert sim.odometry("bot0").linear == pytest.approx(0.2, abs=0.02)


def test_the_simulation_process_reports_the_cpu_it_spent():
    with PipelinedSim(box_room(), SETTINGS) as sim:
        sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
        built = sim.process_cpu_s  # the child built the walls and spawned the robot
        for _ in range(20):
            sim.step(0.5)  # 10 s of physics and LiDAR
        stepped = sim.process_cpu_s - built
    assert built > 0.0
    # the child's own clock: the parent only waited meanwhile
    assert stepped > 0.01


def test_bad_use_is_refused_with_the_reason():
    with PipelinedSim(box_room(), SETTINGS) as sim:
        sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
        with pytest.raises(ValueError, match="already exists"):
            sim.add_robot("bot0", Pose2D(1.0, 0.0, 0.0))
        with pytest.raises(KeyError, match="no robot named 'bot9'"):
            sim.command_velocity("bot9", 0.1, 0.0)
        with pytest.raises(ValueError, match="must be finite"):
            sim.command_velocity("bot0", float("nan"), 0.0)
        # a failure inside the child comes back with its traceback; the child keeps serving
        with pytest.raises(SimProcessError, match="Error"):
            sim.add_obstacle(np.zeros((1, 2)))
        sim.step(0.1)
        with pytest.raises(RuntimeError, match="before the first step"):
            sim.add_robot("bot1", Pose2D(1.0, 0.0, 0.0))
        sim.step(0.1)
        assert sim.time_s == pytest.approx(0.2)


def test_a_dead_simulation_process_is_reported_not_waited_for():
    sim = PipelinedSim(box_room(), SETTINGS)
    try:
        sim.add_robot("bot0", Pose2D(0.0, 0.0, 0.0))
        sim.step(0.1)
        sim._process.kill()
        with pytest.raises(SimProcessError, match="exited unexpectedly"):
            for _ in range(3):
                sim.step(0.1)
    finally:
        sim.close()
    sim.close()  # twice is fine
    assert not sim._process.is_alive()


def test_staggered_lidars_sweep_in_turns():
    settings = SimSettings(lidar=LidarSpec(rate_hz=5.0), lidar_phases=2)
    with PyBulletSim(box_room(), settings) as sim:
        for index in range(4):
            sim.add_robot(f"bot{index}", Pose2D(-1.5 + index, 0.0, 0.0))
        sim.step(0.1)
        stamps = [
            None if (s := sim.latest_scan(f"bot{i}")) is None else s.stamp_s for i in range(4)
        ]
        assert stamps == [None, pytest.approx(0.1), None, pytest.approx(0.1)]
        sim.step(0.1)
        stamps = [sim.latest_scan(f"bot{i}").stamp_s for i in range(4)]
        assert stamps == pytest.approx([0.2, 0.1, 0.2, 0.1])


def test_an_exploration_gives_the_same_result_in_a_process_and_inline():
    plugins = PluginManager()
    plugins.load()
    results = []
    for execution in ("process", "inline"):
        config = FleetConfig().with_overrides(
            {
                "world.size_m": 8.0,
                "robots.count": 2,
                "run.max_sim_time_s": 40.0,
                "sim.execution": execution,
            }
        )
        setup = build_exploration(config, plugins)
        try:
            setup.mission.run()
            results.append(
                (
                    [setup.sim.true_pose(name) for name in ("bot0", "bot1")],
                    setup.mission.coverage.to_csv(),
                    setup.mission.stats.goals_assigned,
                )
            )
        finally:
            setup.close()
    assert results[0] == results[1]
    assert results[0][2] >= 2


def test_the_child_ends_when_its_parent_is_killed(tmp_path):
    # a parent process builds a PipelinedSim, prints its child's pid and is SIGKILLed
    script = (
        "import sys; sys.path.insert(0, '.')\n"
        "from tests.core.sim.test_sim_pybullet import box_room\n"
        "from fleetd.core.sim.pipelined_sim import PipelinedSim\n"
        "sim = PipelinedSim(box_room())\n"
        "print(sim._process.pid, flush=True)\n"
        "import time; time.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, cwd=ROOT)
    child_pid = int(parent.stdout.readline())
    parent.kill()
    parent.communicate()
    for _ in range(100):
        try:
            os.kill(child_pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        os.kill(child_pid, signal.SIGKILL)
        pytest.fail("the simulation process outlived its parent")
