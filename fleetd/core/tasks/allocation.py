"""One allocation cycle: price every (robot, task) pair by traversable distance, then assign.

One distance field per available robot prices every pending task at once (no A* per pair).
Higher-priority tasks are allocated first; lower ones share the robots that are left.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.planning.coarse_distance import distance_matrix

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.geometry import Pose2D

UNREACHABLE = "no available robot can reach it on the current map"
WAITING = "waiting for a free robot"


@dataclass(frozen=True, slots=True)
class TaskOffer:
    """A pending task as an allocation cycle sees it.

    Attributes
    ----------
    task_id : int
        Queue id.
    x, y : float
        Goal in the frame of the costmap, m.
    priority : int
        Higher is allocated first.
    excluded_bots : frozenset of str
        Robots that must not get it (they already failed it).
    """

    task_id: int
    x: float
    y: float
    priority: int = 0
    excluded_bots: frozenset[str] = frozenset()


@dataclass(frozen=True, slots=True)
class TaskMatch:
    """One robot given one task, with the traversable distance it will drive (m)."""

    task_id: int
    bot: str
    distance_m: float


@dataclass(frozen=True, slots=True)
class AllocationCycle:
    """What one cycle decided.

    Attributes
    ----------
    matches : tuple of TaskMatch
        Assignments, at most one task per robot and one robot per task.
    waiting : dict of int to str
        Every task left pending, with the reason (unreachable, or no robot free).
    distance_m : (R, T) float64
        Traversable distance from each robot (``bots`` order) to each task (``tasks`` order),
        ``inf`` where unreachable.
    bots : tuple of str
        Row order of ``distance_m``.
    elapsed_s : float
        Wall time of the cycle, s.
    """

    matches: tuple[TaskMatch, ...]
    waiting: dict[int, str]
    distance_m: np.ndarray = field(repr=False)
    bots: tuple[str, ...]
    elapsed_s: float


def allocate_tasks(
    costmap: Costmap,
    robots: Mapping[str, Pose2D],
    tasks: Sequence[TaskOffer],
    allocator: Allocator,
    *,
    factor: int = 2,
) -> AllocationCycle:
    """Assign pending tasks to available robots by traversable distance.

    Parameters
    ----------
    costmap : Costmap
        The merged costmap (unknown space priced as planners price it).
    robots : mapping of str to Pose2D
        Available robots and their poses in the costmap's frame.
    tasks : sequence of TaskOffer
        Pending tasks in serving order.
    allocator : Allocator
        The allocator plugin. A non-exclusive one (``nearest``) may pick one task for several
        robots; the nearest of them keeps it.
    factor : int
        Coarsening of the distance fields (see :func:`distance_matrix`).

    Returns
    -------
    AllocationCycle
    """
    started = time.perf_counter()
    bots = tuple(robots)
    distance = np.full((len(bots), len(tasks)), np.inf)
    if bots and tasks:
        goals = np.array([(task.x, task.y) for task in tasks])
        rows, cols = costmap.spec.world_to_cell(goals[:, 0], goals[:, 1])
        inside = np.asarray(costmap.spec.contains(rows, cols))
        if inside.any():
            sources = [(robots[bot].x, robots[bot].y) for bot in bots]
            goal_cells = np.column_stack((rows[inside], cols[inside]))
            distance[:, inside] = distance_matrix(costmap, sources, goal_cells, factor=factor)
        for column, task in enumerate(tasks):
            for row, bot in enumerate(bots):
                if bot in task.excluded_bots:
                    distance[row, column] = np.inf
    matches = _by_priority(distance, bots, tasks, allocator)
    assigned = {match.task_id for match in matches}
    # with no robot free, nothing is known about reachability: the tasks just wait
    reachable = np.isfinite(distance).any(axis=0) if bots else np.ones(len(tasks), dtype=bool)
    waiting = {
        task.task_id: (WAITING if reachable[column] else UNREACHABLE)
        for column, task in enumerate(tasks)
        if task.task_id not in assigned
    }
    return AllocationCycle(tuple(matches), waiting, distance, bots, time.perf_counter() - started)


def _by_priority(
    distance: np.ndarray,
    bots: tuple[str, ...],
    tasks: Sequence[TaskOffer],
    allocator: Allocator,
) -> list[TaskMatch]:
    """Allocate priority classes from the highest down, each among the robots still free."""
    free = np.ones(len(bots), dtype=bool)
    matches: list[TaskMatch] = []
    priorities = sorted({task.priority for task in tasks}, reverse=True)
    for priority in priorities:
        columns = np.array([i for i, task in enumerate(tasks) if task.priority == priority])
        rows = np.flatnonzero(free)
        if len(rows) == 0:
            break
        sub = distance[np.ix_(rows, columns)]
        best: dict[int, tuple[float, int]] = {}
        for assignment in allocator.assign(sub):
            column = int(columns[assignment.target])
            row = int(rows[assignment.robot])
            if column not in best or assignment.cost < best[column][0]:
                best[column] = (assignment.cost, row)
        for column, (cost, row) in sorted(best.items()):
            free[row] = False
            matches.append(TaskMatch(tasks[column].task_id, bots[row], float(cost)))
    return matches
