"""A*, Dijkstra fields and field descent against a scipy.sparse.csgraph reference."""

from __future__ import annotations

import itertools
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from fleetd.core.planning.gridsearch import (
    SearchStatus,
    astar,
    descend_field,
    dijkstra_field,
    path_cost,
    warm_up,
)

MOVES = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]


def reference_graph(cost: np.ndarray, resolution: float, cost_weight: float) -> csr_matrix:
    """The cost model of gridsearch.py, written out as an explicit directed graph."""
    height, width = cost.shape
    passable = cost < 253
    index = np.arange(height * width).reshape(height, width)
    tails, heads, weights = [], [], []
    for d_row, d_col in MOVES:
        u_rows = slice(max(0, -d_row), height - max(0, d_row))
        u_cols = slice(max(0, -d_col), width - max(0, d_col))
        v_rows = slice(max(0, d_row), height - max(0, -d_row))
        v_cols = slice(max(0, d_col), width - max(0, -d_col))
        valid = passable[v_rows, v_cols].copy()
        step = 1.0
        if d_row and d_col:
            valid &= passable[v_rows, u_cols] & passable[u_rows, v_cols]
            step = math.sqrt(2.0)
        weight = step * resolution * (1.0 + cost_weight * cost[v_rows, v_cols] / 252.0)
        tails.append(index[u_rows, u_cols][valid])
        heads.append(index[v_rows, v_cols][valid])
        weights.append(weight[valid])
    n = height * width
    return csr_matrix(
        (np.concatenate(weights), (np.concatenate(tails), np.concatenate(heads))), shape=(n, n)
    )


def independent_path_cost(
    cost: np.ndarray, path: np.ndarray, resolution: float, cost_weight: float
) -> float:
    """Price a path step by step, asserting each step is an allowed move."""
    total = 0.0
    for (r0, c0), (r1, c1) in itertools.pairwise(path):
        d_row, d_col = int(r1 - r0), int(c1 - c0)
        assert max(abs(d_row), abs(d_col)) == 1, f"non-adjacent step {(r0, c0)} -> {(r1, c1)}"
        assert cost[r1, c1] < 253, f"path enters impassable cell {(r1, c1)}"
        if d_row and d_col:
            assert cost[r0 + d_row, c0] < 253 and cost[r0, c0 + d_col] < 253, (
                f"corner cut at {(r0, c0)} -> {(r1, c1)}"
            )
        step = math.sqrt(2.0) if d_row and d_col else 1.0
        total += step * resolution * (1.0 + cost_weight * cost[r1, c1] / 252.0)
    return total


def random_grid(rng: np.random.Generator) -> np.ndarray:
    height, width = rng.integers(20, 61, size=2)
    cost = rng.integers(0, 253, size=(height, width)).astype(np.uint8)
    cost[rng.random((height, width)) < rng.uniform(0.3, 0.8)] = 0
    obstacle = rng.random((height, width)) < rng.uniform(0.05, 0.45)
    cost[obstacle] = rng.choice(np.array([253, 254], dtype=np.uint8), size=int(obstacle.sum()))
    return cost


@pytest.fixture(scope="module", autouse=True)
def compiled() -> None:
    warm_up()


def test_astar_matches_csgraph_on_random_grids() -> None:
    rng = np.random.default_rng(20240611)
    reachable = unreachable = 0
    for _ in range(60):
        cost = random_grid(rng)
        height, width = cost.shape
        resolution = float(rng.uniform(0.02, 0.5))
        cost_weight = float(rng.choice([0.0, rng.uniform(0.0, 6.0)]))
        start = (int(rng.integers(height)), int(rng.integers(width)))
        goal = (int(rng.integers(height)), int(rng.integers(width)))
        if rng.random() < 0.8:  # mostly passable starts; sometimes inside an obstacle
            free = np.argwhere(cost < 253)
            start = tuple(int(v) for v in free[rng.integers(len(free))])
        reference = dijkstra(
            reference_graph(cost, resolution, cost_weight),
            indices=start[0] * width + start[1],
        )[goal[0] * width + goal[1]]

        path, total, expansions, status = astar(cost, start, goal, resolution, cost_weight)

        if math.isinf(reference):
            unreachable += 1
            assert status is SearchStatus.NO_PATH
            assert path.shape == (0, 2) and math.isinf(total)
            continue
        reachable += 1
        assert status is SearchStatus.FOUND
        assert total == pytest.approx(reference, rel=1e-9, abs=1e-12)
        assert path.dtype == np.int32 and tuple(path[0]) == start and tuple(path[-1]) == goal
        walked = independent_path_cost(cost, path, resolution, cost_weight)
        assert walked == pytest.approx(total, rel=1e-9, abs=1e-12)
        assert path_cost(cost, path, resolution, cost_weight) == pytest.approx(total, rel=1e-12)
        assert 0 < expansions <= height * width
    assert reachable >= 30 and unreachable >= 5


