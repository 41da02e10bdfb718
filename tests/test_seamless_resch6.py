"""RESCH-6 on ``Y^c``: the face-centred cell rule read from the closed unit cell, and ``X^c`` as the dual of
``Y^c`` — on a regular lattice patch, on cones of valence 5 and 7 built by gluing lattice wedges, and on a
closed icosahedron (twelve pentagons)."""

from __future__ import annotations

import numpy as np
import pytest

from smocknb.errors import PatternError
from smocknb.resch import resch_3, resch_6
from smocknb.seamless.dual import OWN, dual_tangram, face_reference, slot_refs
from smocknb.seamless.reference import lattice_basis


@pytest.fixture(scope="module")
def fref():
    return face_reference(resch_6())


def lattice_patch(R: int) -> tuple[np.ndarray, np.ndarray]:
    """A hexagon-shaped patch of the triangular lattice: lattice points (L, 2) and CCW triangles (t, 3)."""
    pts = [(i, j) for i in range(-R, R + 1) for j in range(-R, R + 1) if abs(i + j) <= R]
    ix = {p: n for n, p in enumerate(pts)}
    F = []
    for (i, j) in pts:
        up = [(i, j), (i + 1, j), (i, j + 1)]
        dn = [(i + 1, j), (i + 1, j + 1), (i, j + 1)]
        for t in (up, dn):
            if all(p in ix for p in t):
                F.append([ix[p] for p in t])
    return np.array(pts, dtype=np.int64), np.array(F, dtype=np.int64)


def wedge_cone(m: int, R: int) -> np.ndarray:
    """A disk of ``m`` 60° lattice wedges of radius ``R`` glued around one vertex (valence ``m`` there)."""
    ids: dict[tuple[int, int, int], int] = {}

    def vid(s: int, i: int, j: int) -> int:
        if i == 0 and j == 0:
            key = (0, 0, 0)
        elif i == 0:
            key = ((s + 1) % m, j, 0)  # wedge s's e2 ray is wedge s+1's e1 ray
        else:
            key = (s, i, j)
        return ids.setdefault(key, len(ids))

    F = []
    for s in range(m):
        for i in range(R):
            for j in range(R - i):
                F.append([vid(s, i, j), vid(s, i + 1, j), vid(s, i, j + 1)])
                if i + j + 2 <= R:
                    F.append([vid(s, i + 1, j), vid(s, i + 1, j + 1), vid(s, i, j + 1)])
    return np.array(F, dtype=np.int64)


def icosahedron() -> np.ndarray:
    F = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    return np.array(F, dtype=np.int64)


def edges_of(faces) -> np.ndarray:
    a = np.concatenate([np.asarray(f) for f in faces])
    b = np.concatenate([np.roll(np.asarray(f), -1) for f in faces])
    return np.stack([a, b], axis=1)


def test_the_cell_rule_is_read_from_the_closed_unit_cell(fref):
    assert fref.N == 6 and fref.hex_refs.shape == (6, 3)
    # the six corners close on the six triangles around the lattice point, counter-clockwise
    B = lattice_basis(6)
    d1 = fref.hex_tri[:, 0] @ B
    ang = np.degrees(np.arctan2(d1[:, 1], d1[:, 0]))
    assert np.allclose(np.diff(np.unwrap(np.radians(ang))), np.radians(60.0))
    assert np.array_equal(fref.hex_tri[1:, 0], fref.hex_tri[:-1, 1])
    # closed, the hexagon is regular: its corners at one distance from their centre, 60° apart
    C = fref.lift(fref.hex_refs, closed=True)
    r = np.linalg.norm(C - C.mean(axis=0), axis=1)
    assert np.allclose(r, r[0]) and r[0] > 0
    # the ring alternates the line's own corners with its neighbours'
    assert np.array_equal(fref.ring_kind == OWN, np.arange(6) % 2 == 0)


def test_other_patterns_are_refused_with_one_line():
    with pytest.raises(PatternError, match="face-centred 6-fold"):
        face_reference(resch_3())


