"""Triangle meshes of axis-aligned wall boxes, for one static collision body."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fleetd.core.grid import GridSpec

# corners 0..3 at the floor (x0y0, x1y0, x1y1, x0y1), 4..7 above them; two triangles a face,
# wound counter-clockwise seen from outside
_FACES = np.array(
    [
        [0, 1, 5, 0, 5, 4],
        [1, 2, 6, 1, 6, 5],
        [2, 3, 7, 2, 7, 6],
        [3, 0, 4, 3, 4, 7],
        [4, 5, 6, 4, 6, 7],
        [0, 3, 2, 0, 2, 1],
    ]
).reshape(-1)


def box_mesh(boxes: np.ndarray, spec: GridSpec, height_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangle indices of a set of boxes standing on the floor.

    Parameters
    ----------
    boxes : (K, 4) int
        Half-open cell rectangles ``[row0, col0, row1, col1)``.
    spec : GridSpec
        Geometry of the grid the rectangles index.
    height_m : float
        Wall height, m.

    Returns
    -------
    vertices : (8 K, 3) float64, m
    indices : (36 K,) int32
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 4)
    x0 = spec.origin_x + boxes[:, 1] * spec.resolution
    x1 = spec.origin_x + boxes[:, 3] * spec.resolution
    y0 = spec.origin_y + boxes[:, 0] * spec.resolution
    y1 = spec.origin_y + boxes[:, 2] * spec.resolution
    xs = np.stack((x0, x1, x1, x0), axis=1)
    ys = np.stack((y0, y0, y1, y1), axis=1)
    floor = np.stack((xs, ys, np.zeros_like(xs)), axis=2)
    top = floor.copy()
    top[:, :, 2] = height_m
    vertices = np.concatenate((floor, top), axis=1).reshape(-1, 3)
    offsets = (np.arange(len(boxes)) * 8)[:, None]
    indices = (offsets + _FACES[None, :]).reshape(-1).astype(np.int32)
    return vertices, indices