def test_dijkstra_field_matches_csgraph_at_every_cell() -> None:
    rng = np.random.default_rng(7)
    for _ in range(25):
        cost = random_grid(rng)
        height, width = cost.shape
        resolution = float(rng.uniform(0.02, 0.5))
        cost_weight = float(rng.choice([0.0, rng.uniform(0.0, 6.0)]))
        sources = np.column_stack(
            [rng.integers(height, size=3), rng.integers(width, size=3)]
        ).astype(np.int64)
        reference = dijkstra(
            reference_graph(cost, resolution, cost_weight),
            indices=sources[:, 0] * width + sources[:, 1],
            min_only=True,
        ).reshape(height, width)

        field = dijkstra_field(cost, sources, resolution, cost_weight)

        assert field.shape == cost.shape and field.dtype == np.float64
        np.testing.assert_array_equal(np.isinf(field), np.isinf(reference))
        finite = np.isfinite(reference)
        np.testing.assert_allclose(field[finite], reference[finite], rtol=1e-9, atol=1e-12)
        assert np.all(field[sources[:, 0], sources[:, 1]] == 0.0)


def test_geodesic_field_from_many_sources_matches_csgraph() -> None:
    # more sources than the two-queue kernel's initial queue holds: its queues must grow
    rng = np.random.default_rng(13)
    cost = random_grid(rng)
    height, width = cost.shape
    sources = np.argwhere(rng.random(cost.shape) < 0.7)
    reference = dijkstra(
        reference_graph(cost, 0.05, 0.0),
        indices=sources[:, 0] * width + sources[:, 1],
        min_only=True,
    ).reshape(height, width)
    field = dijkstra_field(cost, sources, 0.05, 0.0)
    np.testing.assert_array_equal(np.isinf(field), np.isinf(reference))
    finite = np.isfinite(reference)
    np.testing.assert_allclose(field[finite], reference[finite], rtol=1e-9, atol=1e-12)


def test_dijkstra_field_with_zero_weight_is_geodesic_metres() -> None:
    cost = np.full((30, 40), 200, dtype=np.uint8)
    field = dijkstra_field(cost, np.array([[0, 0]]), 0.1, 0.0)
    # Open grid: octile distance.
    rows, cols = np.mgrid[0:30, 0:40]
    octile = 0.1 * (np.maximum(rows, cols) + (math.sqrt(2) - 1) * np.minimum(rows, cols))
    np.testing.assert_allclose(field, octile, rtol=1e-12)


@pytest.mark.parametrize("cost_weight", [0.0, 2.0])  # the two-queue and the heap kernel
def test_dijkstra_field_max_cost_truncates_to_inf(cost_weight: float) -> None:
    rng = np.random.default_rng(3)
    cost = random_grid(rng)
    sources = np.argwhere(cost < 253)[:2]
    full = dijkstra_field(cost, sources, 0.05, cost_weight)
    limit = float(np.nanmedian(np.where(np.isfinite(full), full, np.nan)))
    truncated = dijkstra_field(cost, sources, 0.05, cost_weight, max_cost=limit)
    np.testing.assert_array_equal(truncated, np.where(full <= limit, full, np.inf))


@pytest.mark.parametrize("cost_weight", [0.0, 1.0])
def test_dijkstra_field_with_targets_stops_once_they_are_final(cost_weight: float) -> None:
    rng = np.random.default_rng(5)
    cost = random_grid(rng)
    free = np.argwhere(cost < 253)
    sources = free[:1]
    full = dijkstra_field(cost, sources, 0.05, cost_weight)
    reachable = free[np.isfinite(full[free[:, 0], free[:, 1]])]
    targets = reachable[rng.choice(len(reachable), 5, replace=False)]
    outside = np.array([[-1, 0], [0, cost.shape[1]]])
    field = dijkstra_field(
        cost, sources, 0.05, cost_weight, targets_rc=np.vstack((targets, outside))
    )
    # the targets and everything cheaper than the farthest of them are exact ...
    np.testing.assert_array_equal(field[targets[:, 0], targets[:, 1]], full[tuple(targets.T)])
    farthest = full[tuple(targets.T)].max()
    nearer = full < farthest
    np.testing.assert_array_equal(field[nearer], full[nearer])
    # ... and the search did stop: some reachable cells farther away were never finalised
    beyond = np.isfinite(full) & (full > farthest)
    assert beyond.any() and np.isinf(field[beyond]).any()
    assert np.all(np.isinf(field[beyond]) | (field[beyond] == full[beyond]))


