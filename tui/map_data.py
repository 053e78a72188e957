"""The daemon's map object decoded into an int8 occupancy grid (row 0 at the bottom)."""

from __future__ import annotations

import binascii
import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from fleetd.api import map_codec

if TYPE_CHECKING:
    from collections.abc import Mapping

    import numpy as np

    from tui.map_render import CellBox


class MapFormatError(ValueError):
    """A map object the TUI cannot decode: names the field that was wrong."""


@dataclass(frozen=True, slots=True, eq=False)
class MapGrid:
    """One version of the merged map.

    Attributes
    ----------
    version : int
        The daemon's map version (``status.map_version``).
    cells : (H, W) int8
        nav_msgs/OccupancyGrid values: -1 unknown, 0..100 occupancy; ``cells[0]`` is the
        bottom row (at ``origin_y``), ``cells[:, 0]`` the left column (at ``origin_x``).
    resolution : float
        m/cell.
    origin_x, origin_y : float
        Shared-frame position of the grid's lower-left corner, m.
    """

    version: int
    cells: np.ndarray
    resolution: float
    origin_x: float
    origin_y: float

    @property
    def height(self) -> int:
        """Rows of cells."""
        return int(self.cells.shape[0])

    @property
    def width(self) -> int:
        """Columns of cells."""
        return int(self.cells.shape[1])

    def box_bounds_m(self, box: CellBox) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of a box of cells, m."""
        return (
            self.origin_x + box.col_start * self.resolution,
            self.origin_y + box.row_start * self.resolution,
            self.origin_x + box.col_stop * self.resolution,
            self.origin_y + box.row_stop * self.resolution,
        )

    @property
    def centre_m(self) -> tuple[float, float]:
        """The shared-frame point at the middle of the grid, m."""
        return (
            self.origin_x + 0.5 * self.width * self.resolution,
            self.origin_y + 0.5 * self.height * self.resolution,
        )


def decode_map(payload: Mapping[str, Any]) -> MapGrid:
    """The map object of ``map.get`` as a :class:`MapGrid` (decoded by :mod:`fleetd.api.map_codec`).

    Raises
    ------
    MapFormatError
        Unknown encoding, bad base64/zlib data, a missing field, or a cell count that is
        not width x height.
    """
    try:
        cells, spec = map_codec.decode_map(payload)
        version = int(payload["version"])
    except KeyError as error:
        raise MapFormatError(f"map object has no {error.args[0]!r} field") from None
    except (ValueError, TypeError, binascii.Error, zlib.error) as error:
        raise MapFormatError(f"unreadable map object: {error}") from None
    return MapGrid(version, cells, spec.resolution, float(spec.origin_x), float(spec.origin_y))
