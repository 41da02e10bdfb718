"""N-fields with singularities, the cut graph and the seamless integer-grid map."""

from __future__ import annotations

import numpy as np
import pytest
from closed_surfaces import annulus, euler, genus2, sphere, torus

from smocknb.geometry.cutgraph import cut_graph
from smocknb.geometry.foldrepair import move_singularity, offending_singularities, repaired_map
from smocknb.geometry.nrosy import nfield
from smocknb.geometry.seamless import lattice_rotations, lattice_unit, seamless_map
from smocknb.mesh import builtin_mesh

SURFACES = {
    "sphere": (lambda: sphere(10, seed=3), 2),
    "sphere_rough": (lambda: sphere(7, seed=5, jitter=0.9), 2),
    "torus": (lambda: torus(36, 14, seed=1), 0),
    "torus_rough": (lambda: torus(24, 11, seed=2, jitter=0.8), 0),
    "genus2": (lambda: genus2(3), -2),
}
_cache: dict = {}


def mesh(name):
    if name not in _cache:
        _cache[name] = SURFACES[name][0]()
    return _cache[name]


def mean_edge(V, F):
    return float(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1).mean())


@pytest.mark.parametrize("name", list(SURFACES))
@pytest.mark.parametrize("N", [1, 2, 3, 4, 6])
def test_index_sum_is_euler_characteristic(name, N):
    V, F = mesh(name)
    chi = SURFACES[name][1]
    assert euler(V, F) == chi
    nf = nfield(V, F, N)
    assert int(nf.index.sum()) == N * chi  # exactly, as integers
    rep = nf.report()
    assert rep["singularities"] == len(nf.singularities)
    assert np.allclose(np.abs(nf.coeff), 1.0)


