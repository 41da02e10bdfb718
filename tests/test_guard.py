"""The crossing guard's per-vertex refresh: after moves of a few vertices its count equals an all-pairs count."""

from __future__ import annotations

import numpy as np
import pytest

from smocknb.validity import CrossingGuard, _crossing


def _all_pairs(g: CrossingGuard, Y: np.ndarray) -> int:
    """Proper crossings of segments of different lines (or edges), every pair tested."""
    i, j = np.triu_indices(len(g.S), 1)
    keep = g.sid[i] != g.sid[j]
    return int(_crossing(Y, g.S, g.S, i[keep], j[keep]).sum())


def _grid(n: int) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """A jittered n × n grid: horizontal stitching lines and vertical underlay edges."""
    rng = np.random.default_rng(5)
    x, y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    Y = np.stack([x.ravel(), y.ravel()], axis=1) + rng.uniform(-0.1, 0.1, (n * n, 2))
    idx = np.arange(n * n).reshape(n, n)
    lines = [idx[r] for r in range(0, n, 2)]
    edges = np.stack([idx[:-1, 1::2].ravel(), idx[1:, 1::2].ravel()], axis=1)
    return Y, lines, edges


class _Counting(CrossingGuard):
    rebuilds = refreshes = 0

    def _rebuild(self, Y: np.ndarray) -> None:
        self.rebuilds += 1
        super()._rebuild(Y)

    def _refresh(self, Y: np.ndarray, moved: np.ndarray) -> None:
        self.refreshes += 1
        super()._refresh(Y, moved)


def test_refreshed_guard_counts_every_crossing_after_far_moves_of_a_few_vertices():
    Y, lines, edges = _grid(24)
    g = _Counting(Y, lines, edges)
    assert g.base == _all_pairs(g, Y) == 0
    rng = np.random.default_rng(8)
    seen = 0
    for step in range(40):
        Y = Y + rng.normal(scale=0.02, size=Y.shape)  # everyone a little
        far = rng.choice(len(Y), size=2, replace=False)
        Y[far] += rng.normal(scale=2.0, size=(2, 2))  # two vertices far, across other segments
        c = g.count(Y)
        assert c == _all_pairs(g, Y), step
        seen += c > 0
    assert seen > 10  # the sequence does cross: the test compares non-trivial counts
    assert g.refreshes > 10 and g.rebuilds < 10  # most updates were the partial refresh


def test_guard_rebuilds_when_many_vertices_move():
    Y, lines, edges = _grid(12)
    g = _Counting(Y, lines, edges)
    rng = np.random.default_rng(2)
    Y2 = Y + rng.normal(scale=0.6, size=Y.shape)
    assert g.count(Y2) == _all_pairs(g, Y2)
    assert g.rebuilds == 2  # the start and the full search again


def _two_barriers(Y: np.ndarray, lines: list, edges: np.ndarray) -> tuple:
    """Two injectivity barriers (delta 0.3) over the same grid's stitching lines and underlay edges."""
    from smocknb.geometry.barrier import InjectivityBarrier

    segs = np.concatenate([np.stack([ln[:-1], ln[1:]], axis=1) for ln in lines] + [edges])
    owner = np.concatenate([np.full(len(ln) - 1, k) for k, ln in enumerate(lines)] + [np.full(len(edges), -1)])
    vline = np.full(len(Y), -1)
    for k, ln in enumerate(lines):
        vline[ln] = k
    return tuple(InjectivityBarrier(Y, segs, owner, vline, np.zeros((0, 3), dtype=np.int64), delta=0.3)
                 for _ in range(2))


def test_barrier_refresh_finds_the_pairs_a_full_search_finds():
    Y, lines, edges = _grid(20)
    b, full = _two_barriers(Y, lines, edges)
    rng = np.random.default_rng(4)
    active = 0
    for step in range(30):
        Y = Y + rng.normal(scale=0.01, size=Y.shape)
        far = rng.choice(len(Y), size=3, replace=False)
        Y[far] += rng.normal(scale=0.8, size=(3, 2))
        r, J = b.residuals(Y, 2 * len(Y))
        full._ref = None  # a full search every time
        r2, J2 = full.residuals(Y, 2 * len(Y))
        assert np.array_equal(r, r2) and (J != J2).nnz == 0, step
        active += len(r)
    assert active > 20  # vertices did come within the barrier's reach