def test_descend_field_gives_valid_path_with_the_field_cost() -> None:
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(20):
        cost = random_grid(rng)
        resolution, cost_weight = 0.05, float(rng.uniform(0.0, 5.0))
        free = np.argwhere(cost < 253)
        sources = free[rng.choice(len(free), size=2, replace=False)]
        field = dijkstra_field(cost, sources, resolution, cost_weight)
        reachable = np.argwhere(np.isfinite(field))
        for goal in reachable[rng.choice(len(reachable), size=min(10, len(reachable)))]:
            goal_rc = (int(goal[0]), int(goal[1]))
            path = descend_field(field, goal_rc, cost)
            assert tuple(path[-1]) == goal_rc
            assert any(np.array_equal(path[0], source) for source in sources)
            walked = independent_path_cost(cost, path, resolution, cost_weight)
            assert walked == pytest.approx(field[goal_rc], rel=1e-9, abs=1e-12)
            # Without the cost grid, finite cells stand in for passable ones: same path here.
            np.testing.assert_array_equal(descend_field(field, goal_rc), path)
            checked += 1
    assert checked >= 150


def test_descend_field_out_of_an_impassable_source() -> None:
    cost = np.zeros((5, 5), dtype=np.uint8)
    cost[2, 2] = 253  # the robot's centre sits in inscribed cost
    cost[1, 2] = 254
    field = dijkstra_field(cost, np.array([[2, 2]]), 1.0, 0.0)
    # (2, 2) -> (1, 1) would squeeze past the lethal (1, 2): the path goes round it.
    assert field[0, 0] == pytest.approx(2 + math.sqrt(2))
    path = descend_field(field, (0, 0), cost)
    assert tuple(path[0]) == (2, 2) and tuple(path[-1]) == (0, 0)
    assert independent_path_cost(cost, path, 1.0, 0.0) == pytest.approx(field[0, 0])


def test_descend_field_unreachable_goal_is_empty() -> None:
    cost = np.zeros((5, 5), dtype=np.uint8)
    cost[:, 2] = 254
    field = dijkstra_field(cost, np.array([[0, 0]]), 0.05, 1.0)
    assert descend_field(field, (0, 4), cost).shape == (0, 2)
    np.testing.assert_array_equal(descend_field(field, (0, 0), cost), [[0, 0]])


def test_astar_never_cuts_corners() -> None:
    # Four rooms split by walls in row 3 and col 3. Cell (3, 3) is open, but entering it from
    # a room is a diagonal squeeze between two wall cells, so the rooms are not connected.
    cost = np.zeros((6, 6), dtype=np.uint8)
    cost[3, :] = 254
    cost[:, 3] = 254
    cost[3, 3] = 0
    assert astar(cost, (0, 0), (5, 5), 0.05, 0.0).status is SearchStatus.NO_PATH
    # Open two doors: the path must use them, not the squeeze.
    cost[3, 1] = 0
    cost[4, 3] = 0
    path, total, _, status = astar(cost, (0, 0), (5, 5), 0.05, 0.0)
    assert status is SearchStatus.FOUND
    assert independent_path_cost(cost, path, 0.05, 0.0) == pytest.approx(total)
    assert [3, 1] in path.tolist() and [4, 3] in path.tolist()
    corner = np.zeros((2, 2), dtype=np.uint8)
    corner[0, 1] = corner[1, 0] = 254
    assert astar(corner, (0, 0), (1, 1), 1.0, 0.0).status is SearchStatus.NO_PATH
    assert math.isinf(path_cost(corner, np.array([[0, 0], [1, 1]]), 1.0, 0.0))
    assert path_cost(
        corner, np.array([[0, 0], [1, 1]]), 1.0, 0.0, allow_corner_cutting=True
    ) == pytest.approx(math.sqrt(2))


def test_astar_start_inside_inscribed_cost_can_plan_out() -> None:
    cost = np.zeros((5, 5), dtype=np.uint8)
    cost[2, 2] = 253
    path, total, _, status = astar(cost, (2, 2), (4, 4), 1.0, 0.0)
    assert status is SearchStatus.FOUND and tuple(path[0]) == (2, 2)
    assert total == pytest.approx(2 * math.sqrt(2))


def test_astar_goal_impassable_or_equal_to_start() -> None:
    cost = np.zeros((4, 4), dtype=np.uint8)
    cost[3, 3] = 253
    assert astar(cost, (0, 0), (3, 3), 1.0, 1.0).status is SearchStatus.NO_PATH
    path, total, expansions, status = astar(cost, (1, 2), (1, 2), 1.0, 1.0)
    assert status is SearchStatus.FOUND and total == 0.0 and expansions == 0
    np.testing.assert_array_equal(path, [[1, 2]])


