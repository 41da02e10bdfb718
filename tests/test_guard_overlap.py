"""The final check's overlap area: its separating-axis prefilter drops only pairs that share no area."""

import numpy as np

from smocknb.validity import _clip_area, _separated, overlap_area, signed_areas


def _ccw(B):
    sa = (B[:, 1, 0] - B[:, 0, 0]) * (B[:, 2, 1] - B[:, 0, 1]) - (B[:, 2, 0] - B[:, 0, 0]) * (B[:, 1, 1] - B[:, 0, 1])
    return np.where((sa < 0)[:, None, None], B[:, ::-1], B)


def test_separated_pairs_share_no_area_and_overlapping_ones_are_kept():
    rng = np.random.default_rng(4)
    A = rng.uniform(0, 3, size=(4000, 3, 2))
    B = rng.uniform(0, 3, size=(4000, 3, 2))
    # degenerate pairs: identical, sharing an edge (both sides), touching at a corner, collinear corners
    a0 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    extra_a = [a0, a0, a0, a0, np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])]
    extra_b = [a0, np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]), np.array([[1.0, 0.0], [0.0, 1.0], [0.2, 0.2]]),
               np.array([[1.0, 0.0], [2.0, 0.0], [1.5, 1.0]]), np.array([[0.5, 0.0], [1.5, 0.0], [1.0, 1.0]])]
    A = np.concatenate([A, extra_a])
    B = np.concatenate([B, extra_b])
    sep = _separated(A, B)
    area = _clip_area(A, _ccw(B))
    assert np.all(area[sep] < 1e-12)  # a separated pair has no common area
    assert np.all(~sep[area > 1e-12])  # every pair with common area is kept
    assert sep.any() and (~sep).any()
    assert list(sep[-5:]) == [False, True, False, True, True]


def test_overlap_area_equals_the_clipped_sum_over_all_pairs():
    rng = np.random.default_rng(7)
    n = 6
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    Y = np.stack([x.ravel(), y.ravel()], axis=1) + rng.normal(scale=0.05, size=((n + 1) ** 2, 2))
    vid = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = vid[:-1, :-1].ravel(), vid[1:, :-1].ravel(), vid[1:, 1:].ravel(), vid[:-1, 1:].ravel()
    T = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    Y[vid[3, 3]] += [1.6, 1.3]  # a fold: faces around it cover the fabric twice
    i, j = np.triu_indices(len(T), k=1)
    area = _clip_area(Y[T[i]], _ccw(Y[T[j]]))
    tol = 1e-9 * float(np.median(np.abs(signed_areas(Y, T))))
    want = float(area[area > tol].sum())
    assert want > 0
    assert abs(overlap_area(Y, T) - want) < 1e-12
