"""Global planning: plan results, the planner Protocol, grid-search kernels and distance fields.

The numba-compiled names (``astar``, ``dijkstra_field``, ``descend_field``, ``DistanceField``
...) load on first use, so importing the light value types does not import numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from fleetd.core.planning.protocol import Planner, check_endpoints
from fleetd.core.planning.result import PlanningError, PlanResult, PlanStatus

if TYPE_CHECKING:
    from fleetd.core.planning.distance_field import DistanceField
    from fleetd.core.planning.gridsearch import (
        GridSearchResult,
        SearchStatus,
        astar,
        descend_field,
        dijkstra_field,
        path_cost,
        warm_up,
    )

_LAZY = {
    "DistanceField": "fleetd.core.planning.distance_field",
    "GridSearchResult": "fleetd.core.planning.gridsearch",
    "SearchStatus": "fleetd.core.planning.gridsearch",
    "astar": "fleetd.core.planning.gridsearch",
    "descend_field": "fleetd.core.planning.gridsearch",
    "dijkstra_field": "fleetd.core.planning.gridsearch",
    "path_cost": "fleetd.core.planning.gridsearch",
    "warm_up": "fleetd.core.planning.gridsearch",
}

__all__ = [
    "DistanceField",
    "GridSearchResult",
    "PlanResult",
    "PlanStatus",
    "Planner",
    "PlanningError",
    "SearchStatus",
    "astar",
    "check_endpoints",
    "descend_field",
    "dijkstra_field",
    "path_cost",
    "warm_up",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
