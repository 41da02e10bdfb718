"""The Tangram on Y^c, its cut and its opening (smocknb.seamless), on procedural closed and curved surfaces."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from closed_surfaces import sphere, torus

from smocknb.errors import MeshError, PatternError
from smocknb.geometry.cutgraph import cut_graph
from smocknb.geometry.latticemesh import lattice_mesh
from smocknb.geometry.nrosy import nfield
from smocknb.geometry.seamless import seamless_map
from smocknb.mesh import builtin_mesh
from smocknb.resch import resch_3, resch_4, resch_6
from smocknb.seamless.closed import closed_tangram
from smocknb.seamless.cut import _rot_matrix, cut_yc
from smocknb.seamless.fans import half_edges, vertex_fans
from smocknb.seamless.opened import open_tangram
from smocknb.seamless.reference import pattern_reference

PATTERNS = {3: resch_3, 4: resch_4}


def _mean_edge(V, F):
    return float(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1).mean())


def _yc(V, F, N, h, index=None):
    """Y^c from the seamless pipeline; ``index`` asks for one singularity of that index at the origin."""
    cons = None
    if index is not None:
        c = V[F].mean(axis=1)
        phi = index * np.arctan2(c[:, 1], c[:, 0])
        cons = (np.arange(len(F)), np.stack([np.cos(phi), np.sin(phi), 0 * phi], axis=1))
    nf = nfield(V, F, N, constraints=cons, weight=10.0)
    cg = cut_graph(nf)
    return lattice_mesh(nf, cg, seamless_map(nf, cg, h=h))


def _surface(name, N):
    if name == "sphere":
        V, F = sphere(8, seed=3)
        return _yc(V, F, N, 0.8 * _mean_edge(V, F))
    if name == "torus":
        V, F = torus(30, 12, seed=1)
        return _yc(V, F, N, 0.8 * _mean_edge(V, F))
    if name == "pringle":
        d = builtin_mesh("saddle", 16)
        return _yc(d.V, d.F, N, _mean_edge(d.V, d.F), index=-1.0 / N)
    d = builtin_mesh("hemisphere", 16)
    return _yc(d.V, d.F, N, _mean_edge(d.V, d.F))


_cache: dict = {}


def build(name, N):
    key = (name, N)
    if key not in _cache:
        if N not in _cache:
            _cache[N] = pattern_reference(PATTERNS[N]())
        ref = _cache[N]
        lm = _surface(name, N)
        cut = cut_yc(lm.F, ref)
        xc = closed_tangram(cut, ref)
        _cache[key] = (lm, ref, cut, xc, open_tangram(cut, ref, xc))
    return _cache[key]


CASES = [(s, N) for s in ("sphere", "torus", "pringle", "hemisphere") for N in (3, 4)]


def _components(n, faces):
    """Connected pieces of a set of polygons over n vertices (vertices of no polygon are not counted)."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    a = np.concatenate([np.asarray(f) for f in faces])
    b = np.concatenate([np.roll(np.asarray(f), 1) for f in faces])
    _, lab = connected_components(sp.coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n)), directed=False)
    return len(np.unique(lab[a]))


def _euler_yc(F):
    k = F.shape[1]
    E = np.unique(np.sort(np.concatenate([F[:, [i, (i + 1) % k]] for i in range(k)]), axis=1), axis=0)
    return len(np.unique(F)) - len(E) + len(F)


def test_reference_reads_sectors_and_refuses_face_centred_patterns():
    assert pattern_reference(resch_3()).faces_per_sector == 2
    assert pattern_reference(resch_4()).faces_per_sector == 1
    with pytest.raises(PatternError, match="RESCH-6 is centred on faces"):
        pattern_reference(resch_6())
    from smocknb import load_pattern

    with pytest.raises(PatternError, match="no vertex-centred rule"):
        pattern_reference(load_pattern("arrow"))