def test_closing_the_regular_dual_puts_closed_points_on_the_triangle_centres(fref):
    pts, F = lattice_patch(4)
    xc = dual_tangram(F, fref)
    refs = slot_refs(fref, pts[F]).reshape(-1, 3)
    Xc = fref.lift(refs, closed=True)
    # every triangle's three corners close into one point ...
    L = Xc.reshape(-1, 3, 2)
    assert np.abs(L - L.mean(axis=1, keepdims=True)).max() < 1e-9
    # ... at the centroid of its three hexagons' centres (the closed point of Y^c's triangle)
    centre0 = fref.lift(fref.hex_refs, closed=True).mean(axis=0)
    hexc = centre0 + pts.astype(np.float64) @ fref.periods_closed
    assert np.abs(L.mean(axis=1) - hexc[F].mean(axis=1)).max() < 1e-9
    # each inner vertex's underlay face is the pattern's hexagon at that lattice point, in order
    for f, v, rim in zip(xc.underlay, xc.underlay_vertex, xc.underlay_rim, strict=True):
        if rim:
            continue
        want = fref.hex_refs.copy()
        want[:, 1:] += pts[v]
        got = refs[f]
        s = int(np.flatnonzero((want == got[0]).all(axis=1))[0])
        assert np.array_equal(np.roll(want, -s, axis=0), got)
    # each pleat ring's open references are one of the pattern's pleat faces, translated, in order
    tg = __import__("smocknb.stages.closing", fromlist=["close_tangram"]).close_tangram(resch_6()).tangram
    faces = [np.c_[np.asarray(p.outer[0]), np.asarray(p.outer[1])] for p in tg.pleat_faces if p.closed]
    n_ok = 0
    for ring in xc.pleats:
        got = refs[ring]
        for pf in faces:
            for s in range(6):
                for d in (1, -1):
                    w = np.roll(pf[::d], -s, axis=0)
                    off = got[0, 1:] - w[0, 1:]
                    if np.array_equal(w[:, 0], got[:, 0]) and np.array_equal(w[:, 1:] + off, got[:, 1:]):
                        n_ok += 1
    assert n_ok == len(xc.pleats) > 0
    # open positions: the ring runs counter-clockwise, the hexagons are not overlapped by it
    Xo = fref.lift(refs)
    for ring in xc.pleats:
        P = Xo[ring]
        assert np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]) > 0


@pytest.mark.parametrize("m", [5, 6, 7])
def test_dual_of_a_cone_has_one_line_per_triangle_and_one_face_per_vertex(fref, m):
    F = wedge_cone(m, 4)
    xc = dual_tangram(F, fref)
    n_tri = len(F)
    assert xc.stitching_lines().shape == (n_tri, 3) and xc.n_vertices == 3 * n_tri
    inner = ~xc.underlay_rim
    val = np.array([len(f) for f in xc.underlay])
    assert val[xc.underlay_vertex == 0][0] == m  # the centre's face: pentagon, hexagon or heptagon
    assert np.all(val[inner & (xc.underlay_vertex != 0)] == 6)
    if m == 6:
        assert xc.singular_faces == []
    else:
        (c,) = xc.singular_faces
        assert c.vertex == 0 and c.m == m and c.index == ((6 - m), 6)
    # every slot is a corner of exactly one underlay face (rim vertices keep the corners they have)
    U = np.concatenate(xc.underlay)
    assert len(np.unique(U)) == len(U)
    # pleats: one per triangle with three interior edges; three own corners, each ring corner on its face
    assert len(xc.pleats) + len(xc.open_lines) == n_tri
    own = xc.line[xc.pleats] == xc.pleat_line[:, None]
    assert np.array_equal(own, np.tile(np.arange(6) % 2 == 0, (len(xc.pleats), 1)))
    # the faces form a surface: no directed side twice
    E = edges_of(xc.faces())
    assert len(np.unique(E, axis=0)) == len(E)
    # sides between pleats and underlay faces: every ring side from an other corner to the next own corner is a
    # side of that corner's underlay face, run the other way
    Uside = {tuple(e) for e in edges_of(xc.underlay)}
    ring_sides = edges_of(list(xc.pleats)).reshape(len(xc.pleats), 6, 2)
    assert all((int(b), int(a)) in Uside for a, b in ring_sides[:, 1::2].reshape(-1, 2))


