"""Half-block pixel pairs and robot markers -> Textual strips, one per terminal row.

Each row is cut into runs of cells with the same (top, bottom) colour pair, so a row of the
map is a handful of segments rather than one per cell.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip

from tui.map_render import (
    FREE,
    FRONTIER_GOAL,
    OCCUPIED,
    PATH,
    PIXEL_CLASSES,
    ROBOT_GOAL,
    TASK_GOAL,
    UNKNOWN,
)

if TYPE_CHECKING:
    from collections.abc import Sequence

    from tui.map_overlays import RobotMarker
    from tui.map_render import HalfBlocks

UPPER_HALF_BLOCK = "▀"


CLASS_NAMES = {
    "unknown": UNKNOWN,
    "free": FREE,
    "occupied": OCCUPIED,
    "path": PATH,
    "frontier_goal": FRONTIER_GOAL,
    "task_goal": TASK_GOAL,
    "robot_goal": ROBOT_GOAL,
}
"""Pixel class by name."""


def _colours(**by_class: str) -> tuple[str, ...]:
    colours = [""] * PIXEL_CLASSES
    for name, colour in by_class.items():
        colours[CLASS_NAMES[name]] = colour
    return tuple(colours)


@dataclass(frozen=True, slots=True)
class MapPalette:
    """Colours of the pixel classes (indexed by class) and of the robot markers."""

    pixel_colours: tuple[str, ...]
    robot: str
    robot_manual: str
    robot_offline: str
    robot_selected_background: str
    _styles: dict[tuple[int, int], Style] = field(default_factory=dict, compare=False, repr=False)

    def colour_of(self, name: str) -> str:
        """The colour of the pixel class called ``name`` (e.g. ``occupied``)."""
        return self.pixel_colours[CLASS_NAMES[name]]

    def pair_style(self, top: int, bottom: int) -> Style:
        """Style of a half-block cell: ``top`` class in front, ``bottom`` behind (cached)."""
        key = (top, bottom)
        style = self._styles.get(key)
        if style is None:
            style = Style(color=self.pixel_colours[top], bgcolor=self.pixel_colours[bottom])
            self._styles[key] = style
        return style


LIVE_PALETTE = MapPalette(
    pixel_colours=_colours(
        unknown="#1c1c1c",
        free="#5a6670",
        occupied="#ffd75f",
        path="#00d7ff",
        frontier_goal="#ff5fd7",
        task_goal="#5fff5f",
        robot_goal="#0087ff",
    ),
    robot="#ffffff",
    robot_manual="#ff8700",
    robot_offline="#ff0000",
    robot_selected_background="#af0087",
)
"""Colours while connected."""

STALE_PALETTE = MapPalette(
    pixel_colours=_colours(
        unknown="#121212",
        free="#303030",
        occupied="#6c6c6c",
        path="#4e4e4e",
        frontier_goal="#4e4e4e",
        task_goal="#4e4e4e",
        robot_goal="#4e4e4e",
    ),
    robot="#8a8a8a",
    robot_manual="#8a8a8a",
    robot_offline="#8a8a8a",
    robot_selected_background="#3a3a3a",
)
"""Greyed colours while disconnected: the picture is the last known one, not live."""


def build_strips(
    blocks: HalfBlocks,
    markers: Sequence[RobotMarker],
    palette: MapPalette,
    selected: str | None = None,
) -> list[Strip]:
    """One strip per terminal row of the view.

    Parameters
    ----------
    blocks : HalfBlocks
        ``top`` and ``bottom`` pixel classes, (rows, columns) uint8.
    markers : sequence of RobotMarker
        Robot labels, drawn over the map on the cell's bottom colour.
    palette : MapPalette
        Colours.
    selected : str, optional
        Name of the selected robot: its label gets a highlight background.
    """
    rows, columns = blocks.top.shape
    pair_codes = blocks.top.astype(np.int16) * PIXEL_CLASSES + blocks.bottom
    run_starts_by_row = [set() for _ in range(rows)]
    changes_row, changes_col = np.nonzero(pair_codes[:, 1:] != pair_codes[:, :-1])
    for row, col in zip(changes_row.tolist(), (changes_col + 1).tolist(), strict=True):
        run_starts_by_row[row].add(col)
    markers_by_row: dict[int, list[RobotMarker]] = {}
    for marker in markers:
        markers_by_row.setdefault(marker.row, []).append(marker)
    strips = []
    for row in range(rows):
        strips.append(
            _row_strip(
                blocks,
                row,
                columns,
                run_starts_by_row[row],
                markers_by_row.get(row, ()),
                palette,
                selected,
            )
        )
    return strips


def _row_strip(
    blocks: HalfBlocks,
    row: int,
    columns: int,
    run_starts: set[int],
    markers: Sequence[RobotMarker],
    palette: MapPalette,
    selected: str | None,
) -> Strip:
    top = blocks.top[row]
    bottom = blocks.bottom[row]
    labels: dict[int, Segment] = {}
    for marker in sorted(markers, key=lambda marker: marker.index):
        for offset, char in enumerate(marker.text):
            column = marker.column + offset
            style = _marker_style(marker, palette, selected, int(bottom[column]))
            labels[column] = Segment(char, style)
    cuts = sorted(run_starts | set(labels) | {column + 1 for column in labels} | {0, columns})
    segments = []
    for start, stop in itertools.pairwise(cuts):
        if start in labels:
            segments.append(labels[start])
            continue
        top_class, bottom_class = int(top[start]), int(bottom[start])
        # a cell whose halves agree is a blank on the background: fewer bytes to the terminal
        text = (" " if top_class == bottom_class else UPPER_HALF_BLOCK) * (stop - start)
        segments.append(Segment(text, palette.pair_style(top_class, bottom_class)))
    return Strip(segments, columns)


def _marker_style(
    marker: RobotMarker, palette: MapPalette, selected: str | None, under_class: int
) -> Style:
    colour = palette.robot
    if not marker.online:
        colour = palette.robot_offline
    elif marker.manual:
        colour = palette.robot_manual
    background = (
        palette.robot_selected_background
        if marker.name == selected
        else palette.pixel_colours[under_class]
    )
    return Style(color=colour, bgcolor=background, bold=True)
