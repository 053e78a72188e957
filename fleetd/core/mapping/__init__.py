"""Occupancy mapping from laser scans: exact grid ray traversal and the log-odds map."""

from __future__ import annotations

from fleetd.core.mapping.logodds_map import LogOddsMap
from fleetd.core.mapping.raytrace import (
    BeamCells,
    BeamMasks,
    CellWindow,
    ScanError,
    ScanRays,
    beam_cells,
    beam_masks,
    scan_rays,
    traverse,
)

__all__ = [
    "BeamCells",
    "BeamMasks",
    "CellWindow",
    "LogOddsMap",
    "ScanError",
    "ScanRays",
    "beam_cells",
    "beam_masks",
    "scan_rays",
    "traverse",
]
