import numpy as np
import pytest

from smocknb import PatternError, build_tangram, builtin_names, load_pattern
from smocknb.geometry.mvc import ear_clip, mean_value_coordinates, polygon_area
from smocknb.pattern import FinitePattern


def _lens(tg, edges):
    E, S = edges
    return np.linalg.norm(tg.positions[E[:, 1]] + S @ tg.periods - tg.positions[E[:, 0]], axis=1)


@pytest.mark.parametrize("name", builtin_names())
def test_underlay_edges_join_different_lines_at_min_distance(name):
    tg = build_tangram(load_pattern(name))
    E, S = tg.underlay_edges
    li, lj = tg.line_of[E[:, 0]], tg.line_of[E[:, 1]]
    assert (li >= 0).all() and (lj >= 0).all()
    rel = S - tg.line_shift[E[:, 1]] + tg.line_shift[E[:, 0]]
    assert not np.any((li == lj) & np.all(rel == 0, axis=1)), "an underlay edge inside one line"
    L = _lens(tg, tg.underlay_edges)
    if tg.source.family == "rotational":  # regular tilings: one edge length
        assert np.allclose(L, L[0])
    else:
        assert np.all((np.isclose(L, 1.0)) | np.isclose(L, np.sqrt(2)))


@pytest.mark.parametrize("name", builtin_names())
def test_faces_partition_the_triangulated_cell(name):
    tg = build_tangram(load_pattern(name))
    tris = np.concatenate([f.triangles for f in tg.faces])
    assert sorted(tris.tolist()) == list(range(len(tg.triangles[0])))
    P = tg.positions[tg.triangles[0]] + tg.triangles[1] @ tg.periods
    total = sum(polygon_area(t) for t in P)
    assert total == pytest.approx(abs(np.linalg.det(tg.periods)))
    # bounded faces: the signed areas of their loops add up to the area of their triangles
    for f in tg.faces:
        if f.closed:
            loops = sum(polygon_area(tg.lift(*loop)) for loop in f.loops)
            assert loops == pytest.approx(sum(polygon_area(P[t]) for t in f.triangles))


@pytest.mark.parametrize("name", builtin_names())
def test_rigid_edges_contain_underlay_edges_and_triangulate_underlay_faces(name):
    tg = build_tangram(load_pattern(name))
    rig = {(int(a), int(b), int(s[0]), int(s[1])) for (a, b), s in zip(*tg.rigid_edges, strict=True)}
    rig |= {(b, a, -sx, -sy) for a, b, sx, sy in rig}
    for (a, b), s in zip(*tg.underlay_edges, strict=True):
        assert (int(a), int(b), int(s[0]), int(s[1])) in rig
    U, US = tg.underlay_triangles
    assert (tg.line_of[U] >= 0).all()
    for t, s in zip(U, US, strict=True):
        for k in range(3):
            d = s[(k + 1) % 3] - s[k]
            assert (int(t[k]), int(t[(k + 1) % 3]), int(d[0]), int(d[1])) in rig


def test_arrow_counts():
    tg = build_tangram(load_pattern("arrow"))
    assert tg.summary() == {"lines": 2, "underlay_vertices": 6, "underlay_edges": 12, "rigid_edges": 12,
                            "underlay_faces": 4, "pleat_faces": 2}
    assert all(len(f.outer[0]) == 3 for f in tg.underlay_faces)


def _underlay_components(tg):
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    vs = [set(np.concatenate([loop[0] for loop in f.loops]).tolist()) for f in tg.underlay_faces]
    A = np.array([[i != j and bool(a & b) for j, b in enumerate(vs)] for i, a in enumerate(vs)], dtype=float)
    isolated = int(sum(1 for row in A if not row.any()))
    return connected_components(csr_matrix(A))[0], isolated


def test_diamond_has_disconnected_underlay_faces():
    n_comp, isolated = _underlay_components(build_tangram(load_pattern("diamond")))
    assert n_comp > 2 and isolated > 0
    # whereas ARROW's underlay faces hang together through hinge vertices
    assert _underlay_components(build_tangram(load_pattern("arrow"))) == (1, 0)
    # DIAMOND's underlay faces include squares around a free grid point
    assert any(len(f.outer[0]) == 4 for f in build_tangram(load_pattern("diamond")).underlay_faces)