def test_barrier_full_search_finds_every_pair_within_reach_with_long_segments():
    from smocknb.geometry.barrier import InjectivityBarrier, point_segment_distance

    rng = np.random.default_rng(7)
    Y = rng.uniform(0, 10, (300, 2))
    S = np.stack([np.arange(0, 300, 2), np.arange(1, 300, 2)], axis=1)  # lengths up to ~14: a few long ones
    b = InjectivityBarrier(Y, S, np.full(len(S), -1), np.full(300, -1),
                           np.zeros((0, 3), dtype=np.int64), delta=0.2)
    b._excluded = np.zeros(0, dtype=np.int64)
    b._ref = None
    v, s = b._candidates(Y)
    vv, ss = np.meshgrid(np.arange(300), np.arange(len(S)), indexing="ij")
    vv, ss = vv.ravel(), ss.ravel()
    d = point_segment_distance(Y[vv], Y[S[ss, 0]], Y[S[ss, 1]])[0]
    want = (d <= 0.2 + b._margin) & (S[ss, 0] != vv) & (S[ss, 1] != vv)
    n = len(S)
    assert set((v * n + s).tolist()) == set((vv[want] * n + ss[want]).tolist())
    assert len(v) > 50  # long segments near many vertices: a real test of the grouped search


def _min_gap(g: CrossingGuard, Y: np.ndarray) -> float:
    """The smallest distance between two segments of different lines (or edges), no shared end, that do not
    properly cross, every pair measured."""
    from smocknb.validity import segment_distance

    i, j = np.triu_indices(len(g.S), 1)
    a, b = g.S[i], g.S[j]
    keep = (g.sid[i] != g.sid[j]) & ~((a[:, 0] == b[:, 0]) | (a[:, 0] == b[:, 1]) | (a[:, 1] == b[:, 0])
                                      | (a[:, 1] == b[:, 1]))
    i, j = i[keep], j[keep]
    apart = ~_crossing(Y, g.S, g.S, i, j)
    return float(segment_distance(Y, g.S[i[apart]], g.S[j[apart]]).min())


def test_clearance_is_a_lower_bound_of_every_gap_and_tight_when_the_closest_pair_is_a_candidate():
    Y, lines, edges = _grid(16)
    g = CrossingGuard(Y, lines, edges)
    rng = np.random.default_rng(4)
    for _ in range(10):
        Y = Y + rng.normal(scale=0.03, size=Y.shape)
        c, gap = g.clearance(Y), _min_gap(g, Y)
        assert 0 < c <= gap + 1e-12
    # a line point pushed next to an underlay edge: that pair is a candidate, and the clearance is its gap
    a, b = edges[40]
    p = lines[3][5]
    Y[p] = 0.5 * (Y[a] + Y[b]) + [0.05, 0.0]
    g = CrossingGuard(Y, lines, edges)
    assert g.clearance(Y) == pytest.approx(_min_gap(g, Y), rel=1e-6) and g.clearance(Y) < 0.06


def test_grows_answered_by_the_clearance_is_what_counting_says():
    """Steps smaller than half the clearance are answered without counting; every answer equals a count."""
    Y, lines, edges = _grid(16)
    g = CrossingGuard(Y, lines, edges)
    ref = CrossingGuard(Y, lines, edges)
    rng = np.random.default_rng(11)
    answers = []
    for step in range(60):
        scale = 0.3 if step % 10 == 9 else 0.002  # mostly small steps, now and then one that crosses
        T = Y + rng.normal(scale=scale, size=Y.shape)
        grew = g.grows(T)
        assert grew == (ref.count(T) > ref.base) == (_all_pairs(g, T) > g.base), step
        answers.append(grew)
        if not grew:
            Y = T
    assert g.skipped > 15 and any(answers)  # both kinds of answers, many of them from the bound