def test_boundary_alignment_follows_the_rim():
    d = builtin_mesh("hemisphere", 12)
    nf = nfield(d.V, d.F, 4, align_boundary=True)
    B = d.boundary_edges
    H = d.F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    face = {(int(a), int(b)): i // 3 for i, (a, b) in enumerate(H)}
    f = np.array([face[(int(a), int(b))] for a, b in B])
    t = d.V[B[:, 1]] - d.V[B[:, 0]]
    z = np.einsum("ij,ij->i", t, nf.frames.e1[f]) + 1j * np.einsum("ij,ij->i", t, nf.frames.e2[f])
    err = np.abs(np.angle((z / np.abs(z)) ** 4 / nf.coeff[f]))
    assert np.median(err) < 0.1
    free = nfield(d.V, d.F, 4)
    err_free = np.abs(np.angle((z / np.abs(z)) ** 4 / free.coeff[f]))
    assert np.median(err) < np.median(err_free)


def test_bad_symmetry_is_refused():
    V, F = mesh("sphere")
    with pytest.raises(ValueError, match="N=5"):
        nfield(V, F, 5)


@pytest.mark.parametrize("name", ["sphere", "torus", "genus2"])
@pytest.mark.parametrize("N", [3, 4, 6])
def test_cut_makes_a_disk_through_every_singularity(name, N):
    V, F = mesh(name)
    nf = nfield(V, F, N)
    cg = cut_graph(nf)
    Fc = cg.corner_vertex
    assert euler(np.zeros((cg.n_cut_vertices, 3)), Fc) == 1  # a disk
    on_cut = np.concatenate([ch.vertices for ch in cg.chains]) if cg.chains else np.zeros(0, np.int64)
    assert np.isin(np.flatnonzero(nf.index), on_cut).all()
    # combed: matching zero off the cut, constant along every chain
    assert (cg.matching[~cg.seam] == 0).all()
    for ch in cg.chains:
        k = np.where(ch.forward, cg.matching[ch.edges], -cg.matching[ch.edges]) % N
        assert (k == ch.k).all()
    if name != "sphere":  # handles are cut: the cut graph has a cycle (2g independent loops)
        se = np.flatnonzero(cg.seam)
        nv = len(np.unique(nf.edge_v[se]))
        assert len(se) - nv + 1 == 2 * (1 if name == "torus" else 2)


def test_cut_joins_boundary_loops():
    V, F = annulus()
    nf = nfield(V, F, 4)
    cg = cut_graph(nf)
    assert euler(np.zeros((cg.n_cut_vertices, 3)), cg.corner_vertex) == 1
    assert len(cg.chains) == 1  # one seam from the waist to the hem


def _check_map(nf, cg, sm, N):
    Rk = lattice_rotations(N)
    # exact transitions across every seam pair (after rounding): right = R left + t, t integer
    if len(sm.pairs):
        L, Rr, c = sm.pairs[:, 0], sm.pairs[:, 1], sm.pairs[:, 2]
        res = sm.pq[Rr] - np.einsum("nij,nj->ni", sm.R[c], sm.pq[L]) - sm.t[c]
        assert np.abs(res).max() < 1e-9
        assert np.abs(sm.t - np.rint(sm.t)).max() < 1e-9
        for ch, R in zip(cg.chains, sm.R, strict=True):
            assert (R == Rk[ch.k]).all()
    assert sm.closure_residual < 1e-9
    sp = sm.pq[sm.singular_copies]
    assert np.abs(sp - np.rint(sp)).max(initial=0) < 1e-9  # singularities on lattice points
    assert sm.integer_residual < 1e-9


@pytest.mark.parametrize("name,N", [("sphere", 3), ("sphere", 4), ("sphere", 6), ("torus", 4), ("torus", 6),
                                    ("torus_rough", 4), ("genus2", 3), ("genus2", 4)])
def test_seamless_map_is_exact_and_fold_free(name, N):
    V, F = mesh(name)
    nf = nfield(V, F, N)
    cg = cut_graph(nf)
    sm = seamless_map(nf, cg, h=0.6 * mean_edge(V, F))
    _check_map(nf, cg, sm, N)
    assert sm.flipped == 0
    assert (sm.face_orientation() > 0).all()


def test_folds_are_counted_never_hidden():
    V, F = mesh("genus2")
    nf = nfield(V, F, 6)
    cg = cut_graph(nf)
    sm = seamless_map(nf, cg, h=4 * mean_edge(V, F), max_trials=3)  # far too coarse a lattice
    _check_map(nf, cg, sm, 6)
    assert sm.flipped == int((sm.face_orientation() <= 0).sum())
    assert sm.flipped > 0


@pytest.mark.parametrize("N", [3, 4, 6])
def test_flat_disk_gives_the_plain_lattice(N):
    d = builtin_mesh("flat", 12)
    nf = nfield(d.V, d.F, N)
    cg = cut_graph(nf)
    assert cg.chains == [] and len(nf.singularities) == 0
    h = 0.1
    sm = seamless_map(nf, cg, h=h)
    uv = sm.uv * h
    xy = d.V[cg.cut_to_vertex, :2]
    # an exact similarity: uv = R xy + c with a rotation R (isometry at scale 1/h)
    A = np.c_[xy, np.ones(len(xy))]
    coef, *_ = np.linalg.lstsq(A, uv, rcond=None)
    assert np.abs(A @ coef - uv).max() < 1e-8
    M = coef[:2].T
    assert np.allclose(M @ M.T, np.eye(2), atol=1e-8) and np.linalg.det(M) > 0
    assert sm.flipped == 0


def _yc(V, F, N, h):
    from smocknb.geometry.latticemesh import lattice_mesh

    nf = nfield(V, F, N)
    cg = cut_graph(nf)
    sm = seamless_map(nf, cg, h=h)
    return nf, sm, lattice_mesh(nf, cg, sm)


@pytest.mark.parametrize("N", [3, 4, 6])
def test_flat_disk_lattice_mesh_is_regular(N):
    d = builtin_mesh("flat", 12)
    _, _, lm = _yc(d.V, d.F, N, 0.1)
    rep = lm.report(d.V, d.F)
    assert lm.F.shape[1] == (4 if N == 4 else 3)
    assert rep["flipped_faces"] == 0 and rep["irregular_interior"] == 0
    assert rep["edge_length_spread"] < 1e-6 and rep["angle_deviation_deg"] < 1e-4
    assert abs(rep["edge_length_mean"] - 0.1) < 1e-6
    assert rep["distance_to_surface_max"] < 1e-9


@pytest.mark.parametrize("N,valence", [(3, 4), (4, 3), (6, 5)])
def test_sphere_lattice_mesh_valences(N, valence):
    V, F = mesh("sphere")
    nf, _, lm = _yc(V, F, N, 0.8 * mean_edge(V, F))
    rep = lm.report(V, F)
    assert rep["flipped_faces"] == 0 and rep["irregular_interior"] == 0
    assert len(rep["singular_vertices"]) == len(nf.singularities)  # every singularity is a lattice point
    assert {s["valence"] for s in rep["singular_vertices"]} == {valence}
    # closed surface: every cell is assembled, Y^c is a closed sphere
    assert rep["boundary_vertices"] == 0
    assert len(lm.V) - len(lm.edges()) + len(lm.F) == 2
    regular = lm.singular == 0
    assert (lm.valence()[regular] == (4 if N == 4 else 6)).all()


@pytest.mark.parametrize("N", [3, 4, 6])
def test_annulus_lattice_mesh_is_one_piece_across_the_seam(N):
    V, F = annulus()
    _, sm, lm = _yc(V, F, N, 0.8 * mean_edge(V, F))
    assert sm.flipped == 0 and len(sm.pairs) > 0
    k = lm.F.shape[1]
    E = lm.edges()
    assert len(lm.V) - len(E) + len(lm.F) == 0  # an annulus: connected across its seam, no duplicates
    assert lm.report(V, F)["flipped_faces"] == 0
    assert k == (4 if N == 4 else 3)


@pytest.mark.parametrize("name", ["torus", "genus2"])
def test_quad_lattice_mesh_valences_with_negative_cones(name):
    V, F = mesh(name)
    nf, sm, lm = _yc(V, F, 4, 0.8 * mean_edge(V, F))
    assert sm.flipped == 0
    rep = lm.report(V, F)
    assert rep["flipped_faces"] == 0 and rep["irregular_interior"] == 0
    val = lm.valence()
    s = lm.singular != 0
    assert s.sum() == len(nf.singularities)
    pos, neg = lm.singular > 0, lm.singular < 0
    assert (val[pos] == 3).all()  # index +1/4 -> valence 3
    assert (val[neg] == 5).all()  # index -1/4 -> valence 5
    assert rep["boundary_vertices"] == 0


@pytest.mark.parametrize("name,N", [(s, n) for s in ("sphere", "sphere_rough", "torus", "torus_rough", "genus2")
                                    for n in (3, 4, 6)])
def test_closed_lattice_mesh_is_complete(name, N):
    """Every cell next to every cone and around every node of the cut is assembled: Y^c is closed and has
    the surface's Euler characteristic, and every cone sits on a vertex of the valence its index gives.
    (The tori with N = 3 fold once after rounding; the recovery moves one singularity.)"""
    V, F = mesh(name)
    nf0 = nfield(V, F, N)
    r = repaired_map(nf0, cut_graph(nf0), 0.6 * mean_edge(V, F))
    nf, sm, lm = _yc_map(r.nf, r.cg, r.sm)
    assert int(nf.index.sum()) == N * SURFACES[name][1]
    assert sm.flipped == 0
    assert lm.report(V, F)["flipped_faces"] == 0 and lm.dropped_faces == 0
    assert not lm.boundary_vertices().any()
    assert len(lm.V) - len(lm.edges()) + len(lm.F) == SURFACES[name][1]
    regular = 4 if N == 4 else 6
    val = lm.valence()
    assert (val[lm.singular == 0] == regular).all()
    # index k/N removes k sectors of the N around a vertex of the lattice (N = 4: 4 − k; N = 6: 6 − k;
    # N = 3: sectors of angle 2π/6 counted twice, 6 − 2k)
    s = lm.singular != 0
    assert s.sum() == len(nf.singularities)  # every cone is a vertex of Y^c
    step = 2 if N == 3 else 1
    assert (val[s] == regular - step * lm.singular[s]).all()


def test_closed_genus0_translational_refused_with_reason():
    from smocknb import Pipeline
    from smocknb.errors import MeshError
    from smocknb.mesh import clean_mesh

    V, F = sphere(6, seed=0)
    m = clean_mesh(V, F, name="ball")
    with pytest.raises(MeshError, match="needs singularities") as e:
        Pipeline(mesh=m, pattern="arrow").run(until="field")
    msg = str(e.value)
    assert "\n" not in msg and "rotational patterns (symmetry 3, 4 or 6)" in msg and "'ball'" in msg
    # a closed torus admits a field without singularities (tiled across its seams); genus 2 is refused
    Vg, Fg = genus2(3, smooth=4)
    with pytest.raises(MeshError, match=r"genus 2.*needs singularities"):
        Pipeline(mesh=clean_mesh(Vg, Fg, name="pretzel"), pattern="arrow").run(until="field")


@pytest.mark.parametrize("name,N", [("sphere", 4), ("torus", 6), ("genus2", 3)])
def test_lattice_unit_from_lines(name, N):
    from smocknb.geometry.seamless import lattice_points_estimate, lattice_unit, seamless_map_for_lines

    V, F = mesh(name)
    nf = nfield(V, F, N)
    cg = cut_graph(nf)
    lines = 150
    sm = seamless_map_for_lines(nf, cg, lines)
    assert abs(lattice_points_estimate(sm) / lines - 1.0) < 0.1
    assert sm.seam_residual < 1e-9
    # four times the lines: half the unit
    h4 = lattice_unit(V, F, N, 4 * lines)
    assert h4 == pytest.approx(0.5 * lattice_unit(V, F, N, lines))
    _, _, lm = _yc_map(nf, cg, sm)
    assert abs(len(lm.V) / lines - 1.0) < 0.15  # one stitching line per closed point


@pytest.mark.parametrize("lines", [0, -3, float("nan"), 10**9])
def test_lattice_unit_refuses_bad_lines(lines):
    from smocknb.errors import ParameterError
    from smocknb.geometry.seamless import lattice_unit

    V, F = mesh("sphere")
    with pytest.raises(ParameterError, match="lines"):
        lattice_unit(V, F, 4, lines)


def _yc_map(nf, cg, sm):
    from smocknb.geometry.latticemesh import lattice_mesh

    return nf, sm, lattice_mesh(nf, cg, sm)


@pytest.mark.parametrize("name", ["sphere", "torus", "torus_rough"])
@pytest.mark.parametrize("N", [2, 4, 6])
def test_nrosy_curl_rounds_reduce_curl(name, N):
    from smocknb.geometry.nrosy import curl

    V, F = mesh(name)
    c = [curl(nfield(V, F, N, iterations=it)) for it in (0, 1, 4)]
    assert c[1] < c[0] and c[2] <= c[1] + 1e-12, c
    nf = nfield(V, F, N, iterations=4)
    assert nf.index_sum == SURFACES[name][1]
    assert np.allclose(np.abs(nf.X), 1.0) and np.allclose(nf.coeff, nf.X**N)


def test_nrosy_curl_rounds_keep_alignment():
    from smocknb.geometry.nrosy import curl

    V, F = annulus(6, 36, seed=1)
    a, b = nfield(V, F, 4, align_boundary=True), nfield(V, F, 4, align_boundary=True, iterations=3)
    assert curl(b) < curl(a)
    H = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    from smocknb.geometry.meshops import boundary_halfedges

    hb = boundary_halfedges(F)
    f = hb // 3
    d = V[H[hb, 1]] - V[H[hb, 0]]
    z = np.einsum("ij,ij->i", d, b.frames.e1[f]) + 1j * np.einsum("ij,ij->i", d, b.frames.e2[f])
    # some root lies within 10° of the boundary tangent on every boundary face
    assert np.abs(np.angle((b.X[f] / z * abs(z)) ** 4)).max() / 4 < np.radians(10)


@pytest.mark.parametrize("kw", [{"iterations": -1}, {"curl_weight": -1.0}, {"closeness": 0.0}])
def test_nrosy_curl_rounds_refuse_bad_weights(kw):
    V, F = mesh("sphere")
    with pytest.raises(ValueError, match="iterations"):
        nfield(V, F, 4, **kw)


def test_moving_a_singularity_changes_one_matching_and_keeps_the_map_exact():
    V, F = mesh("torus")
    nf = nfield(V, F, 3)
    v = int(nf.singularities[0, 0])
    s = int(nf.index[v])
    ev = nf.edge_v
    nb = np.unique(np.concatenate([ev[ev[:, 0] == v, 1], ev[ev[:, 1] == v, 0]]))
    w = int(next(x for x in nb if nf.index[x] == 0))
    moved = move_singularity(nf, v, w)
    assert moved is not None
    assert moved.index[v] == 0 and moved.index[w] == s
    assert int(moved.index.sum()) == int(nf.index.sum())  # still N·χ
    assert (moved.matching != nf.matching).sum() == 1  # one period jump changed, the roots kept
    assert np.array_equal(moved.X, nf.X)
    cg = cut_graph(moved)
    assert np.isin(w, np.concatenate([ch.vertices for ch in cg.chains]))  # the cut passes through w
    sm = seamless_map(moved, cg, h=0.8 * mean_edge(V, F))
    _check_map(moved, cg, sm, 3)


def test_moving_a_singularity_refuses_what_it_cannot_do():
    V, F = mesh("torus")
    nf = nfield(V, F, 3)
    sing = nf.singularities[:, 0]
    regular = int(np.flatnonzero(nf.index == 0)[0])
    assert move_singularity(nf, regular, int(sing[0])) is None  # v regular
    far = int(np.argmax(np.linalg.norm(V - V[sing[0]], axis=1)))
    assert move_singularity(nf, int(sing[0]), far) is None  # not a neighbour
    if len(sing) > 1:
        assert move_singularity(nf, int(sing[0]), int(sing[1])) is None  # w singular or not adjacent


@pytest.mark.parametrize("nu,nv,seed,lines", [(40, 16, 1, 170), (48, 20, 0, 170)])
def test_folding_rounding_is_repaired_by_moving_a_singularity(nu, nv, seed, lines):
    """Small tori whose 3-field rounds to a folded map at a coarse lattice: moving the singularity next to
    the fold gives a fold-free exact map and a closed Y^c."""
    from smocknb.geometry.latticemesh import lattice_mesh

    V, F = torus(nu, nv, seed=seed)
    nf = nfield(V, F, 3)
    cg = cut_graph(nf)
    h = lattice_unit(V, F, 3, lines)
    first = seamless_map(nf, cg, h)
    assert first.flipped > 0  # the rounding folds here
    assert len(offending_singularities(nf, first)) > 0
    r = repaired_map(nf, cg, h)
    assert r.flipped_before == first.flipped
    assert r.sm.flipped == 0 and len(r.moves) >= 1
    _check_map(r.nf, r.cg, r.sm, 3)
    assert int(r.nf.index.sum()) == 0
    v, w, k = r.moves[-1]
    assert r.nf.index[v] == 0 and r.nf.index[w] == k != 0
    lm = lattice_mesh(r.nf, r.cg, r.sm)
    assert lm.report(V, F)["flipped_faces"] == 0
    assert len(lm.V) - len(lm.edges()) + len(lm.F) == 0


def test_a_fold_the_recovery_cannot_repair_stays_counted():
    V, F = mesh("genus2")
    nf = nfield(V, F, 6)
    cg = cut_graph(nf)
    r = repaired_map(nf, cg, h=4 * mean_edge(V, F), max_trials=3, max_evaluations=4)  # far too coarse
    assert r.evaluations <= 4
    assert r.sm.flipped > 0
    assert r.sm.flipped == int((r.sm.face_orientation() <= 0).sum())
    assert r.sm.flipped <= r.flipped_before


def test_design_field_takes_the_repaired_map():
    """The seamless design's Y^c is built through the recovery: a torus whose 3-field folds after rounding at
    170 lines (two cones of one sign 0.77 lattice units apart) gets its closed Y^c, and what the recovery did is
    reported (cones spread or cancelled, singularities moved) with the total index kept."""
    from smocknb.geometry.cutgraph import cut_graph
    from smocknb.geometry.seamless import seamless_map
    from smocknb.seamless.design import build_yc, lattice_spacing

    V, F = torus(40, 16, seed=1)
    nf = nfield(V, F, 3)
    assert seamless_map(nf, cut_graph(nf), lattice_spacing(V, F, 3, 170)).flipped > 0  # folds as given
    b = build_yc(V, F, 3, 170)
    yc = b.yc
    assert yc.report(V, F)["flipped_faces"] == 0
    assert len(yc.V) - len(yc.edges()) + len(yc.F) == 0
    assert int(b.singularities[:, 1].sum()) == 0
    assert (yc.singular != 0).sum() == len(b.singularities)
    assert b.cones is not None and b.cones.cancelled + b.cones.spread >= 1
    assert b.cones.closest_after > b.cones.closest_before
    assert b.moved is not None
    for v, w, k in b.moved:  # moves, if any, end on a cone
        assert k != 0 and v != w


def test_field_stage_reports_the_fold_recovery():
    """The field stage of a RESCH-3 design on a torus whose rounding folds reports the cones the recovery
    spread or cancelled (its row), moved singularities with index and position, and the unfolded case says
    none."""
    from dataclasses import replace

    from smocknb import Pipeline
    from smocknb.mesh import clean_mesh

    V, F = torus(40, 16, seed=1)
    p = Pipeline(mesh=clean_mesh(V, F, name="torus"), pattern="resch_3", field__lines=170)
    p.run(until="field")
    fld = p.field
    c = fld.cones
    assert c is not None
    row = dict(fld.rows())["cones at the lattice's scale (fold recovery)"]
    assert row.startswith(f"{c.before} → {c.after} cones: {c.cancelled} ± pair(s) cancelled, {c.spread} move(s)")
    assert f"{c.closest_before:.2f} → {c.closest_after:.2f} lattice units" in row
    s = fld.singularities
    w, k = int(s[0, 0]), int(s[0, 1])
    moved = replace(fld, moved=np.array([[w + 1, w, k]]))  # the row of a moved singularity
    mrow = dict(moved.rows())["singularities moved (fold recovery)"]
    assert mrow.startswith("1: ") and f"vertex {w + 1} → {w}" in mrow and f"{k:+d}/3" in mrow
    assert f"at ({', '.join(f'{x:.3g}' for x in fld.singularity_positions[0])})" in mrow
    V2, F2 = torus(40, 16, seed=1)
    q = Pipeline(mesh=clean_mesh(V2, F2, name="torus"), pattern="resch_3", field__lines=300)
    q.run(until="field")
    if q.field.cones is None:
        assert dict(q.field.rows())["cones at the lattice's scale (fold recovery)"] == "none"
    if len(q.field.moved) == 0:
        assert dict(q.field.rows())["singularities moved (fold recovery)"] == "none"


def test_direction_constraint_aligns_the_n_field():
    """One world direction as user directions: on a Pringle one of the N roots follows its projection."""
    from smocknb.geometry.nrosy import direction_constraint

    m = builtin_mesh("saddle", 12)
    d = np.array([np.cos(0.5), np.sin(0.5), 0.0])
    faces, dirs = direction_constraint(m.V, m.F, d)
    assert len(faces) == len(m.F) and np.allclose(np.linalg.norm(dirs, axis=1) > 0.3, True)
    for N in (3, 4):
        free, aligned = nfield(m.V, m.F, N), nfield(m.V, m.F, N, constraints=(faces, dirs), weight=10.0)

        def misalignment(nf):
            fr = nf.frames
            z = np.einsum("ij,ij->i", dirs, fr.e1[faces]) + 1j * np.einsum("ij,ij->i", dirs, fr.e2[faces])
            return float(np.abs(np.angle((nf.X[faces] / z) ** nf.N)).mean()) / nf.N

        assert misalignment(aligned) < np.radians(3) < misalignment(free)
    vertical = direction_constraint(m.V, m.F, [0.0, 0.0, 1.0])  # normal to the (nearly flat) middle
    assert len(vertical[0]) < len(m.F)


def test_seamless_field_stage_parameters_reach_the_field():
    """field__rounds, field__align='boundary' and 'direction' change the RESCH-3 field stage's Y^c; bad
    values and contradictory combinations are refused in one line."""
    from smocknb import Pipeline
    from smocknb.errors import ParameterError

    m = builtin_mesh("saddle", 16)

    def yc(**kw):
        p = Pipeline(mesh=m, pattern="resch_3", field__lines=80, **kw)
        p.run(until="field")
        return p.field

    base = yc()
    assert len(base.singularities) == 0
    boundary = yc(field__align="boundary")  # a disk's boundary turns once: aligned, it forces cones
    assert len(boundary.singularities) > 0 and boundary.report["flipped_faces"] == 0
    assert int(boundary.singularities[:, 1].sum()) != 0
    direction = yc(field__align="direction", field__direction=30.0)
    rounds = yc(field__rounds=5)
    for other in (direction, rounds):
        assert other.report["flipped_faces"] == 0
        assert len(other.yc.V) != len(base.yc.V) or not np.allclose(other.yc.V, base.yc.V)
    for bad in ({"field__rounds": -1}, {"field__rounds": 21}, {"field__rounds": "five"}):
        with pytest.raises(ParameterError, match="field__rounds"):
            Pipeline(mesh=m, pattern="resch_3", **bad).run("field")
    with pytest.raises(ParameterError, match="field__rounds"):
        Pipeline(mesh=m, pattern="arrow", field__rounds=3).run("field")
    with pytest.raises(ParameterError, match="field__align='direction' and field__singularity"):
        Pipeline(mesh=m, pattern="resch_3", field__align="direction", field__singularity=-1).run("field")