def test_pleat_mvc_reproduces_open_positions():
    for name in ["arrow", "braid", "diamond", "box"]:
        tg = build_tangram(load_pattern(name))
        assert tg.pleat_vertex_mvc, name
        for v, (fi, w, sv) in tg.pleat_vertex_mvc.items():
            assert w.sum() == pytest.approx(1.0)
            p = tg.positions[v] + sv @ tg.periods
            np.testing.assert_allclose(w @ tg.lift(*tg.faces[fi].outer), p, atol=1e-12)
        for fi, (c, w) in tg.pleat_face_centers.items():
            np.testing.assert_allclose(w @ tg.lift(*tg.faces[fi].outer), c, atol=1e-12)


def test_mvc_linear_precision_and_vertex():
    P = np.array([[0, 0], [3, 0], [4, 2], [1, 3], [-1, 1.5]], dtype=float)
    p = np.array([1.2, 1.1])
    w = mean_value_coordinates(P, p)
    np.testing.assert_allclose(w @ P, p, atol=1e-12)
    np.testing.assert_allclose(mean_value_coordinates(P, P[2]), [0, 0, 1, 0, 0])


def test_ear_clip_covers_polygon():
    P = np.array([[0, 0], [4, 0], [4, 3], [2, 1], [0, 3]], dtype=float)
    T = ear_clip(P)
    assert len(T) == 3
    assert sum(abs(polygon_area(P[t])) for t in T) == pytest.approx(polygon_area(P))


def test_tiled_tangram_has_the_unit_faces_inside():
    unit = build_tangram(load_pattern("arrow"))
    tiled = build_tangram(load_pattern("arrow").tile(5, 5))
    inner = [f for f in tiled.underlay_faces if f.closed]
    # interior tiles carry the unit cell's underlay faces
    assert len(inner) >= 9 * len(unit.underlay_faces)
    assert not tiled.periodic and np.all(tiled.periods == 0)


def test_no_underlay_edges_is_reported():
    fp = FinitePattern(name="lonely", vertices=np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]),
                       faces=[[0, 1, 2, 3]], lines=(np.array([0, 2]),))
    with pytest.raises(PatternError, match=r"no underlay edges|no Tangram"):
        build_tangram(fp)


def test_non_manifold_grid_is_reported():
    V = np.array([[0, 0], [1, 0], [0, 1], [1, 1], [-1, -1.0]])
    fp = FinitePattern(name="nm", vertices=V, faces=[[0, 1, 2], [1, 3, 2], [0, 2, 1]], lines=(np.array([0, 3]),))
    with pytest.raises(PatternError, match="non-manifold"):
        build_tangram(fp)


def test_border_faces_with_pleat_vertices_stay_rigid_over_lines_only():
    # a tiled DIAMOND has underlay faces at the fabric border whose loop passes through pleat vertices
    from smocknb import close_tangram

    tg = build_tangram(load_pattern("diamond").tile(2, 2))
    assert (tg.line_of[tg.rigid_edges[0]] >= 0).all()
    r = close_tangram(tg)
    assert r.well_constrained and max(r.stitch_residual, r.rigid_residual) < 1e-9


def test_translation_keyer_gives_the_edge_keyer_keys():
    """The Tangram's own keys of translational edges are EdgeKeyer's, flips included, loops and bounds too."""
    from smocknb.symmetry import EdgeKeyer
    from smocknb.tangram import _TranslationKeyer

    rng = np.random.default_rng(0)
    for n, bound in ((5, 1), (60, 3), (900, 7)):
        i = rng.integers(0, n, 5000)
        j = rng.integers(0, n, 5000)
        j[:800] = i[:800]  # loops (i, i, s): the larger translation is canonical
        s = rng.integers(-bound, bound + 1, (5000, 2))
        s[:100] = 0
        k_ref, f_ref = EdgeKeyer(n, bound)(i, j, s)
        k, f = _TranslationKeyer(n, bound)(i, j, s)
        assert k.dtype == np.int64
        np.testing.assert_array_equal(k, k_ref)
        np.testing.assert_array_equal(f, f_ref)
    with pytest.raises(PatternError, match="spans 3 periods"):
        _TranslationKeyer(4, 2)(np.array([0]), np.array([1]), np.array([[3, 0]]))


