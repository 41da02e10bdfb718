"""The injectivity barrier's full search (a grid of the vertices against the segments' boxes) against
vectorised brute force: the same pairs, on random and degenerate layouts."""

import numpy as np
import pytest
from lattice_fabric import lattice_fabric

from smocknb.geometry.barrier import InjectivityBarrier, point_box_pairs, point_segment_distance


def _all_point_box_pairs(P, lo, hi):
    v, s = (x.ravel() for x in np.meshgrid(np.arange(len(P)), np.arange(len(lo)), indexing="ij"))
    inside = np.all((lo[s] <= P[v]) & (P[v] <= hi[s]), axis=1)
    return set(zip(v[inside].tolist(), s[inside].tolist(), strict=True))


def _boxes(case):
    rng = np.random.default_rng(case)
    if case == 0:  # scattered points and boxes of many sizes, a few long ones
        P = rng.uniform(0, 10, size=(300, 2))
        lo = rng.uniform(-1, 10, size=(250, 2))
        side = rng.exponential(0.4, size=(250, 2))
        side[:4] *= 25
        return P, lo, lo + side
    if case == 1:  # a lattice's points on the boxes' corners and sides (closed boxes: they count)
        g = np.stack([x.ravel() for x in np.meshgrid(np.arange(9.0), np.arange(9.0), indexing="ij")], 1)
        return g, g[:40], g[:40] + 1.0
    if case == 2:  # coincident points, flat and point-like boxes
        P = np.repeat(rng.uniform(0, 3, size=(20, 2)), 5, axis=0)
        lo = np.concatenate([P[::7], rng.uniform(0, 3, size=(30, 2))])
        hi = lo.copy()
        hi[15:, 0] += rng.uniform(0, 2, size=len(lo) - 15)
        return P, lo, hi
    if case == 3:  # boxes far from every point
        return rng.uniform(0, 1, size=(50, 2)), rng.uniform(5, 6, size=(20, 2)), rng.uniform(6, 7, size=(20, 2))
    # everything in one point
    return np.ones((30, 2)), np.ones((10, 2)), np.ones((10, 2))


@pytest.mark.parametrize("case", range(5))
def test_point_box_pairs_equal_all_pairs(case):
    P, lo, hi = _boxes(case)
    v, s = point_box_pairs(P, lo, hi)
    got = set(zip(v.tolist(), s.tolist(), strict=True))
    assert len(got) == len(v)  # each pair once
    assert v.dtype == np.int64 and s.dtype == np.int64
    assert got == _all_point_box_pairs(P, lo, hi)


def test_point_box_pairs_of_nothing():
    P = np.zeros((3, 2))
    assert len(point_box_pairs(P, np.zeros((0, 2)), np.zeros((0, 2)))[0]) == 0
    assert len(point_box_pairs(np.zeros((0, 2)), P, P)[0]) == 0


def _crumpled(rng, n=12):
    """A lattice's triangles and edges, stitching lines across two cells, then folded and crumpled: pairs at
    every distance, some segments long."""
    Y, S, owner, vline, T = lattice_fabric(n)
    Y[:, 0] = np.abs(Y[:, 0] - 0.5 * n) * rng.uniform(0.6, 1.0)  # folded in half: the halves meet
    Y = Y + rng.normal(scale=0.25, size=Y.shape)
    Y[rng.integers(0, len(Y), 3)] += rng.normal(scale=4.0, size=(3, 2))  # a few far: long segments
    return Y, S, owner, vline, T


@pytest.mark.parametrize("seed", range(4))
def test_full_search_finds_every_pair_within_reach_and_margin(seed):
    """After a full search the candidates are exactly the (vertex, segment) pairs of the brute force within
    reach + margin, off the segment and its line and not excluded, in (vertex, segment) order."""
    rng = np.random.default_rng(seed)
    Y0, S, owner, vline, T = _crumpled(rng)
    bar = InjectivityBarrier(Y0, S, owner, vline, T, delta=0.05)
    Y = Y0 + rng.normal(scale=0.2, size=Y0.shape)
    bar._search(Y)
    n, ns = len(Y), len(S)
    v, s = (x.ravel() for x in np.meshgrid(np.arange(n), np.arange(ns), indexing="ij"))
    ok = (S[s, 0] != v) & (S[s, 1] != v) & ~((owner[s] >= 0) & (owner[s] == vline[v]))
    ok &= point_segment_distance(Y[v], Y[S[s, 0]], Y[S[s, 1]])[0] <= bar.delta + bar._margin
    ok &= ~np.isin(v * ns + s, bar._excluded)
    assert len(bar._v) > 50  # the folded halves bring many pairs within reach and margin
    assert np.array_equal(bar._v, v[ok]) and np.array_equal(bar._s, s[ok])


def test_median_is_numpys_median_on_ties_odd_and_even_lengths_and_nan():
    from smocknb.geometry.barrier import median

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 4, 7, 10, 911, 912):
        for x in (rng.random(n), rng.integers(0, 3, n).astype(float), np.full(n, 0.25), rng.normal(size=n) * 1e300):
            assert median(x) == float(np.median(x)), (n, x[:5])
    assert median(np.array([np.inf, 1.0, -np.inf, 3.0])) == 2.0
    for x in (np.array([1.0, np.nan, 2.0]), np.array([np.nan, 1.0]), np.array([np.nan])):
        assert np.isnan(median(x)) and np.isnan(np.median(x))