@pytest.mark.parametrize("name,N", CASES)
def test_cut_is_a_lattice_disk_through_every_singularity(name, N):
    lm, _ref, cut, _, _ = build(name, N)
    assert cut.euler_characteristic() == 1
    inner = np.zeros(len(lm.V), dtype=bool)
    inner[cut.fans.vertex[cut.fans.cycle]] = True
    sing = np.flatnonzero((lm.singular != 0) & inner)  # a singularity on a hole of Y^c is on the rim, not a cone
    assert len(cut.cones) >= 1 and {c.vertex for c in cut.cones} >= set(sing.tolist())
    on_cut = np.concatenate([ch.vertices for ch in cut.chains])
    assert all(c.vertex in on_cut for c in cut.cones)
    k = cut.F.shape[1]
    ia, jb = cut.edge_h % k, cut.he.twin[cut.edge_h] % k
    qa_f, qb_f = cut.q[cut.edge_f, ia], cut.q[cut.edge_f, (ia + 1) % k]
    qb_g, qa_g = cut.q[cut.edge_g, jb], cut.q[cut.edge_g, (jb + 1) % k]
    off = ~cut.seam
    assert (qa_f[off] == qa_g[off]).all() and (qb_f[off] == qb_g[off]).all()  # one chart off the cut
    steps = 4 if N == 4 else 6
    for ch in cut.chains:  # one lattice element per chain (right side -> left side of the chain)
        e, fw = ch.edges, ch.forward
        r = cut.rotation[e] * (1 if N == 4 else 2)
        assert (qa_f[e] == np.einsum("ei,eij->ej", qa_g[e], np.stack([_rot_matrix(N, int(x)) for x in r]))
                + cut.translation[e]).all()
        assert (qb_f[e] == np.einsum("ei,eij->ej", qb_g[e], np.stack([_rot_matrix(N, int(x)) for x in r]))
                + cut.translation[e]).all()
        r_lr = np.where(fw, r, -r) % steps
        t_lr = np.array([t if f else -t @ _rot_matrix(N, -int(x)) for t, f, x in zip(cut.translation[e], fw, r,
                                                                                     strict=True)])
        assert (r_lr == r_lr[0]).all() and (t_lr == t_lr[0]).all()
        assert r_lr[0] == ch.k * (1 if N == 4 else 2)


@pytest.mark.parametrize("name,N", CASES)
def test_closed_tangram_tiles_the_surface(name, N):
    lm, ref, cut, xc, _ = build(name, N)
    # rim closed points keep no pleat: a cell whose corners all lie on the rim then stands alone (a disk)
    extra = _components(xc.n_vertices, xc.faces()) - 1
    # a vertex of Y^c where two holes touch has two fans: X^c keeps them apart (Y^c split there)
    split = len(cut.fans) - len(lm.edges()) + len(lm.F)
    assert xc.euler_characteristic() - extra == split
    assert name != "sphere" or (extra == 0 and split == _euler_yc(lm.F))
    S = xc.sides()
    assert len(np.unique(S, axis=0)) == len(S)  # every directed side once: an oriented surface
    _und, cnt = np.unique(np.sort(S, axis=1), axis=0, return_counts=True)
    if name == "sphere" and not lm.boundary_vertices().any():
        assert (cnt == 2).all()
    # every Y^c edge is an underlay edge between the open vertices of its two closed points
    k = lm.F.shape[1]
    Su = np.concatenate([xc.underlay[:, [i, (i + 1) % k]] for i in range(k)])
    lines = np.unique(np.sort(xc.line[Su], axis=1), axis=0)
    yedges = np.unique(np.sort(np.concatenate([lm.F[:, [i, (i + 1) % k]] for i in range(k)]), axis=1), axis=0)
    assert np.array_equal(lines, yedges)
    # open vertices: m per closed point (m sectors), N at a regular point
    fans = cut.fans
    m = ref.sectors(fans.size)
    assert xc.n_vertices == int(m[fans.cycle].sum()) + int(np.bincount(xc.line)[fans.vertex[~fans.cycle]].sum())
    sizes = np.array([len(p) for p in xc.pleats])
    assert (sizes == 2 * ref.sectors(fans.size[fans.cycle])).all()


def _star(xc, cut, v):
    fans = cut.fans
    j = int(np.flatnonzero((fans.vertex == v) & fans.cycle)[0])
    faces = fans.he[fans.ptr[j]:fans.ptr[j + 1]] // cut.he.k
    verts = np.unique(xc.underlay[faces])
    _, cnt = np.unique(xc.line[verts], return_counts=True)
    return len(faces), len(verts), sorted(int(c) for c in cnt if c > 1)