def test_face_offsets_are_those_of_a_walk_of_every_face():
    """The offsets propagated along one breadth-first tree equal, face by face, those of a walk across the
    face's non-separating edges from its first triangle; the faces that wrap are found by both."""
    import smocknb.tangram as tgm

    found_wrap = False
    for name in builtin_names() + ["arrow 3x2"]:
        p = load_pattern(name) if " " not in name else load_pattern(name.split()[0]).tile(3, 2)
        args = tgm._periodic_grid(p) if p.__class__.__name__ == "UnitPattern" else tgm._finite_grid(p)
        periodic, positions, periods, quads, quad_shifts, tris, tri_shifts, lines, cand = args
        grid = tgm._index_lines(periodic, positions, periods, lines, cand, quad_shifts, tri_shifts)
        C = tgm._underlay_candidates(grid, *cand)
        T, TS, crossing_d1, _ = tgm._triangulate_cells(grid, C, quads, quad_shifts, tris, tri_shifts)
        H = tgm._half_edges(grid, C, T, TS, crossing_d1)
        n_comp, comp, parent = tgm._graph_faces(H, len(T), periodic)
        if periodic:  # the faces found by one search per face are the connected components
            n_ref, comp_ref, _ = tgm._graph_faces(H, len(T), False)
            assert n_comp == n_ref
            np.testing.assert_array_equal(comp, comp_ref)
        offsets, wraps = tgm._consistent_lifts(periodic, len(T), n_comp, comp, H.twin, H.separates, TS, parent)
        off_own, wraps_own = tgm._consistent_lifts(periodic, len(T), n_comp, comp, H.twin, H.separates, TS)
        np.testing.assert_array_equal(off_own, offsets)
        np.testing.assert_array_equal(wraps_own, wraps)
        walked = np.zeros_like(offsets)
        walk_wraps = np.zeros(n_comp, dtype=bool)
        if periodic:
            for c in range(n_comp):
                tgm._walk_lifts(int(np.flatnonzero(comp == c)[0]), walked, H.twin, H.separates, TS)
            h = np.flatnonzero((H.twin >= 0) & ~H.separates)
            t, k = np.divmod(h, 3)
            t2, m = np.divmod(H.twin[h], 3)
            misfit = np.any(walked[t2] != walked[t] + TS[t, k] - TS[t2, (m + 1) % 3], axis=1)
            walk_wraps[comp[t[misfit]]] = True
        np.testing.assert_array_equal(offsets, walked, err_msg=name)
        np.testing.assert_array_equal(wraps, walk_wraps, err_msg=name)
        found_wrap |= bool(wraps.any())
    assert found_wrap  # the library has a pattern whose face wraps the period


@pytest.mark.parametrize("name", ["arrow", "leaf", "box", "braid"])
def test_small_cells_locate_points_as_the_buckets_do(name, monkeypatch):
    """Testing every (point, triangle) pair finds the triangles the buckets find, in the same order: inside
    points, points on edges and corners (several triangles each) and points outside the fabric."""
    import smocknb.tangram as tgm

    tg = build_tangram(load_pattern(name))
    T, TS = tg.triangles
    rng = np.random.default_rng(3)
    corners = tg.positions[T[:, 0]] + TS[:, 0] @ tg.periods
    mids = 0.5 * (corners + tg.positions[T[:, 1]] + TS[:, 1] @ tg.periods)
    pts = np.concatenate([rng.uniform(-2.0, 6.0, (60, 2)), corners, mids])
    brute = tgm._locate_all(pts, tg.positions, tg.periods, T, TS, tg.periodic)
    monkeypatch.setattr(tgm, "BRUTE_LOCATE_PAIRS", 0)
    buckets = tgm._locate_all(pts, tg.positions, tg.periods, T, TS, tg.periodic)
    np.testing.assert_array_equal(brute, buckets)
    assert (brute >= 0).sum(axis=1).max() >= 3  # corners are found in several triangles


