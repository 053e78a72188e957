"""Every fleetd hook. Only :mod:`fleetd.plugins.manager` calls them.

Registration hooks are called once per plugin, at start-up, by :meth:`PluginManager.load`.
Each receives ``register(name, factory)``: ``name`` is what ``fleetd.toml`` selects (e.g.
``planning.planner = "astar"``) and ``factory(options)`` builds the object from the plugin's
``[plugins.<name>]`` table (an empty mapping when there is none). Hooks stay synchronous and
cheap: they only hand over factories; the work happens in the objects those factories build.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from fleetd.plugins.markers import hookspec

if TYPE_CHECKING:
    from fleetd.core.allocation.protocol import Allocator
    from fleetd.core.exploration.protocol import ExplorationStrategy
    from fleetd.core.merging.maps import MapMerger
    from fleetd.core.planning.protocol import Planner
    from fleetd.core.planning.smoothing import PathSmoother
    from fleetd.plugins.protocols import Register


@hookspec
def fleetd_register_exploration_strategies(register: Register[ExplorationStrategy]) -> None:
    """Called by PluginManager.load() at start-up to collect exploration strategy factories.

    Parameters
    ----------
    register : Callable[[str, Callable[[Mapping[str, Any]], ExplorationStrategy]], None]
        Call ``register("frontier", FrontierStrategy)`` once per strategy the plugin provides.
    """


@hookspec
def fleetd_register_planners(register: Register[Planner]) -> None:
    """Called by PluginManager.load() at start-up to collect global planner factories.

    Parameters
    ----------
    register : Callable[[str, Callable[[Mapping[str, Any]], Planner]], None]
        Call ``register("astar", AStarPlanner)`` once per planner the plugin provides.
    """


@hookspec
def fleetd_register_mergers(register: Register[MapMerger]) -> None:
    """Called by PluginManager.load() at start-up to collect map merger factories.

    Parameters
    ----------
    register : Callable[[str, Callable[[Mapping[str, Any]], MapMerger]], None]
        Call ``register("logodds", LogOddsMerger)`` once per merger the plugin provides.
    """


@hookspec
def fleetd_register_allocators(register: Register[Allocator]) -> None:
    """Called by PluginManager.load() at start-up to collect task allocator factories.

    Parameters
    ----------
    register : Callable[[str, Callable[[Mapping[str, Any]], Allocator]], None]
        Call ``register("hungarian", HungarianAllocator)`` once per allocator the plugin provides.
    """


@hookspec
def fleetd_register_smoothers(register: Register[PathSmoother]) -> None:
    """Called by PluginManager.load() at start-up to collect path smoother factories.

    Parameters
    ----------
    register : Callable[[str, Callable[[Mapping[str, Any]], PathSmoother]], None]
        Call ``register("bspline", BSplineSmoother)`` once per smoother the plugin provides.
    """
