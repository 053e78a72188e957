"""Serving tasks end to end: real PyBullet fleet, real SQLite queue, real allocators."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from scipy import ndimage

from fleetd.assembly import build_exploration
from fleetd.config import FleetConfig
from fleetd.core.geometry import Pose2D
from fleetd.core.planning.result import PlanStatus
from fleetd.core.tasks import TaskError, TaskStatus
from fleetd.core.world.reachability import reachable_free_mask
from fleetd.plugins.manager import PluginManager
from fleetd.services.task_service import ScheduledFault, ServiceSettings, TaskService
from fleetd.store import TaskStore

pytestmark = pytest.mark.slow

BASE = {
    "world.size_m": 10.0,
    "robots.count": 2,
    "run.max_sim_time_s": 400.0,
    "navigation.progress_timeout_s": 6.0,
    "navigation.max_recoveries": 1,
}


@pytest.fixture(scope="module")
def plugins():
    manager = PluginManager()
    manager.load()
    return manager


def _goals(setup, count: int, seed: int) -> np.ndarray:
    """Reachable free places at least 0.35 m from walls, spread over the world."""
    world = setup.world
    reachable = reachable_free_mask(
        world.free_mask(),
        world.spec,
        [(start.x, start.y) for start in setup.starts],
        robot_radius_m=0.105,
        sensor_range_m=0.0,
    )
    clear = ndimage.distance_transform_edt(world.free_mask()) * world.spec.resolution > 0.35
    rows, cols = np.nonzero(reachable & clear)
    picks = np.random.default_rng(seed).choice(len(rows), size=count, replace=False)
    x, y = world.spec.cell_to_world(rows[picks], cols[picks])
    return np.column_stack((x, y))


async def _serve(plugins, tmp_path, overrides=None, faults=None, tasks=3, seed=0):
    config = FleetConfig().with_overrides({**BASE, **(overrides or {})})
    setup = build_exploration(config, plugins, explore=False, serve_tasks=True)
    origin = datetime.now(UTC)
    store = await TaskStore.open(
        tmp_path / "tasks.db", lambda: origin + timedelta(seconds=setup.sim.time_s)
    )
    service = TaskService(
        setup.mission,
        store,
        plugins.create_allocator(config),
        setup.bounds,
        ServiceSettings(max_attempts=3, max_robot_failures=1),
        faults,
        setup.sim.stick,
    )
    await service.start()
    submitted = [await service.submit(float(x), float(y)) for x, y in _goals(setup, tasks, seed)]
    return setup, store, service, submitted


async def _run(service, limit_s: float) -> None:
    while await service.unfinished() and service.mission.backend.time_s < limit_s:
        await service.advance(1.0)


async def test_every_task_is_driven_to_its_goal_and_recorded(plugins, tmp_path):
    setup, store, service, submitted = await _serve(plugins, tmp_path, tasks=4)
    try:
        await _run(service, 300.0)
        for task in submitted:
            done = await store.get(task.id)
            assert done.status is TaskStatus.SUCCEEDED, done
            assert done.bot in ("bot0", "bot1")
            assert done.distance_m > 0.0
            assert done.started_at >= done.added_at
        bots = {(await store.get(task.id)).bot for task in submitted}
        assert bots == {"bot0", "bot1"}, "both robots should have served tasks"
        assert setup.sim.collision_count() == 0
        assert sorted(await store.available_bots()) == ["bot0", "bot1"]
    finally:
        await store.close()
        setup.close()


async def test_a_stuck_robot_gives_its_task_back_and_another_robot_finishes_it(plugins, tmp_path):
    faults = [ScheduledFault(3.0, "bot0", "stick")]
    setup, store, service, submitted = await _serve(plugins, tmp_path, faults=faults, tasks=2)
    try:
        await _run(service, 300.0)
        tasks = [await store.get(task.id) for task in submitted]
        assert all(task.status is TaskStatus.SUCCEEDED for task in tasks), tasks
        assert {task.bot for task in tasks} == {"bot1"}
        retried = [task for task in tasks if task.attempts == 1]
        assert retried, "bot0's task should have come back once"
        assert service.stats.taken_out == ["bot0"]
        assert "bot0" not in await store.available_bots()
    finally:
        await store.close()
        setup.close()


async def test_a_goal_another_robot_stands_on_is_tried_again_without_blaming_the_robot(
    plugins, tmp_path
):
    # bot1 breaks down where a task's goal is: each of bot0's runs ends with the goal occupied,
    # which is not bot0's fault, so it keeps trying (up to max_attempts) and stays in service
    faults = [ScheduledFault(0.5, "bot1", "disable")]
    setup, store, service, [free] = await _serve(plugins, tmp_path, faults=faults, tasks=1)
    try:
        await service.advance(1.0)
        assert "bot1" in setup.mission.tasks.disabled
        broken_down = setup.sim.true_pose("bot1")
        covered = await service.submit(broken_down.x, broken_down.y)
        await _run(service, 400.0)
        failed, done = await store.get(covered.id), await store.get(free.id)
        assert done.status is TaskStatus.SUCCEEDED, done
        assert failed.status is TaskStatus.FAILED, failed
        assert failed.error_code == PlanStatus.GOAL_OCCUPIED
        assert failed.attempts == 3, failed
        assert {failed.bot, done.bot} == {"bot0"}
        assert service.stats.taken_out == []
        assert "bot0" in await store.available_bots()
        assert setup.sim.collision_count() == 0
    finally:
        await store.close()
        setup.close()


async def test_a_disabled_robot_task_returns_at_once(plugins, tmp_path):
    faults = [ScheduledFault(2.0, "bot1", "disable")]
    setup, store, service, submitted = await _serve(plugins, tmp_path, faults=faults, tasks=2)
    try:
        await _run(service, 300.0)
        tasks = [await store.get(task.id) for task in submitted]
        assert all(task.status is TaskStatus.SUCCEEDED for task in tasks), tasks
        assert {task.bot for task in tasks} == {"bot0"}
        assert "bot1" in setup.mission.tasks.disabled
    finally:
        await store.close()
        setup.close()


async def test_bad_goals_are_refused_and_change_nothing(plugins, tmp_path):
    setup, store, service, _ = await _serve(plugins, tmp_path, tasks=1)
    try:
        with pytest.raises(TaskError, match="outside the map") as outside:
            await service.submit(50.0, 0.0)
        assert outside.value.code == 304
        await service.advance(2.0)  # the robots have seen the walls around them
        merged = setup.mission.merged
        occupied = np.argwhere(merged.occupancy() >= 65)
        wall_x, wall_y = merged.spec.cell_to_world(*occupied[0])
        with pytest.raises(TaskError, match="inside a wall") as wall:
            await service.submit(float(wall_x), float(wall_y))
        assert wall.value.code == 306
        with pytest.raises(TaskError, match="finite"):
            await service.submit(float("nan"), 0.0)
        assert sum((await store.counts()).values()) == 1
    finally:
        await store.close()
        setup.close()


async def test_with_unknown_start_poses_goals_are_checked_in_bot0s_frame(plugins, tmp_path):
    """With the `overlap` merger the map frame is bot0's start pose: a goal is inside the map
    when the world holds it there, not when the world's own frame does."""
    setup, store, service, _ = await _serve(
        plugins, tmp_path, overrides={"merging.merger": "overlap"}, tasks=0
    )
    try:
        anchor = setup.starts[0]
        world = setup.world.spec
        # free world points, in bot0's frame, that lie outside the world's own extent
        places = anchor.inverse().transform_points(_goals(setup, 40, seed=1))
        outside_own = [
            (float(x), float(y)) for x, y in places if not world.contains_point(float(x), float(y))
        ]
        assert outside_own  # the start pose moves and turns the frame
        x, y = outside_own[0]
        task = await service.submit(x, y)
        assert task.status is TaskStatus.PENDING
        # the world's far corner, in bot0's frame, stays outside
        far = anchor.inverse().transform_points(np.array([[world.extent[1] + 10.0, 0.0]]))[0]
        with pytest.raises(TaskError, match="outside the map"):
            await service.submit(float(far[0]), float(far[1]))
    finally:
        await store.close()
        setup.close()


