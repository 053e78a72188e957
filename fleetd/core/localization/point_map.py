"""A voxel-filtered point map: the scan matcher's reference, at sub-cell precision.

An occupancy grid quantises walls to its cells (5 cm); matching against cell centres leaves
the matcher a fraction of a degree of noise per scan, which a robot exploring new ground
integrates into drift. The point map keeps the laser returns themselves instead: each voxel
holds the mean of the returns that fell into it, so a wall is a dense, straight row of points
whose normals PLICP can trust.
"""

from __future__ import annotations

import numpy as np

_GROW = 1.5


class PointMap:
    """Returns in the map frame, one averaged point per voxel.

    Parameters
    ----------
    voxel_m : float
        Voxel edge, m.
    """

    def __init__(self, voxel_m: float = 0.025) -> None:
        if voxel_m <= 0.0:
            raise ValueError(f"voxel_m must be > 0, got {voxel_m}")
        self.voxel_m = voxel_m
        self._index: dict[int, int] = {}
        self._sums = np.zeros((1024, 2))
        self._counts = np.zeros(1024)
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def add(self, points: np.ndarray) -> None:
        """Fold ``(N, 2)`` map-frame points into their voxels."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if len(points) == 0:
            return
        cells = np.floor(points / self.voxel_m).astype(np.int64)
        keys = (cells[:, 0] << 32) ^ (cells[:, 1] & 0xFFFFFFFF)
        unique, inverse = np.unique(keys, return_inverse=True)
        slots = np.empty(len(unique), dtype=np.int64)
        index = self._index
        for position, key in enumerate(unique.tolist()):
            slot = index.get(key)
            if slot is None:
                slot = index[key] = self._claim()
            slots[position] = slot
        np.add.at(self._sums, slots[inverse], points)
        np.add.at(self._counts, slots[inverse], 1.0)

    def _claim(self) -> int:
        """The next free slot, growing the arrays when full."""
        if self._size == len(self._counts):
            capacity = int(len(self._counts) * _GROW) + 1
            self._sums = np.resize(self._sums, (capacity, 2))
            self._counts = np.resize(self._counts, capacity)
            self._sums[self._size :] = 0.0
            self._counts[self._size :] = 0.0
        self._size += 1
        return self._size - 1

    def points(self) -> np.ndarray:
        """``(M, 2)`` voxel means."""
        size = self._size
        return self._sums[:size] / self._counts[:size, None]

    def near(self, x: float, y: float, reach_m: float) -> np.ndarray:
        """The voxel means within a square of half-width ``reach_m`` around ``(x, y)``."""
        points = self.points()
        inside = (np.abs(points[:, 0] - x) <= reach_m) & (np.abs(points[:, 1] - y) <= reach_m)
        return points[inside]
