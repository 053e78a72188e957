"""One thread pool for the numba kernels that release the GIL (``nogil=True``).

Grid kernels (Dijkstra fields, map warps) are pure functions of their arrays, so running them
in threads changes nothing but the wall time: results are the same as in one thread.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

_Item = TypeVar("_Item")
_Result = TypeVar("_Result")

MAX_WORKERS = 4
"""Upper bound on kernel threads (fewer on machines with fewer cores)."""


def workers() -> int:
    """How many kernel threads the pool runs: the cores this process may use, at most 4."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_WORKERS, cores))


@cache
def _pool() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=workers(), thread_name_prefix="fleetd-kernel")


# a forked child inherits the pool object but not its threads: it must make its own
os.register_at_fork(after_in_child=_pool.cache_clear)


def parallel_map(function: Callable[[_Item], _Result], items: Iterable[_Item]) -> list[_Result]:
    """``[function(item) for item in items]``, in the kernel threads when there is more than one.

    ``function`` must spend its time in GIL-free kernels for this to help, and must not call
    :func:`parallel_map` itself (the pool is shared and bounded).
    """
    items = list(items)
    if len(items) <= 1 or workers() == 1:
        return [function(item) for item in items]
    return list(_pool().map(function, items))