async def test_a_restart_resumes_the_active_task_with_the_same_robot(plugins, tmp_path):
    setup, store, service, submitted = await _serve(plugins, tmp_path, tasks=1)
    try:
        while not (await store.tasks([TaskStatus.ACTIVE])):
            await service.advance(1.0)
    finally:
        await store.close()
        setup.close()  # the daemon dies with the task active
    [active] = submitted
    config = FleetConfig().with_overrides(BASE)
    setup = build_exploration(config, plugins, explore=False, serve_tasks=True)
    store = await TaskStore.open(tmp_path / "tasks.db")
    try:
        service = TaskService(
            setup.mission, store, plugins.create_allocator(config), setup.world.spec
        )
        recovery = await service.start()
        assert recovery.resumed == (active.id,)
        await _run(service, 300.0)
        done = await store.get(active.id)
        assert done.status is TaskStatus.SUCCEEDED
        assert done.attempts == 0
    finally:
        await store.close()
        setup.close()


async def test_moving_obstacles_are_seen_and_avoided_without_collisions(plugins, tmp_path):
    overrides = {"obstacles.count": 4, "obstacles.speed_mps": 0.25}
    setup, store, service, submitted = await _serve(
        plugins, tmp_path, overrides=overrides, tasks=4, seed=1
    )
    try:
        before = setup.sim.obstacle_poses()
        assert len(before) == 4
        await _run(service, 400.0)
        tasks = [await store.get(task.id) for task in submitted]
        assert all(task.status is TaskStatus.SUCCEEDED for task in tasks), tasks
        assert setup.sim.collision_count() == 0
        after = setup.sim.obstacle_poses()
        assert max(a.distance_to(b) for a, b in zip(before, after, strict=True)) > 0.5
    finally:
        await store.close()
        setup.close()


