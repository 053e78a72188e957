"""The view's world <-> terminal-cell mapping (REP-103: x right, y up on screen)."""

from __future__ import annotations

import numpy as np
import pytest

from tui.map_render import OCCUPIED, UNKNOWN, classify_cells, downsample_classes, view_pixels
from tui.viewport import ZOOM_LEVELS, Viewport, zoom_index_to_fit


@pytest.mark.parametrize("zoom", ZOOM_LEVELS)
def test_a_clicked_cell_maps_back_to_the_cell_holding_that_point(zoom):
    viewport = Viewport.centred_on(
        (1.3, -2.2), origin_m=(-5.0, -7.5), resolution=0.05, zoom=zoom, columns=37, rows=11
    )
    column, row = np.meshgrid(np.arange(37), np.arange(11))
    x_m, y_m = viewport.cell_centre_m(column.ravel(), row.ravel())
    back_column, back_row = viewport.world_to_cell(x_m, y_m)
    assert back_column.tolist() == column.ravel().tolist()
    assert back_row.tolist() == row.ravel().tolist()


def test_screen_right_is_plus_x_and_screen_up_is_plus_y():
    viewport = Viewport.centred_on(
        (0.0, 0.0), origin_m=(-2.0, -2.0), resolution=0.1, zoom=(1, 1), columns=10, rows=5
    )
    x_left, y_top = viewport.cell_centre_m(0, 0)
    x_right, y_bottom = viewport.cell_centre_m(9, 4)
    assert x_right > x_left
    assert y_top > y_bottom
    # ten 0.1 m pixels across, ten (two per row) down, centred on the origin
    assert float(x_left) == pytest.approx(-0.45)
    assert float(y_top) == pytest.approx(0.4)
    assert viewport.centre_m == pytest.approx((0.0, 0.0))


def test_a_cell_centre_lies_on_the_pixel_the_view_draws_for_it():
    """The point a click sends is inside the map cell drawn under the mouse."""
    cells = np.full((40, 60), -1, dtype=np.int8)
    cells[23, 17] = 100  # row 23 from the bottom, column 17
    grid_origin = (-1.0, 2.0)
    resolution = 0.05
    x_m = grid_origin[0] + (17 + 0.5) * resolution
    y_m = grid_origin[1] + (23 + 0.5) * resolution
    for zoom in ZOOM_LEVELS:
        viewport = Viewport.centred_on(
            (x_m + 0.07, y_m - 0.04),
            origin_m=grid_origin,
            resolution=resolution,
            zoom=zoom,
            columns=30,
            rows=12,
        )
        classes = downsample_classes(classify_cells(cells), viewport.cells_per_pixel)
        pixels = view_pixels(classes, viewport)
        pixel_row, pixel_col = viewport.world_to_pixel(np.array([x_m]), np.array([y_m]))
        assert pixels[pixel_row[0], pixel_col[0]] == OCCUPIED, zoom
        assert (pixels == OCCUPIED).sum() == zoom[1] ** 2  # a magnified cell is p x p pixels
        assert pixels[0, 0] == UNKNOWN


def test_the_fitted_zoom_is_the_most_magnified_that_shows_the_whole_extent():
    index = zoom_index_to_fit((10.0, 10.0), 0.05, columns=60, rows=30)
    cells_per_pixel, pixels_per_cell = ZOOM_LEVELS[index]
    pixel_m = 0.05 * cells_per_pixel / pixels_per_cell
    assert 10.0 / pixel_m <= 60
    finer_cells, finer_pixels = ZOOM_LEVELS[index - 1]
    assert 10.0 / (0.05 * finer_cells / finer_pixels) > 60