@pytest.mark.parametrize("name,N", CASES)
def test_star_of_every_closed_point_is_the_local_rule(name, N):
    from smocknb import close_tangram
    from smocknb.local_rule import local_patch, sector_of

    _, ref, cut, xc, _ = build(name, N)
    sector = sector_of(close_tangram(PATTERNS[N]()), N)
    fans = cut.fans
    cones = [c.vertex for c in cut.cones]
    wants: dict = {}
    seen_regular = seen_singular = 0
    for j in np.flatnonzero(fans.cycle):
        v = int(fans.vertex[j])
        m = int(ref.sectors(fans.size[j]))
        if m not in wants:
            patch = local_patch(sector, m)
            wants[m] = (len(patch.faces), len(patch.X_open), sorted(len(g) for g in patch.groups))
        want = wants[m]
        star = _star(xc, cut, v)
        # the local rule describes one isolated point: skip points next to the rim or to another cone
        nb = np.unique(xc.line[np.unique(xc.underlay[fans.he[fans.ptr[j]:fans.ptr[j + 1]] // cut.he.k])])
        if np.isin(nb, fans.vertex[~fans.cycle]).any() or np.isin(np.setdiff1d(nb, [v]), cones).any():
            continue
        assert star == want, (v, m, star, want)
        seen_regular += m == N
        seen_singular += m != N
    assert seen_regular > 10 and seen_singular >= 1


@pytest.mark.parametrize("name,N", CASES)
def test_open_tangram_is_a_disk_whose_seams_sew_back(name, N):
    _lm, _ref, _cut, xc, xo = build(name, N)
    extra = _components(len(xo.X), xo.faces()) - 1
    assert xo.euler_characteristic() - extra == 1
    assert name != "sphere" or extra == 0
    S = polygon_sides_of(xo)
    assert len(np.unique(S, axis=0)) == len(S)
    # underlay faces are never split: X^o has every Y^c face whole, on the same closed vertices
    assert np.array_equal(xo.to_closed[xo.underlay], xc.underlay)
    # sewing: twin vertices share their identity, every X^c vertex is there, halves rebuild each pleat ring
    assert set(xo.sewn[xo.kind == 0].tolist()) == set(range(xc.n_vertices))
    ring_of = {int(v): r for v, r in zip(xc.pleat_line, xc.pleats, strict=True)}
    halves = defaultdict(list)
    for h in xo.halves:
        halves[h.line].append(h)
    for v, hs in halves.items():
        ring = ring_of[v]
        got = np.concatenate([h.corners for h in hs])
        assert set(got.tolist()) == set(ring.tolist())
        n_twin = sum(h.start_twin for h in hs)
        assert len(got) - n_twin == len(ring)
        doubled = np.r_[ring, ring]
        for h in hs:  # each half is an arc of the ring, in the ring's order
            i0 = int(np.flatnonzero(ring == h.corners[0])[0])
            assert np.array_equal(doubled[i0:i0 + len(h.corners)], h.corners)
    # seams: twin edges of equal length, turned by the chain's rotation
    for s in xo.seams:
        a = xo.X[s.C[:, 1]] - xo.X[s.C[:, 0]]
        b = xo.X[s.C_twin[:, 1]] - xo.X[s.C_twin[:, 0]]
        assert np.allclose(np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1), atol=1e-12)
        turn = np.arctan2(b[:, 0] * a[:, 1] - b[:, 1] * a[:, 0], np.einsum("ij,ij->i", a, b))
        d = np.mod(turn - s.rotation * 2 * np.pi / N + np.pi, 2 * np.pi) - np.pi
        assert np.abs(d).max() < 1e-9
        assert np.array_equal(xo.sewn[s.C], xo.sewn[s.C_twin])
    assert xo.lost_seam_edges == 0 or name != "sphere"


def polygon_sides_of(xo):
    from smocknb.seamless.closed import polygon_sides

    return polygon_sides(xo.faces())


@pytest.mark.parametrize("name,N", CASES)
def test_gap_at_every_cone_is_its_index(name, N):
    _, _, cut, _, xo = build(name, N)
    swept = defaultdict(float)
    for h in xo.halves:
        swept[h.line] += xo.centre_angle(h)
    cones = {c.vertex: c for c in cut.cones}
    for v, a in swept.items():
        if v in cones:
            p, q = cones[v].index
            assert abs((2 * np.pi - a) - 2 * np.pi * p / q) < 1e-9
            assert abs(a - cones[v].theta) < 1e-9
        else:
            assert abs(a - 2 * np.pi) < 1e-9
    ends = [(s.cone_start, s.theta_start) for s in xo.seams] + [(s.cone_end, s.theta_end) for s in xo.seams]
    for v, th in ends:
        if v >= 0:
            assert th == cones[v].theta


def test_flat_patch_is_the_periodic_pattern():
    d = builtin_mesh("flat", 10)
    for N in (3, 4):
        lm = _yc(d.V, d.F, N, 0.15)
        ref = pattern_reference(PATTERNS[N]())
        cut = cut_yc(lm.F, ref)
        assert not cut.cones and not cut.seam.any()
        xc = closed_tangram(cut, ref)
        xo = open_tangram(cut, ref, xc)
        assert not xo.halves and xo.euler_characteristic() == 1
        # every underlay edge has the pattern's open length (1 for RESCH-3's unit triangles)
        k = lm.F.shape[1]
        L = np.linalg.norm(xo.X[xo.underlay] - xo.X[np.roll(xo.underlay, -1, axis=1)], axis=2)
        assert np.ptp(L) < 1e-9
        assert len(xo.X) == len(xc.line) and k == ref.k


def test_bad_lattice_meshes_are_refused():
    ref3, ref4 = pattern_reference(resch_3()), pattern_reference(resch_4())
    lm, _, _, _, _ = build("sphere", 4)
    with pytest.raises(PatternError, match="needs a lattice mesh of 3-gons"):
        cut_yc(lm.F, ref3)
    # an icosahedron: valence 5 cannot be built from RESCH-3 sectors of two triangles
    t = (1 + 5 ** 0.5) / 2
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=float)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    assert V.shape[0] == 12
    with pytest.raises(PatternError, match="sectors of 2"):
        cut_yc(F, ref3)
    with pytest.raises(MeshError, match="non-manifold or not consistently oriented"):
        cut_yc(np.r_[lm.F, lm.F[:1]], ref4)
    with pytest.raises(MeshError, match="non-negative"):
        cut_yc(np.r_[lm.F, [[-1, 0, 1, 2]]], ref4)
    with pytest.raises(MeshError, match="repeats a vertex"):
        cut_yc(np.r_[lm.F, [[0, 0, 1, 2]]], ref4)
    with pytest.raises(MeshError, match="integer index array"):
        cut_yc(lm.F.astype(float), ref4)


def test_fans_walk_boundary_and_cut_vertices():
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])  # a closed fan around 0 (a square pyramid rim)
    he = half_edges(F)
    fans = vertex_fans(he)
    j = int(np.flatnonzero(fans.vertex == 0)[0])
    assert fans.cycle[j] and fans.size[j] == 4
    assert not fans.cycle[fans.vertex != 0].any()  # the rim vertices are on the boundary
    blocked = np.zeros(len(he.twin), dtype=bool)
    h = int(np.flatnonzero((he.origin == 0) & (he.target == 2))[0])
    blocked[[h, he.twin[h]]] = True
    cut = vertex_fans(he, blocked)
    assert sorted(cut.size[cut.vertex == 0].tolist()) == [4]  # cut once: one open fan of four faces
    assert not cut.cycle[cut.vertex == 0].any()


