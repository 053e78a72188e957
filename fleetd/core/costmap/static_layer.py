"""The static layer: Nav2 costs from an OccupancyGrid map (nav2_costmap_2d StaticLayer)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.costmap.values import FREE_SPACE, LETHAL_OBSTACLE, NO_INFORMATION

if TYPE_CHECKING:
    from fleetd.core.grid import GridSpec


class CostmapError(ValueError):
    """A costmap input that cannot be used: a layer setting, or a map or spec that does not fit.

    Shared by every costmap module (it lives here because the static layer is the one module
    the others already import; ``fleetd.core.costmap.layered`` re-exports it).
    """


class StaticLayer:
    """Turns OccupancyGrid values (-1 unknown, 0..100) into Nav2 costs, as Nav2's StaticLayer.

    Each int8 value is read as an unsigned byte (so -1 is 255), then: the unknown value ->
    ``NO_INFORMATION`` when ``track_unknown_space`` else ``FREE_SPACE``; ``>= lethal_threshold``
    -> ``LETHAL_OBSTACLE``; anything else ``FREE_SPACE`` when ``trinary`` else
    ``int(LETHAL_OBSTACLE * value / lethal_threshold)``. Nav2's default threshold is 100; the
    default here is 65, map_server's ``occupied_thresh`` in percent.

    Parameters
    ----------
    lethal_threshold : int
        Occupancy (1..100) from which a cell is an obstacle.
    track_unknown_space : bool
        Keep unknown cells unknown (else they are free).
    trinary : bool
        Map non-lethal known cells to free (else scale them).
    unknown_value : int
        The OccupancyGrid value meaning unknown.

    Attributes
    ----------
    cost : (H, W) uint8 or None
        Costs of the last map given to :meth:`set_map`.
    spec : GridSpec or None
        Its geometry.
    """

    def __init__(
        self,
        lethal_threshold: int = 65,
        *,
        track_unknown_space: bool = True,
        trinary: bool = True,
        unknown_value: int = -1,
    ) -> None:
        if not 1 <= lethal_threshold <= 100:
            raise CostmapError(f"lethal_threshold must be in 1..100, got {lethal_threshold!r}")
        self.lethal_threshold = int(lethal_threshold)
        self.track_unknown_space = bool(track_unknown_space)
        self.trinary = bool(trinary)
        self.unknown_value = int(unknown_value)
        self._table = self._cost_table()
        self.cost: np.ndarray | None = None
        self.spec: GridSpec | None = None

    @property
    def default_cost(self) -> int:
        """The cost of a cell no map has described yet."""
        return NO_INFORMATION if self.track_unknown_space else FREE_SPACE

    def _cost_table(self) -> np.ndarray:
        """(256,) uint8 cost for every occupancy byte."""
        values = np.arange(256)
        if self.trinary:
            table = np.full(256, FREE_SPACE, dtype=np.uint8)
        else:
            table = (LETHAL_OBSTACLE * values / self.lethal_threshold).astype(np.int64)
            table = np.minimum(table, LETHAL_OBSTACLE).astype(np.uint8)
        table[values >= self.lethal_threshold] = LETHAL_OBSTACLE
        table[self.unknown_value & 0xFF] = self.default_cost
        return table

    def interpret(self, occupancy: np.ndarray) -> np.ndarray:
        """Return the ``(H, W) uint8`` costs for an ``(H, W) int8`` occupancy grid."""
        occupancy = np.asarray(occupancy)
        if occupancy.dtype != np.int8:
            raise CostmapError(
                f"occupancy must be int8 OccupancyGrid values (-1, 0..100), got dtype "
                f"{occupancy.dtype}"
            )
        # np.take is several times faster than fancy indexing for a table lookup.
        return np.take(self._table, occupancy.view(np.uint8))

    def set_map(self, occupancy: np.ndarray, spec: GridSpec) -> None:
        """Take a new map: ``occupancy`` is ``(H, W) int8`` with ``spec.shape == (H, W)``."""
        occupancy = np.asarray(occupancy)
        if occupancy.shape != spec.shape:
            raise CostmapError(
                f"occupancy shape {occupancy.shape} does not match its spec's (height, width) "
                f"{spec.shape}"
            )
        self.cost = self.interpret(occupancy)
        self.spec = spec
