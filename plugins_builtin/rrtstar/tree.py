"""One OMPL RRT* tree in the plane, grown a little at a time, and OMPL's seeding."""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

if TYPE_CHECKING:
    from fleetd.core.exploration.state_validity import GridValidity


class NeverReached(ob.Goal):
    """A goal no state satisfies: the tree grows for as long as it is allowed to."""

    def isSatisfied(self, state: Any, *args: Any) -> bool:
        return False


def seed_ompl(seed: int) -> None:
    """Reseed OMPL's generator of per-instance seeds before a tree's sampler is made.

    OMPL logs an error when its seed changes after the first random number; the change still
    takes effect (the next sampler draws its seed from the reseeded generator), which is all a
    tree needs, so the message is silenced.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    try:
        ou.RNG.setSeed(seed)
    finally:
        ou.setLogLevel(level)


class ExplorationTree:
    """One OMPL RRT* tree in the plane, grown a little at a time.

    Parameters
    ----------
    roots_xy : (R, 2) float, m
        Valid start states (the tree's roots).
    bounds : (x_min, x_max, y_min, y_max) float, m
        Where states are sampled.
    validity : GridValidity
        The state validity checker (shared, updated with the map).
    resolution : float, m
        Motion-checking step along an edge.
    range_m : float, m
        RRT*'s maximum edge length.
    seed : int
        Seed of this tree's sampler (> 0).
    """

    def __init__(
        self,
        roots_xy: np.ndarray,
        bounds: tuple[float, float, float, float],
        validity: GridValidity,
        resolution: float,
        range_m: float,
        seed: int,
    ) -> None:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)  # RRT* informs about every solve() otherwise
        seed_ompl(seed)
        self.bounds = bounds
        space = ob.RealVectorStateSpace(2)
        limits = ob.RealVectorBounds(2)
        for axis, (low, high) in enumerate(((bounds[0], bounds[1]), (bounds[2], bounds[3]))):
            limits.setLow(axis, low)
            limits.setHigh(axis, high)
        space.setBounds(limits)
        self._space = space
        self._si = ob.SpaceInformation(space)
        self._si.setStateValidityChecker(validity)
        self._si.setStateValidityCheckingResolution(resolution / space.getMaximumExtent())
        self._si.setup()
        self._problem = ob.ProblemDefinition(self._si)
        for x, y in np.asarray(roots_xy, dtype=np.float64).reshape(-1, 2):
            state = self._si.allocState()
            state[0], state[1] = float(x), float(y)
            self._problem.addStartState(state)  # copies it; the wrapper frees the original
        self._goal = NeverReached(self._si)
        self._problem.setGoal(self._goal)
        self._objective = ob.PathLengthOptimizationObjective(self._si)
        self._problem.setOptimizationObjective(self._objective)
        self._planner = og.RRTstar(self._si)
        self._planner.setRange(range_m)
        self._planner.setProblemDefinition(self._problem)
        self._planner.setup()
        self.vertices = len(np.asarray(roots_xy).reshape(-1, 2))

    def grow(self, iterations: int, deadline_s: float) -> int:
        """Run RRT* for ``iterations`` iterations or until ``time.perf_counter() >= deadline_s``.

        Returns the number of iterations run.
        """
        done = 0

        def stop() -> bool:
            nonlocal done
            if done >= iterations or time.perf_counter() >= deadline_s:
                return True
            done += 1
            return False

        if iterations > 0:
            self._planner.solve(ob.PlannerTerminationCondition(stop))
        return done

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """The tree's edges as ``(parents_xy, children_xy)``, each (E, 2) float64, m."""
        data = ob.PlannerData(self._si)
        self._planner.getPlannerData(data)
        count = data.numVertices()
        self.vertices = count
        vertices_xy = np.empty((count, 2))
        parents: list[int] = []
        children: list[int] = []
        for index in range(count):
            state = data.getVertex(index).getState()
            vertices_xy[index] = state[0], state[1]
            below = data.getEdges(index)
            parents.extend([index] * len(below))
            children.extend(below)
        return vertices_xy[parents].reshape(-1, 2), vertices_xy[children].reshape(-1, 2)
