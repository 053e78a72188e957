"""Classification of nav_msgs/OccupancyGrid values into free, occupied and unknown."""

from __future__ import annotations

import numpy as np

FREE_MAX = 49
"""Highest occupancy value (0..100) still classified free: p(occupied) < 0.5."""
OCCUPIED_MIN = 65
"""Lowest occupancy value classified occupied (map_saver's occupied_thresh 0.65)."""


def known_free(occupancy: np.ndarray) -> np.ndarray:
    """Boolean mask of cells known to be free; ``occupancy`` is (H, W) int8 (-1, 0..100)."""
    return (occupancy >= 0) & (occupancy <= FREE_MAX)


def known_occupied(occupancy: np.ndarray) -> np.ndarray:
    """Boolean mask of cells known to be occupied."""
    return occupancy >= OCCUPIED_MIN


def unknown(occupancy: np.ndarray) -> np.ndarray:
    """Boolean mask of cells never observed."""
    return occupancy < 0
