"""Square erosion and dilation agree with scipy.ndimage on random masks, edges included."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from fleetd.core.morphology import dilate_square, erode_square


@pytest.mark.parametrize("size", [1, 3, 5, 7])
@pytest.mark.parametrize("outside", [False, True])
def test_square_filters_match_scipy(size: int, outside: bool) -> None:
    rng = np.random.default_rng(size + 10 * outside)
    for _ in range(10):
        shape = tuple(int(n) for n in rng.integers(1, 40, size=2))
        mask = rng.random(shape) < rng.uniform(0.1, 0.9)
        cells = mask.view(np.uint8)
        eroded = ndimage.minimum_filter(cells, size=size, mode="constant", cval=int(outside))
        dilated = ndimage.maximum_filter(cells, size=size, mode="constant", cval=int(outside))
        np.testing.assert_array_equal(erode_square(mask, size, outside=outside), eroded == 1)
        np.testing.assert_array_equal(dilate_square(mask, size, outside=outside), dilated == 1)


def test_default_edges_and_bad_sizes() -> None:
    mask = np.zeros((5, 5), dtype=bool)
    mask[0, 0] = True
    # erosion assumes set cells beyond the edge, dilation clear ones: the corner survives alone
    assert erode_square(np.ones((5, 5), bool), 3).all()
    assert dilate_square(mask, 3).sum() == 4
    for size in (0, 2, -3):
        with pytest.raises(ValueError, match="odd"):
            erode_square(mask, size)
    with pytest.raises(ValueError, match="2-D"):
        dilate_square(np.zeros(4, bool), 3)
