"""The `rrtstar` exploration strategy: OMPL RRT* trees detect frontiers, the allocator assigns them.

After rrt_exploration (Umari and Mukhopadhyay, IROS 2017), with OMPL's RRT* as the tree: a
global tree, rooted where the robots were when it was planted, and one local tree per robot,
rooted at the robot and planted again after every decision in which it found something, grow a
few hundred iterations per decision over free and unknown space (a state is invalid on lethal
and inscribed cells of the merged costmap). The first frontier cell each edge reaches over
passable cells is a candidate (:mod:`fleetd.core.exploration.tree_frontiers`); candidates
are kept across decisions while they stay on a frontier, clustered with complete linkage, and
priced like the `frontier` strategy prices frontiers: traversable distance from one distance
field per robot, less ``gain_weight`` times the unknown area within sensor range of the
cluster's goal (less what other robots' goals will already see, for an exclusive allocator).

Random trees miss small frontiers. When the trees have had nothing to offer for
``dry_decisions`` decisions in a row, the strategy checks the whole map for frontiers
(:func:`~fleetd.core.exploration.frontiers.detect_frontiers`) and sends the robots to those; it
reports ``complete`` only when that check finds no reachable frontier either.

OMPL's ``solve()`` holds the GIL: growth is capped per decision at ``iterations`` RRT*
iterations (all trees together) and ``budget_ms`` of wall time, whichever comes first. The
iteration cap is meant to bind (then a run is repeatable for a ``seed`` and does not depend on
the machine's load: with a 75 ms budget binding instead, one robot on a loaded machine grew
too little to finish the 20 m office in 1800 s); the wall budget only keeps a slow machine from
stalling the fleet. Every tree seeds OMPL's generator of sampler seeds from ``seed`` and the
number of trees planted before it.
"""

from __future__ import annotations

import collections
import logging
import math
import time
import weakref
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fleetd.core.exploration.frontiers import detect_frontiers, frontier_clusters
from fleetd.core.exploration.protocol import ExplorationDecision
from fleetd.core.exploration.state_validity import GridValidity
from fleetd.core.exploration.target_assignment import TargetPricing, assign_targets
from fleetd.core.exploration.tree_frontiers import (
    CandidateClusters,
    cluster_candidates,
    edge_frontier_points,
    thin_points,
)
from fleetd.core.planning.coarse_distance import distance_matrix
from fleetd.plugins import hookimpl
from fleetd.plugins.options import checked_options
from plugins_builtin.rrtstar.tree import ExplorationTree

if TYPE_CHECKING:
    from fleetd.core.exploration.protocol import ExplorationView

logger = logging.getLogger(__name__)

_DEFAULTS: dict[str, float] = {
    "seed": 0,
    "iterations": 800,
    "budget_ms": 400.0,
    "global_share": 0.5,
    "range_m": 1.0,
    "bounds_margin_m": 4.0,
    "max_tree_vertices": 4000,
    "cluster_diameter_m": 1.5,
    "thin_cells": 3,
    "min_frontier_cells": 8,
    "distance_weight": 1.0,
    "gain_weight": 0.2,
    "gain_radius_m": 0.0,
    "keep_radius_m": 1.0,
    "switch_margin_m": 2.0,
    "goal_update_m": 0.5,
    "dry_decisions": 2,
    "distance_coarsening": 3,
    "assignment_exponent": 2.0,
    "max_rounds": 2,
    "frame_jump_m": 3.0,
    "spent_radius_m": 0.4,
}
_INTEGER_OPTIONS = frozenset(
    {
        "seed",
        "iterations",
        "max_tree_vertices",
        "thin_cells",
        "min_frontier_cells",
        "dry_decisions",
        "distance_coarsening",
        "max_rounds",
    }
)


@dataclass(slots=True)
class _Context:
    """The trees and candidates of one frame (the shared map, or one robot's own map)."""

    validity: GridValidity
    bounds: tuple[float, float, float, float]
    global_tree: ExplorationTree | None = None
    local: dict[str, ExplorationTree] = field(default_factory=dict)
    replant: set[str] = field(default_factory=set)
    candidates_xy: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    spent_xy: list[tuple[float, float]] = field(default_factory=list)
    dry: int = 0
    positions: dict[str, tuple[float, float]] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class DecisionTiming:
    """Where one decision's time went, ms of wall time."""

    total_ms: float
    growth_ms: float
    iterations: int
    tree_vertices: int
    tree_candidates: int
    map_check: bool