async def test_keepout_zones_are_left_refused_as_goals_and_speed_zones_slow_robots(
    plugins, tmp_path
):
    probe = build_exploration(FleetConfig().with_overrides(BASE), plugins, explore=False)
    start = probe.starts[0]
    probe.close()
    box = [[start.x - 0.6, start.y - 0.6], [start.x + 0.6, start.y - 0.6]]
    box += [[start.x + 0.6, start.y + 0.6], [start.x - 0.6, start.y + 0.6]]
    everywhere = [[-5.0, -5.0], [5.0, -5.0], [5.0, 5.0], [-5.0, 5.0]]
    overrides = {
        "filters.keepout": [box],
        "filters.speed_zones": [everywhere],
        "filters.speed_limits_mps": [0.1],
    }
    setup, store, service, submitted = await _serve(
        plugins, tmp_path, overrides=overrides, tasks=2, seed=3
    )
    try:
        with pytest.raises(TaskError, match="keepout zone 0") as refused:
            await service.submit(start.x + 0.3, start.y)
        assert refused.value.code == 306
        await _run(service, 400.0)
        tasks = [await store.get(task.id) for task in submitted]
        assert all(task.status is TaskStatus.SUCCEEDED for task in tasks), tasks
        # bot0 started inside the keepout zone and got out; nobody drove faster than 0.1 m/s
        assert any(task.bot == "bot0" for task in tasks)
        for task in tasks:
            travel = (task.finished_at - task.started_at).total_seconds()
            assert task.distance_m / travel <= 0.1 + 1e-6
    finally:
        await store.close()
        setup.close()


async def test_a_task_given_while_exploring_pauses_that_robot_then_exploration_ends(
    plugins, tmp_path
):
    config = FleetConfig().with_overrides({**BASE, "run.max_sim_time_s": 900.0})
    setup = build_exploration(config, plugins, explore=True, serve_tasks=True)
    store = await TaskStore.open(tmp_path / "tasks.db")
    service = TaskService(setup.mission, store, plugins.create_allocator(config), setup.world.spec)
    try:
        await service.start()
        await service.advance(5.0)
        [goal] = _goals(setup, 1, seed=5)
        task = await service.submit(float(goal[0]), float(goal[1]))
        mission = setup.mission
        while (await store.get(task.id)).status is not TaskStatus.SUCCEEDED:
            await service.advance(1.0)
            holder = next(iter(mission.tasks.active), None)
            if holder is not None:
                assert mission.goals[holder] is None, "a robot on a task has no frontier goal"
            assert mission.backend.time_s < 400.0
        assert mission.phase.value == "exploring"
        while not mission.exploration_complete and mission.backend.time_s < 900.0:
            await service.advance(5.0)
        assert mission.exploration_complete
        assert mission.phase.value == "serving"
        assert mission.coverage.latest > 0.95
    finally:
        await store.close()
        setup.close()


async def test_compute_path_to_pose_from_the_robot_or_a_given_start_names_bad_planners(
    plugins, tmp_path
):
    setup, store, service, _ = await _serve(plugins, tmp_path, tasks=1)
    try:
        service.planners = {"astar": plugins.planners.create("astar", {})}
        await service.advance(1.0)
        [goal] = _goals(setup, 1, seed=7)
        target = Pose2D(float(goal[0]), float(goal[1]))
        result = await service.compute_path("bot1", target, planner_id="astar")
        assert result.ok, result.message
        assert np.allclose(result.path_xy[-1], goal)
        assert result.planning_time_s > 0.0 and result.length_m > 0.0
        start = Pose2D(*result.path_xy[len(result.path_xy) // 2])
        from_start = await service.compute_path("bot1", target, start=start)
        assert from_start.ok and from_start.length_m < result.length_m
        unknown = await service.compute_path("bot1", target, planner_id="rrt")
        assert unknown.status == PlanStatus.INVALID_PLANNER
        assert "installed: astar" in unknown.message
        with pytest.raises(ValueError, match="no robot named 'bot9'"):
            await service.compute_path("bot9", target)
    finally:
        await store.close()
        setup.close()