def test_grows_skips_the_aligned_tests_only_when_a_segment_length_changed_by_the_clearance(monkeypatch):
    """A step that changes a segment's length by the safe layout's clearance or more cannot be answered by the
    aligned tests (no rigid fit is tried); a turn of the whole layout changes no length and is answered by
    them; either way the answer is the all-pairs count's."""
    import smocknb.validity as validity

    Y, lines, edges = _grid(12)
    g = CrossingGuard(Y, lines, edges)
    assert not g.grows(Y)
    _, c, _, Ls = g._safe
    fits = []
    fit = validity.rigidly_onto
    monkeypatch.setattr(validity, "rigidly_onto", lambda *a: fits.append(1) or fit(*a))
    th = 0.2
    turned = Y @ np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]]) + [3.0, -1.0]
    assert not g.grows(turned) and g.skipped == 1 and len(fits) == 1  # aligned: answered by the bound
    rng = np.random.default_rng(3)
    for scale in (0.25, 0.4, 0.6):
        T = Y + rng.normal(scale=scale * c, size=Y.shape)  # most steps move a vertex farther than c / 2
        k = lines[2][4]
        T[k] += [1.2 * c, 0.0]  # and one segment's length changes by more than c
        assert np.abs(g._lengths(T) - Ls).max() > c
        skipped, fitted = g.skipped, len(fits)
        assert g.grows(T) == (_all_pairs(g, T) > g.base)
        assert g.skipped == skipped and len(fits) - fitted <= 1  # counted; at most the renewal's own fit
        g.grows(Y)  # back to the safe layout
        _, c, _, Ls = g._safe


def test_count_and_clearance_from_one_renewal_are_an_all_pairs_count_and_a_lower_bound_of_every_gap():
    """Through rebuilds, refreshes and block-bound steps: the count is exact, the clearance (when measured) a
    lower bound of the gaps, as separate :meth:`count` and :meth:`clearance` calls would give."""
    Y, lines, edges = _grid(16)
    g = _Counting(Y, lines, edges)
    rng = np.random.default_rng(8)
    measured = 0
    for step in range(40):
        T = Y + rng.normal(scale=0.2 if step % 8 == 7 else 0.03, size=Y.shape)
        if step % 5 == 4:  # a few vertices moved far: a refresh
            far = rng.choice(len(T), 3, replace=False)
            T[far] += rng.normal(scale=0.6, size=(3, 2))
        n, c = g._count_clearance(T)
        assert n == _all_pairs(g, T), step
        if n > g.base:
            assert np.isnan(c)
        else:
            measured += 1
            assert 0 <= c <= _min_gap(g, T) + 1e-12, step
            Y = T
    assert measured > 10 and g.rebuilds > 1 and g.refreshes > 0


def test_a_layout_with_touching_segments_has_no_clearance():
    Y = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 1.0]])  # the second segment starts on the first
    g = CrossingGuard(Y, [np.array([0, 1]), np.array([2, 3])], np.zeros((0, 2), dtype=np.int64))
    assert g.clearance(Y) == 0.0
    assert not g.grows(Y) and g._safe is None
    assert g.grows(Y + [[0, 0], [0, 0], [0, -1e-9], [0, 0]])  # the slightest move makes it cross


def test_a_layout_turned_as_a_whole_keeps_the_guards_candidates_and_counts():
    """A rigid motion moves every far vertex beyond the margin but changes no distance: the guard and the
    barrier measure moves after aligning the layout with their reference, so neither searches again, and
    their answers are those of a full search."""
    from smocknb.geometry.barrier import rigidly_onto

    Y, lines, edges = _grid(20)
    th = 0.3
    Rot = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved = (Y - Y[0]) @ Rot.T + Y[0] + [5.0, -2.0]
    assert np.allclose(rigidly_onto(moved, Y, 0.1), Y, atol=1e-9)
    two = Y[:2] + 1.0
    assert rigidly_onto(two, Y[:2], 0.1) is two  # too few points: left as they are
    g = _Counting(Y, lines, edges)
    rng = np.random.default_rng(3)
    Yt = moved + rng.normal(scale=0.01, size=Y.shape)
    Yt[7] = 0.5 * (Yt[lines[2][3]] + Yt[lines[4][3]])  # one vertex onto the middle of a crossing position
    assert g.count(Yt) == _all_pairs(g, Yt)
    assert g.rebuilds == 1 and g.refreshes <= 1  # the start only; at most the one far vertex searched again
    b, full = _two_barriers(Y, lines, edges)
    b.residuals(Y, 2 * len(Y))
    ref = b._ref
    Yb = moved + rng.normal(scale=0.01, size=Y.shape)
    r, _ = b.residuals(Yb, 2 * len(Y))
    assert b._ref is ref  # no full search: the turned layout is near its reference once aligned
    full._ref = None
    r2, _ = full.residuals(Yb, 2 * len(Y))
    assert np.allclose(np.sort(r), np.sort(r2)) and len(r) == len(r2)


