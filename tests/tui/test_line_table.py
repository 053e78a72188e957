"""The Line API table's cells: fixed widths, cut with an ellipsis, styles kept."""

from __future__ import annotations

from rich.style import Style
from rich.text import Text

from tui.widgets.line_table import cell_segment, row_strip


def test_a_cell_is_padded_to_its_width_with_a_space_either_side():
    assert cell_segment("bot1", 6).text == " bot1   "


def test_a_long_cell_is_cut_with_an_ellipsis():
    assert cell_segment("succeeded", 5).text == " succ… "


def test_a_text_cell_keeps_its_style():
    segment = cell_segment(Text("failed", style="bold red"), 8)
    assert segment.style == Style.parse("bold red")
    assert segment.text == " failed   "


def test_a_row_is_as_wide_as_its_columns():
    strip = row_strip(["1", Text("x"), "a long value"], [2, 3, 4])
    assert strip.cell_length == (2 + 3 + 4) + 2 * 3
    assert "".join(segment.text for segment in strip) == " 1   x    a l… "
