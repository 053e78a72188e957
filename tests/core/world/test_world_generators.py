"""Procedural worlds: determinism, outer wall, wall thickness and the traversability guarantee."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.world import DEFAULT_WORLD_SIZES_M, OccupancyMap, generate_world, world_names

EIGHT = np.ones((3, 3), dtype=bool)
ROBOT_CLEARANCE_M = 0.105 + 0.05
MIN_PASSAGE_M = {"office": 0.9, "maze": 1.0, "warehouse": 1.2, "cave": 1.0}


def edt_m(free: np.ndarray, resolution: float) -> np.ndarray:
    """Distance (m) to the nearest non-free cell centre, the grid border counting as non-free."""
    return ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * resolution


def component_count(mask: np.ndarray) -> int:
    return ndimage.label(mask, structure=EIGHT)[1]


def check_world(world: OccupancyMap, kind: str, size_m: float) -> None:
    resolution = world.spec.resolution
    cells = round(size_m / resolution)
    assert world.occupancy.dtype == np.int8
    assert world.occupancy.shape == (cells, cells)
    assert world.spec.origin_x == world.spec.origin_y == pytest.approx(-cells * resolution / 2)
    assert set(np.unique(world.occupancy)) == {0, 100}
    free = world.free_mask()
    solid = ~free

    wall = math.ceil(0.15 / resolution - 1e-9)
    for ring in (solid[:wall], solid[-wall:], solid[:, :wall], solid[:, -wall:]):
        assert ring.all(), "outer wall missing"
    # Every solid cell lies in a wall x wall solid square: nothing thinner than 0.15 m.
    assert np.array_equal(ndimage.binary_opening(solid, np.ones((wall, wall), bool)), solid)

    # All free space one 8-connected region, traversable by the robot everywhere.
    assert component_count(free) == 1
    traversable = edt_m(free, resolution) > ROBOT_CLEARANCE_M
    assert component_count(traversable) == 1
    to_traversable_m = ndimage.distance_transform_edt(~traversable) * resolution
    assert to_traversable_m[free].max() <= ROBOT_CLEARANCE_M * math.sqrt(2) + resolution + 1e-9

    # The kind's narrowest passage admits a disc of that width between all its open areas.
    wide = edt_m(free, resolution) > MIN_PASSAGE_M[kind] / 2 - 1.5 * resolution
    assert component_count(wide) == 1
    assert free.mean() > 0.4


@pytest.mark.parametrize("kind", ["office", "maze", "warehouse", "cave"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_worlds_keep_every_guarantee(kind: str, seed: int) -> None:
    size_m = DEFAULT_WORLD_SIZES_M[kind]
    check_world(generate_world(kind, size_m=size_m, seed=seed), kind, size_m)


@pytest.mark.parametrize(
    ("kind", "size_m"), [("office", 9.0), ("office", 31.0), ("maze", 7.3), ("warehouse", 13.0)]
)
def test_guarantees_hold_at_other_sizes_and_resolutions(kind: str, size_m: float) -> None:
    check_world(generate_world(kind, size_m=size_m, seed=5, resolution=0.1), kind, size_m)


def test_cave_guarantees_at_a_coarser_resolution() -> None:
    check_world(generate_world("cave", size_m=14.0, seed=11, resolution=0.1), "cave", 14.0)


@pytest.mark.parametrize("kind", ["office", "maze", "warehouse", "cave"])
def test_generation_is_deterministic_per_seed(kind: str) -> None:
    first = generate_world(kind, size_m=12.0, seed=4, resolution=0.1)
    again = generate_world(kind, size_m=12.0, seed=4, resolution=0.1)
    other = generate_world(kind, size_m=12.0, seed=5, resolution=0.1)
    np.testing.assert_array_equal(first.occupancy, again.occupancy)
    assert first.spec == again.spec
    assert not np.array_equal(first.occupancy, other.occupancy)


def test_generation_leaves_the_global_rng_alone() -> None:
    # The legacy global state is exactly what must stay untouched, hence the legacy calls.
    before = np.random.get_state()  # noqa: NPY002
    generate_world("cave", size_m=8.0, seed=1, resolution=0.1)
    after = np.random.get_state()  # noqa: NPY002
    assert before[0] == after[0] and np.array_equal(before[1], after[1]) and before[2:] == after[2:]


def test_world_names() -> None:
    assert world_names() == ("office", "maze", "warehouse", "cave")
    assert set(DEFAULT_WORLD_SIZES_M) == set(world_names())


def test_unknown_kind_lists_the_kinds() -> None:
    with pytest.raises(ValueError, match="office, maze, warehouse, cave"):
        generate_world("castle", size_m=20.0, seed=0)


@pytest.mark.parametrize(
    ("kind", "size_m", "resolution", "fragment"),
    [
        ("office", 5.0, 0.05, "size_m"),
        ("warehouse", float("nan"), 0.05, "size_m"),
        ("maze", 10.0, 0.0, "resolution"),
        ("maze", 10.0, 2.0, "resolution"),
    ],
)
def test_bad_sizes_and_resolutions(kind: str, size_m: float, resolution: float, fragment: str):
    with pytest.raises(ValueError, match=fragment):
        generate_world(kind, size_m=size_m, seed=0, resolution=resolution)


def test_maze_has_loops_and_office_has_rooms() -> None:
    maze = generate_world("maze", size_m=16.0, seed=0)
    walls = maze.occupied_mask()
    # A perfect maze's walls form one connected tree with the outer wall; loops cut pieces off.
    assert component_count(walls) > 1
    office = generate_world("office", size_m=20.0, seed=0)
    rooms = edt_m(office.free_mask(), 0.05) > 1.0  # room cores, separated at doors
    assert component_count(rooms) >= 8