def _grid_and_disjoint_pairs():
    """A 40-line grid layout, its crossing guard, and every pair of its segments that share no vertex."""
    Y, lines, edges = _grid(40)
    g = CrossingGuard(Y, lines, edges)
    i, j = np.triu_indices(len(g.S), 1)
    a, b = g.S[i], g.S[j]
    free = ~((a[:, 0] == b[:, 0]) | (a[:, 0] == b[:, 1]) | (a[:, 1] == b[:, 0]) | (a[:, 1] == b[:, 1]))
    return Y, g, a[free], b[free]


def test_drift_bound_is_a_lower_bound_of_the_distances_after_the_move():
    """Every pair of segments at least ``gap`` apart before a move is at least ``drift_bound`` apart after it,
    for smooth stretches (bound positive although far vertices move by more than the gap) and for a jump of
    one vertex across its neighbours (bound negative)."""
    from smocknb.geometry.barrier import drift_bound, row_norms
    from smocknb.validity import segment_distance

    Y, g, a, b = _grid_and_disjoint_pairs()
    gap = 0.5
    far = segment_distance(Y, a, b) >= gap
    a, b = a[far], b[far]
    lmax = float(row_norms(Y[g.S[:, 1]] - Y[g.S[:, 0]]).max())
    rng = np.random.default_rng(9)
    for stretch in (0.02, 0.03):
        Yt = (Y - Y.mean(axis=0)) * (1 + stretch) + Y.mean(axis=0) + rng.normal(scale=0.002, size=Y.shape)
        bound = drift_bound(Y, Yt - Y, 2 * lmax, gap, gap)
        assert float(row_norms(Yt - Y).max()) > gap  # the per-vertex test would search again
        assert 0 < bound <= segment_distance(Yt, a, b).min()
    Yj = Y.copy()
    Yj[100] += [3.0, 0.0]
    assert drift_bound(Y, Yj - Y, 2 * lmax, gap, gap) < 0
    Yj[100] = np.nan
    assert drift_bound(Y, Yj - Y, 2 * lmax, gap, gap) < 0


def test_drift_bound_measures_the_levels_when_the_one_block_bound_falls_short_of_what_is_needed():
    """A small smooth stretch: all points as one block give a positive bound below ``need`` (the barrier's
    reach), the nested blocks one above it; with ``need`` the levels are measured and their bound returned,
    and it is still a lower bound of the distances after the move."""
    from smocknb.geometry.barrier import _spread, drift_bound, row_norms
    from smocknb.validity import segment_distance

    Y, g, a, b = _grid_and_disjoint_pairs()
    gap, need = 0.5, 0.4
    far = segment_distance(Y, a, b) >= gap
    a, b = a[far], b[far]
    lmax = float(row_norms(Y[g.S[:, 1]] - Y[g.S[:, 0]]).max())
    Yt = (Y - Y.mean(axis=0)) * 1.004 + Y.mean(axis=0)
    one_block = gap - 2 * _spread(Yt - Y)
    assert 0 < one_block < need
    assert drift_bound(Y, Yt - Y, 2 * lmax, gap, gap) == pytest.approx(one_block)  # need 0: the shortcut
    bound = drift_bound(Y, Yt - Y, 2 * lmax, gap, gap, need=need)
    assert need < bound <= segment_distance(Yt, a, b).min()


def test_drift_bound_with_kept_grids_equals_the_bound_measured_afresh():
    """The cells that ``grids`` keeps for one reference give every later move the bound that measuring them
    anew gives, and a reference changed in place with its grids emptied is measured anew."""
    from smocknb.geometry.barrier import drift_bound, row_norms

    Y, g, _, _ = _grid_and_disjoint_pairs()
    gap, need = 0.5, 0.4
    lmax = float(row_norms(Y[g.S[:, 1]] - Y[g.S[:, 0]]).max())
    grids: dict = {}
    for f in (1.004, 1.002, 0.997):
        Yt = (Y - Y.mean(axis=0)) * f + Y.mean(axis=0)
        assert drift_bound(Y, Yt - Y, 2 * lmax, gap, gap, need=need, grids=grids) == \
            drift_bound(Y, Yt - Y, 2 * lmax, gap, gap, need=need)
    assert "frame" in grids and len(grids) > 2  # the extent and the cells of more than one level
    R = Y.copy()
    R[:, 0] *= 3.0  # the reference stretched in place: its cells are others
    Yt = (R - R.mean(axis=0)) * 1.004 + R.mean(axis=0)
    grids.clear()
    assert drift_bound(R, Yt - R, 6 * lmax, gap, gap, need=need, grids=grids) == \
        drift_bound(R, Yt - R, 6 * lmax, gap, gap, need=need)


