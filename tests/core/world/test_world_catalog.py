"""resolve_world: built-in names, YAML paths and helpful errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fleetd.core.world import DEFAULT_WORLD_SIZES_M, MapFormatError, generate_world, resolve_world

DATA = Path(__file__).resolve().parents[2] / "data" / "maps"


@pytest.mark.parametrize("size_m", [None, 0.0])
@pytest.mark.parametrize("name", ["office", "maze", "warehouse", "cave"])
def test_builtin_names_use_default_sizes(name: str, size_m: float | None) -> None:
    world = resolve_world(name, size_m=size_m, seed=3, resolution=0.1)
    assert world.spec.width * world.spec.resolution == pytest.approx(DEFAULT_WORLD_SIZES_M[name])
    expected = generate_world(name, size_m=DEFAULT_WORLD_SIZES_M[name], seed=3, resolution=0.1)
    np.testing.assert_array_equal(world.occupancy, expected.occupancy)


def test_explicit_size_is_used() -> None:
    world = resolve_world("maze", size_m=8.0, seed=1, resolution=0.1)
    assert world.spec.shape == (80, 80)


def test_yaml_path_loads_the_map() -> None:
    world = resolve_world(str(DATA / "small_slam.yaml"), size_m=None, seed=0, resolution=0.1)
    assert world.spec.shape == (90, 120)
    assert world.spec.resolution == 0.05  # a map file keeps its own resolution


def test_missing_yaml_is_a_map_format_error(tmp_path: Path) -> None:
    with pytest.raises(MapFormatError, match=r"gone\.yml"):
        resolve_world(str(tmp_path / "gone.yml"), size_m=None, seed=0, resolution=0.05)


def test_anything_else_lists_the_choices() -> None:
    with pytest.raises(ValueError) as caught:
        resolve_world("castle", size_m=None, seed=0, resolution=0.05)
    message = str(caught.value)
    assert "office, maze, warehouse, cave" in message
    assert ".yaml" in message and "'castle'" in message


def test_negative_size_is_rejected() -> None:
    with pytest.raises(ValueError, match="size_m"):
        resolve_world("office", size_m=-1.0, seed=0, resolution=0.05)