class RrtStarStrategy:
    """RRT*-tree frontier detection (rrt_exploration on OMPL), allocator-coordinated."""

    name = "rrtstar"

    def __init__(self, options: Mapping[str, Any] | None = None) -> None:
        options = checked_options("rrtstar", options, _DEFAULTS)
        settings = {**_DEFAULTS, **options}
        for key, value in settings.items():
            if not isinstance(value, int | float) or isinstance(value, bool) or value < 0:
                raise ValueError(f"rrtstar: option {key!r} must be a number >= 0, got {value!r}")
            if key in _INTEGER_OPTIONS and value != int(value):
                raise ValueError(f"rrtstar: option {key!r} must be a whole number, got {value!r}")
        for key in ("range_m", "cluster_diameter_m"):
            if settings[key] <= 0:
                raise ValueError(f"rrtstar: option {key!r} must be > 0, got {settings[key]!r}")
        if settings["global_share"] > 1:
            raise ValueError(
                f"rrtstar: global_share must be in [0, 1], got {settings['global_share']}"
            )
        self.seed = int(settings["seed"])
        self.iterations = int(settings["iterations"])
        self.budget_s = float(settings["budget_ms"]) / 1000.0
        self.global_share = float(settings["global_share"])
        self.range_m = float(settings["range_m"])
        self.bounds_margin_m = float(settings["bounds_margin_m"])
        self.max_tree_vertices = max(1, int(settings["max_tree_vertices"]))
        self.cluster_diameter_m = float(settings["cluster_diameter_m"])
        self.thin_cells = max(1, int(settings["thin_cells"]))
        self.min_frontier_cells = int(settings["min_frontier_cells"])
        self.pricing = TargetPricing(
            distance_weight=float(settings["distance_weight"]),
            gain_weight=float(settings["gain_weight"]),
            gain_radius_m=float(settings["gain_radius_m"]),
            keep_radius_m=float(settings["keep_radius_m"]),
            switch_margin_m=float(settings["switch_margin_m"]),
            goal_update_m=float(settings["goal_update_m"]),
            assignment_exponent=max(1.0, float(settings["assignment_exponent"])),
            max_rounds=max(1, int(settings["max_rounds"])),
        )
        self.dry_decisions = int(settings["dry_decisions"])
        self.distance_coarsening = max(1, int(settings["distance_coarsening"]))
        self.frame_jump_m = float(settings["frame_jump_m"])
        self.spent_radius_m = float(settings["spent_radius_m"])
        self.timings: collections.deque[DecisionTiming] = collections.deque(maxlen=100_000)
        """Per-decision timing, newest last."""
        self._contexts: dict[tuple[str, ...], _Context] = {}
        self._planted = 0
        # OMPL objects still alive when the interpreter exits make the bindings report leaks
        weakref.finalize(self, self._contexts.clear)

    # -- the decision -------------------------------------------------------------------------

    def decide(self, view: ExplorationView) -> ExplorationDecision:
        """Grow the trees, collect their frontier candidates and assign robots to clusters."""
        started = time.perf_counter()
        everyone = tuple(robot.name for robot in view.robots)
        if not view.robots:
            return ExplorationDecision()
        passable = view.costmap.passable()
        frontier = self._frontier_cells(view.occupancy, passable)
        context = self._context(view)
        iterations, vertices, found = self._grow_and_detect(
            view, context, frontier, passable, started
        )
        growth_ms = (time.perf_counter() - started) * 1000.0

        stored = thin_points(np.vstack((context.candidates_xy, found)), view.spec)
        rows, cols = view.spec.world_to_cell(stored[:, 0], stored[:, 1])
        stored = stored[frontier[rows, cols]]
        self._spend(view, context)
        stored = stored[~self._near_spent(context, stored)]
        context.candidates_xy = stored
        blocked = view.blacklist.blocked(stored, view.now_s)
        waiting = bool((blocked & ~view.blacklist.abandoned(stored)).any())

        targets = cluster_candidates(
            thin_points(stored[~blocked], view.spec, self.thin_cells),
            view.spec,
            self.cluster_diameter_m,
        )
        distance = self._distances(view, targets)
        reachable = bool(np.isfinite(distance).any())
        context.dry = 0 if reachable else context.dry + 1
        map_check = not reachable and context.dry >= self.dry_decisions
        if map_check:
            targets, map_waiting = self._map_frontiers(view, passable, context)
            waiting |= map_waiting
            distance = self._distances(view, targets)
        if not np.isfinite(distance).any():
            # no target this time: robots still driving keep their goals while the trees look
            complete = map_check and not waiting
            idle = everyone if map_check else tuple(r.name for r in view.robots if r.needs_goal)
            decision = ExplorationDecision(
                idle=idle,
                complete=complete,
                candidates=len(targets),
                candidate_points=targets.goals_xy,
            )
        else:
            decision = self._assign(view, targets, distance)
        self._record(started, growth_ms, iterations, vertices, len(found), map_check)
        return decision

    def _record(
        self,
        started: float,
        growth_ms: float,
        iterations: int,
        vertices: int,
        found: int,
        map_check: bool,
    ) -> None:
        total_ms = (time.perf_counter() - started) * 1000.0
        self.timings.append(
            DecisionTiming(total_ms, growth_ms, iterations, vertices, found, map_check)
        )
        logger.debug(
            "rrtstar: %.1f ms (%.1f ms growing, %d iterations, %d vertices), %d tree candidates%s",
            total_ms,
            growth_ms,
            iterations,
            vertices,
            found,
            ", map check" if map_check else "",
        )

    def _frontier_cells(self, occupancy: np.ndarray, passable: np.ndarray) -> np.ndarray:
        """(H, W) bool: passable frontier cells of clusters of ``min_frontier_cells`` or more."""
        labels, count = frontier_clusters(occupancy)
        sizes = np.bincount(labels.ravel(), minlength=count + 1)
        big = sizes >= max(1, self.min_frontier_cells)
        big[0] = False
        return big[labels] & passable

    # -- trees --------------------------------------------------------------------------------

    def _context(self, view: ExplorationView) -> _Context:
        """The frame's trees, planted afresh when the frame moved or outgrew their bounds."""
        key = tuple(sorted(robot.name for robot in view.robots))
        positions = {robot.name: (robot.pose.x, robot.pose.y) for robot in view.robots}
        context = self._contexts.get(key)
        if context is not None:
            # a robot's pose jumps when its frame changes (its map was merged): a new frame
            jumped = any(
                math.dist(positions[name], xy) > self.frame_jump_m
                for name, xy in context.positions.items()
                if name in positions
            )
            x_min, x_max, y_min, y_max = view.spec.extent
            b = context.bounds
            outgrown = x_min < b[0] or x_max > b[1] or y_min < b[2] or y_max > b[3]
            if jumped or outgrown:
                context = None
        if context is None:
            # a robot works in one frame at a time: trees of its other frames are stale
            for other in [k for k in self._contexts if set(k) & set(key)]:
                del self._contexts[other]
            x_min, x_max, y_min, y_max = view.spec.extent
            margin = self.bounds_margin_m
            bounds = (x_min - margin, x_max + margin, y_min - margin, y_max + margin)
            context = _Context(GridValidity(view.costmap), bounds)
            self._contexts[key] = context
        else:
            context.validity.update(view.costmap)
        context.positions = positions
        return context

    def _plant(
        self,
        context: _Context,
        roots_xy: list[tuple[float, float]],
        view: ExplorationView,
        passable: np.ndarray,
    ) -> ExplorationTree | None:
        """A new tree at the valid ones of ``roots_xy`` (each moved to the nearest valid cell
        within half a metre); None when none is valid."""
        roots = [
            xy
            for xy in (self._valid_root(view, passable, *xy) for xy in roots_xy)
            if xy is not None
        ]
        if not roots:
            return None
        seed = int(np.random.SeedSequence([self.seed, self._planted]).generate_state(1)[0]) | 1
        self._planted += 1
        return ExplorationTree(
            np.array(roots),
            context.bounds,
            context.validity,
            view.spec.resolution,
            self.range_m,
            seed,
        )

    @staticmethod
    def _valid_root(
        view: ExplorationView, passable: np.ndarray, x: float, y: float
    ) -> tuple[float, float] | None:
        """``(x, y)`` if a state may be there, else the nearest passable cell within 0.5 m."""
        spec = view.spec
        row, col = spec.world_to_cell(x, y)
        if not spec.contains(row, col):
            return (x, y) if view.costmap.unknown_traversable else None
        if passable[row, col]:
            return (x, y)
        reach = max(1, round(0.5 / spec.resolution))
        rows = slice(max(0, row - reach), row + reach + 1)
        cols = slice(max(0, col - reach), col + reach + 1)
        near_rows, near_cols = np.nonzero(passable[rows, cols])
        if len(near_rows) == 0:
            return None
        near_rows += rows.start
        near_cols += cols.start
        nearest = int(np.argmin((near_rows - row) ** 2 + (near_cols - col) ** 2))
        cx, cy = spec.cell_to_world(near_rows[nearest], near_cols[nearest])
        return (float(cx), float(cy))

    def _grow_and_detect(
        self,
        view: ExplorationView,
        context: _Context,
        frontier: np.ndarray,
        passable: np.ndarray,
        started: float,
    ) -> tuple[int, int, np.ndarray]:
        """Grow every tree within the decision's budget; (iterations, vertices, candidates)."""
        robots_xy = [(robot.pose.x, robot.pose.y) for robot in view.robots]
        tree = context.global_tree
        if tree is None or tree.vertices > self.max_tree_vertices:
            context.global_tree = self._plant(context, robots_xy, view, passable)
        for robot, xy in zip(view.robots, robots_xy, strict=True):
            if robot.name not in context.local or robot.name in context.replant:
                planted = self._plant(context, [xy], view, passable)
                if planted is not None:
                    context.local[robot.name] = planted
                    context.replant.discard(robot.name)
        for name in [name for name in context.local if name not in {r.name for r in view.robots}]:
            del context.local[name]
        local_names = [robot.name for robot in view.robots if robot.name in context.local]
        global_iterations = (
            round(self.iterations * self.global_share) if local_names else self.iterations
        )
        local_iterations = (self.iterations - global_iterations) // max(1, len(local_names))
        deadline = started + self.budget_s
        grown = [(context.global_tree, global_iterations, None)] + [
            (context.local[name], local_iterations, name) for name in local_names
        ]
        iterations = vertices = 0
        found = [np.empty((0, 2))]
        share_left = len(grown)
        for tree, budget, name in grown:
            if tree is None:
                share_left -= 1
                continue
            # each tree gets its share of what is left of the wall-time budget
            now = time.perf_counter()
            iterations += tree.grow(budget, now + max(0.0, deadline - now) / share_left)
            share_left -= 1
            parents, children = tree.edges()
            vertices += tree.vertices
            points = edge_frontier_points(parents, children, frontier, passable, view.spec)
            found.append(points)
            if name is not None and len(points):
                context.replant.add(name)  # rrt_exploration's local detector restarts at the robot
        return iterations, vertices, np.vstack(found)

    # -- targets ------------------------------------------------------------------------------

    def _spend(self, view: ExplorationView, context: _Context) -> None:
        """Remember the goals robots stand on: a frontier still there once a robot reached it
        cannot be revealed from there (the mission does not blacklist a reached goal)."""
        for robot in view.robots:
            goal = robot.goal
            if goal is not None and robot.pose.distance_to(goal) <= self.spent_radius_m:
                context.spent_xy.append((goal.x, goal.y))

    def _near_spent(self, context: _Context, points_xy: np.ndarray) -> np.ndarray:
        """(N,) bool: points within ``spent_radius_m`` of a spent goal."""
        if not context.spent_xy or len(points_xy) == 0:
            return np.zeros(len(points_xy), dtype=bool)
        spent = np.array(context.spent_xy)
        gaps = np.hypot(
            points_xy[:, None, 0] - spent[None, :, 0], points_xy[:, None, 1] - spent[None, :, 1]
        )
        return (gaps <= self.spent_radius_m).any(axis=1)

    def _map_frontiers(
        self, view: ExplorationView, passable: np.ndarray, context: _Context
    ) -> tuple[CandidateClusters, bool]:
        """Frontier goals of the whole map that are not blacklisted, and whether any wait."""
        found = detect_frontiers(
            view.occupancy, view.spec, passable, min_cells=self.min_frontier_cells
        )
        goals_xy = np.array([f.goal_xy for f in found], dtype=np.float64).reshape(-1, 2)
        blocked = view.blacklist.blocked(goals_xy, view.now_s)
        waiting = bool((blocked & ~view.blacklist.abandoned(goals_xy)).any())
        # a frontier a robot stood on and did not reveal is given up, like an abandoned goal
        spent = np.array(
            [self._near_spent(context, f.cells_xy).any() for f in found], dtype=bool
        ).reshape(-1)
        blocked |= spent
        kept = [f for f, out in zip(found, blocked, strict=True) if not out]
        goals_rc = np.array([f.goal_rc for f in kept], dtype=np.int64).reshape(-1, 2)
        sizes = np.array([f.size_cells for f in kept], dtype=np.int64)
        targets = CandidateClusters(goals_xy[~blocked], goals_rc, sizes, np.arange(len(kept)))
        if kept:
            logger.debug(
                "rrtstar: the trees missed %d frontier(s); the map check found them", len(kept)
            )
        return targets, waiting

    def _distances(self, view: ExplorationView, targets: CandidateClusters) -> np.ndarray:
        """(R, C) traversable distance (m) from each robot to each target; inf if unreachable."""
        if len(targets) == 0:
            return np.full((len(view.robots), 0), np.inf)
        return distance_matrix(
            view.costmap,
            [(robot.pose.x, robot.pose.y) for robot in view.robots],
            targets.goals_rc,
            factor=self.distance_coarsening,
        )

    def _assign(
        self, view: ExplorationView, targets: CandidateClusters, distance: np.ndarray
    ) -> ExplorationDecision:
        """Price every (robot, target) pair and let the allocator choose."""
        choice = assign_targets(view, targets.goals_xy, targets.goals_rc, distance, self.pricing)
        return ExplorationDecision(
            goals=choice.goals,
            idle=choice.idle,
            complete=False,
            candidates=len(targets),
            candidate_points=targets.goals_xy,
        )


@hookimpl
def fleetd_register_exploration_strategies(register):
    """Register the `rrtstar` strategy."""
    register("rrtstar", RrtStarStrategy)
