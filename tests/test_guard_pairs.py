"""The crossing guard's grid search of overlapping boxes against all pairs, on degenerate layouts."""

import numpy as np
import pytest

from smocknb.validity import _grid_box_pairs


def _all_pairs(lo, hi):
    a, b = np.triu_indices(len(lo), k=1)
    ov = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
    return set(zip(a[ov].tolist(), b[ov].tolist(), strict=True))


def _layouts():
    rng = np.random.default_rng(11)
    # collinear segments on one horizontal line: flat boxes that touch end to end
    x = np.sort(rng.uniform(0, 20, size=120))
    yield np.stack([x[:-1], np.zeros(119)], 1), np.stack([x[1:], np.zeros(119)], 1)
    # a unit grid of boxes that touch exactly at their sides and corners
    gx, gy = np.meshgrid(np.arange(12.0), np.arange(12.0), indexing="ij")
    lo = np.stack([gx.ravel(), gy.ravel()], 1)
    yield lo, lo + 1.0
    # coincident boxes and coincident points, with some long and some tiny ones
    lo = rng.uniform(0, 5, size=(200, 2))
    lo[50:80] = lo[0]
    side = rng.exponential(0.3, size=(200, 2))
    side[50:80] = side[0]
    side[80:100] = 0.0
    lo[90:100] = lo[80]
    side[:3] *= 30
    yield lo, lo + side
    # everything in one point
    yield np.ones((40, 2)), np.ones((40, 2))


@pytest.mark.parametrize("case", range(4))
def test_grid_box_pairs_equal_all_pairs_on_degenerate_boxes(case):
    lo, hi = list(_layouts())[case]
    i, j = _grid_box_pairs(lo, hi)
    got = set(zip(i.tolist(), j.tolist(), strict=True))
    assert len(got) == len(i) and np.all(i < j)  # each pair once
    assert got == _all_pairs(lo, hi)
