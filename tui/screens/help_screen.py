"""The help screen (``?``): every key of the TUI and what it does."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from rich.table import Table
from rich.text import Text
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

from tui.widgets.map_strips import LIVE_PALETTE

if TYPE_CHECKING:
    from textual.app import ComposeResult

KEY_HELP: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    (
        "Fleet",
        (
            ("p", "pause / resume exploration"),
            ("s", "save the merged map (./fleetd-map-<time>/)"),
            ("click map", "add a task at the clicked point"),
            ("r", "reconnect to the daemon now"),
            ("q", "quit (stops an in-process daemon first)"),
            ("?", "this help"),
        ),
    ),
    (
        "Map",
        (
            ("+ / -", "zoom in / out"),
            ("c", "fit the known map (and keep it fitted)"),
            ("f", "follow the selected robot (again: stop)"),
            ("arrows", "pan (map focused, not driving)"),
            ("tab", "move focus: map, robots, tasks, events"),
        ),
    ),
    (
        "Teleop",
        (
            ("0-9", "select a robot by index (or in the robots table)"),
            ("t", "drive the selected robot by hand / give it back"),
            ("↑ / ↓", "forward / back 0.22 m/s while pressed"),
            ("← / →", "turn left / right 1.5 rad/s while pressed"),
            ("space", "stop"),
            ("esc", "leave teleop (the robot returns to autonomy)"),
        ),
    ),
)
"""Sections of ``(key, what it does)`` rows."""


HELP_NOTE = (
    "Teleop takes the robot out of exploration and task allocation until you give it back; "
    "the dead-man stops it 0.5 s (sim) after the last key press."
)


MAP_LEGEND: tuple[tuple[str, str], ...] = (
    ("occupied", "wall or obstacle"),
    ("free", "free space"),
    ("unknown", "not seen yet"),
    ("path", "a robot's planned path"),
    ("robot_goal", "a robot's current goal"),
    ("frontier_goal", "frontier goal (exploration)"),
    ("task_goal", "task goal (pending or active)"),
)
"""Map colours by pixel class name (see :data:`tui.widgets.map_strips.LIVE_PALETTE`)."""


def legend_table() -> Table:
    """The map's colours: a swatch per pixel class, and the robot labels."""
    table = Table(show_header=False, box=None, padding=(0, 2))
    table.add_column(no_wrap=True)
    table.add_column()
    table.add_row("[b]Map[/b]", "")
    for name, what in MAP_LEGEND:
        table.add_row(Text("  ██", style=LIVE_PALETTE.colour_of(name)), what)
    robot = Text("  ↑3", style=f"bold {LIVE_PALETTE.robot}")
    table.add_row(robot, "robot 3, heading north")
    table.add_row("", "orange: driven by hand; red: offline")
    table.add_row("", "not drawn while unmerged: exploring on its own map, pose in that map")
    return table


def help_table() -> Table:
    """The key reference as a Rich table."""
    table = Table(show_header=False, box=None, padding=(0, 2))
    table.add_column(style="bold cyan", no_wrap=True)
    table.add_column()
    for section, rows in KEY_HELP:
        table.add_row(f"[b]{section}[/b]", "", style="underline")
        for key, what in rows:
            table.add_row(key, what)
        table.add_row("", "")
    return table


class HelpScreen(ModalScreen[None]):
    """Dismissed with ``?``, ``esc`` or ``q``."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("escape,question_mark,q", "dismiss", "Close help"),
    ]

    def compose(self) -> ComposeResult:
        with VerticalScroll(id="help-box"):
            yield Static("fleetd — keys and map colours", id="help-title")
            with Horizontal(id="help-columns"):
                yield Static(help_table(), id="help-keys")
                yield Static(legend_table(), id="help-legend")
            yield Static(HELP_NOTE, id="help-note")
