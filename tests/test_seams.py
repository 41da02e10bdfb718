"""Translational patterns across seams: cylinders (a skirt) and a torus left open at the top (Fig. 7).

Surfaces are built procedurally (irregular triangulations: jittered vertices, random diagonals, a wavy hem
or tube), designed end to end, and checked by the independent checker from ``pattern.json`` alone.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from closed_surfaces import annulus, open_torus, torus

from smocknb import Pipeline
from smocknb.errors import MeshError
from smocknb.geometry.field import face_frames, smoothest_field, smoothness_operator
from smocknb.geometry.periodic import PeriodicPoisson, periodic_cut, round_translations
from smocknb.mesh import clean_mesh
from smocknb.stages.seam_energy import SeamEnergy
from smocknb.validity import check_pattern


def _skirt():
    V, F = annulus(nr=9, nt=56, r0=0.55, r1=0.9, seed=3)
    return clean_mesh(V, F, name="skirt")


@pytest.mark.parametrize("builder", ["skirt", "open_torus"])
def test_periodic_integration_rounds_seams_to_the_lattice(builder):
    V, F = annulus(8, 48, seed=1) if builder == "skirt" else open_torus(40, 20, seed=2)
    cut = periodic_cut(V, F)
    # a skirt is cut once (waist to hem); an opened torus along its two handle loops and to the opening
    assert cut.n_chains >= 1 and cut.basis.shape[1] == (1 if builder == "skirt" else 2)
    pp = PeriodicPoisson(V, F, cut)
    fr = face_frames(V, F)
    U = smoothest_field(fr, smoothness_operator(fr))
    X = np.stack([U, 1j * U], axis=1)
    lattice = np.array([[0.11, 0.02], [-0.03, 0.13]])
    pm = round_translations(pp, X, lattice)
    k = pm.translations @ lattice
    assert np.abs(k).max() > 1.0  # the field goes round: a real period, not a disk
    assert pm.seam_residual < 1e-9  # both sides related by a lattice vector exactly
    assert pm.flipped == 0
    # the rounded translations are the nearest lattice vectors of the continuous ones, or next to them
    assert np.abs(pm.continuous - pm.translations).max() < 1.5


def test_seam_energy_jacobian_matches_finite_differences():
    rng = np.random.default_rng(0)
    n = 12
    Y = rng.normal(size=(n, 2))
    pairs = np.array([[[0, 1], [6, 7]], [[1, 2], [7, 8]], [[2, 3], [8, 9]], [[4, 5], [10, 11]]])
    chains = [np.array([0, 1, 2]), np.array([3])]
    se = SeamEnergy(pairs, chains, 2 * n + 4, weight=0.3)
    r, J = se.residuals(Y)
    assert len(r) == 4 + 2 and J.shape == (6, 2 * n + 4)
    Jd = J.toarray()
    eps = 1e-6
    for c in range(2 * n):
        d = np.zeros(2 * n)
        d[c] = eps
        rp, _ = se.residuals(Y + d.reshape(-1, 2))
        rm, _ = se.residuals(Y - d.reshape(-1, 2))
        np.testing.assert_allclose((rp - rm) / (2 * eps), Jd[:, c], atol=1e-6, rtol=1e-5)
    # equal sides (a translation) give zero energy
    Y2 = Y.copy()
    Y2[6:10] = Y[0:4] + [3.0, -1.0]
    Y2[10:12] = Y[4:6] + [3.0, -1.0]
    assert se.energy(Y2) < 1e-20


def test_skirt_design_is_sewable(tmp_path):
    from smocknb.cli import main

    mesh = _skirt()
    import trimesh

    trimesh.Trimesh(mesh.V, mesh.F, process=False).export(tmp_path / "skirt.obj")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(["design", str(tmp_path / "skirt.obj"), "--pattern", "braid", "--lines", "160",
                     "--no-preview", "--out", str(tmp_path / "o")])
    assert code == 0
    data = json.loads((tmp_path / "o" / "pattern.json").read_text())
    res = check_pattern(data, mesh.V, mesh.F)
    assert data["converged"] is True
    assert res["E_shape"] < 1e-4 and res["unreferenced_vertices"] == 0
    assert res["seam_pairs"] > 0 and res["seams_ok"] and res["seam_length_error"] < 0.01
    assert res["overlap_fraction"] == 0 and res["stitch_crossings"] == 0 and res["stitch_edge_crossings"] == 0
    assert res["surface_distance"] < 0.05 and res["coverage"] > 0.6
    _seams_consistent(data)
    assert len(data["fabric"]["seam_chains"]) == 2  # the skirt's one seam, waist to hem, is one chain


def _seams_consistent(data):
    """Every seam pair joins two fabric edges whose ends are the same closed points, of equal length."""
    fab = data["fabric"]
    line_of = np.full(len(fab["vertices"]), -1)
    for k, ln in enumerate(fab["stitching_lines"]):
        line_of[ln] = k
    C = np.asarray(data["closed"]["vertices"])
    S = np.asarray(fab["seams"])
    for side_a, side_b in ((S[:, 0, 0], S[:, 1, 0]), (S[:, 0, 1], S[:, 1, 1])):
        np.testing.assert_allclose(C[line_of[side_a]], C[line_of[side_b]], atol=1e-9)
    chains = fab["seam_chains"]
    assert len(chains) % 2 == 0
    covered = sorted(e for c in chains if c["side"] == 0 for e in c["edges"])
    assert covered == list(range(len(S)))  # every seam pair in exactly one chain
    for c in chains:
        twin = chains[c["twin"]]
        assert twin["twin"] == chains.index(c) and twin["edges"] == c["edges"] and c["rotation_deg"] == 0
        e = c["edges"]
        # consecutive pairs continue each other on both sides (one side of a chain is one fabric path)
        assert (S[e[:-1], :, 1] == S[e[1:], :, 0]).all()
    assert len(data["closed"]["faces"]) == len(fab["underlay_faces"])


def test_disk_designs_write_no_seam_chains():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = Pipeline(mesh="builtin:saddle", pattern="braid", field__lines=60)
        p.run(until="optimize")
    from smocknb.export import pattern_dict

    d = pattern_dict(p, 1.0)
    assert d["fabric"]["seams"] == [] and "seam_chains" not in d["fabric"]
    assert p.cut.seam_data is None and p.field.uv_faces is None


def test_closed_surfaces_without_a_flat_metric_are_refused():
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=2)
    sphere = clean_mesh(s.vertices, s.faces, name="sphere")
    with pytest.raises(MeshError, match=r"genus 0.*only rotational patterns"):
        Pipeline(mesh=sphere, pattern="arrow").run(until="field")


def test_closed_torus_field_has_two_periods():
    V, F = torus(36, 16, seed=4)
    p = Pipeline(mesh=clean_mesh(V, F, name="torus"), pattern="arrow", field__lines=200)
    p.run(until="field")
    f = p.field
    assert f.uv_faces is not None and len(f.seam_vertices) >= 2
    assert np.linalg.matrix_rank(f.seam_translations.astype(float)) == 2
    assert f.distortion.flipped == 0


def test_opened_torus_design_is_sewable():
    """Fig. 7: a torus left open at the top (genus 1, one boundary loop), a thin irregular tube."""
    from smocknb.export import pattern_dict

    V, F = open_torus(nu=44, nv=16, r=0.2, seed=5)
    mesh = clean_mesh(V, F, name="opened torus")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = Pipeline(mesh=mesh, pattern="twisted_square", field__lines=180)
        p.run(until="optimize")
    assert p.optimize.converged
    assert np.linalg.matrix_rank(p.field.seam_translations.astype(float)) == 2  # both periods of the torus
    data = json.loads(json.dumps(pattern_dict(p, 1.0)))
    res = check_pattern(data)
    assert res["E_shape"] < 1e-4 and res["seams_ok"] and res["seam_pairs"] > 20
    assert res["overlap_fraction"] == 0 and res["stitch_crossings"] == 0 and res["stitch_edge_crossings"] == 0
    _seams_consistent(data)


def test_points_along_a_seam_are_sewn_to_their_twins():
    """Midpoints (and pleat-grid points) inside seam edges are matched at the same place along the twin."""
    from smocknb.geometry.arap import subdivide
    from smocknb.stages.preview import seam_edge_matches

    rest = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    T = np.array([[0, 1, 3], [0, 3, 2]])
    pairs = np.array([[[2, 0], [3, 1]]])  # left edge (0,1)->(0,0) sewn to the right edge (1,1)->(1,0)
    T2, R2, _ = subdivide(T, rest, levels=2)
    M = seam_edge_matches(pairs, T2, R2)
    assert len(M) == 3
    np.testing.assert_allclose(R2[M[:, 0], 0], 0.0)
    np.testing.assert_allclose(R2[M[:, 1], 0], 1.0)
    np.testing.assert_allclose(R2[M[:, 0], 1], R2[M[:, 1], 1])
    # points off the seams (the bottom and top edges) are not touched; no pairs, nothing to match
    assert not np.isin(M, np.flatnonzero((R2[:, 1] == 0) | (R2[:, 1] == 1))).any()
    assert len(seam_edge_matches(np.zeros((0, 2, 2), np.int64), T2, R2)) == 0


def test_distortion_figure_shows_the_seams_of_a_cut_surface():
    import matplotlib

    matplotlib.use("Agg")
    from smocknb import Pipeline
    from smocknb.notebook.views2d import distortion_figure, seam_edges_uv

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = Pipeline(mesh=_skirt(), pattern="braid", field__lines=80)
        p.run(until="field")
    E = seam_edges_uv(p.field)
    assert len(E) > 0
    # the waist (radius 0.55) holds as many cells as the hem (0.9): they must differ in size by about 0.9/0.55
    assert 1.3 < p.field.cell_stretch() < 2.0
    # both sides of the one seam: twice as many segments as mesh edges on the cut
    n_cut_edges = sum(len(v) - 1 for v in p.field.seam_vertices)
    assert len(E) == 2 * n_cut_edges
    fig = distortion_figure(p.field)
    assert len(fig.axes) == 4  # two histograms, the parameter domain and its colour bar
    from smocknb.mesh import builtin_mesh

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = Pipeline(mesh=builtin_mesh("hemisphere", 10), pattern="braid", field__lines=40)
        d.run(until="field")
    assert len(distortion_figure(d.field).axes) == 2  # a disk has no seams to show


def test_cell_stretch_is_the_spread_of_the_cell_scale():
    from smocknb.stages.periodic_field import cell_stretch

    sigma = np.ones((100, 2))
    area = np.ones(100)
    assert cell_stretch(sigma, area) == pytest.approx(1.0)
    sigma[50:] *= 2.0  # half the surface with cells twice the size
    assert cell_stretch(sigma, area) == pytest.approx(2.0)
    area[50:] = 1e-6  # ... on a negligible area: below the 2 % quantile
    assert cell_stretch(sigma, area) == pytest.approx(1.0)


def test_a_loop_round_a_pinch_is_spliced_into_its_seam_chain():
    """Side 0 runs 0 → 1 → 2 → 3 and, at vertex 2, round a small loop 2 → 10 → 11 → 2 (a pleat face touching
    the seam at a vertex); side 1 is its twin (vertex + 100). The walk goes straight on at 2; the loop is
    spliced in, so the seam is one chain whose consecutive pairs continue each other on both sides."""
    from smocknb.seams import _chains

    path = [(0, 1), (1, 2), (2, 3), (2, 10), (10, 11), (11, 2)]
    P = np.array([[[a, b], [a + 100, b + 100]] for a, b in path], dtype=np.int64)
    Q, chains = _chains(P)
    assert len(chains) == 1 and sorted(chains[0].tolist()) == list(range(len(path)))
    e = chains[0]
    assert (Q[e[:-1], :, 1] == Q[e[1:], :, 0]).all()
    ends = {int(Q[e[0], 0, 0]), int(Q[e[-1], 0, 1])}
    assert ends == {0, 3}


@pytest.mark.parametrize("surface,pattern,most", [("skirt", "leaf", 2), ("open_torus", "leaf", 3)])
def test_no_seam_chain_is_a_loop_another_chain_passes(surface, pattern, most):
    """A closed chain whose node another chain passes would be a part of that seam cut off: after the
    splice no such chain is left (the skirt's leaf pattern had a loop of 3 pairs as a chain of its own)."""
    V, F = annulus(10, 60) if surface == "skirt" else open_torus(nu=56, nv=20, r=0.3, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = Pipeline(mesh=clean_mesh(V, F, name=surface), pattern=pattern, field__lines=300)
        p.run(until="cut")
    sd = p.cut.seam_data
    S = sd.pairs
    assert sorted(int(k) for c in sd.chains for k in c) == list(range(len(S)))
    nodes = []
    for c in sd.chains:
        assert (S[c[:-1], :, 1] == S[c[1:], :, 0]).all()  # one fabric path on both sides
        nodes.append({(int(S[c[0], 0, 0]), int(S[c[0], 1, 0]))} | {(int(a), int(b)) for a, b in S[c, :, 1]})
    for i, c in enumerate(sd.chains):
        start, end = (int(S[c[0], 0, 0]), int(S[c[0], 1, 0])), (int(S[c[-1], 0, 1]), int(S[c[-1], 1, 1]))
        if start == end:
            assert not any(start in nodes[j] for j in range(len(nodes)) if j != i)
    assert len(sd.chains) <= most
