"""A person's hand on a running mission: teleop, pausing exploration, swapping plugins.

Every method changes the mission between control periods (the caller makes sure the fleet
is still), and each is safe to repeat.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from fleetd.core.navigation.result import NavStatus

if TYPE_CHECKING:
    from collections.abc import Callable

    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.exploration.protocol import ExplorationStrategy
    from fleetd.core.fleet.mission import FleetMission
    from fleetd.core.merging.maps import MapMerger
    from fleetd.core.planning.protocol import Planner
    from fleetd.core.planning.smoothing import PathSmoother

logger = logging.getLogger(__name__)


class FleetOperator:
    """Operator commands for one mission.

    Parameters
    ----------
    mission : FleetMission
        The mission to steer.
    """

    def __init__(self, mission: FleetMission) -> None:
        self.mission = mission

    def drive_manually(self, bot: str, linear: float, angular: float, timeout_s: float) -> float:
        """Teleop: drive ``bot`` at (``linear``, ``angular``) for ``timeout_s`` of sim time.

        The robot leaves exploration and task allocation (its goal is dropped) until
        :meth:`release_manual` or :data:`~fleetd.core.fleet.manual.RELEASE_AFTER_S` without
        a command; the collision monitor still guards it, against every LiDAR return.
        Returns the sim time the command holds until.

        Raises
        ------
        ValueError
            An unknown or disabled robot, or one serving a task.
        """
        mission = self.mission
        agent = mission.agent(bot)
        held = mission.tasks.active.get(bot)
        if held is not None:
            raise ValueError(f"{bot} is serving task {held.task_id}; cancel the task first")
        if bot in mission.tasks.disabled:
            raise ValueError(f"{bot} is disabled")
        now = mission.backend.time_s
        if bot not in mission.manual:
            mission.traffic.redirect(bot, None, None)
            agent.navigator.cancel(now, "taken over by teleop")
            agent.navigator.status = NavStatus.IDLE
            mission.release(bot)
            logger.info("%s: under manual control at sim time %.1f s", bot, now)
        return mission.manual.command(bot, linear, angular, now, timeout_s).until_s

    def release_manual(self, bot: str) -> bool:
        """Return a teleoperated robot to autonomy; False if it was not under manual control."""
        mission = self.mission
        mission.agent(bot)
        released = mission.manual.release(bot)
        if released:
            logger.info("%s: back to autonomy at sim time %.1f s", bot, mission.backend.time_s)
        return released

    def pause_exploration(self) -> None:
        """Stop exploring: exploring robots drop their goals and wait (tasks go on)."""
        mission = self.mission
        if mission.exploration_paused:
            return
        mission.exploration_paused = True
        mission.decisions.discard()
        now = mission.backend.time_s
        for agent in mission.agents:
            name = agent.name
            if mission.goals.get(name) is not None and not mission.traffic.is_yielding(name):
                agent.navigator.cancel(now, "exploration paused")
                agent.navigator.status = NavStatus.IDLE
                mission.goals[name] = None
        logger.info("exploration paused at sim time %.1f s", now)

    def resume_exploration(self) -> None:
        """Explore again after :meth:`pause_exploration` (decisions are taken at once)."""
        mission = self.mission
        if not mission.exploration_paused:
            return
        mission.exploration_paused = False
        mission.schedule_decision()
        logger.info("exploration resumed at sim time %.1f s", mission.backend.time_s)

    def restart_exploration(self) -> None:
        """Explore again: resume a paused exploration, reopen a completed one."""
        self.resume_exploration()
        self.mission.reopen_exploration()

    def use_plugins(
        self,
        *,
        strategy: ExplorationStrategy | None = None,
        merger: MapMerger | None = None,
        allocator: Allocator | None = None,
        planner: Callable[[], Planner] | None = None,
        smoother: Callable[[], PathSmoother | None] | None = None,
    ) -> None:
        """Swap plugins while running (None keeps one); robots replan with a new planner.

        ``planner`` and ``smoother`` are factories: every robot gets its own instance.
        A new merger starts from the robots' maps as they are; a frame-estimating one
        places them again.
        """
        mission = self.mission
        if strategy is not None:
            mission.strategy = strategy
            mission.decisions.discard()  # the old strategy's
            mission.schedule_decision()
        if merger is not None:
            mission.merger = merger
            mission.schedule_map_update()
        if allocator is not None:
            mission.allocator = allocator
        for agent in mission.agents:
            if planner is not None:
                agent.navigator.use_planner(planner())
            if smoother is not None:
                agent.navigator.smoother = smoother()
