"""The map-drawing kernel: classes, downsampling precedence, view crops, half-blocks, headings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tui.map_render import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    CellBox,
    classify_cells,
    downsample_classes,
    half_block_pairs,
    heading_glyph,
    heading_octants,
    known_box,
    view_pixels,
)
from tui.viewport import Viewport


def _viewport(*, left_px=0, bottom_px=0, columns=4, rows=2, zoom=(1, 1)) -> Viewport:
    return Viewport(0.0, 0.0, 0.1, zoom[0], zoom[1], left_px, bottom_px, columns, rows)


def test_occupancy_values_map_to_classes_with_map_server_thresholds():
    cells = np.array([[-1, 0, 24, 25, 64, 65, 100]], dtype=np.int8)
    assert classify_cells(cells).tolist() == [
        [UNKNOWN, FREE, FREE, UNKNOWN, UNKNOWN, OCCUPIED, OCCUPIED]
    ]


def test_downsampling_lets_occupied_beat_free_beat_unknown():
    classes = np.array(
        [
            [UNKNOWN, FREE, UNKNOWN, UNKNOWN, OCCUPIED, UNKNOWN],
            [UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN, FREE, FREE],
        ],
        dtype=np.uint8,
    )
    # blocks: {U,F,U,U} -> FREE, {U,U,U,U} -> UNKNOWN, {O,U,F,F} -> OCCUPIED
    assert downsample_classes(classes, 2).tolist() == [[FREE, UNKNOWN, OCCUPIED]]


def test_downsampling_pads_a_ragged_edge_with_unknown_without_hiding_walls():
    classes = np.full((5, 5), FREE, dtype=np.uint8)
    classes[4, 4] = OCCUPIED
    scaled = downsample_classes(classes, 2)
    assert scaled.shape == (3, 3)
    assert scaled[2, 2] == OCCUPIED  # the lone corner cell survives the padding
    assert scaled[2, 0] == FREE  # half-padded block: free beats the unknown padding
    assert (scaled[:2, :2] == FREE).all()


def test_downsampling_by_one_is_the_identity_and_zero_is_refused():
    classes = np.array([[OCCUPIED, FREE]], dtype=np.uint8)
    assert downsample_classes(classes, 1) is classes
    with pytest.raises(ValueError, match="positive"):
        downsample_classes(classes, 0)


def test_the_view_shows_the_top_map_row_first_and_unknown_beyond_the_map():
    classes = np.array([[FREE, FREE], [OCCUPIED, FREE]], dtype=np.uint8)  # row 0 = bottom
    pixels = view_pixels(classes, _viewport(left_px=-1, bottom_px=-1, columns=4, rows=2))
    assert pixels.tolist() == [
        [UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN],
        [UNKNOWN, OCCUPIED, FREE, UNKNOWN],
        [UNKNOWN, FREE, FREE, UNKNOWN],
        [UNKNOWN, UNKNOWN, UNKNOWN, UNKNOWN],
    ]


def test_magnified_view_repeats_each_cell_and_starts_mid_cell():
    classes = np.array([[FREE, OCCUPIED]], dtype=np.uint8)
    # 2 pixels per cell, starting at pixel 1 (the right half of cell 0)
    pixels = view_pixels(classes, _viewport(left_px=1, bottom_px=0, columns=3, rows=1, zoom=(1, 2)))
    assert pixels.tolist() == [[FREE, OCCUPIED, OCCUPIED], [FREE, OCCUPIED, OCCUPIED]]


def test_half_blocks_pair_the_upper_pixel_with_the_foreground():
    pixels = np.array([[OCCUPIED, FREE], [FREE, UNKNOWN], [UNKNOWN, OCCUPIED], [FREE, FREE]])
    blocks = half_block_pairs(pixels.astype(np.uint8))
    assert blocks.top.tolist() == [[OCCUPIED, FREE], [UNKNOWN, OCCUPIED]]
    assert blocks.bottom.tolist() == [[FREE, UNKNOWN], [FREE, FREE]]
    with pytest.raises(ValueError, match="even"):
        half_block_pairs(pixels[:3].astype(np.uint8))


@pytest.mark.parametrize(
    ("theta", "glyph"),
    [
        (0.0, "→"),
        (math.pi / 4, "↗"),
        (math.pi / 2, "↑"),
        (3 * math.pi / 4, "↖"),
        (math.pi, "←"),
        (-math.pi, "←"),
        (-3 * math.pi / 4, "↙"),
        (-math.pi / 2, "↓"),
        (-math.pi / 4, "↘"),
        (0.3, "→"),  # under 22.5 degrees rounds to east
        (0.5, "↗"),
        (2 * math.pi + math.pi / 2, "↑"),
    ],
)
def test_heading_glyph_points_along_the_heading_octant(theta, glyph):
    assert heading_glyph(theta) == glyph


def test_heading_octants_are_vectorised_and_counter_clockwise():
    theta = np.arange(8) * (math.pi / 4) + 0.1
    assert heading_octants(theta).tolist() == list(range(8))


def test_the_known_box_bounds_every_cell_that_is_not_unknown():
    classes = np.zeros((6, 8), dtype=np.uint8)
    assert known_box(classes) is None
    classes[1, 2] = FREE
    classes[4, 6] = OCCUPIED
    assert known_box(classes) == CellBox(row_start=1, row_stop=5, col_start=2, col_stop=7)


@pytest.mark.parametrize("factor", [2, 3, 4, 7])
def test_downsampling_is_the_block_maximum(factor):
    rng = np.random.default_rng(3)
    classes = rng.integers(0, 3, size=(23, 31)).astype(np.uint8)
    height, width = -(-23 // factor) * factor, -(-31 // factor) * factor
    padded = np.zeros((height, width), dtype=np.uint8)
    padded[:23, :31] = classes
    expected = padded.reshape(height // factor, factor, width // factor, factor).max(axis=(1, 3))
    assert np.array_equal(downsample_classes(classes, factor), expected)