def test_closed_icosahedron_gives_twelve_pentagons_and_keeps_its_topology(fref):
    F = icosahedron()
    xc = dual_tangram(F, fref)
    assert len(xc.underlay) == 12 and all(len(f) == 5 for f in xc.underlay)
    assert len(xc.singular_faces) == 12 and all(c.index == (1, 6) for c in xc.singular_faces)
    assert len(xc.pleats) == 20 and len(xc.open_lines) == 0
    assert xc.euler_characteristic() == 2
    # a closed X^c: every side is shared by exactly two faces, in opposite directions
    E = edges_of(xc.faces())
    S = {tuple(e) for e in E}
    assert len(S) == len(E) and all((b, a) in S for a, b in S)


def _opened(F, fref, split=True):
    from smocknb.seamless.cut import cut_yc
    from smocknb.seamless.pieces import pieces, split_negative_cones
    from smocknb.seamless.resch6 import open_dual

    cut = cut_yc(F, fref)
    if split and any(c.m > c.N for c in cut.cones):
        cut = split_negative_cones(cut)
    xc = dual_tangram(F, fref)
    return cut, xc, open_dual(cut, fref, xc, pieces(cut))


def _canon(faces) -> list[tuple[int, ...]]:
    return sorted(tuple(int(x) for x in np.roll(f, -int(np.argmin(f)))) for f in faces)


@pytest.mark.parametrize("case", ["icosahedron", "pentagon", "heptagon"])
def test_the_cut_turns_by_sixty_degrees_and_sewing_the_twins_rebuilds_x_c(fref, case):
    F = {"icosahedron": icosahedron(), "pentagon": wedge_cone(5, 4), "heptagon": wedge_cone(7, 4)}[case]
    cut, xc, xo = _opened(F, fref)
    n_pieces = 2 if case == "heptagon" else 1  # a heptagon gets a lattice ray more: two pieces
    assert cut.euler_characteristic() == n_pieces
    assert all(0 <= ch.k < 6 for ch in cut.chains) and any(ch.k % 2 for ch in cut.chains)  # 60°, not only 120°
    # the fabric is one disk per piece, every face whole; merging the copies of every slot gives X^c face by face
    assert xo.euler_characteristic() == n_pieces
    assert _canon(xo.slot[f] for f in xo.faces()) == _canon(xc.faces())
    # twin seam edges join copies of the same two slots, and are as long as each other in the open layout
    # where no corner of a singular face (made regular, so its neighbours' sides change) is on them
    S = xo.seam_pairs
    assert len(S) > 0
    assert np.array_equal(xo.slot[S[:, 0]], xo.slot[S[:, 1]])
    sing = np.zeros(len(xo.X), dtype=bool)
    for f, v in zip(xo.underlay, xo.underlay_vertex, strict=True):
        if v in {c.vertex for c in xc.singular_faces}:
            sing[f] = True
    away = ~sing[S.reshape(len(S), -1)].any(axis=1)
    L = np.linalg.norm(xo.X[S[:, :, 1]] - xo.X[S[:, :, 0]], axis=2)
    assert np.allclose(L[away, 0], L[away, 1]) and (away.any() or case == "icosahedron")
    # every fabric vertex that is not on a seam is the only copy of its slot
    on_seam = np.zeros(len(xo.X), dtype=bool)
    on_seam[S.ravel()] = True
    cnt = np.bincount(xo.slot, minlength=int(xo.slot.max()) + 1)
    assert np.all(cnt[xo.slot[~on_seam]] == 1)


