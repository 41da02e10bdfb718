"""The seamless design pipeline end to end: RESCH patterns on closed and curved surfaces (issue: seamless
smocking). Small procedural meshes keep the suite fast."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from closed_surfaces import blob, holed_shell, sphere, torus

from smocknb.errors import MeshError, ParameterError
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.pipeline import Pipeline
from smocknb.seamless.design import gauge_free_columns_per_piece, lattice_spacing
from smocknb.stages.seamless_optimize import SEAM_TOLERANCE, seam_mismatch

_runs: dict = {}


def surface(name: str) -> tuple[Mesh, dict]:
    if name == "sphere":
        V, F = sphere(8, seed=3)
        return Mesh(V, F, name="bumpy sphere"), {}
    if name == "pringle":
        return builtin_mesh("saddle", 16), {"field__singularity": -1}
    if name == "blob":
        V, F = blob(10, seed=4)
        return Mesh(V, F, name="lumpy blob"), {}
    if name == "shell":
        V, F = holed_shell(16, seed=5)
        return Mesh(V, F, name="shell with a hole"), {}
    return builtin_mesh("hemisphere", 16), {}


def design(name: str, pattern: str, lines: int = 100, until: str = "optimize") -> Pipeline:
    key = (name, pattern, lines, until)
    if key not in _runs:
        mesh, kw = surface(name)
        p = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, **kw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run(until)
        _runs[key] = p
    return _runs[key]


@pytest.mark.parametrize("name", ["hemisphere", "pringle", "sphere"])
def test_resch_3_design_converges_with_its_seams(name):
    p = design(name, "resch_3")
    opt, cut = p.optimize, p.cut
    assert opt.E_shape < 1e-4
    assert opt.converged, opt
    assert opt.seam_mismatch < SEAM_TOLERANCE
    assert np.isfinite(opt.E_seam) and opt.E_seam < 0.1
    assert seam_mismatch(np.asarray(opt.Y_open), cut.seams, cut.seam_data.chains) == pytest.approx(opt.seam_mismatch)
    assert opt.edge_mismatch >= opt.seam_mismatch - 1e-12
    # every cone is a singularity of the field's lattice mesh; the pieces follow the negative cones
    assert len(cut.design.cut.cones) >= 1
    negative = any(c.m > c.N for c in cut.design.cut.cones)
    assert (cut.n_pieces > 1) == negative
    assert opt.n_pieces == cut.n_pieces
    if name == "sphere":
        assert sum(c.N - c.m for c in cut.design.cut.cones) == 2 * 3  # indices sum to χ = 2
    if name == "pringle":
        assert negative


@pytest.mark.parametrize("name", ["blob", "shell"])
def test_resch_3_design_converges_on_a_blob_and_a_shell_with_a_hole(name, tmp_path):
    from smocknb.validity import check_seamless_pattern

    p, data, _ = _written(tmp_path, name)
    mesh = p.target()
    r = check_seamless_pattern(data, mesh.V, mesh.F)  # from pattern.json alone
    assert r["ok"], r
    opt, cut = p.optimize, p.cut
    assert opt.E_shape < 1e-4
    assert opt.converged, opt
    assert opt.seam_mismatch < SEAM_TOLERANCE
    if name == "blob":  # closed genus 0: the cones' indices sum to χ = 2
        assert sum(c.N - c.m for c in cut.design.cut.cones) == 2 * 3
    else:  # an annulus: two boundary loops, and Y^c keeps its Euler characteristic 0
        assert len(p.field.mesh.boundary_loops) == 2
        yc = p.field.yc
        assert Mesh(yc.V, yc.F, name="Y^c").euler_characteristic == 0


def test_a_folding_map_on_a_torus_gets_one_line_with_a_remedy():
    V, F = torus(48, 20, seed=3)  # its 6-field has 20 singularities: at 60 lines (30 lattice points) the
    # rounding folds and neither spreading the cones nor moving one repairs it (at 100 lines it folded or not
    # by the round-off of the machine's BLAS kernels; its 3-field at 150 lines, which moving cones did not
    # repair, is repaired by spreading them)
    with pytest.raises(MeshError, match=r"folds over.*20 singularities.*raise --lines") as err:
        Pipeline(mesh=Mesh(V, F, name="torus"), pattern="resch_6", field__lines=60).run("field")
    assert "\n" not in str(err.value)


def test_lines_set_the_lattice_unit():
    p = design("hemisphere", "resch_3")
    n = len(p.field.yc.V)
    assert 0.6 * 100 < n < 1.6 * 100
    mesh = p.field.mesh
    assert p.field.scale == pytest.approx(lattice_spacing(mesh.V, mesh.F, 3, 100))
    # a rigid edge's target is one lattice unit on average
    assert np.mean(p.open.targets) == pytest.approx(p.field.scale, rel=0.15)


def test_gauge_is_fixed_per_piece():
    Y = np.random.default_rng(0).random((10, 2))
    piece = np.array([0] * 4 + [1] * 5 + [2])
    free = gauge_free_columns_per_piece(Y, piece)
    assert len(free) == 20 - 3 - 3 - 2
    for p in range(2):
        idx = np.flatnonzero(piece == p)
        cols = np.concatenate([2 * idx, 2 * idx + 1])
        assert len(np.setdiff1d(cols, free)) == 3


def test_rotational_seam_energy_jacobian_matches_finite_differences():
    p = design("pringle", "resch_3", until="open")
    cut = p.cut
    n = len(p.open.X_open)
    term = cut.seam_energy(2 * n + 6)
    Y = np.asarray(p.open.X_open) + 0.01 * np.random.default_rng(1).standard_normal((n, 2))
    r, J = term.residuals(Y)
    assert J.shape == (len(r), 2 * n + 6)
    d = np.random.default_rng(2).standard_normal((n, 2))
    eps = 1e-6
    fd = (term.residuals(Y + eps * d)[0] - term.residuals(Y - eps * d)[0]) / (2 * eps)
    assert np.allclose(J[:, : 2 * n] @ d.ravel(), fd, atol=1e-5)
    assert len(term.terms.cones) > 0  # Eq. 4c is in


def test_resch_4_design_runs_and_reports_honestly():
    p = design("sphere", "resch_4")
    opt = p.optimize
    assert np.isfinite(opt.E_shape)
    if opt.converged:
        assert opt.E_shape < 1e-4 and opt.seam_mismatch < SEAM_TOLERANCE
    else:
        v = opt.validity
        assert opt.E_shape >= opt.params.tolerance or not v.valid or opt.seam_mismatch >= SEAM_TOLERANCE


def test_bad_seamless_input_gets_one_clear_line():
    mesh, _ = surface("hemisphere")
    with pytest.raises(ParameterError, match="field__rotation"):
        Pipeline(mesh=mesh, pattern="resch_3", field__rotation=10.0).run("field")
    with pytest.raises(ParameterError, match="open__eta"):
        Pipeline(mesh=mesh, pattern="resch_3", field__lines=60, open__eta=0.5).run("open")
    with pytest.raises(ParameterError, match="field__singularity"):
        Pipeline(mesh=mesh, pattern="arrow", field__singularity=1).run("field")
    with pytest.raises(ParameterError, match="does not match"):
        Pipeline(mesh=mesh, pattern="resch_3", field__symmetry=4).run("field")
    # a translational pattern on a closed surface still gets its one line
    s, _ = surface("sphere")
    with pytest.raises(MeshError, match="rotational patterns"):
        Pipeline(mesh=s, pattern="arrow").run("field")


def test_twin_seam_edges_agree_within_the_tolerance_when_converged():
    for name in ("hemisphere", "pringle", "sphere"):
        opt = design(name, "resch_3").optimize
        if opt.converged:
            assert opt.edge_mismatch <= SEAM_TOLERANCE, name


def _written(tmp_path, name="pringle"):
    import json

    from smocknb.export import write_design

    p = design(name, "resch_3")
    out = tmp_path / name
    write_design(p, out, size_mm=200.0)
    return p, json.loads((out / "pattern.json").read_text()), out


def test_pattern_files_carry_pieces_seams_and_singularities(tmp_path):
    p, data, out = _written(tmp_path)
    fab = data["fabric"]
    n = len(fab["vertices"])
    assert len(fab["pieces"]) == n and len(set(fab["pieces"])) == p.cut.n_pieces == 2
    assert len(fab["seam_rotation_deg"]) == len(fab["seams"]) > 0
    assert {round(r) % 120 for r in fab["seam_rotation_deg"]} == {0}  # multiples of 2π/3
    sides = [c for c in fab["seam_chains"] if c["side"] == 0]
    assert sum(len(c["edges"]) for c in sides) == len(fab["seams"])
    (s,) = data["singularities"]
    assert s["index"] == "-1/3" and s["cone_angle_deg"] == pytest.approx(480.0)
    assert 0 <= s["stitching_line"] < len(fab["stitching_lines"])
    assert data["closed"]["singularities"] == [{"line": s["stitching_line"], "index": [-1, 3]}]  # DESIGN.md §3
    dxf = (out / "pattern.dxf").read_text()
    assert dxf.count("\nCUT\n") > 4 + 20  # piece outlines, not only the sheet's rectangle
    assert "S1a" in dxf and "S1b" in dxf
    sheet = (out / "sewing_sheet.html").read_text()
    assert "fabric pieces" in sheet and "step 1: seam" in sheet and "smock the stitching lines" in sheet
    svg = (out / "pattern.svg").read_text()
    assert "S1a" in svg and "S1b" in svg
    rep = __import__("json").loads((out / "report.json").read_text())
    assert rep["fabric_pieces"] == 2 and rep["E_seam"] >= 0 and rep["singularities"] == ["-1/3"]
    assert rep["params"]["field__symmetry"] == 3  # the symmetry the design used, not the parameter's default 2


def test_independent_check_from_pattern_json_alone(tmp_path):
    from smocknb.validity import check_seamless_pattern

    p, data, _ = _written(tmp_path)
    mesh = p.target()
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    assert r["ok"], r
    assert r["E_shape"] == pytest.approx(p.optimize.E_shape, rel=1e-3)
    assert r["surface_distance"] < 1e-6 and r["faces_across_pieces"] == 0 and r["seam_chain_error"] < 0.01
    assert 0.5 < r["coverage_underlay"] <= 1.01
    # bad inputs: unequal seams, a face across pieces, a shape that is off, a pattern without pieces
    import copy

    bad = copy.deepcopy(data)
    (_i, j), _ = bad["fabric"]["seams"][0]
    V = bad["fabric"]["vertices"]
    V[j] = [V[j][0] + 5.0, V[j][1] + 5.0]
    assert not check_seamless_pattern(bad)["ok"]
    bad = copy.deepcopy(data)
    f = bad["fabric"]["underlay_faces"][0][0]
    bad["fabric"]["pieces"][f] = 1 - bad["fabric"]["pieces"][f]
    r = check_seamless_pattern(bad)
    assert r["faces_across_pieces"] > 0 and not r["ok"]
    bad = copy.deepcopy(data)  # one stitched corner pulled across its neighbours: lines cross, not sewable
    on_seam = set(np.asarray(bad["fabric"]["seams"]).ravel().tolist())
    v = next(int(x) for x in bad["fabric"]["stitching_lines"][len(bad["fabric"]["stitching_lines"]) // 2]
             if int(x) not in on_seam)
    Y = np.asarray(bad["fabric"]["vertices"])
    step = 3.0 * float(np.median(np.linalg.norm(Y[bad["fabric"]["underlay_edges"]][:, 1]
                                                - Y[bad["fabric"]["underlay_edges"]][:, 0], axis=1)))
    bad["fabric"]["vertices"][v] = [Y[v, 0] + step, Y[v, 1] + 0.3 * step]
    r = check_seamless_pattern(bad, tolerance=1e9)
    assert r["stitch_crossings"] + r["stitch_edge_crossings"] > 0 and not r["ok"]
    bad = copy.deepcopy(data)
    bad["fabric"]["vertices"] = (np.asarray(bad["fabric"]["vertices"]) * 1.05).tolist()
    assert check_seamless_pattern(bad)["E_shape"] > 1e-3
    del bad["fabric"]["pieces"]
    with pytest.raises(ValueError, match="pieces"):
        check_seamless_pattern(bad)


@pytest.mark.parametrize("name", ["pringle", "sphere"])
def test_seamless_preview_is_one_surface_without_nan(name):
    from smocknb.seamless.preview import fabric_mesh, subdivide_seams

    p = design(name, "resch_3")
    p.run("preview")
    pv = p.preview
    m = pv.metrics
    assert np.all(np.isfinite(pv.V))
    assert m["seam_pairs"] > 0 and m["seam_gap_max"] < 1e-9 and m["closed_point_distance_max"] < 1e-9
    assert m["distance_mean"] < 0.05
    # the seams survive subdivision: twin edges' midpoints are twins and sit at the same rest distance
    cut = p.cut
    fm = fabric_mesh(cut, np.asarray(p.optimize.Y_open), np.asarray(p.optimize.Y_closed))
    T, (rest,), _, P = subdivide_seams(fm.T, fm.pairs, [fm.rest], fm.label, 2)
    assert len(P) == 4 * len(fm.pairs)
    la = np.linalg.norm(rest[P[:, 0, 1]] - rest[P[:, 0, 0]], axis=1)
    lb = np.linalg.norm(rest[P[:, 1, 1]] - rest[P[:, 1, 0]], axis=1)
    assert np.allclose(la, lb, rtol=0.05, atol=1e-9)
    # every subdivided seam vertex is an endpoint of a subdivided edge
    E = {tuple(e) for e in np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1).tolist()}
    assert all(tuple(sorted(e)) in E for e in P[:, 0].tolist())


def test_parts_left_open_are_unsmocked_and_in_the_pattern(tmp_path):
    from smocknb.export import mm_per_unit, pattern_dict

    mesh, _ = surface("sphere")
    p = Pipeline(mesh=mesh, pattern="resch_3", field__lines=100, field__open_fraction=0.1, field__open_at="both")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p.run("optimize")
    whole = design("sphere", "resch_3", until="field").field
    assert len(p.field.open_radii) == 2 and np.all(p.field.open_radii > 0)
    # about 10 % of Y^c's area is gone, around the top and the bottom
    lost = 1 - len(p.field.yc.F) / len(whole.yc.F)
    assert 0.05 < lost < 0.2
    c = p.field.yc.V[p.field.yc.F].mean(axis=1)
    for centre, r in zip(p.field.open_centres, p.field.open_radii, strict=True):
        assert np.linalg.norm(c - centre, axis=1).min() >= r - 1e-12  # nothing smocked inside the opening
    assert p.field.open_centres[0, 2] == mesh.V[:, 2].max() and p.field.open_centres[1, 2] == mesh.V[:, 2].min()
    assert p.optimize.E_shape < 1e-4
    data = pattern_dict(p, mm_per_unit(mesh.V, 200.0))
    regions = data["open_regions"]
    assert len(regions) == 2 and all(r["radius"] > 0 and r["rim_stitching_lines"] for r in regions)
    assert data["unsmocked"] == []  # the openings drop cells; every remaining line is sewn
    with pytest.raises(ParameterError, match="field__open_fraction"):
        Pipeline(mesh=surface("hemisphere")[0], pattern="arrow", field__open_fraction=0.1).run("field")
    with pytest.raises(MeshError, match="open_fraction"):
        from smocknb.seamless.design import leave_open

        leave_open(whole.yc, whole.yc.V[:1], 1.0)


def test_iterate_optimize_gives_the_seamless_result_too():
    mesh, kw = surface("pringle")
    p = Pipeline(mesh=mesh, pattern="resch_3", field__lines=60, optimize__max_outer=3, optimize__schedule="custom",
                 **kw)
    snaps = list(p.iterate_optimize())
    assert 1 <= len(snaps) <= 3
    res = p.optimize
    assert np.isfinite(res.E_seam) and res.n_pieces == p.cut.n_pieces


def test_seam_rows_appended_in_place_equal_the_stacked_jacobian():
    import scipy.sparse as sp

    p = design("pringle", "resch_3", until="open")
    n_unknowns = 2 * len(p.open.X_open)
    term = p.cut.seam_energy(n_unknowns)
    Y = np.asarray(p.open.X_open) + 0.01 * np.random.default_rng(1).normal(size=p.open.X_open.shape)
    J0 = sp.random(7, n_unknowns, density=0.05, random_state=2, format="coo")
    r0 = np.arange(7.0)
    r, J = term.stack(Y, r0, J0)
    rs, Js = term.residuals(Y)
    assert np.array_equal(r, np.concatenate([r0, rs]))
    assert abs(J.tocsr() - sp.vstack([J0, Js]).tocsr()).max() < 1e-15
    m = term.terms.n_residuals  # E_seam is Eq. 4 alone: the held lengths' rows (when any) follow its rows
    assert term.energy(Y) == pytest.approx(float(rs[:m] @ rs[:m]) / term.w)


def _small_torus() -> Mesh:
    # at 100 lines its cones leave one piece whose opening lies on itself (seed 2 left a hole in Y^c there,
    # which the field stage now refuses on a closed surface)
    V, F = torus(24, 10, seed=5)
    return Mesh(V, F, name="small torus")


def _small_torus_design() -> Pipeline:
    if "small torus" not in _runs:
        p = Pipeline(mesh=_small_torus(), pattern="resch_3", field__lines=100)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run("optimize")
        _runs["small torus"] = p
    return _runs["small torus"]


def test_an_opening_that_lies_on_itself_is_split_into_pieces_that_sew(tmp_path):
    import json

    from smocknb.export import write_design
    from smocknb.seamless import closed_tangram, cut_yc, open_tangram, pattern_reference
    from smocknb.seamless.overlap import overlapping_faces
    from smocknb.seamless.pieces import pieces, split_negative_cones, split_overlaps
    from smocknb.validity import check_seamless_pattern

    p = _small_torus_design()
    # without the splits one piece holds two overlapping underlay faces (the negative cones' split alone
    # separates them on this torus since it also cuts fans with a part of 2π; split_overlaps is the general net)
    ref = pattern_reference(p.closing.pattern)
    cut0 = cut_yc(np.asarray(p.field.yc.F, dtype=np.int64), ref)
    assert any(c.m > c.N for c in cut0.cones)
    assert split_negative_cones(cut0).seam.sum() > cut0.seam.sum()
    xo0 = open_tangram(cut0, ref, closed_tangram(cut0, ref))
    pairs = overlapping_faces(xo0.X, xo0.underlay)
    fp0 = pieces(cut0)
    assert np.any(fp0[pairs[:, 0]] == fp0[pairs[:, 1]])
    # the split separates every overlapping pair and only adds cuts (in the disk's chart)
    cut1 = split_overlaps(cut0, pairs)
    fp1 = pieces(cut1)
    assert not np.any(fp1[pairs[:, 0]] == fp1[pairs[:, 1]])
    assert np.all(cut1.seam >= cut0.seam) and cut1.seam.sum() > cut0.seam.sum()
    assert np.all(cut1.rotation[cut1.seam & ~cut0.seam] == 0)
    assert int(fp1.max()) > int(fp0.max()) and p.cut.n_pieces > 1
    # the design sews: converged, and the file alone passes the independent check
    opt = p.optimize
    assert opt.E_shape < 1e-4 and opt.converged, opt
    assert opt.validity.overlap_area == 0.0
    write_design(p, tmp_path / "t", size_mm=200.0)
    data = json.loads((tmp_path / "t" / "pattern.json").read_text())
    mesh = p.target()
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    assert r["ok"], r
    assert r["pieces"] == p.cut.n_pieces and r["piece_overlap_fraction"] == 0.0


def test_an_opening_that_the_split_cannot_flatten_is_refused_before_optimizing(monkeypatch):
    import smocknb.stages.seamless_cut as sc

    monkeypatch.setattr(sc, "split_overlaps", lambda cut, pairs: cut)  # a split that separates nothing
    monkeypatch.setattr(sc, "split_negative_cones", lambda cut: cut)  # (which alone separates this torus's)
    p = Pipeline(mesh=_small_torus(), pattern="resch_3", field__lines=100)
    with pytest.raises(MeshError, match=r"still lies on itself after splitting.*covered twice.*try another --lines") \
            as e:
        p.run("open")
    assert "\n" not in str(e.value)


def test_a_stall_next_to_one_cone_is_named_with_a_remedy():
    from dataclasses import replace

    from smocknb.stages.seamless_optimize import HOTSPOT_SHARE, cone_shares, shape_hotspot

    p = _small_torus_design()
    opt, cut = p.optimize, p.cut
    assert shape_hotspot(opt, cut) == ""  # converged: nothing to say
    assert opt.stall == "" and opt.converged
    # the fabric pulled out of shape at the corners of one rigid edge next to the first cone
    cone = cut.design.cut.cones[0]
    j = int(np.flatnonzero(cut.fabric.closed_point == cone.vertex)[0])
    pt = cut.tangram
    L = pt.vertex_line[pt.rigid_edges]
    e = int(np.flatnonzero((L == j).any(axis=1))[0])
    Y = np.array(opt.Y_open)
    a, b = pt.rigid_edges[e]
    Y[b] += 0.3 * (Y[b] - Y[a])
    bad = replace(opt, Y_open=Y, E_shape=1.0)
    line = shape_hotspot(bad, cut)
    p_, q_ = cone.index
    assert f"next to the cone of index {p_:+d}/{q_} at stitching line {j}" in line, line
    assert "try another --lines" in line and "\n" not in line
    # spread evenly, no cone holds the share: nothing is named
    rel = np.full(len(L), 0.01)
    share, count = cone_shares(rel, L, np.asarray(opt.Y_closed), np.array([j]))
    assert share[0] < HOTSPOT_SHARE and count[0] >= 3
    assert shape_hotspot(replace(opt, Y_open=np.array(opt.Y_open) * 1.02, E_shape=1.0), cut) == ""


def _squeezed_lattice(pull: float):
    """A flat triangle lattice (unit spacing) on a finer flat mesh, its middle vertex a cone, one neighbour of it
    pulled ``pull`` of the way towards it."""
    from smocknb.geometry.latticemesh import LatticeMesh
    from smocknb.geometry.project import SurfaceProjector

    n = 7
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    P = np.stack([i + 0.5 * j, j * np.sqrt(3) / 2, 0 * i], axis=-1).reshape(-1, 3).astype(float)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
    Fy = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
    g = np.linspace(-1.0, 10.0, 45)  # the surface: a finer flat grid under the lattice
    gx, gy = np.meshgrid(g, g, indexing="ij")
    V = np.stack([gx, gy, 0 * gx], axis=-1).reshape(-1, 3)
    k = np.arange(45 * 45).reshape(45, 45)
    a, b, c, d = k[:-1, :-1].ravel(), k[1:, :-1].ravel(), k[:-1, 1:].ravel(), k[1:, 1:].ravel()
    F = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    cone, nb = int(idx[3, 3]), int(idx[4, 3])
    P[nb] += pull * (P[cone] - P[nb])
    _, face = SurfaceProjector(V, F).project(P)
    sing = np.zeros(len(P), dtype=np.int64)
    sing[cone] = 1
    lm = LatticeMesh(V=P, F=Fy, face=face, bary=np.full((len(P), 3), 1 / 3), singular=sing, N=3, h=1.0,
                     dropped_faces=0)
    return lm, V, F


def test_squeezed_cells_next_to_a_cone_are_relaxed_along_the_surface():
    from smocknb.geometry.latticerelax import relax_near_cones, squeeze_near_cones

    lm, V, F = _squeezed_lattice(0.6)  # one cell side at 40 % of the median
    assert squeeze_near_cones(lm) < 0.45
    out, moved = relax_near_cones(lm, V, F)
    assert moved > 0 and squeeze_near_cones(out) > 0.6
    assert np.array_equal(out.F, lm.F) and np.array_equal(out.singular, lm.singular)  # connectivity, cone kept
    assert np.allclose(out.V[:, 2], 0.0)  # still on the surface
    bnd = lm.boundary_vertices()
    assert np.array_equal(out.V[bnd], lm.V[bnd])  # the rim stays
    assert (out.orientation(V, F) > 0).all()  # no cell turned over
    m = np.linalg.norm(out.V - lm.V, axis=1) > 0
    rec = np.einsum("pk,pkd->pd", out.bary[m], V[F[out.face[m]]])  # the moved points' barycentric coordinates
    assert np.allclose(rec, out.V[m], atol=1e-9)
    same, none = relax_near_cones(*_squeezed_lattice(0.1))  # nothing squeezed: returned as it is
    assert none == 0 and squeeze_near_cones(same) > 0.85


def _matrix_surface(name: str) -> tuple[Mesh, int, dict]:
    """The surfaces of ``bench/seamless_design.py --matrix`` at their own lines."""
    if name == "sphere":
        V, F = sphere(18, seed=1)
        return Mesh(V, F, name="bumpy sphere"), 411, {}
    if name == "pringle":
        return builtin_mesh("saddle", 24), 135, {"field__singularity": -1}
    if name == "hemisphere":
        return builtin_mesh("hemisphere", 24), 200, {}
    if name == "torus":
        V, F = torus(48, 20, seed=2)
        return Mesh(V, F, name="torus"), 250, {}
    if name == "blob":
        V, F = blob(16, seed=4)
        return Mesh(V, F, name="lumpy blob"), 250, {}
    V, F = holed_shell(24, seed=5)
    return Mesh(V, F, name="shell with a hole"), 200, {}


# the cells of the matrix that converge (README "The whole matrix"); torus RESCH-3 (2 crossings at a negative
# cone), blob RESCH-4 (squeezed quads) and torus RESCH-6 (the map folds) do not
MATRIX_CONVERGED = [(s, p) for s in ("sphere", "pringle", "hemisphere", "torus", "blob", "shell")
                    for p in ("resch_3", "resch_4", "resch_6")
                    if (s, p) not in {("torus", "resch_3"), ("blob", "resch_4"), ("torus", "resch_6")}]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "pattern"), MATRIX_CONVERGED)
def test_the_matrix_cells_converge_with_their_preview_and_pass_the_check(name, pattern):
    import json

    from smocknb.export import json_safe, mm_per_unit, pattern_dict
    from smocknb.validity import check_seamless_pattern

    mesh, lines, kw = _matrix_surface(name)
    p = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p.run("preview")
    assert p.optimize.converged and p.optimize.E_shape < 1e-4
    data = json.loads(json.dumps(json_safe(pattern_dict(p, mm_per_unit(mesh.V, 200.0)))))
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    assert r["ok"], {k: r[k] for k in ("E_shape", "seams_ok", "stitch_crossings", "stitch_edge_crossings")}
    m = p.preview.metrics
    assert np.all(np.isfinite(p.preview.V))
    assert m["distance_mean"] < 0.02 and m["underlay_distance_mean"] < 0.01
    assert m["closed_point_distance_max"] < 1e-9 and m["seam_gap_max"] < 1e-9


def test_a_stitch_group_on_one_line_is_ordered_along_it():
    from smocknb.seamless.design import _ordered

    # three copies of one closed point on a line, the middle one at their mean (a line split at a cone):
    # the thread runs end, middle, end — not from one end to the other through the middle point
    X = np.array([[2.618 - 1e-9, 2.315], [2.618, 1.893], [2.618, 2.737], [0.0, 0.0]])  # round-off off the line
    g = _ordered(X, np.array([0, 1, 2]))
    assert g[1] == 0 and set(g[[0, 2]]) == {1, 2}
    ring = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  # around a pleat: angular order
    assert list(_ordered(ring, np.array([2, 0, 3, 1]))) == [3, 0, 1, 2]


def test_a_stitch_group_split_over_two_halves_is_ordered_along_the_pleat_rings():
    """The jittered icosphere with RESCH-3: one line's four points lie on two halves of its pleat (73, 92 and
    102, 556) joined by a cone's half; the rings join them 92–73–556–102, the angle about their mean did not
    (its 556–92 segment crossed two underlay edges at 73)."""
    from types import SimpleNamespace

    from smocknb.seamless.design import _along_rings, _ring_neighbours

    n = 700
    kind = np.zeros(n, dtype=np.int8)
    line = np.arange(n)
    for v in (73, 92, 102, 556):
        line[v] = 0
    line[[99, 74]] = 5  # another line's points, twice on the cone's ring
    centres = [600, 601, 602]
    kind[centres] = 1
    polys = [np.array([73, 72, 92, 91, 600]), np.array([557, 102, 104, 556, 601]),
             np.array([556, 99, 101, 74, 73, 602])]
    xo = SimpleNamespace(pleats=[], kind=kind, line=line)
    nb = _ring_neighbours(xo, polys)
    order = _along_rings(np.array([102, 556, 92, 73]), nb)
    assert order is not None and order.tolist() in ([92, 73, 556, 102], [102, 556, 73, 92])
    # a group the rings do not join into one path or cycle is left to the angular order
    assert _along_rings(np.array([102, 556, 92, 73, 300]), nb) is None
    # a whole pleat's ring closes: its own corners form a cycle
    ring = np.array([10, 11, 12, 13, 14, 15])
    line[[10, 12, 14]] = 7
    xo2 = SimpleNamespace(pleats=[ring], kind=kind, line=line)
    cyc = _along_rings(np.array([14, 10, 12]), _ring_neighbours(xo2, [ring]))
    assert cyc is not None and sorted(cyc.tolist()) == [10, 12, 14]


def test_fabric_pieces_laid_apart_keep_room_to_grow():
    """The optimizer deforms every piece (only its rigid motion is fixed): pieces laid side by side must keep
    room between them, or one piece grows into the next and the crossing guard refuses every step (RESCH-6 on
    the Stanford bunny at 600 lines stalled at E_shape 3.3 so, lines of two pieces crossing)."""
    from smocknb.seamless.pieces import spread_labelled

    rng = np.random.default_rng(0)
    sizes = (40.0, 6.0, 25.0)  # lattice units: one large piece, a small one, a middling one
    X = np.concatenate([rng.uniform(0, s, (200, 2)) for s in sizes])
    lab = np.repeat(np.arange(3), 200)
    Y = spread_labelled(X, lab, gap=2.0)
    for p in range(3):  # every piece moved rigidly (a translation)
        d = Y[lab == p] - X[lab == p]
        assert np.allclose(d, d[0])
    grow = 1.4  # every piece grown by a fifth of its extent on either side (about its centre)
    G = np.concatenate([(Y[lab == p] - Y[lab == p].mean(axis=0)) * grow + Y[lab == p].mean(axis=0)
                        for p in range(3)])
    boxes = [(G[lab == p, 0].min(), G[lab == p, 0].max()) for p in range(3)]
    assert all(boxes[p][1] < boxes[p + 1][0] for p in range(2))  # still apart along x
    small = spread_labelled(rng.uniform(0, 0.5, (20, 2)), np.repeat(np.arange(2), 10), gap=2.0)
    assert small[10:, 0].min() - small[:10, 0].max() >= 2.0 - 1e-12  # tiny pieces keep the given gap


@pytest.mark.slow
@pytest.mark.parametrize("lines", [750, 988])
def test_resch_6_on_the_bunny_converges_with_its_pieces_apart(lines):
    """The bunny's RESCH-6 at 600 asked lines (568 lines, 36 cones) stalled at E_shape 3.3 while its pieces lay
    2 lattice cells apart; with room between them it converges and passes the check. (Where the BLAS kernels'
    round-off makes the field's map fold at 600, the field refuses that count naming 750: hence 750 here.)
    At 988 (1,010 lines, 60 cones) three heptagons' fans were cut into parts of 1 and 6 triangles, the part of
    six spanning exactly 2π (its two cut sides on one ray): E_shape 8.1 until those parts were cut too. Where
    the field's round-off gives 976 lines at 988 asked, a saddle heptagon triangulated from its first corner
    turned that corner reflex and its side crossed a pleat side (E_shape 7.3) until such polygons were
    triangulated from another corner."""
    import json
    from pathlib import Path

    from smocknb.export import json_safe, mm_per_unit, pattern_dict
    from smocknb.mesh import load_mesh
    from smocknb.validity import check_seamless_pattern

    mesh = load_mesh(str(Path(__file__).parent / "data" / "bunny_1k.obj"))
    p = Pipeline(mesh=mesh, pattern="resch_6", field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p.run("optimize")
    assert p.cut.n_pieces > 1
    assert p.optimize.converged and p.optimize.E_shape < 1e-4
    data = json.loads(json.dumps(json_safe(pattern_dict(p, mm_per_unit(mesh.V, 200.0)))))
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    assert r["ok"], {k: r[k] for k in ("E_shape", "seams_ok", "stitch_crossings", "stitch_edge_crossings")}


def test_the_optimized_pieces_are_packed_back_together_by_translations_only():
    """The cut lays pieces far apart (room to grow); the optimized fabric moves them back together along x,
    two median rigid edges apart, each piece translated rigidly."""
    from smocknb.stages.seamless_optimize import packed

    p = _small_torus_design()
    cut, opt = p.cut, p.optimize
    assert cut.n_pieces > 1
    piece = np.asarray(cut.fabric.piece)
    Y = np.asarray(opt.Y_open)
    wide = np.asarray(optimize_unpacked(p))
    for k in range(cut.n_pieces):
        d = Y[piece == k] - wide[piece == k]
        assert np.allclose(d, d[0], atol=1e-12)
    E = np.asarray(cut.tangram.rigid_edges)
    gap = 2.0 * np.median(np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1))
    lo = [Y[piece == k, 0].min() for k in range(cut.n_pieces)]
    hi = [Y[piece == k, 0].max() for k in range(cut.n_pieces)]
    assert all(np.isclose(lo[k + 1] - hi[k], gap) for k in range(cut.n_pieces - 1))
    assert np.array_equal(packed(Y, cut), Y)  # packing a packed fabric changes nothing


def optimize_unpacked(p: Pipeline) -> np.ndarray:
    """The last optimizer iterate of ``p`` (the pieces where the optimizer left them)."""
    return p.optimize.history[-1].Y


def _jittered_icosphere(sub: int = 3, jitter: float = 0.01, seed: int = 1) -> Mesh:
    """An icosphere with its vertices moved by ``jitter`` and pushed back onto the sphere (as
    ``bench/sphere_triangulations.py --jitter``)."""
    import trimesh

    b = trimesh.creation.icosphere(subdivisions=sub)
    V = np.asarray(b.vertices) + jitter * np.random.default_rng(seed).standard_normal(b.vertices.shape)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    return Mesh(V, np.asarray(b.faces), name="jittered icosphere")


def _jittered_design(pattern: str, until: str = "optimize") -> Pipeline:
    key = ("jittered icosphere", pattern, until)
    if key not in _runs:
        p = Pipeline(mesh=_jittered_icosphere(), pattern=pattern, field__lines=200)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run(until)
        _runs[key] = p
    return _runs[key]


def test_twin_pairs_on_no_rigid_edge_keep_their_common_length_and_nothing_else():
    from smocknb.seamless.energy import SeamTerms, hold_structure, hold_values, seam_energy

    p = _jittered_design("resch_4", until="open")
    cut = p.cut
    X = np.asarray(cut.tangram.X_open)
    n = len(X)
    hold = cut.hold
    rigid = np.bincount(np.asarray(cut.tangram.rigid_edges).ravel(), minlength=n) > 0
    P = np.asarray(cut.seams).reshape(-1, 4)
    loose = P[~rigid[P].any(axis=1)]
    assert len(loose) > 0  # RESCH-4's seams run through its pleats only
    assert {tuple(q) for q in hold.pairs.tolist()} == {tuple(q) for q in loose.tolist()}
    r, _ = hold_values(X, hold)
    assert np.abs(r).max() < 1e-12
    # rigid motions keep the lengths; a scaled fabric does not
    c, s_ = np.cos(0.7), np.sin(0.7)
    Yr = X @ np.array([[c, s_], [-s_, c]]) + np.array([3.0, -1.0])
    assert np.abs(hold_values(Yr, hold)[0]).max() < 1e-9
    assert np.allclose(hold_values(2.5 * X, hold)[0], 1.5)
    # the term moves along what Eq. 4 leaves free: a twin pair grown on both sides alike keeps E_seam at zero
    i, j, k, l_ = (int(v) for v in hold.pairs[0])
    Y1 = X.copy()
    Y1[j] = X[i] + 1.3 * (X[j] - X[i])
    Y1[l_] = X[k] + 1.3 * (X[l_] - X[k])
    pair_terms = SeamTerms(lengths=np.array([[i, j, k, l_]]), angles=cut.terms.angles[:0], cones=cut.terms.cones[:0],
                           theta=cut.terms.theta[:0])
    assert seam_energy(Y1, pair_terms) < 1e-20
    assert hold_values(Y1, hold)[0][0] == pytest.approx(0.3)
    # the Jacobian matches finite differences
    import scipy.sparse as sp

    rows, cols = hold_structure(hold)
    Y = X + 0.01 * np.random.default_rng(3).standard_normal((n, 2))
    J = sp.coo_matrix((hold_values(Y, hold)[1], (rows, cols)), shape=(len(r), 2 * n)).tocsr()
    d = np.random.default_rng(4).standard_normal((n, 2))
    eps = 1e-6
    fd = (hold_values(Y + eps * d, hold)[0] - hold_values(Y - eps * d, hold)[0]) / (2 * eps)
    assert np.allclose(J @ d.ravel(), fd, atol=1e-6)
    # the optimizer's term carries them after Eq. 4's rows; E_seam itself stays Eq. 4
    term = cut.seam_energy(2 * n, p.open)
    assert term.m == term.terms.n_residuals + len(hold.pairs)
    Yo = np.asarray(p.open.X_open) + 0.01 * np.random.default_rng(5).standard_normal((n, 2))
    rt, Jt = term.residuals(Yo)
    ft = (term.residuals(Yo + eps * d)[0] - term.residuals(Yo - eps * d)[0]) / (2 * eps)
    assert np.allclose(Jt @ d.ravel(), ft, atol=1e-6)
    # held at the opened layout's lengths, in its units (it is the pattern scaled by about 0.19 here)
    assert np.abs(term.residuals(np.asarray(p.open.X_open))[0][term.terms.n_residuals:]).max() < 1e-9
    assert term.energy(Yo) == pytest.approx(float(rt[: term.terms.n_residuals] @ rt[: term.terms.n_residuals]) / term.w)
    assert len(cut.seam_energy(2 * n).rows) < len(term.rows)  # without the open result: Eq. 4 alone


def test_seams_with_a_rigid_end_hold_no_lengths():
    # RESCH-3's seams alternate pleat centres and split corners; RESCH-6's have one side on underlay corners
    for pattern in ("resch_3", "resch_6"):
        cut = _jittered_design(pattern, until="cut").cut
        assert len(cut.seams) > 0 and len(cut.hold.pairs) == 0, pattern


def test_a_seam_made_of_pleat_points_only_sews_on_a_jittered_icosphere():
    from smocknb.export import mm_per_unit, pattern_dict
    from smocknb.validity import check_seamless_pattern

    p = _jittered_design("resch_4")
    opt, cut = p.optimize, p.cut
    Y = np.asarray(opt.Y_open)
    P = np.asarray(cut.seams)
    E = np.asarray(cut.tangram.rigid_edges)
    med = float(np.median(np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1)))
    shortest = min(float(np.linalg.norm(Y[P[:, k, 1]] - Y[P[:, k, 0]], axis=1).min()) for k in (0, 1))
    # without the held lengths its pleat points folded together (the shortest seam edge 0.0003 of the median
    # rigid edge) and its seams stayed apart: reported not converged
    assert shortest > 0.1 * med
    assert opt.E_shape < 1e-4 and opt.edge_mismatch <= SEAM_TOLERANCE and opt.converged, opt
    target = p.target()
    check = check_seamless_pattern(pattern_dict(p, mm_per_unit(target.V, 200.0)), target.V, target.F)
    assert check["ok"], check
