"""The validity checks (overlap, crossings, flips), the independent checker and the realistic surfaces."""

import numpy as np
import pytest

from smocknb.errors import ParameterError
from smocknb.surfaces import SURFACES, realistic_surface
from smocknb.validity import (
    CrossingGuard,
    _crossing,
    _edge_neighbours_apart,
    _grid_box_pairs,
    check_pattern,
    fabric_validity,
    flat_lines,
    flipped_faces,
    line_segments,
    overlap_area,
    segment_distance,
    stitch_crossings,
)


def grid(n=4):
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    Y = np.stack([x.ravel(), y.ravel()], axis=1)
    vid = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = vid[:-1, :-1].ravel(), vid[1:, :-1].ravel(), vid[1:, 1:].ravel(), vid[:-1, 1:].ravel()
    T = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return Y, T


def test_a_triangulated_grid_has_no_overlap():
    Y, T = grid()
    assert overlap_area(Y, T) < 1e-12
    assert flipped_faces(Y, T) == 0


def test_edge_neighbours_on_either_side_are_apart_and_a_fold_over_the_edge_is_not():
    Y = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [0.3, 0.3], [0.5, 0.5]])
    Ta = np.array([[0, 1, 2], [0, 1, 2], [0, 1, 2], [0, 1, 2]])
    # across the edge 1-2; folded back over it (4 on 0's side); a corner on the edge's line; one corner shared
    Tb = np.array([[2, 3, 1], [1, 2, 4], [1, 5, 2], [1, 3, 4]])
    assert _edge_neighbours_apart(Y, Ta, Tb).tolist() == [True, False, False, False]
    assert overlap_area(Y, np.array([[0, 1, 2], [1, 2, 4]])) == pytest.approx(0.5 * 0.4, rel=1e-9)


def test_a_rotated_grid_has_no_overlap_however_its_shared_corners_round():
    # rotated by an angle whose sine and cosine round: neighbours' shared corners project a hair apart
    Y, T = grid(12)
    t = 0.3
    Y = Y @ np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]]) * 1.7 + [3.1, -2.3]
    assert overlap_area(Y, T) == 0.0
    # the pairs that share an edge and are apart: every pair of neighbours across an edge
    e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    _, per_edge = np.unique(e, axis=0, return_counts=True)
    ia, ib = np.triu_indices(len(T), 1)
    assert _edge_neighbours_apart(Y, T[ia], T[ib]).sum() == (per_edge == 2).sum()


def test_overlap_of_two_shifted_squares_is_their_intersection():
    # two unit squares (two triangles each), the second shifted by (0.5, 0.25): intersection 0.5 * 0.75
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    Y = np.concatenate([sq, sq + [0.5, 0.25]])
    T = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    assert overlap_area(Y, T) == pytest.approx(0.375, rel=1e-9)


def test_overlap_is_found_for_a_clockwise_face_too():
    Y = np.array([[0, 0], [1, 0], [0, 1.0], [0.2, 0.2], [0.2, 0.6], [0.6, 0.2]])
    T = np.array([[0, 1, 2], [3, 4, 5]])  # the second is clockwise and lies inside the first
    assert overlap_area(Y, T) == pytest.approx(0.08, rel=1e-9)
    assert flipped_faces(Y, T) == 1


def test_a_folded_grid_flips_and_overlaps():
    Y, T = grid(3)
    Yf = Y.copy()
    Yf[5] = [2.6, 2.6]  # drag an interior vertex across its neighbours
    v = fabric_validity(Yf, T, [], np.zeros((0, 2), dtype=np.int64), reference=Y)
    assert v.flipped > 0 and v.overlap_area > 0 and not v.valid
    assert fabric_validity(Y, T, [], np.zeros((0, 2), dtype=np.int64), reference=Y).valid


def test_crossing_lines_are_counted_and_touching_ones_are_not():
    Y = np.array([[0, 0], [1, 1], [0, 1], [1, 0], [1, 1.0], [2, 2]])
    lines = [np.array([0, 1]), np.array([2, 3])]
    assert stitch_crossings(Y, lines, np.zeros((0, 2), dtype=np.int64)) == (1, 0)
    # a line that only touches another one at a shared point does not cross it
    assert stitch_crossings(Y, [np.array([0, 1]), np.array([1, 5])], np.zeros((0, 2), dtype=np.int64)) == (0, 0)
    # the stitching line 0-1 crosses the underlay edge 2-3
    assert stitch_crossings(Y, [np.array([0, 1])], np.array([[2, 3]])) == (0, 1)


