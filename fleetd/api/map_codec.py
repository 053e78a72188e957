"""The merged map on the wire: int8 OccupancyGrid cells, zlib-compressed, base64 in JSON."""

from __future__ import annotations

import base64
import zlib
from typing import TYPE_CHECKING, Any

import numpy as np

from fleetd.core.grid import GridSpec

if TYPE_CHECKING:
    from collections.abc import Mapping

ENCODING = "int8-zlib-base64"


def encode_map(occupancy: np.ndarray, spec: GridSpec, version: int) -> dict[str, Any]:
    """The ``map.get`` object of a grid.

    Parameters
    ----------
    occupancy : (H, W) int8
        OccupancyGrid values (-1 unknown, 0..100), row 0 at ``spec``'s origin y.
    spec : GridSpec
        Resolution and origin of the grid.
    version : int
        The map's version (it grows with every map update).
    """
    cells = np.ascontiguousarray(occupancy, dtype=np.int8)
    return {
        "version": version,
        "width": int(cells.shape[1]),
        "height": int(cells.shape[0]),
        "resolution": spec.resolution,
        "origin": [spec.origin_x, spec.origin_y],
        "encoding": ENCODING,
        "data": base64.b64encode(zlib.compress(cells.tobytes(), 1)).decode("ascii"),
    }


def decode_map(message: Mapping[str, Any]) -> tuple[np.ndarray, GridSpec]:
    """The grid and its spec from a ``map.get`` object.

    Raises
    ------
    ValueError
        An unknown encoding, or data that does not hold ``width * height`` cells.
    """
    if message.get("encoding") != ENCODING:
        raise ValueError(f"map encoding {message.get('encoding')!r} is not {ENCODING!r}")
    width, height = int(message["width"]), int(message["height"])
    raw = zlib.decompress(base64.b64decode(message["data"]))
    if len(raw) != width * height:
        raise ValueError(f"map data holds {len(raw)} cells, not {width} x {height}")
    cells = np.frombuffer(raw, dtype=np.int8).reshape(height, width)
    origin_x, origin_y = message["origin"]
    return cells, GridSpec(float(message["resolution"]), origin_x, origin_y, width, height)