# ARROW over a mirrored ARROW: the lower chevrons are nested one cell apart, so the cell between two of them has
# a stitch of one line as a diagonal and, as the other diagonal, the nearest join of two other lines.
HERRINGBONE = [[[0, 2], [1, 1], [2, 2]], [[2, 1], [3, 0], [4, 1]], [[0, 3], [1, 4], [2, 3]], [[2, 4], [3, 3], [4, 4]]]


def _herringbone():
    from smocknb.pattern import UnitPattern

    return UnitPattern(name="herringbone", grid=(4, 4), lines=HERRINGBONE)


def _stitches_across_underlay(tg) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
    """Pairs (stitching-line edge, underlay edge) of the flat Tangram that cross properly, as end points; in a
    periodic cell the underlay edges of the eight neighbouring cells count too."""
    P, T = tg.positions, tg.periods
    (se, ss), (ue, us) = tg.stitch_edges, tg.underlay_edges
    a1, a2 = P[se[:, 0]], P[se[:, 1]] + ss @ T
    shifts = [(i, j) for i in (-1, 0, 1) for j in (-1, 0, 1)] if tg.periodic else [(0, 0)]

    def side(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])

    out = []
    for sh in shifts:
        o = np.asarray(sh, dtype=np.float64) @ T
        b1, b2 = P[ue[:, 0]] + o, P[ue[:, 1]] + us @ T + o
        A1, A2, B1, B2 = a1[:, None], a2[:, None], b1[None], b2[None]
        hit = (side(A1, A2, B1) * side(A1, A2, B2) < -1e-9) & (side(B1, B2, A1) * side(B1, B2, A2) < -1e-9)
        for a, b in zip(*np.nonzero(hit), strict=True):
            out.append((tuple(np.r_[a1[a], a2[a]]), tuple(np.r_[b1[b], b2[b]])))
    return out


def test_no_underlay_edge_crosses_a_stitch_of_nested_chevrons():
    """A cell diagonal crossing a stitching-line edge is no underlay edge: the cell is split along the stitch and
    belongs to a pleat face (before, the diagonal (2, 3)-(3, 4) joined lines 2 and 3 across the stitch
    (2, 4)-(3, 3) of line 3, 21 crossings in a 4×4 tiling)."""
    p = _herringbone()
    cell = build_tangram(p)
    assert _stitches_across_underlay(cell) == []
    tiled = build_tangram(p.tile(4, 4))
    assert _stitches_across_underlay(tiled) == []
    assert len(cell.underlay_faces) == 4 and len(cell.pleat_faces) == 4
    for rule in ("nearest", "all"):
        assert _stitches_across_underlay(build_tangram(p, underlay_rule=rule)) == []


def test_nested_chevrons_close_without_a_flipped_underlay_triangle():
    """Nested chevrons close (Remark B.1) with every underlay triangle turned, none flipped: the cells between
    the chevrons fold as pleats."""
    from smocknb import close_tangram

    res = close_tangram(_herringbone())
    assert res.well_constrained
    tg = res.tangram
    U, US = tg.underlay_triangles

    def areas(X, T):
        pts = X[tg.uid[U]] + US.astype(np.float64) @ T
        d1, d2 = pts[:, 1] - pts[:, 0], pts[:, 2] - pts[:, 0]
        return d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]

    a_open = areas(res.X_open, res.periods_open)
    a_closed = areas(res.X_closed, res.periods_closed)
    assert np.all(a_open > 0)
    assert np.all(a_closed > 0), f"{int(np.sum(a_closed <= 0))} underlay triangle(s) flipped"


def test_every_library_tangram_is_free_of_stitches_across_underlay_edges():
    for name in builtin_names():
        assert _stitches_across_underlay(build_tangram(load_pattern(name))) == [], name