@pytest.mark.parametrize("name,N", [("sphere", 4), ("pringle", 3), ("hemisphere", 3)])
def test_seam_energy_vanishes_on_the_opened_pattern_and_its_jacobian_is_exact(name, N):
    from smocknb.seamless.energy import seam_energy, seam_residuals, seam_terms

    _, _, cut, _, xo = build(name, N)
    terms = seam_terms(xo)
    assert len(terms.lengths) == len(xo.seam_edges()) and len(terms.angles) > 0
    cone_halves = [h for h in xo.halves if h.line in {c.vertex for c in cut.cones}]
    assert len(terms.cones) == len(cone_halves) >= 1
    for c in cut.cones:  # the parts of a cone's pleat keep angles summing to its cone angle
        assert abs(sum(t for t, (j, _, _) in zip(terms.theta, terms.cones, strict=True)
                       if xo.line[j] == c.vertex) - c.theta) < 1e-9
    assert seam_energy(xo.X, terms) < 1e-20  # X^o is seamless as built: equal twins, cone angles exact
    rng = np.random.default_rng(0)
    Y = xo.X + 0.05 * rng.normal(size=xo.X.shape)
    _, J = seam_residuals(Y, terms)
    assert seam_energy(Y, terms) > 1e-4 and J.shape == (terms.n_residuals, 2 * len(Y))
    touched = np.unique(np.concatenate([terms.lengths.ravel(), terms.angles.ravel(), terms.cones.ravel()]))
    cols = np.concatenate([2 * touched, 2 * touched + 1])
    h = 1e-6
    for c in rng.choice(cols, size=min(40, len(cols)), replace=False):
        dY = np.zeros(Y.size)
        dY[c] = h
        rp, _ = seam_residuals(Y + dY.reshape(Y.shape), terms)
        rm, _ = seam_residuals(Y - dY.reshape(Y.shape), terms)
        fd = (rp - rm) / (2 * h)
        assert np.abs(fd - J[:, c].toarray().ravel()).max() < 1e-6 * max(1.0, np.abs(fd).max())


