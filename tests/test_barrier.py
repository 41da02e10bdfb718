"""The injectivity barrier's active pairs against a brute-force search over every (vertex, segment) pair."""

import numpy as np
import pytest
from lattice_fabric import lattice_fabric

from smocknb.geometry.barrier import InjectivityBarrier, point_segment_distance


def _layout(rng, n=7):
    Y, S, owner, vline, T = lattice_fabric(n)
    return Y + rng.normal(scale=0.02, size=Y.shape), S, owner, vline, T


def _brute(Y0, Y, S, owner, vline, T, delta):
    """Every (vertex, segment) pair the barrier should hold at Y: off the segment, and off its line unless the
    vertex is on an underlay edge, not a corner and the opposite edge of one triangle, not already within reach
    at Y0, and within reach at Y."""
    n, ns = len(Y), len(S)
    v, s = (x.ravel() for x in np.meshgrid(np.arange(n), np.arange(ns), indexing="ij"))
    edged = np.zeros(n, dtype=bool)
    edged[S[owner < 0].ravel()] = True
    ok = (S[s, 0] != v) & (S[s, 1] != v) & ~((owner[s] >= 0) & (owner[s] == vline[v]) & ~edged[v])
    tri = set()
    edge_id = {tuple(sorted(e)): k for k, e in enumerate(S.tolist())}
    for t in T.tolist():
        for k in range(3):
            e = tuple(sorted((t[(k + 1) % 3], t[(k + 2) % 3])))
            if e in edge_id:
                tri.add((t[k], edge_id[e]))
    ok &= np.array([(a, b) not in tri for a, b in zip(v.tolist(), s.tolist(), strict=True)])
    d0 = point_segment_distance(Y0[v], Y0[S[s, 0]], Y0[S[s, 1]])[0]
    d = point_segment_distance(Y[v], Y[S[s, 0]], Y[S[s, 1]])[0]
    keep = ok & (d0 >= delta) & (d < delta)
    return {(a, b): 1.0 - dd / delta for a, b, dd in zip(v[keep].tolist(), s[keep].tolist(), d[keep].tolist(),
                                                          strict=True)}


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("renew", [False, True])
def test_barrier_holds_exactly_the_pairs_of_a_brute_force_search(seed, renew, monkeypatch):
    """Random moves small and large (beyond the candidates' margin, some vertices alone, most together,
    the whole layout turned, a line's point folded onto its own line): the active residuals are those of the
    all-pairs search, value for value (with and without the fresh searches for the clearance bound,
    ``RENEW_CLEAR``)."""
    monkeypatch.setattr(InjectivityBarrier, "RENEW_CLEAR", renew)
    rng = np.random.default_rng(seed)
    Y0, S, owner, vline, T = _layout(rng)
    delta = 0.15
    bar = InjectivityBarrier(Y0, S, owner, vline, T, delta)
    Y = Y0.copy()
    lines = [np.flatnonzero(vline == k) for k in range(int(vline.max()) + 1)]
    for step in range(30):
        kind = step % 5
        if kind == 4:  # a line's first point (on underlay edges) folded onto its line's second segment
            ln = lines[(step // 5) % len(lines)]
            a, b = Y[ln[1]], Y[ln[2]]
            normal = np.array([b[1] - a[1], a[0] - b[0]]) / np.linalg.norm(b - a)
            Y = Y.copy()
            Y[ln[0]] = 0.5 * (a + b) + 0.3 * delta * normal
        elif kind == 0:  # a few vertices far
            moved = rng.random(len(Y)) < 0.03
            Y = Y + moved[:, None] * rng.normal(scale=0.4, size=Y.shape)
        elif kind == 1:  # all a little
            Y = Y + rng.normal(scale=0.03, size=Y.shape)
        elif kind == 2:  # a turn of the whole layout
            th = 0.3
            Y = Y @ np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
        else:  # many far
            Y = Y + rng.normal(scale=0.15, size=Y.shape)
        r = bar.triplets(Y)[0]
        want = _brute(Y0, Y, S, owner, vline, T, delta)
        if len(r) == 0:  # perhaps answered by the clearance bound, the candidates not renewed for Y
            assert want == {}
            continue
        vv, ss = bar._v, bar._s
        a, b = S[ss, 0], S[ss, 1]
        d = point_segment_distance(Y[vv], Y[a], Y[b])[0]
        on = d < delta
        got = dict(zip(zip(vv[on].tolist(), ss[on].tolist(), strict=True), (r / bar.sw).tolist(), strict=True))
        assert got.keys() == want.keys()
        assert np.allclose([got[k] for k in want], [want[k] for k in want], rtol=0, atol=1e-12)
    assert len(want) > 0


def test_barrier_keeps_a_vertex_on_an_underlay_edge_off_its_own_lines_other_segments():
    """A line a–b–c bent at b, with an underlay edge a–d: a folding onto segment b–c would take a–d across it
    (a crossing the line search rejects), so the pair (a, b–c) is held; the end f of a line f–g–k on no
    underlay edge may fold onto its own line freely."""
    Y0 = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 1.0],  # a b c (a line), d (a's edge)
                   [3.0, 1.0], [4.0, 0.0], [3.0, -1.0]])  # f g k: a line on no edge
    S = np.array([[0, 1], [1, 2], [4, 5], [5, 6], [0, 3]])
    owner = np.array([0, 0, 1, 1, -1])
    vline = np.array([0, 0, 0, -1, 1, 1, 1])
    bar = InjectivityBarrier(Y0, S, owner, vline, np.zeros((0, 3), dtype=np.int64), 0.3)
    Y = Y0.copy()
    Y[0] = [0.45, -0.4]  # a within 0.1 of segment b–c
    Y[4] = [3.45, -0.4]  # f as close to segment g–k
    r, _rows, cols, _vals = bar.triplets(Y)
    assert len(r) == 1
    assert set(cols.tolist()) >= {0, 1, 2, 3, 4, 5}  # a's and b's and c's coordinates
    assert not set(cols.tolist()) & {8, 9, 10, 11, 12, 13}  # f, g and k are not held


