"""Decoding the daemon's map object (int8-zlib-base64, row 0 at the bottom)."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.api.map_codec import encode_map
from fleetd.core.grid import GridSpec
from tui.map_data import MapFormatError, decode_map


def _payload(cells: np.ndarray, version: int = 7) -> dict:
    spec = GridSpec(0.05, -1.5, 2.0, cells.shape[1], cells.shape[0])
    return encode_map(cells, spec, version)


def test_a_map_object_decodes_to_its_cells_origin_and_version():
    cells = np.arange(-1, 11, dtype=np.int8).reshape(3, 4)
    grid = decode_map(_payload(cells))
    assert np.array_equal(grid.cells, cells)
    assert (grid.version, grid.width, grid.height) == (7, 4, 3)
    assert (grid.origin_x, grid.origin_y, grid.resolution) == (-1.5, 2.0, 0.05)
    assert grid.centre_m == pytest.approx((-1.5 + 0.1, 2.0 + 0.075))


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"encoding": "png"}, "encoding"),
        ({"width": 5}, "cells"),
        ({"data": "not base64!"}, "unreadable"),
    ],
)
def test_a_broken_map_object_is_refused_with_what_was_wrong(change, words):
    payload = {**_payload(np.zeros((3, 4), dtype=np.int8)), **change}
    with pytest.raises(MapFormatError, match=words):
        decode_map(payload)


def test_a_map_object_without_a_version_is_refused():
    payload = _payload(np.zeros((2, 2), dtype=np.int8))
    del payload["version"]
    with pytest.raises(MapFormatError, match="version"):
        decode_map(payload)
