"""The merged map with robots, paths and goals: zoom, pan, follow a robot, click to add a task."""

from __future__ import annotations

from typing import TYPE_CHECKING, ClassVar

from rich.segment import Segment
from rich.style import Style
from textual.binding import Binding, BindingType
from textual.geometry import Region
from textual.strip import Strip
from textual.widget import Widget

from tui.map_overlays import Overlays, on_merged_map, paint_overlays, robot_markers
from tui.map_render import (
    CellBox,
    classify_cells,
    downsample_classes,
    half_block_pairs,
    known_box,
    view_pixels,
)
from tui.messages import MapClicked
from tui.viewport import ZOOM_LEVELS, Viewport, zoom_index_to_fit
from tui.widgets.map_strips import LIVE_PALETTE, STALE_PALETTE, build_strips

if TYPE_CHECKING:
    import numpy as np
    from textual import events

    from tui.map_data import MapGrid


class MapView(Widget, can_focus=True):
    """Draws the last map and snapshot; re-renders only when the map, view or overlays change."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("left", "pan(-1, 0)", "Pan", show=False),
        Binding("right", "pan(1, 0)", "Pan", show=False),
        Binding("up", "pan(0, 1)", "Pan", show=False),
        Binding("down", "pan(0, -1)", "Pan", show=False),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.grid: MapGrid | None = None
        self.overlays = Overlays()
        self.viewport: Viewport | None = None
        self.zoom_index: int | None = None
        self.centre_m: tuple[float, float] | None = None
        self.following: str | None = None
        self.auto_fit = True
        """Zoom and centre follow the known part of the map until the user zooms or pans."""
        self._known_bounds_m: tuple[float, float, float, float] | None = None
        self.selected: str | None = None
        self.stale = False
        self.render_count = 0
        """How often the picture changed and was repainted (in part or whole)."""
        self._cell_classes: np.ndarray | None = None
        self._scaled: tuple[tuple[int, int], np.ndarray] | None = None
        self._strips: list[Strip] = []
        self._render_key: tuple[object, ...] | None = None
        self._render_scheduled = False

    # -- inputs -----------------------------------------------------------------------------

    def show_map(self, grid: MapGrid) -> None:
        """Draw ``grid`` from now on (while auto-fitting, the view fits its known part)."""
        if self.grid is not None and grid.version == self.grid.version:
            return
        self.grid = grid
        self._cell_classes = classify_cells(grid.cells)
        self._scaled = None
        box = known_box(self._cell_classes)
        self._known_bounds_m = None if box is None else grid.box_bounds_m(box)
        self._redraw()

    def show_overlays(self, overlays: Overlays) -> None:
        """Draw the robots, paths and goals of the latest snapshot."""
        if overlays == self.overlays:
            return
        self.overlays = overlays
        self._follow_target()
        self._redraw()

    def select(self, name: str | None) -> None:
        """Highlight the robot called ``name`` (None: no robot)."""
        self.selected = name
        self._redraw()

    def set_stale(self, stale: bool) -> None:
        """Grey the picture out while the daemon is away (it is the last known one)."""
        self.stale = stale
        self._update_titles()
        self._redraw()

    def follow(self, name: str | None) -> None:
        """Keep the robot called ``name`` in the middle of the view (None: stop following)."""
        self._take_over_view()
        self.following = name
        self._follow_target()
        self._update_titles()
        self._redraw()

    # -- actions ----------------------------------------------------------------------------

    def action_pan(self, right: int, up: int) -> None:
        """Move the view a quarter of its size (stops following)."""
        if self.viewport is None:
            return
        self._take_over_view()
        self.following = None
        pixel_m = self.viewport.pixel_m
        x_m, y_m = self.viewport.centre_m
        step_x = max(1, self.viewport.columns // 4) * pixel_m
        step_y = max(1, self.viewport.pixel_rows // 4) * pixel_m
        self.centre_m = (x_m + right * step_x, y_m + up * step_y)
        self._update_titles()
        self._redraw()

    def zoom(self, steps: int) -> None:
        """Zoom in (``steps`` < 0: fewer cells per pixel) or out, keeping the centre."""
        if self.zoom_index is None:
            return
        self._take_over_view()
        self.zoom_index = min(max(self.zoom_index + steps, 0), len(ZOOM_LEVELS) - 1)
        self._update_titles()
        self._redraw()

    def fit(self) -> None:
        """Fit the known part of the map, now and as it grows (stops following)."""
        self.following = None
        self.auto_fit = True
        self._update_titles()
        self._redraw()

    def _take_over_view(self) -> None:
        """The user steers the view: keep its current zoom and centre from now on."""
        if self.auto_fit and self.viewport is not None:
            self.centre_m = self.viewport.centre_m
        self.auto_fit = False

    # -- rendering --------------------------------------------------------------------------

    def on_mount(self) -> None:
        self._update_titles()

    def on_resize(self) -> None:
        self._redraw()

    def on_click(self, event: events.Click) -> None:
        offset = event.get_content_offset(self)
        if offset is None or self.viewport is None or self.grid is None:
            return
        x_m, y_m = self.viewport.cell_centre_m(offset.x, offset.y)
        self.post_message(MapClicked(float(x_m), float(y_m), offset.x, offset.y))

    def render_line(self, y: int) -> Strip:
        if y < len(self._strips):
            return self._strips[y]
        width = self.size.width
        if self.grid is None and y == self.size.height // 2:
            text = "waiting for the map…"[:width]
            pad = (width - len(text)) // 2
            return Strip([Segment(" " * pad + text + " " * (width - pad - len(text)), Style())])
        return Strip.blank(width)

    def _follow_target(self) -> None:
        if self.following is None:
            return
        for robot in self.overlays.robots:
            if robot["name"] == self.following and on_merged_map(robot):
                self.centre_m = (robot["pose"]["x"], robot["pose"]["y"])
                return

    def _current_viewport(self) -> Viewport | None:
        columns, rows = self.size.width, self.size.height
        if self.grid is None or columns <= 0 or rows <= 0:
            return None
        grid = self.grid
        if self.auto_fit or self.zoom_index is None:
            self._fit_known(grid, columns, rows)
        return Viewport.centred_on(
            self.centre_m or grid.centre_m,
            origin_m=(grid.origin_x, grid.origin_y),
            resolution=grid.resolution,
            zoom=ZOOM_LEVELS[self.zoom_index],
            columns=columns,
            rows=rows,
        )

    def _fit_known(self, grid: MapGrid, columns: int, rows: int) -> None:
        x_min, y_min, x_max, y_max = self._known_bounds_m or grid.box_bounds_m(
            CellBox(0, grid.height, 0, grid.width)
        )
        margin_m = 2 * grid.resolution
        extent_m = (x_max - x_min + 2 * margin_m, y_max - y_min + 2 * margin_m)
        zoom_index = zoom_index_to_fit(extent_m, grid.resolution, columns, rows)
        if zoom_index != self.zoom_index:
            self.zoom_index = zoom_index
            self._update_titles()
        self.centre_m = (0.5 * (x_min + x_max), 0.5 * (y_min + y_max))

    def _redraw(self) -> None:
        """Move the view now; build the picture once the messages queued now are handled.

        A snapshot and a map arriving together are drawn once, not twice.
        """
        self.viewport = self._current_viewport()
        if not self._render_scheduled:
            self._render_scheduled = True
            self.call_later(self._render)

    def _render(self) -> None:
        self._render_scheduled = False
        viewport = self.viewport
        if viewport is None or self.grid is None or self._cell_classes is None:
            return
        key = (self.grid.version, viewport, self.overlays, self.selected, self.stale)
        if key == self._render_key:
            return
        self._render_key = key
        pixels = view_pixels(self._scaled_classes(viewport), viewport)
        pixels = paint_overlays(pixels, self.overlays, viewport)
        markers = robot_markers(self.overlays.robots, viewport)
        palette = STALE_PALETTE if self.stale else LIVE_PALETTE
        strips = build_strips(half_block_pairs(pixels), markers, palette, self.selected)
        previous, self._strips = self._strips, strips
        widths = {strip.cell_length for strip in previous} | {s.cell_length for s in strips}
        if len(previous) != len(strips) or len(widths) > 1:
            self.render_count += 1
            self.refresh()
            return
        # repaint only the rows that changed: most snapshots move a robot by a row or two
        changed = [
            Region(0, row, strip.cell_length, 1)
            for row, (strip, old) in enumerate(zip(strips, previous, strict=True))
            if strip != old
        ]
        if changed:
            self.render_count += 1
            self.refresh(*changed)

    def _scaled_classes(self, viewport: Viewport) -> np.ndarray:
        """The map's classes at the view's cells-per-pixel, cached until the map or zoom change."""
        assert self._cell_classes is not None
        if self._scaled is None or self._scaled[0] != viewport.zoom:
            scaled = downsample_classes(self._cell_classes, viewport.cells_per_pixel)
            self._scaled = (viewport.zoom, scaled)
        return self._scaled[1]

    def _update_titles(self) -> None:
        if self.zoom_index is None:
            scale = ""
        else:
            cells_per_pixel, pixels_per_cell = ZOOM_LEVELS[self.zoom_index]
            if pixels_per_cell == 1:
                scale = f"{cells_per_pixel} cells/px"
            else:
                scale = f"{pixels_per_cell} px/cell"
        title = "map · STALE (disconnected)" if self.stale else "map"
        if self.following:
            title += f" · following {self.following}"
        self.border_title = title
        self.border_subtitle = f"{scale} · fit" if self.auto_fit else scale
