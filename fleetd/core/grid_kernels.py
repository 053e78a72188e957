"""World-to-cell conversion for compiled kernels: :meth:`GridSpec.world_to_cell`'s twin.

Numba kernels take a grid as its array and ``origin_x, origin_y, resolution`` scalars; they call
:func:`cell_of` so the conversion has one rule in compiled code as it has in Python.
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def cell_of(x, y, origin_x, origin_y, resolution):  # pragma: no cover - compiled
    """``(row, col)`` of the cell holding world point ``(x, y)`` (m), not clipped.

    The same arithmetic as :meth:`fleetd.core.grid.GridSpec.world_to_cell`.
    """
    return (
        math.floor((y - origin_y) / resolution),
        math.floor((x - origin_x) / resolution),
    )