@pytest.mark.parametrize("m", [5, 7])
def test_the_gap_at_a_cone_cut_once_is_its_index_times_two_pi(fref, m):
    cut, _xc, xo = _opened(wedge_cone(m, 4), fref, split=False)
    k = int(np.flatnonzero(xo.underlay_vertex == 0)[0])
    f, o = xo.underlay[k], xo.centre[k]
    angs = []
    for u in f:
        for w in np.flatnonzero((xo.slot == xo.slot[u]) & (np.arange(len(xo.X)) != u)):
            a, b = xo.X_lattice[u] - o, xo.X_lattice[w] - o
            angs.append(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))
    (c,) = cut.cones
    p, q = c.index
    assert len(angs) == 1 and np.isclose(-angs[0], 2 * np.pi * p / q)
    # the singular face is a regular m-gon of the hexagon's side in the fabric
    P = xo.X[f]
    side = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
    H = fref.lift(fref.hex_refs)
    assert np.allclose(side, np.linalg.norm(H[1] - H[0]))


_designs: dict = {}


def _design6(name: str, tmp_path_factory):
    import json
    import warnings

    from closed_surfaces import sphere

    from smocknb.export import write_design
    from smocknb.mesh import Mesh, builtin_mesh
    from smocknb.pipeline import Pipeline

    if name not in _designs:
        if name == "sphere":
            V, F = sphere(8, seed=3)
            mesh, kw = Mesh(V, F, name="bumpy sphere"), {}
        elif name == "pringle":
            mesh, kw = builtin_mesh("saddle", 16), {"field__singularity": 1}
        elif name == "pringle-":
            mesh, kw = builtin_mesh("saddle", 16), {"field__singularity": -1}
        else:
            mesh, kw = builtin_mesh("hemisphere", 16), {}
        p = Pipeline(mesh=mesh, pattern="resch_6", field__lines=100, **kw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run("optimize")
        out = tmp_path_factory.mktemp(name)
        write_design(p, out, size_mm=200.0)
        _designs[name] = p, json.loads((out / "pattern.json").read_text())
    return _designs[name]


@pytest.mark.parametrize("name", ["sphere", "pringle", "hemisphere", "pringle-"])
def test_resch_6_design_converges_and_passes_the_check_from_pattern_json_alone(name, tmp_path_factory):
    from smocknb.validity import check_seamless_pattern

    p, data = _design6(name, tmp_path_factory)
    opt = p.optimize
    assert opt.converged and opt.E_shape < 1e-4 and opt.seam_mismatch < 0.01, opt
    assert opt.validity.stitch_crossings == 0 and opt.validity.overlap_area == 0 and opt.validity.flipped == 0
    mesh = p.target()
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    assert r["ok"], r
    assert r["E_shape"] == pytest.approx(opt.E_shape, rel=1e-3)
    # the singularities are faces: pentagons of index +1/6, each of five stitching lines
    faces = data["closed"]["singular_faces"]
    assert data["closed"]["singularities"] == []
    assert len(faces) == len(p.cut.design.closed.singular_faces) > 0
    if name == "pringle-":  # one heptagon (index −1/6): a lattice ray more splits the fabric into two pieces
        assert [(f["index"], len(f["lines"])) for f in faces] == [([-1, 6], 7)]
        assert p.cut.n_pieces == 2 and r["pieces"] == 2 and r["faces_across_pieces"] == 0
        return
    assert all(f["index"] == [1, 6] and len(f["lines"]) == 5 for f in faces)
    if name == "sphere":  # closed genus 0: the indices sum to χ = 2
        assert len(faces) == 12
    if name == "pringle":  # the one singularity asked for
        assert len(faces) == 1
    assert p.cut.n_pieces == 1
    # one line per Y^c triangle, three points each (its parts, listed too, where a seam splits it)
    assert p.cut.tangram.n_lines == len(p.cut.design.cut.F)
    assert max(len(x) for x in data["fabric"]["stitching_lines"]) == 3


@pytest.mark.parametrize("m", [8, 9])
def test_an_opening_that_lies_on_itself_is_split_into_pieces_that_do_not(fref, m):
    """A cone of valence 8 or 9 cut only once turns its fan by 480° or 540°: the opening lies on itself. The
    split cuts between the overlapping faces' anchor triangles until no piece does, splitting no face."""
    from smocknb.seamless.pieces import pieces
    from smocknb.stages.seamless_dual import open_in_pieces, overlapping_anchors

    F = wedge_cone(m, 4)
    cut, xc, xo = _opened(F, fref, split=False)
    assert len(overlapping_anchors(xo, pieces(cut))) > 0 and cut.euler_characteristic() == 1
    cut2, fp, xo2 = open_in_pieces(cut, fref, xc)
    n = int(fp.max()) + 1
    assert n >= 2 and np.array_equal(fp, pieces(cut2)) and cut2.euler_characteristic() == n
    assert len(overlapping_anchors(xo2, fp)) == 0
    assert xo2.euler_characteristic() == n
    # every face whole, sewing the twins (old and new seams) gives X^c face by face
    assert _canon(xo2.slot[f] for f in xo2.faces()) == _canon(xc.faces())
    S = xo2.seam_pairs
    assert len(S) > len(xo.seam_pairs) and np.array_equal(xo2.slot[S[:, 0]], xo2.slot[S[:, 1]])
    # a fabric vertex belongs to one piece: no face joins two
    lab = np.full(len(xo2.X), -1)
    for f, t in zip(xo2.underlay, xo2.anchor, strict=True):
        lab[f] = fp[t]
    for f, t in zip(xo2.pleats, xo2.pleat_line, strict=True):
        assert np.all((lab[f] == fp[t]) | (lab[f] == -1))


def test_resch_6_gets_the_lines_asked_within_a_few_percent():
    """Y^c is corrected towards one triangle per line asked (the area estimate misses the cones' cells:
    134 triangles for 150 asked on this sphere without the correction)."""
    from closed_surfaces import sphere

    from smocknb.seamless.design import build_yc

    V, F = sphere(8, seed=3)
    b = build_yc(V, F, 6, 150)
    assert abs(len(b.yc.F) - 150) <= 0.05 * 150, len(b.yc.F)


def test_a_heptagon_cut_twice_with_a_part_of_two_pi_is_cut_again(fref):
    """A heptagon's fan cut at 1 and 6 of its 7 triangles keeps a part of exactly 2π: laid flat, its two cut
    sides lie on one ray and the optimizer can only cross them. The split cuts that part too, and the
    opened pieces hold no overlapping faces."""
    from smocknb.seamless.cut import cut_yc
    from smocknb.seamless.pieces import (
        _edge_of_he,
        _with_seam,
        cone_fan,
        lattice_ray,
        pieces,
        split_negative_cones,
        wide_negative_fans,
    )
    from smocknb.seamless.resch6 import open_dual
    from smocknb.stages.seamless_dual import overlapping_anchors

    F = wedge_cone(7, 4)
    cut0 = cut_yc(F, fref)
    (cone,) = [c for c in cut0.cones if c.m == 7]
    ring = cone_fan(cut0, cone.vertex)
    (at,) = np.flatnonzero(cut0.seam[_edge_of_he(cut0)[ring]])  # cut once, to the rim
    seam = cut0.seam.copy()
    on_cut = np.zeros(int(F.max()) + 1, dtype=bool)
    on_cut[cut0.edges[cut0.seam].ravel()] = True
    on_cut[cut0.he.origin[cut0.he.twin < 0]] = True
    lattice_ray(cut0, int(ring[(at + 1) % len(ring)]), seam, on_cut, len(F))  # the neighbouring edge too
    twice = _with_seam(cut0, seam)
    assert wide_negative_fans(twice) == 1  # parts of 1 and 6 triangles
    split = split_negative_cones(twice)
    assert (split.seam | ~twice.seam).all() and split.seam.sum() > twice.seam.sum()  # only cuts added
    assert wide_negative_fans(split) == 0
    xc = dual_tangram(F, fref)
    fp = pieces(split)
    assert len(np.unique(fp)) == 3
    assert len(overlapping_anchors(open_dual(split, fref, xc, fp), fp)) == 0


def _saddle_polygon(m: int, h: float) -> np.ndarray:
    """(m, 3) — corners of a regular m-gon of unit radius lifted onto the saddle z = −h sin 2θ."""
    th = 2 * np.pi * np.arange(m) / m
    return np.c_[np.cos(th), np.sin(th), h * np.cos(2 * th + np.pi / 2)]


def test_a_saddle_polygon_is_triangulated_from_a_corner_whose_fan_has_no_reflex_corner():
    """Laid flat, a fan keeps its triangles' angles: from the first corner of this saddle heptagon the apex
    takes 201°, so the cut stage triangulates it from another corner (all below 180°); a flat heptagon and
    a saddle hexagon whose first corner's fan is convex keep their first corner."""
    from types import SimpleNamespace
    from typing import Any, cast

    from smocknb.stages.seamless_dual import _fan_max_angle, as_open_tangram, fan_starts

    saddle = _saddle_polygon(7, 0.7)
    flat = _saddle_polygon(7, 0.0)
    hexagon = _saddle_polygon(6, 0.3)
    closed = np.concatenate([saddle, flat, hexagon])  # one closed point per Y^c triangle
    faces = (np.arange(7), 7 + np.arange(7), 14 + np.arange(6))  # fabric vertices; vertex i is slot 3i
    od = cast(Any, SimpleNamespace(underlay=faces, slot=3 * np.arange(20)))
    assert np.rad2deg(_fan_max_angle(saddle[None])[0]) > 190
    start = fan_starts(od, closed)
    assert start[0] != 0 and start[1:].tolist() == [0, 0]
    assert _fan_max_angle(np.roll(saddle, -start[0], axis=0)[None])[0] < np.pi
    od = cast(Any, SimpleNamespace(underlay=faces, slot=3 * np.arange(20), X=np.zeros((20, 2)),
                                   line=np.arange(20), pleats=np.zeros((0, 6), dtype=np.int64),
                                   pleat_line=np.zeros(0, dtype=np.int64),
                                   seam_pairs=np.zeros((0, 2, 2), dtype=np.int64), X_lattice=np.zeros((20, 2))))
    tri = as_open_tangram(od, start=start).underlay
    assert len(tri) == 5 + 5 + 4
    assert (tri[:5, 0] == start[0]).all() and (tri[5:10, 0] == 7).all() and (tri[10:, 0] == 14).all()
    assert (as_open_tangram(od).underlay[:5, 0] == 0).all()  # without starts: the first corner, as before


def test_the_coverage_is_the_area_of_the_closed_underlay_faces_not_of_y_c():
    """RESCH-6 sews one closed point per Y^c triangle: its closed Tangram is the dual of Y^c and stops at the
    outermost triangles' centres, so on an open surface it covers less than Y^c (its coverage used to be Y^c's)."""
    from smocknb.mesh import builtin_mesh
    from smocknb.pipeline import Pipeline
    from smocknb.seamless.design import surface_area

    mesh = builtin_mesh("hemisphere", 16)
    p = Pipeline(mesh=mesh, pattern="resch_6", field__lines=100)
    p.run("cut")
    cut = p.cut
    closed = surface_area(cut.Y_closed, cut.tangram.closed_triangles)
    total = surface_area(mesh.V, mesh.F)
    assert cut.coverage == pytest.approx(closed / total, rel=1e-12)
    yc = surface_area(p.field.yc.V, p.field.yc.F)
    assert closed < 0.98 * yc  # the rim band between Y^c's rim and the dual's is no longer counted
