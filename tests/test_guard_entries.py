"""The crossing guard's grid search, which forms only the pairs of boxes a cell owns and gathers the boxes' sides
per cell entry: the same pairs, in the same order, as the search that formed every pair of a cell and gathered
them per pair, and every overlapping pair (all pairs as the reference), on random and folded layouts of
stitching lines and underlay edges."""

from __future__ import annotations

import numpy as np
import pytest

from smocknb.validity import CELL, CrossingGuard, _grid_box_pairs, _owned_pairs, _segments_within


def _group_pairs(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All pairs (p, q), p < q, of positions of a sorted key array that hold the same key, by p, then q."""
    e = len(key)
    if e < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    start = np.r_[True, key[1:] != key[:-1]]
    end = np.r_[np.flatnonzero(start)[1:], e]
    gend = np.repeat(end, np.diff(np.r_[np.flatnonzero(start), e]))
    partners = gend - np.arange(e) - 1
    p = np.repeat(np.arange(e), partners)
    q = p + 1 + np.arange(len(p)) - np.repeat(np.cumsum(partners) - partners, partners)
    return p, q


def _per_pair_search(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The grid search as it was: every pair of a cell formed, those the cell owns kept, their boxes gathered,
    then their sides."""
    k = len(lo)
    side = np.maximum(hi - lo, 0.0)
    origin = lo.min(axis=0)
    span = float((hi.max(axis=0) - origin).max())
    h = max(CELL * float(np.median(side.max(axis=1))), span / (2.0 * np.sqrt(k)), 1e-300)
    while True:
        c0 = np.floor((lo - origin) / h).astype(np.int64)
        c1 = np.floor((hi - origin) / h).astype(np.int64)
        nx, ny = c1[:, 0] - c0[:, 0] + 1, c1[:, 1] - c0[:, 1] + 1
        if int((nx * ny).sum()) <= 8 * k or h >= span:
            break
        h *= 2.0
    box = np.repeat(np.arange(k), nx * ny)
    local = np.arange(len(box)) - np.repeat(np.cumsum(nx * ny) - nx * ny, nx * ny)
    col, row = local % nx[box], local // nx[box]
    key = (c0[box, 1] + row) * (int(c1[:, 0].max()) + 1) + c0[box, 0] + col
    first = (col == 0).astype(np.uint8) | ((row == 0).astype(np.uint8) << 1)
    o = np.argsort(key, kind="stable")
    p, q = _group_pairs(key[o])
    own = (first[o][p] | first[o][q]) == 3
    a, b = box[o][p[own]], box[o][q[own]]
    ov = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
    return a[ov], b[ov]


def _layouts():
    """(Y, lines, edges): a jittered grid of horizontal lines and vertical edges, moved at random, and the same
    grid folded over itself along a vertical and a slanted crease (segments lie on one another)."""
    rng = np.random.default_rng(23)
    n = 14
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    Y0 = np.stack([x.ravel(), y.ravel()], axis=1)
    idx = np.arange(n * n).reshape(n, n)
    lines = [idx[r] for r in range(0, n, 2)]
    edges = np.concatenate([np.stack([idx[:-1, 1::2].ravel(), idx[1:, 1::2].ravel()], axis=1),
                            np.stack([idx[1::2, :-1].ravel(), idx[1::2, 1:].ravel()], axis=1)])
    yield Y0 + rng.uniform(-0.3, 0.3, Y0.shape), lines, edges
    yield Y0 + rng.normal(scale=0.6, size=Y0.shape), lines, edges
    folded = Y0.copy()
    folded[:, 0] = np.where(folded[:, 0] > 6.5, 13.0 - folded[:, 0], folded[:, 0])  # exactly onto each other
    yield folded, lines, edges
    slant = Y0 + rng.uniform(-0.05, 0.05, Y0.shape)
    over = slant[:, 0] + 0.5 * slant[:, 1] > 10.0
    d = (slant[over, 0] + 0.5 * slant[over, 1] - 10.0) / 1.25
    slant[over] -= 2.0 * d[:, None] * np.array([1.0, 0.5])
    yield slant, lines, edges


def _boxes(g: CrossingGuard, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    A, B = Y[g.S[:, 0]], Y[g.S[:, 1]]
    pad = g._pad(Y)
    return np.minimum(A, B) - pad, np.maximum(A, B) + pad


@pytest.mark.parametrize("case", range(4))
def test_grid_search_gives_the_per_pair_searchs_pairs_in_its_order_and_every_overlapping_pair(case):
    Y, lines, edges = list(_layouts())[case]
    g = CrossingGuard(Y, lines, edges)
    lo, hi = _boxes(g, Y)
    i, j = _grid_box_pairs(lo, hi)
    ri, rj = _per_pair_search(lo, hi)
    assert np.array_equal(i, ri) and np.array_equal(j, rj)
    a, b = np.triu_indices(len(lo), k=1)
    ov = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
    assert len(i) == int(ov.sum()) > 0
    assert set(zip(i.tolist(), j.tolist(), strict=True)) == set(zip(a[ov].tolist(), b[ov].tolist(), strict=True))


@pytest.mark.parametrize("case", range(4))
def test_rebuilt_candidates_are_the_pairs_of_different_lines_apart_and_within_the_margin(case):
    Y, lines, edges = list(_layouts())[case]
    g = CrossingGuard(Y, lines, edges)
    a, b = np.triu_indices(len(g.S), k=1)
    S, sid = g.S, g.sid
    apart = (sid[a] != sid[b]) & ~((S[a, 0] == S[b, 0]) | (S[a, 0] == S[b, 1]) | (S[a, 1] == S[b, 0])
                                   | (S[a, 1] == S[b, 1]))
    a, b = a[apart], b[apart]
    near = _segments_within(Y, S[a], S[b], g.margin)
    assert len(g._i) == int(near.sum()) > 0
    assert (set(zip(g._i.tolist(), g._j.tolist(), strict=True))
            == set(zip(a[near].tolist(), b[near].tolist(), strict=True)))


@pytest.mark.parametrize("seed", range(6))
def test_owned_pairs_are_the_pairs_of_a_cell_whose_flags_or_to_three_in_order(seed):
    rng = np.random.default_rng(seed)
    e = [0, 1, 2, 40, 300, 2000][seed]
    key = np.sort(rng.integers(0, max(e // [1, 1, 1, 3, 8, 30][seed], 1), size=e))
    flag = rng.integers(0, 4, size=e).astype(np.uint8)
    if seed == 4:
        flag[:150] = 0  # cells without any entry that starts in them
    p, q = _group_pairs(key)
    own = (flag[p] | flag[q]) == 3
    gp, gq = _owned_pairs(key, flag)
    assert np.array_equal(gp, p[own]) and np.array_equal(gq, q[own])
    for f in range(4):  # one flag everywhere: all pairs of a cell (3), or none
        gp, gq = _owned_pairs(key, np.full(e, f, dtype=np.uint8))
        assert len(gp) == (len(p) if f == 3 else 0) and (f != 3 or np.array_equal(gq, q))