def test_seam_energy_sees_a_wrong_cone_angle():
    from smocknb.seamless.energy import SeamTerms, seam_energy, seam_terms

    _, _, _, _, xo = build("sphere", 4)
    t = seam_terms(xo)
    wrong = SeamTerms(lengths=t.lengths[:0], angles=t.angles[:0], cones=t.cones, theta=t.theta + 0.3)
    assert abs(seam_energy(xo.X, wrong) - len(t.cones) * 0.09 / (2 * np.pi)) < 1e-12


def test_overlapping_faces_found_exactly():
    from smocknb.seamless.overlap import overlapping_faces

    X = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5], [2, 0], [2, 1],
                  [3, 0], [4, 0], [4, 1], [3, 1]], dtype=float)
    F = np.array([[0, 1, 2, 3], [4, 5, 6, 7], [1, 8, 9, 2], [10, 11, 12, 13]])
    assert overlapping_faces(X, F).tolist() == [[0, 1], [1, 2]]  # 0 and 2 only share an edge; 3 touches 2 at none
    assert overlapping_faces(X, F[[0, 2, 3]]).tolist() == []


def test_open_tangram_overlaps_itself_only_around_a_negative_cone():
    from smocknb.seamless.overlap import overlapping_faces

    for N in (3, 4):
        _, _, cut, _, xo = build("pringle", N)
        assert all(c.m > N for c in cut.cones)  # index −1/N: more than 2π of material around the cone
        ov = overlapping_faces(xo.X, xo.underlay)
        assert len(ov) > 0
        # the overlap is the fan around the cone laid over itself: it contains faces at the cone
        at_cone = np.isin(cut.F, [c.vertex for c in cut.cones]).any(axis=1)
        assert at_cone[np.unique(ov)].any()
    d = builtin_mesh("flat", 8)
    lm = _yc(d.V, d.F, 4, 0.15)
    ref = pattern_reference(resch_4())
    cut = cut_yc(lm.F, ref)
    xo = open_tangram(cut, ref, closed_tangram(cut, ref))
    assert len(overlapping_faces(xo.X, xo.underlay)) == 0


@pytest.mark.parametrize("N", [3, 4])
def test_negative_cone_split_into_pieces_that_do_not_overlap(N):
    from smocknb.seamless.energy import seam_energy, seam_terms
    from smocknb.seamless.overlap import overlapping_faces
    from smocknb.seamless.pieces import pieces, split_negative_cones, spread_pieces, vertex_pieces

    _, ref, cut0, _, _ = build("pringle", N)
    cut = split_negative_cones(cut0)
    assert cut.seam.sum() > cut0.seam.sum() and (cut.seam | ~cut0.seam).all()  # only cuts added
    xc = closed_tangram(cut, ref)
    xo = open_tangram(cut, ref, xc)
    face_piece = pieces(cut)
    n_pieces = len(np.unique(face_piece))
    assert n_pieces >= 2
    ov = overlapping_faces(xo.X, xo.underlay)
    assert len(ov) > 0 and (face_piece[ov[:, 0]] != face_piece[ov[:, 1]]).all()  # no overlap inside a piece
    lab = vertex_pieces(xo, face_piece)
    assert (lab >= 0).all() and len(np.unique(lab)) == n_pieces
    extra = _components(len(xo.X), xo.faces()) - n_pieces  # cells standing alone at the rim
    assert xo.euler_characteristic() - extra == n_pieces  # every piece a disk
    X = spread_pieces(xo, face_piece)
    assert len(overlapping_faces(X, xo.underlay)) == 0
    assert seam_energy(X, seam_terms(xo)) < 1e-20  # pieces moved rigidly: the seams still match
    between = [s for s in xo.seams if (lab[s.C[:, 0]] != lab[s.C_twin[:, 0]]).any()]
    assert between  # seams joining two pieces


def test_twisted_resch_3_opens_seamlessly_too():
    from smocknb.seamless import seamless_tangram
    from smocknb.seamless.energy import seam_energy, seam_terms

    lm, _, cut, xc, _ = build("sphere", 3)
    st = seamless_tangram(lm.F, resch_3(100.0))  # same cell rule, other open geometry (Fig. 24)
    xo = st.open
    assert xo.euler_characteristic() == 1 and st.closed.n_vertices == xc.n_vertices
    assert seam_energy(xo.X, seam_terms(xo)) < 1e-20
    swept = defaultdict(float)
    for h in xo.halves:
        swept[h.line] += xo.centre_angle(h)
    cones = {c.vertex: c.theta for c in cut.cones}
    assert all(abs(a - cones.get(v, 2 * np.pi)) < 1e-9 for v, a in swept.items())