def test_checker_reads_a_pattern_alone_and_sees_a_bad_edge():
    Y, T = grid(2)
    E = np.unique(np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    lines = [[i] for i in range(len(Y))]
    closed = np.column_stack([Y, np.zeros(len(Y))])
    data = {"fabric": {"vertices": Y.tolist(), "stitching_lines": lines, "underlay_edges": E.tolist(),
                       "underlay_faces": T.tolist(), "pleat_faces": []},
            "closed": {"vertices": closed.tolist(), "faces": T.tolist()}}
    ok = check_pattern(data, closed, T, mm_per_unit=1.0)
    assert ok["E_shape"] < 1e-20 and ok["surface_distance"] < 1e-12 and ok["coverage"] == pytest.approx(1.0)
    assert ok["stitch_crossings"] == 0 and ok["overlap_area"] == 0 and ok["flipped"] == 0
    closed[4, 2] = 0.3  # lift the middle point: its four edges get longer targets
    data["closed"]["vertices"] = closed.tolist()
    bad = check_pattern(data)
    assert bad["E_shape"] > 1e-3 and bad["max_edge_error"] > 0.02


def test_checker_estimates_the_scale_from_the_mesh():
    m = realistic_surface("bumpy_cap", n_vertices=300)
    idx = np.arange(0, len(m.V), 7)
    data = {"fabric": {"vertices": np.zeros((len(idx), 2)).tolist(), "stitching_lines": [[i] for i in range(len(idx))],
                       "underlay_edges": [[0, 1]], "underlay_faces": [], "pleat_faces": []},
            "closed": {"vertices": (m.V[idx] * 250.0).tolist(), "faces": []}}
    out = check_pattern(data, m.V, m.F)
    assert out["mm_per_unit"] == pytest.approx(250.0, rel=1e-3)
    assert out["surface_distance"] < 1e-3


@pytest.mark.parametrize("name", SURFACES)
def test_realistic_surfaces_are_uneven_deterministic_disks(name):
    a = realistic_surface(name, n_vertices=400, seed=3)
    b = realistic_surface(name, n_vertices=400, seed=3)
    assert a.is_disk and np.array_equal(a.V, b.V) and np.array_equal(a.F, b.F)
    el = np.linalg.norm(a.V[a.edges[:, 1]] - a.V[a.edges[:, 0]], axis=1)
    assert np.percentile(el, 95) / np.percentile(el, 5) > 2.5  # an uneven triangulation
    assert not np.array_equal(realistic_surface(name, n_vertices=400, seed=4).V, a.V)


def test_realistic_surface_rejects_bad_input():
    with pytest.raises(ParameterError, match="unknown realistic surface 'lily'"):
        realistic_surface("lily")
    with pytest.raises(ParameterError, match="at least 30"):
        realistic_surface("shell", n_vertices=5)


def test_segment_distance_matches_dense_sampling():
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(40, 2))
    a, b = rng.integers(0, 40, size=(200, 2)), rng.integers(0, 40, size=(200, 2))
    d = segment_distance(Y, a, b)
    t = np.linspace(0, 1, 201)
    P = Y[a[:, :1]] + t[None, :, None] * (Y[a[:, 1:]] - Y[a[:, :1]])
    Q = Y[b[:, :1]] + t[None, :, None] * (Y[b[:, 1:]] - Y[b[:, :1]])
    dense = np.linalg.norm(P[:, :, None] - Q[:, None, :], axis=3).min(axis=(1, 2))
    assert np.all(d <= dense + 1e-12) and np.all(dense - d < 0.02)


def test_crossing_guard_counts_every_crossing_of_a_moving_layout():
    """Reused candidate pairs stay complete: the guard's count equals a fresh count from scratch while the
    layout is jittered step by step (the pairs are rebuilt as vertices move)."""
    Y, T = grid(8)
    rng = np.random.default_rng(0)
    lines = [np.arange(k * 9, k * 9 + 9) for k in range(9)]
    E = np.unique(np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1), axis=0)
    guard = CrossingGuard(Y, lines, E)
    counts = []
    for _ in range(30):
        Y = Y + rng.normal(scale=0.08, size=Y.shape)
        ll, le = stitch_crossings(Y, lines, E)
        ee = stitch_crossings(Y, [e for e in E], np.zeros((0, 2), dtype=np.int64))[0]
        counts.append(guard.count(Y))
        assert counts[-1] == ll + le + ee
    assert max(counts) > 0


