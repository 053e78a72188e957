"""A small, fast table on Textual's Line API: rows synced in place by key, one strip per row.

DataTable re-renders every cell through Rich whenever any cell changes; at five snapshots a
second that alone cost the simulation several percent of its speed. This table keeps one
pre-built strip per row and rebuilds only the rows whose cells changed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual.binding import Binding, BindingType
from textual.geometry import Region, Size
from textual.message import Message
from textual.scroll_view import ScrollView
from textual.strip import Strip

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence

    from textual import events

Cell = str | Text
"""A cell: plain text, or a Text whose (whole-cell) style is used."""

_HEADER_STYLE = Style(bold=True, color="#d0d0d0", bgcolor="#303a46")
_ZEBRA_STYLE = Style(bgcolor="#1e242b")
_CURSOR_STYLE = Style(bgcolor="#0f4c81")
_STALE_STYLE = Style(dim=True, color="#8a8a8a")


def cell_segment(cell: Cell, width: int) -> Segment:
    """One cell, cut or padded to ``width`` characters, with a space either side."""
    if isinstance(cell, Text):
        text, style = cell.plain, cell.style
        style = Style.parse(style) if isinstance(style, str) else style
    else:
        text, style = cell, Style()
    if len(text) > width:
        text = text[: max(width - 1, 0)] + "…"
    return Segment(f" {text:<{width}} ", style)


def row_strip(cells: Sequence[Cell], widths: Sequence[int]) -> Strip:
    """The strip of one row."""
    segments = [cell_segment(cell, width) for cell, width in zip(cells, widths, strict=True)]
    return Strip(segments, sum(widths) + 2 * len(widths))


class LineTable(ScrollView, can_focus=True):
    """Subclasses name their columns in ``COLUMNS`` as ``(key, label, width)``."""

    COLUMNS: ClassVar[tuple[tuple[str, str, int], ...]] = ()
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("up", "cursor(-1)", "Up", show=False),
        Binding("down", "cursor(1)", "Down", show=False),
        Binding("home", "cursor_to(0)", "First", show=False),
        Binding("end", "cursor_to(-1)", "Last", show=False),
    ]

    @dataclass
    class Highlighted(Message):
        """The cursor moved to the row with ``key``."""

        table: LineTable
        key: str

        @property
        def control(self) -> LineTable:
            return self.table

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self._widths = [width for _, _, width in self.COLUMNS]
        self._header = row_strip([label for _, label, _ in self.COLUMNS], self._widths)
        self._keys: list[str] = []
        self._cells: dict[str, tuple[Cell, ...]] = {}
        self._strips: dict[str, Strip] = {}
        self.cursor_row = 0
        self.rebuilt_rows = 0
        """Row strips built so far (unchanged rows are not rebuilt)."""

    # -- data -------------------------------------------------------------------------------

    @property
    def row_count(self) -> int:
        """Rows of data (the header not counted)."""
        return len(self._keys)

    @property
    def highlighted_key(self) -> str | None:
        """The key of the row under the cursor."""
        return self._keys[self.cursor_row] if self._keys else None

    def get_row(self, key: str) -> tuple[Cell, ...]:
        """The cells of the row with ``key``."""
        return self._cells[key]

    def sync_rows(self, rows: Mapping[str, Sequence[Cell]]) -> None:
        """Show ``rows`` (key -> cells) in their order; only changed rows are rebuilt."""
        highlighted = self.highlighted_key
        keys = list(rows)
        for key in set(self._keys) - set(rows):
            del self._cells[key], self._strips[key]
        changed_rows = []
        for index, (key, cells) in enumerate(rows.items()):
            cells = tuple(cells)
            if self._cells.get(key) != cells:
                self._cells[key] = cells
                self._strips[key] = row_strip(cells, self._widths)
                self.rebuilt_rows += 1
                changed_rows.append(index)
        if keys != self._keys:
            self._keys = keys
            self.virtual_size = Size(self._header.cell_length, len(keys) + 1)
            if highlighted in rows:
                self.cursor_row = keys.index(highlighted)
            self.cursor_row = min(self.cursor_row, max(len(keys) - 1, 0))
            if self.highlighted_key != highlighted and self.highlighted_key is not None:
                self.post_message(self.Highlighted(self, self.highlighted_key))
            self.refresh()
        elif changed_rows:
            # only the changed rows that are on screen: the rest of the table stays cached
            top = self.scroll_offset.y
            width = self.size.width
            self.refresh(
                *(Region(0, 1 + index - top, width, 1) for index in changed_rows if index >= top)
            )

    # -- cursor -----------------------------------------------------------------------------

    def move_cursor(self, row: int) -> None:
        """Put the cursor on data row ``row`` (clamped) and say so."""
        if not self._keys:
            return
        self.cursor_row = min(max(row, 0), len(self._keys) - 1)
        self.scroll_to_region_of_row(self.cursor_row)
        self.refresh()
        self.post_message(self.Highlighted(self, self._keys[self.cursor_row]))

    def scroll_to_region_of_row(self, row: int) -> None:
        """Scroll so that data row ``row`` is visible under the header."""
        visible_rows = max(self.size.height - 1, 1)
        if row < self.scroll_offset.y:
            self.scroll_to(y=row, animate=False)
        elif row >= self.scroll_offset.y + visible_rows:
            self.scroll_to(y=row - visible_rows + 1, animate=False)

    def action_cursor(self, step: int) -> None:
        self.move_cursor(self.cursor_row + step)

    def action_cursor_to(self, row: int) -> None:
        self.move_cursor(row if row >= 0 else len(self._keys) - 1)

    def on_click(self, event: events.Click) -> None:
        offset = event.get_content_offset(self)
        if offset is None or offset.y == 0:
            return
        self.move_cursor(offset.y - 1 + self.scroll_offset.y)

    # -- rendering --------------------------------------------------------------------------

    def render_line(self, y: int) -> Strip:
        scroll_x, scroll_y = self.scroll_offset
        width = self.size.width
        if y == 0:
            strip = self._header.apply_style(_HEADER_STYLE)
        else:
            row = y - 1 + scroll_y
            if row >= len(self._keys):
                return Strip.blank(width)
            strip = self._strips[self._keys[row]]
            if row == self.cursor_row:
                strip = strip.apply_style(_CURSOR_STYLE)
            elif row % 2:
                strip = strip.apply_style(_ZEBRA_STYLE)
        if self.has_class("-stale"):  # the last known rows, not live ones: grey over all colours
            segments = Segment.apply_style(list(strip), post_style=_STALE_STYLE)
            strip = Strip(segments, strip.cell_length)
        return strip.crop(scroll_x, scroll_x + width).extend_cell_length(width)