def test_guard_and_barrier_keep_their_candidates_through_a_smooth_shrink():
    """A fabric shrunk as a whole by 3 % moves its far vertices beyond the margins but its nearby ones little:
    neither the guard nor the barrier searches again, and their answers are those of a full search (one
    vertex, just beyond the barrier's reach of an underlay edge, comes within it)."""
    from smocknb.geometry.barrier import point_segment_distance

    Y, lines, edges = _grid(40)
    a, b = 285, 325  # an underlay edge; vertex 286 (on no segment) is put just beyond the reach 0.3 of it
    t = (Y[b] - Y[a]) / np.linalg.norm(Y[b] - Y[a])
    Y[286] = 0.5 * (Y[a] + Y[b]) + 0.305 * np.array([t[1], -t[0]])
    assert point_segment_distance(Y[286:287], Y[a:a + 1], Y[b:b + 1])[0][0] == pytest.approx(0.305)
    g = _Counting(Y, lines, edges)
    bar, full = _two_barriers(Y, lines, edges)
    assert len(bar.residuals(Y, 2 * len(Y))[0]) == 0
    ref = bar._ref
    calls = {"search": 0, "refresh": 0}
    search, refresh = bar._search, bar._refresh

    def counted_search(Yk):
        calls["search"] += 1
        search(Yk)

    def counted_refresh(Yk, moved):
        calls["refresh"] += 1
        refresh(Yk, moved)

    bar._search, bar._refresh = counted_search, counted_refresh  # type: ignore[method-assign]
    rng = np.random.default_rng(6)
    Yt = (Y - Y.mean(axis=0)) * 0.97 + Y.mean(axis=0) + rng.normal(scale=0.0005, size=Y.shape)
    assert g.count(Yt) == _all_pairs(g, Yt)
    assert g.rebuilds == 1 and g.refreshes == 0
    r, _ = bar.residuals(Yt, 2 * len(Y))
    assert bar._ref is ref and calls == {"search": 0, "refresh": 0}  # neither searched nor refreshed again
    full._ref = None
    r2, _ = full.residuals(Yt, 2 * len(Y))
    assert np.array_equal(np.sort(r), np.sort(r2)) and len(r) == 1
    Yt[7] = 0.5 * (Yt[lines[2][3]] + Yt[lines[4][3]])  # one vertex jumps across lines: searched again
    assert g.count(Yt) == _all_pairs(g, Yt) > 0
    assert g.rebuilds + g.refreshes > 1


def test_the_guard_bounds_the_line_crossings_of_the_layouts_it_lets_pass():
    """``line_crossings`` counts the crossings of stitching-line segments in the layout ``grows`` last let
    pass, not those of two underlay edges: a start whose two edges cross has one crossing and none of a line;
    a layout with those edges apart and a line across an edge has as many crossings (it passes) and one of a
    line; a small move of a layout without any is answered by the bound and has none either."""
    Y, lines, edges = _grid(10)
    idx = np.arange(100).reshape(10, 10)
    diag = np.array([[idx[1, 2], idx[2, 3]], [idx[1, 3], idx[2, 2]]])  # the two diagonals of one cell
    g = CrossingGuard(Y, lines, np.concatenate([edges, diag]))
    assert g.base == 1 and g.line_crossings == -1
    assert not g.grows(Y) and g.line_crossings == 0
    B = Y.copy()
    B[[idx[1, 2], idx[1, 3]]] = Y[[idx[1, 3], idx[1, 2]]]  # the diagonals apart
    B[idx[4, 6]] = [4.5, 3.5]  # line 4's segment to (4, 7) across the edge from (3, 5) to (4, 5)
    assert not g.grows(B) and g.line_crossings == 1
    C = B.copy()
    C[idx[4, 6]] = Y[idx[4, 6]]  # no crossing at all
    assert not g.grows(C) and g.line_crossings == 0
    skipped = g.skipped
    assert not g.grows(C + 1e-4) and g.skipped == skipped + 1 and g.line_crossings == 0
    assert not g.grows(B) and g.line_crossings == 1
