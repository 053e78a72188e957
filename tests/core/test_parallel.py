"""The kernel thread pool: same results as a loop, and usable again in a forked child."""

from __future__ import annotations

import multiprocessing
import os

import numpy as np
import pytest

from fleetd.core.parallel import parallel_map
from fleetd.core.planning.gridsearch import dijkstra_field


def _fields(count: int) -> list[np.ndarray]:
    cost = np.zeros((60, 60), dtype=np.uint8)
    cost[20:40, 30] = 254
    return parallel_map(
        lambda row: dijkstra_field(cost, np.array([[row, 0]]), 0.05, 0.0), range(count)
    )


def test_parallel_map_equals_a_loop_in_order() -> None:
    assert parallel_map(lambda x: x * x, range(7)) == [x * x for x in range(7)]
    assert parallel_map(str, []) == []
    fields = _fields(4)
    cost = np.zeros((60, 60), dtype=np.uint8)
    cost[20:40, 30] = 254
    for row, field in enumerate(fields):
        np.testing.assert_array_equal(field, dijkstra_field(cost, np.array([[row, 0]]), 0.05, 0.0))


def _child(queue) -> None:
    queue.put(len(_fields(3)))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")
def test_a_forked_child_gets_a_working_pool() -> None:
    _fields(2)  # the parent's pool exists before the fork
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_child, args=(queue,))
    child.start()
    try:
        child.join(timeout=30)
        assert child.exitcode == 0, "the child hung on the parent's dead pool threads"
        assert queue.get(timeout=1) == 3
    finally:
        child.kill()
        child.join()