def test_tie_breaking_on_larger_g_keeps_open_grids_cheap() -> None:
    cost = np.zeros((200, 200), dtype=np.uint8)
    _, total, expansions, status = astar(cost, (0, 0), (199, 199), 1.0, 0.0)
    assert status is SearchStatus.FOUND and total == pytest.approx(199 * math.sqrt(2))
    # Every cell on the diagonal has the same f; preferring deep nodes walks straight there.
    assert expansions <= 2 * 200
    _, _, expansions, _ = astar(cost, (100, 0), (100, 199), 1.0, 0.0)
    assert expansions <= 2 * 200


def test_expansion_limit_and_timeout() -> None:
    cost = np.zeros((300, 300), dtype=np.uint8)
    cost[150, 1:] = 254
    result = astar(cost, (299, 299), (0, 299), 0.05, 1.0, max_expansions=10)
    assert result.status is SearchStatus.EXPANSION_LIMIT and result.expansions == 10
    assert result.path_rc.shape == (0, 2)
    result = astar(cost, (299, 299), (0, 299), 0.05, 1.0, timeout_s=1e-9, chunk_expansions=50)
    assert result.status is SearchStatus.TIMEOUT and 0 < result.expansions <= 50
    # Chunking changes nothing about the answer.
    whole = astar(cost, (299, 299), (0, 299), 0.05, 1.0)
    chunked = astar(cost, (299, 299), (0, 299), 0.05, 1.0, chunk_expansions=7)
    assert whole.status is chunked.status is SearchStatus.FOUND
    assert whole.total_cost == chunked.total_cost and whole.expansions == chunked.expansions
    np.testing.assert_array_equal(whole.path_rc, chunked.path_rc)


def test_kernels_run_in_threads() -> None:
    rng = np.random.default_rng(5)
    grids = [random_grid(rng) for _ in range(6)]
    jobs = [(grid, (0, 0), (grid.shape[0] - 1, grid.shape[1] - 1)) for grid in grids]
    for grid, _, _ in jobs:
        grid[0, 0] = grid[-1, -1] = 0
    serial = [astar(grid, s, g, 0.05, 2.0) for grid, s, g in jobs]
    with ThreadPoolExecutor(max_workers=3) as pool:
        threaded = list(pool.map(lambda job: astar(job[0], job[1], job[2], 0.05, 2.0), jobs))
    for one, other in zip(serial, threaded, strict=True):
        assert one.status is other.status and one.expansions == other.expansions
        assert one.total_cost == other.total_cost or math.isinf(one.total_cost)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: astar(np.zeros((3, 3)), (0, 0), (1, 1), 1.0, 0.0), "uint8"),
        (lambda: astar(np.zeros((3, 3), np.uint8), (3, 0), (1, 1), 1.0, 0.0), r"start cell \(3"),
        (lambda: astar(np.zeros((3, 3), np.uint8), (0, 0), (1, -1), 1.0, 0.0), "goal cell"),
        (lambda: astar(np.zeros((3, 3), np.uint8), (0, 0), (1, 1), 0.0, 0.0), "resolution"),
        (lambda: astar(np.zeros((3, 3), np.uint8), (0, 0), (1, 1), 1.0, -1.0), "cost_weight"),
        (lambda: astar(np.zeros((3, 3), np.uint8), (0, 0), (1, 1), 1.0, 0.0, 0), "max_expansions"),
        (
            lambda: dijkstra_field(np.zeros((3, 3), np.uint8), np.array([[5, 0]]), 1.0, 0.0),
            "source",
        ),
        (lambda: dijkstra_field(np.zeros((3, 3), np.uint8), np.zeros((0, 2), int), 1.0, 0.0), "K"),
        (lambda: descend_field(np.zeros(3), (0, 0)), "2-D"),
    ],
)
def test_bad_arguments_name_the_problem(call, match) -> None:
    with pytest.raises(ValueError, match=match):
        call()


def test_warm_up_reports_seconds() -> None:
    elapsed = warm_up()
    assert 0.0 < elapsed < 60.0


def test_read_only_inputs_reuse_the_compiled_kernels() -> None:
    from fleetd.core.planning import gridsearch

    cost = np.zeros((8, 8), dtype=np.uint8)
    cost.setflags(write=False)
    field = dijkstra_field(cost, np.array([[0, 0]]), 1.0, 0.0)
    field.setflags(write=False)
    assert astar(cost, (0, 0), (7, 7), 1.0, 0.0).status is SearchStatus.FOUND
    assert len(descend_field(field, (7, 7), cost)) == 8
    assert len(descend_field(np.asfortranarray(field), (7, 7))) == 8
    kernels = (gridsearch._astar_chunk, gridsearch._dijkstra_kernel, gridsearch._descend_kernel)
    for kernel in kernels:
        assert len(kernel.signatures) == 1, kernel.signatures