def test_a_guard_given_the_lines_segments_is_the_guard_that_cuts_them_itself():
    Y, T = grid(6)
    lines = [np.arange(k * 7, k * 7 + 7) for k in range(7)] + [np.array([3]), [4, 12, 20]]
    E = T[:, [0, 1]]
    flat = flat_lines(lines)
    assert flat[0].tolist() == [7] * 7 + [1, 3] and flat[1].dtype == np.int64
    straight = line_segments(lines, flat)
    for a, b in zip(straight, line_segments(lines), strict=True):
        assert np.array_equal(a, b) and a.dtype == b.dtype
    g1, g2 = CrossingGuard(Y, lines, E), CrossingGuard(Y, lines, E, None, straight)
    assert np.array_equal(g1.S, g2.S) and np.array_equal(g1.sid, g2.sid) and g1.base == g2.base
    Yj = Y + np.random.default_rng(3).normal(scale=0.3, size=Y.shape)
    assert g1.count(Yj) == g2.count(Yj) > 0


def _all_pairs_crossings(Y, S, sid):
    """Brute force: proper crossings over every pair of segments of different lines."""
    i, j = np.triu_indices(len(S), k=1)
    diff = sid[i] != sid[j]
    return int(_crossing(Y, S, S, i[diff], j[diff]).sum())


def test_grid_box_pairs_finds_every_overlapping_pair_once():
    rng = np.random.default_rng(5)
    lo = rng.uniform(0, 10, size=(300, 2))
    side = rng.exponential(0.4, size=(300, 2))
    side[:5] *= 40  # a few long boxes (coarsen the grid)
    side[5:15] = 0.0  # points
    lo[20:25] = lo[30]  # identical boxes
    hi = lo + side
    i, j = _grid_box_pairs(lo, hi)
    got = set(zip(i.tolist(), j.tolist(), strict=True))
    assert len(got) == len(i) and np.all(i < j)
    a, b = np.triu_indices(300, k=1)
    ov = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
    assert got == set(zip(a[ov].tolist(), b[ov].tolist(), strict=True))
    assert len(_grid_box_pairs(lo[:1], hi[:1])[0]) == 0


@pytest.mark.parametrize("seed", [1, 2])
def test_crossing_guard_agrees_with_all_pairs_on_random_moves(seed):
    """Small and large random moves (many beyond the guard's margin), a few long segments and underlay edges:
    the guard's count equals the brute-force all-pairs count on every layout, and so does its answer."""
    rng = np.random.default_rng(seed)
    Y, T = grid(7)
    Y = np.concatenate([Y, [[-1.0, -1.0], [8.0, -1.5]]])  # a long line below the grid
    n = len(Y)
    lines = [np.arange(k * 8, k * 8 + 8) for k in range(0, 8, 2)] + [np.arange(8, 16, 2), np.array([n - 2, n - 1])]
    E = np.unique(np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1), axis=0)[::3]
    S0, sid0 = line_segments(lines)
    S = np.concatenate([S0, E])
    sid = np.concatenate([sid0, -1 - np.arange(len(E))])
    guard = CrossingGuard(Y, lines, E)
    base = _all_pairs_crossings(Y, S, sid)
    assert guard.base == base
    seen = set()
    for step in range(40):
        scale = [0.01, 0.05, 0.3, 1.5][step % 4]
        moved = rng.random(n) < 0.3
        Yt = Y + moved[:, None] * rng.normal(scale=scale, size=Y.shape)
        want = _all_pairs_crossings(Yt, S, sid)
        assert guard.count(Yt) == want
        assert guard.grows(Yt) == (want > base)
        seen.add(want > base)
        if want <= base:  # accept the steps a line search would, so that the layout drifts from the start
            Y = Yt
    assert seen == {True, False}


def test_clip_area_of_a_hexagram_is_two_thirds_of_a_triangle():
    """A triangle and its half turn about the centroid meet in a hexagon (the clipped polygon's most corners)
    of two thirds of the triangle's area; a triangle clipped by itself keeps its area, one beside it none."""
    from smocknb.validity import _clip_area

    A = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])
    c = A.mean(axis=0)
    B = 2 * c - A  # the half turn: counter-clockwise as well
    far = A + [5.0, 0.0]
    area = 0.5 * np.sqrt(3) / 2
    got = _clip_area(np.stack([A, A, A]), np.stack([B, A, far]))
    np.testing.assert_allclose(got, [2 / 3 * area, area, 0.0], atol=1e-12)
