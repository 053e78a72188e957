"""wall_boxes: exact, disjoint cover of the built cells with few boxes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.world import DEFAULT_WORLD_SIZES_M, generate_world, surface_cells, wall_boxes


def paint(boxes: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """How many boxes cover each cell."""
    cover = np.zeros(shape, dtype=np.int64)
    for r0, c0, r1, c1 in boxes:
        assert 0 <= r0 < r1 <= shape[0] and 0 <= c0 < c1 <= shape[1]
        cover[r0:r1, c0:c1] += 1
    return cover


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("density", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("surface_only", [False, True])
def test_random_masks_are_covered_exactly_once(seed: int, density: float, surface_only: bool):
    rng = np.random.default_rng(seed)
    coarse = rng.random((9, 13)) < density
    solid = np.kron(coarse, np.ones((rng.integers(1, 5), rng.integers(1, 5)), dtype=bool))
    solid ^= rng.random(solid.shape) < 0.05  # ragged edges
    boxes = wall_boxes(solid, surface_only=surface_only)
    assert boxes.ndim == 2 and boxes.shape[1] == 4
    assert np.issubdtype(boxes.dtype, np.integer)
    if surface_only:
        # Independent definition: chessboard distance to a non-solid cell of at most 2.
        target = solid & (ndimage.distance_transform_cdt(solid, metric="chessboard") <= 2)
    else:
        target = solid
    cover = paint(boxes, solid.shape)
    assert cover.max() <= 1, "boxes overlap"
    np.testing.assert_array_equal(cover == 1, target)


def test_surface_only_drops_deep_solid() -> None:
    solid = np.ones((40, 40), dtype=bool)
    solid[18:22, 18:22] = False
    shell = surface_cells(solid)
    assert shell.sum() == 8 * 8 - 16  # rows and cols 16..23 minus the hole
    boxes = wall_boxes(solid)
    np.testing.assert_array_equal(paint(boxes, solid.shape) == 1, shell)
    assert len(boxes) == 4


def test_degenerate_masks() -> None:
    assert wall_boxes(np.zeros((5, 7), dtype=bool)).shape == (0, 4)
    assert wall_boxes(np.ones((5, 7), dtype=bool)).shape == (0, 4)  # no surface at all
    np.testing.assert_array_equal(wall_boxes(np.ones((5, 7), dtype=bool), False), [[0, 0, 5, 7]])
    with pytest.raises(ValueError, match="2-D"):
        wall_boxes(np.ones(5, dtype=bool))


def test_a_room_outline_is_four_boxes() -> None:
    solid = np.zeros((30, 50), dtype=bool)
    solid[5:25, 10:40] = True
    solid[8:22, 13:37] = False  # walls 3 cells thick
    assert len(wall_boxes(solid)) == 4


@pytest.mark.parametrize(
    ("kind", "limit"), [("office", 300), ("maze", 300), ("warehouse", 300), ("cave", 2500)]
)
def test_default_worlds_need_few_boxes(kind: str, limit: int) -> None:
    world = generate_world(kind, size_m=DEFAULT_WORLD_SIZES_M[kind], seed=0)
    solid = world.occupied_mask()
    boxes = wall_boxes(solid)
    assert len(boxes) <= limit
    np.testing.assert_array_equal(paint(boxes, solid.shape) == 1, surface_cells(solid))
