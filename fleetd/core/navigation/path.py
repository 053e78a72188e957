"""Polyline helpers shared by the controller, the navigator and the metrics."""

from __future__ import annotations

import numpy as np


def polyline_length(points_xy: np.ndarray) -> float:
    """Total length (m) of a (N, 2) polyline; 0 for fewer than two points."""
    if len(points_xy) < 2:
        return 0.0
    return float(np.hypot(*np.diff(points_xy, axis=0).T).sum())


def cumulative_length(points_xy: np.ndarray) -> np.ndarray:
    """(N,) float64 arc length (m) from the first point to each point of a polyline."""
    if len(points_xy) == 0:
        return np.zeros(0)
    steps = np.hypot(*np.diff(points_xy, axis=0).T) if len(points_xy) > 1 else np.zeros(0)
    return np.concatenate(([0.0], np.cumsum(steps)))


def resample_polyline(points_xy: np.ndarray, spacing_m: float) -> np.ndarray:
    """Resample a polyline at (about) even arc-length spacing, keeping both ends.

    Parameters
    ----------
    points_xy : (N, 2) float64, m
        The polyline.
    spacing_m : float
        Target distance between consecutive output points, m.

    Returns
    -------
    (M, 2) float64, m
    """
    if len(points_xy) < 2:
        return points_xy.copy()
    arc = cumulative_length(points_xy)
    keep = np.concatenate(([True], np.diff(arc) > 1e-9))
    arc, points_xy = arc[keep], points_xy[keep]
    if len(points_xy) < 2:
        return points_xy.copy()
    count = max(2, int(np.ceil(arc[-1] / spacing_m)) + 1)
    samples = np.linspace(0.0, arc[-1], count)
    return np.column_stack(
        (np.interp(samples, arc, points_xy[:, 0]), np.interp(samples, arc, points_xy[:, 1]))
    )