def test_collapse_barrier_takes_the_areas_the_caller_measured():
    """Given the triangles' signed areas at the layout, the collapse barrier's triplets are those it measures
    itself: none while no triangle has shrunk below its floor, the active ones' once one has."""
    from smocknb.geometry.barrier import CollapseBarrier, signed_area

    Y0 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    T = np.array([[0, 1, 2], [1, 3, 2]])
    cb = CollapseBarrier(Y0, T, tau=0.25)
    for Y, active in ((Y0 * 1.1, 0), (np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.1, 0.1]]), 1)):
        own = cb.triplets(Y)
        given = cb.triplets(Y, signed_area(Y, T))
        assert [len(x) for x in own] == [active, 6 * active, 6 * active, 6 * active]
        for a, b in zip(own, given, strict=True):
            np.testing.assert_array_equal(a, b)


def test_barrier_answers_small_steps_from_its_clearance_and_measures_a_step_beyond_it():
    """A layout with no pair within reach is kept with its clearance: steps that move every vertex less than
    half of the clearance beyond the reach are answered empty without renewing the candidates (and a brute-force
    search agrees); a step that brings one vertex within reach of a segment, beyond that bound, is measured."""
    rng = np.random.default_rng(3)
    Y0, S, owner, vline, T = _layout(rng)
    delta = 0.15
    bar = InjectivityBarrier(Y0, S, owner, vline, T, delta)
    assert len(bar.triplets(Y0)[0]) == 0
    assert bar._clear is not None
    Yc, half = bar._clear
    assert 0 < half < np.inf
    for _ in range(5):  # every vertex moved by less than ``half`` from the kept layout
        u = rng.normal(size=Y0.shape)
        Y = Yc + 0.9 * half * u / np.linalg.norm(u, axis=1).max()
        searched = bar._ref.copy()
        assert len(bar.triplets(Y)[0]) == 0
        assert bar._clear[0] is Yc and np.array_equal(bar._ref, searched)  # answered by the bound alone
        assert _brute(Y0, Y, S, owner, vline, T, delta) == {}
    # one vertex pushed onto the middle of a line segment it is not on: farther than ``half``, within reach
    s = 0
    a, b = S[s]
    d0 = point_segment_distance(Y0, Y0[[a] * len(Y0)], Y0[[b] * len(Y0)])[0]
    v = int(np.flatnonzero((d0 > 1.0) & (vline != owner[s]))[0])
    Y = Yc.copy()
    mid = 0.5 * (Yc[a] + Yc[b])
    Y[v] = mid + 0.5 * delta * (Yc[v] - mid) / np.linalg.norm(Yc[v] - mid)
    assert np.linalg.norm(Y[v] - Yc[v]) > half
    want = _brute(Y0, Y, S, owner, vline, T, delta)
    assert (v, s) in want
    r = bar.triplets(Y)[0]
    assert len(want) > 0 and len(r) == len(want)
    assert np.allclose(np.sort(r / bar.sw), np.sort(list(want.values())), rtol=0, atol=1e-12)
    assert bar._clear is None


def test_barrier_tries_no_block_bound_once_a_segment_length_changed_by_the_margin(monkeypatch):
    """A step that stretches one segment by more than the candidates' margin (a few vertices far, so that the
    per-vertex renewal is what remains) goes to the renewal without the block bound; one that only turns the
    layout a little and deforms it smoothly still asks the bound; the residuals are the brute force's."""
    import smocknb.geometry.barrier as barrier

    rng = np.random.default_rng(5)
    Y0, S, owner, vline, T = _layout(rng, n=9)
    delta = 0.05
    bar = InjectivityBarrier(Y0, S, owner, vline, T, delta)
    asked = []
    bound = barrier.drift_bound
    monkeypatch.setattr(barrier, "drift_bound", lambda *a, **k: asked.append(1) or bound(*a, **k))
    Y = Y0 * 1.03  # every vertex away from its reference by up to 3 % of the extent: beyond half the margin
    assert np.abs(Y - Y0).max() > 0.5 * bar._margin
    bar.triplets(Y)
    assert len(asked) == 1
    Y = Y0.copy()
    a, b = S[0]
    Y[b] = Y[a] + 1.2 * (Y0[b] - Y0[a]) * (1 + 2 * bar._margin / np.linalg.norm(Y0[b] - Y0[a]))
    assert abs(np.linalg.norm(Y[b] - Y[a]) - np.linalg.norm(Y0[b] - Y0[a])) > bar._margin
    r = bar.triplets(Y)[0]
    assert len(asked) == 1  # not asked again
    want = _brute(Y0, Y, S, owner, vline, T, delta)
    vv, ss = bar._v, bar._s
    d = point_segment_distance(Y[vv], Y[S[ss, 0]], Y[S[ss, 1]])[0]
    assert set(zip(vv[d < delta].tolist(), ss[d < delta].tolist(), strict=True)) == want.keys()
    assert len(r) == len(want)
