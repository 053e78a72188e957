"""Half-block strips: the upper pixel is the foreground, runs are merged, markers drawn on top."""

from __future__ import annotations

import numpy as np
from rich.color import Color

from tui.map_overlays import RobotMarker
from tui.map_render import FREE, OCCUPIED, UNKNOWN, HalfBlocks
from tui.widgets.map_strips import LIVE_PALETTE, STALE_PALETTE, UPPER_HALF_BLOCK, build_strips


def _colour(name: str) -> Color:
    return Color.parse(name)


def _cells(strip):
    """(char, fg, bg) per terminal cell of a strip."""
    return [
        (char, segment.style.color, segment.style.bgcolor)
        for segment in strip
        for char in segment.text
    ]


def test_each_cell_draws_its_upper_pixel_in_front_and_its_lower_pixel_behind():
    blocks = HalfBlocks(
        top=np.array([[OCCUPIED, FREE, UNKNOWN]], dtype=np.uint8),
        bottom=np.array([[FREE, UNKNOWN, UNKNOWN]], dtype=np.uint8),
    )
    [strip] = build_strips(blocks, [], LIVE_PALETTE)
    colours = LIVE_PALETTE.pixel_colours
    cells = _cells(strip)
    assert cells[0] == (UPPER_HALF_BLOCK, _colour(colours[OCCUPIED]), _colour(colours[FREE]))
    assert cells[1] == (UPPER_HALF_BLOCK, _colour(colours[FREE]), _colour(colours[UNKNOWN]))
    # both halves unknown: a blank on the unknown colour
    assert cells[2][0] == " " and cells[2][2] == _colour(colours[UNKNOWN])


def test_runs_of_equal_cells_become_one_segment_per_run():
    top = np.array([[FREE, FREE, FREE, OCCUPIED, OCCUPIED, FREE]], dtype=np.uint8)
    blocks = HalfBlocks(top=top, bottom=np.full_like(top, FREE))
    [strip] = build_strips(blocks, [], LIVE_PALETTE)
    assert [segment.text for segment in strip] == ["   ", UPPER_HALF_BLOCK * 2, " "]
    assert strip.cell_length == 6


def test_a_marker_replaces_its_cells_and_keeps_the_map_colour_behind_it():
    top = np.full((2, 6), FREE, dtype=np.uint8)
    bottom = top.copy()
    bottom[1, 2] = OCCUPIED
    marker = RobotMarker(2, 1, "↑1", 1, "bot1", manual=False, online=True)
    strips = build_strips(HalfBlocks(top, bottom), [marker], LIVE_PALETTE)
    cells = _cells(strips[1])
    assert "".join(char for char, _, _ in cells) == "  ↑1  "
    assert cells[2][1] == _colour(LIVE_PALETTE.robot)
    assert cells[2][2] == _colour(LIVE_PALETTE.pixel_colours[OCCUPIED])
    assert cells[3][2] == _colour(LIVE_PALETTE.pixel_colours[FREE])
    assert all(strip.cell_length == 6 for strip in strips)


def test_the_selected_robot_is_highlighted_and_a_manual_one_has_its_own_colour():
    top = np.full((1, 4), FREE, dtype=np.uint8)
    marker = RobotMarker(0, 0, "→0", 0, "bot0", manual=True, online=True)
    [strip] = build_strips(HalfBlocks(top, top.copy()), [marker], LIVE_PALETTE, selected="bot0")
    char, fg, bg = _cells(strip)[0]
    assert (char, fg, bg) == (
        "→",
        _colour(LIVE_PALETTE.robot_manual),
        _colour(LIVE_PALETTE.robot_selected_background),
    )


def test_the_stale_palette_greys_out_every_class():
    live = set(LIVE_PALETTE.pixel_colours)
    assert not live & set(STALE_PALETTE.pixel_colours)
    for colour in STALE_PALETTE.pixel_colours:
        red, green, blue = _colour(colour).get_truecolor()
        assert red == green == blue  # grey: nothing looks live
