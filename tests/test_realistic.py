"""Translational patterns on realistic procedural disk meshes (smocknb.surfaces), each output checked
independently from its pattern.json alone (smocknb.validity.check_pattern).

The default suite runs a few cases that exercise sliding closed points; ``pytest -m slow`` runs every
closing translational pattern on all six surfaces at 300 lines (``python bench/realistic.py`` prints the
same matrix with timings).
"""

import json
import re
import warnings

import pytest

from smocknb import Pipeline
from smocknb.export import write_design
from smocknb.geometry.resolution import SADDLE_FAIL, SADDLE_OK, saddle_at_cell_scale
from smocknb.surfaces import SURFACES, realistic_surface
from smocknb.validity import check_pattern

SHAPING = ["arrow", "box", "braid", "brick", "diamond", "double_heart", "heart", "leaf", "leaf_reverse",
           "twisted_square"]
# measured with bench/realistic.py at 300 lines: every shaping pattern converges on all six, BRICK with its
# tiling aligned to the principal curvature directions (field__align='auto'; without it BRICK stays above the
# tolerance on the two saddles). Every run ends untangled (injectivity barrier, crossing rejection).
KNOWN: set[tuple[str, str]] = set()
# at 1,000 lines (bench/realistic.py --lines 1000 --patterns box brick) on the 1,500-vertex surfaces a closed edge
# spans about one mesh edge: BOX converges on bumpy_cap and shell only, BRICK on none, and the run says the mesh is
# coarser than the pattern. On 6,000-vertex surfaces (--vertices 6000) BOX converges on five of six, BRICK on
# turtle_shell and wavy_lily; with optimize__smooth_start=10 also BOX on wavy_lily and BRICK on shell and bumpy_cap
# (not BRICK on the saddles). In the latest whole matrix (defaults, fallback on, BRICK's tiling aligned with the
# principal curvature directions) every closing translational pattern converges at 1,000 lines on the 6,000-vertex
# surfaces; README "Realistic surfaces"


def design(tmp_path, surface, pattern, lines=300, n_vertices=1500, height_scale=1.0, **params):
    mesh = realistic_surface(surface, n_vertices=n_vertices, height_scale=height_scale)
    pipe = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, **params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="optimize")
    rep = write_design(pipe, tmp_path, 300.0)
    data = json.loads((tmp_path / "pattern.json").read_text())
    return pipe, rep, data, check_pattern(data, mesh.V, mesh.F, mm_per_unit=rep["mm_per_unit"])


def assert_honest(pipe, rep, data, chk):
    """converged ⇔ the independent check passes; either way the files say which."""
    tol = pipe.params("optimize").tolerance
    passes = (chk["E_shape"] < tol * 1.001 and chk["overlap_fraction"] < 1e-6 and chk["stitch_crossings"] == 0
              and chk["stitch_edge_crossings"] == 0 and chk["flipped"] == 0)
    assert data["converged"] is rep["converged"] is pipe.optimize.converged
    assert passes == pipe.optimize.converged
    assert chk["surface_distance"] < 1e-5  # closed points on the surface, sliding or not
    assert chk["coverage"] > 0.5 and chk["unreferenced_vertices"] == 0


@pytest.mark.parametrize("surface, pattern", [("wavy_lily", "twisted_square"), ("turtle_shell", "box"),
                                              ("shell", "leaf"), ("monkey_saddle", "diamond")])
def test_converges_on_realistic_meshes(tmp_path, surface, pattern):
    pipe, rep, data, chk = design(tmp_path, surface, pattern)
    assert pipe.optimize.converged, (surface, pattern, pipe.optimize.E_shape, chk)
    assert_honest(pipe, rep, data, chk)


@pytest.mark.slow
@pytest.mark.parametrize("surface", SURFACES)
@pytest.mark.parametrize("pattern", SHAPING)
def test_every_pattern_on_every_realistic_mesh(tmp_path, surface, pattern):
    pipe, rep, data, chk = design(tmp_path, surface, pattern)
    assert_honest(pipe, rep, data, chk)
    if (surface, pattern) not in KNOWN:
        assert pipe.optimize.converged, (surface, pattern, pipe.optimize.E_shape, chk)


@pytest.mark.slow
def test_box_converges_at_1000_lines_on_bumpy_cap(tmp_path):
    pipe, rep, data, chk = design(tmp_path, "bumpy_cap", "box", lines=1000)
    assert pipe.optimize.converged, (pipe.optimize.E_shape, chk)
    assert_honest(pipe, rep, data, chk)


@pytest.mark.slow
@pytest.mark.parametrize("surface, pattern", [("monkey_saddle", "box"), ("mixed", "box"), ("turtle_shell", "box"),
                                              ("turtle_shell", "brick"), ("wavy_lily", "brick"),
                                              ("monkey_saddle", "brick"), ("mixed", "brick")])
def test_1000_lines_converge_on_a_mesh_finer_than_the_pattern(tmp_path, surface, pattern):
    """BRICK on the two saddles with its tiling along the principal curvature directions (field__align='auto').

    BRICK sits near the tolerance on these two, and the last bits of the field decide it (`mixed`: 9.4e-5 with
    one BLAS thread, 3.3e-4 with two, before the field stage ran with one whatever the machine; README "What
    BRICK needs")."""
    pipe, rep, data, chk = design(tmp_path, surface, pattern, lines=1000, n_vertices=6000)
    assert pipe.optimize.converged, (surface, pattern, pipe.optimize.E_shape, chk)
    assert_honest(pipe, rep, data, chk)


@pytest.mark.slow
@pytest.mark.parametrize("surface, pattern", [("bumpy_cap", "arrow"), ("monkey_saddle", "braid"),
                                              ("turtle_shell", "diamond"), ("wavy_lily", "double_heart"),
                                              ("mixed", "heart"), ("shell", "leaf"), ("bumpy_cap", "leaf_reverse"),
                                              ("monkey_saddle", "twisted_square")])
def test_the_other_patterns_converge_at_1000_lines(tmp_path, surface, pattern):
    """At 1,000 lines on the 6,000-vertex surfaces every closing translational pattern but BOX and BRICK converges
    on all six directly (bench/realistic.py --lines 1000 --vertices 6000: 48 of 48); one case per pattern here."""
    pipe, rep, data, chk = design(tmp_path, surface, pattern, lines=1000, n_vertices=6000)
    assert pipe.optimize.converged, (surface, pattern, pipe.optimize.E_shape, chk)
    assert_honest(pipe, rep, data, chk)


@pytest.mark.slow
def test_smooth_start_converges_where_the_direct_run_does_not(tmp_path):
    """BOX at 1,000 lines on the 6,000-vertex wavy lily: 9.1e-4 directly in an earlier run of bench/realistic.py
    (9.1e-5, converged, in the latest: near the tolerance single runs vary), converged when the first rounds run
    on a Taubin-smoothed copy (optimize__smooth_start), closed points on the given mesh."""
    pipe, rep, data, chk = design(tmp_path, "wavy_lily", "box", lines=1000, n_vertices=6000,
                                  optimize__smooth_start=10)
    assert pipe.optimize.converged, (pipe.optimize.E_shape, chk)
    assert_honest(pipe, rep, data, chk)


@pytest.mark.slow
def test_a_mesh_coarser_than_the_pattern_is_named_with_its_remedy(tmp_path):
    """BOX at 1,000 lines on a 1,500-vertex surface misses the tolerance and says why (a closed edge spans about
    one mesh edge) on the report's one line; the remedy it names, fewer lines, converges (300 lines: above)."""
    pipe, rep, data, chk = design(tmp_path, "wavy_lily", "box", lines=1000)
    assert not pipe.optimize.converged
    assert_honest(pipe, rep, data, chk)
    assert "coarser than the pattern" in rep["not_converged"] and "lines" in pipe.optimize.advice
    lines = int(pipe.optimize.advice.split("at most about ")[1].split()[0])
    assert 250 < lines < 700, pipe.optimize.advice
    pipe2, _rep2, _data2, chk2 = design(tmp_path / "fewer", "wavy_lily", "box", lines=lines)
    assert pipe2.optimize.converged, (lines, pipe2.optimize.E_shape, chk2)


@pytest.mark.slow
def test_brick_on_the_saddle_needs_the_curvature_alignment(tmp_path):
    """Without the alignment BRICK misses the tolerance on the monkey saddle and says why (its closed Tangram is
    a mesh of rigid planar quads; the saddle curvature at the cell's scale beyond what an unaligned tiling was
    measured to realise), naming the alignment; the default design, aligned, converges there."""
    pipe, rep, _data, _chk = design(tmp_path, "monkey_saddle", "brick", field__align="none")
    assert not pipe.optimize.converged and "over-braced" in rep["not_converged"]
    assert "rigid planar quads" in pipe.optimize.advice and "field__align='curvature'" in pipe.optimize.advice
    assert "twisted_square" in pipe.optimize.advice
    product = float(re.search(r"(\S+) times the \d+ lines", pipe.optimize.advice).group(1))
    assert product >= SADDLE_FAIL, pipe.optimize.advice
    pipe2, rep2, data2, chk2 = design(tmp_path / "aligned", "monkey_saddle", "brick")
    assert pipe2.field.align == "curvature"
    assert pipe2.optimize.converged, (pipe2.optimize.E_shape, chk2)
    assert_honest(pipe2, rep2, data2, chk2)


@pytest.mark.slow
@pytest.mark.parametrize("surface, height", [("monkey_saddle", 0.25), ("bumpy_cap", 2.0)])
def test_brick_converges_on_a_flatter_saddle_and_on_a_steeper_dome(tmp_path, surface, height):
    """What stops an unaligned BRICK is saddle curvature at the cell's scale, not curvature as such
    (bench/brick_curvature.py):
    the same saddle at a quarter of its height converges, and so does the bumpy cap at twice its height, whose
    largely positive curvature at the cell's scale exceeds the full saddle's."""
    import numpy as np

    pipe, rep, data, chk = design(tmp_path, surface, "brick", height_scale=height, field__align="none")
    assert_honest(pipe, rep, data, chk)
    assert pipe.optimize.converged, (pipe.optimize.E_shape, chk)
    pairs = np.unique(np.sort(pipe.cut.tangram.vertex_line[pipe.open.rigid_edges], axis=1), axis=0)
    mesh = pipe.cut.mesh
    neg = saddle_at_cell_scale(mesh.V, mesh.F, pipe.optimize.Y_closed, pairs[pairs[:, 0] != pairs[:, 1]])
    assert neg * pipe.cut.n_lines <= SADDLE_OK


@pytest.mark.parametrize("pattern, shared", [("brick", True), ("box", True), ("twisted_square", False)])
def test_over_braced_tangrams_have_edges_between_the_same_closed_points(pattern, shared):
    """Why sliding cannot rescue BOX and BRICK everywhere: several of their rigid edges join the same two
    stitching lines, so those fabric edges must keep equal lengths wherever the closed points slide (README
    "Realistic surfaces"); TWISTED_SQUARE, which converges everywhere, has none."""
    import numpy as np

    mesh = realistic_surface("monkey_saddle", n_vertices=600)
    pipe = Pipeline(mesh=mesh, pattern=pattern, field__lines=100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="open")
    pairs = np.sort(pipe.cut.tangram.vertex_line[pipe.open.rigid_edges], axis=1)
    repeated = len(pairs) - len(np.unique(pairs, axis=0))
    assert (repeated > 0.1 * len(pairs)) is shared, (pattern, repeated, len(pairs))


def test_sliding_points_return_to_the_mesh_the_better_way():
    """At the end of a round the sliding closed points go back onto the mesh as closest points or walked along
    it, whichever gives the lower energy; either way they are on the surface."""
    import numpy as np

    from smocknb.geometry.project import closest_on_triangles
    from smocknb.stages.optimize import _SlideState

    mesh = realistic_surface("monkey_saddle", n_vertices=600)
    rng = np.random.default_rng(5)
    f = rng.integers(0, len(mesh.F), 200)
    Z0 = np.einsum("pi,pik->pk", rng.dirichlet([2, 2, 2], 200), mesh.V[mesh.F[f]])
    st = _SlideState(mesh, Z0)
    np.testing.assert_allclose(st.Z, Z0, atol=1e-12)
    h = float(np.median(np.linalg.norm(mesh.V[mesh.F[:, 1]] - mesh.V[mesh.F[:, 0]], axis=1)))
    moved = st.moved(rng.normal(0, h, (200, 2)))
    pairs = rng.integers(0, 200, (400, 2))
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    chords = np.linalg.norm(moved.Z[pairs[:, 1]] - moved.Z[pairs[:, 0]], axis=1)

    def energy(Z):
        return float(np.sum((np.linalg.norm(Z[pairs[:, 1]] - Z[pairs[:, 0]], axis=1) / chords - 1) ** 2))

    closest = moved.projected()
    best = moved.projected(energy)
    assert energy(best.Z) <= energy(closest.Z)
    T = mesh.V[mesh.F]
    for s in (closest, best):
        # exact distance to the mesh: the closest point over every face
        P = closest_on_triangles(np.repeat(s.Z, len(T), axis=0), *(np.tile(T[:, k], (len(s.Z), 1)) for k in range(3)))
        d = np.linalg.norm(P - np.repeat(s.Z, len(T), axis=0), axis=1).reshape(len(s.Z), len(T)).min(axis=1)
        assert d.max() < 1e-9
        assert s.B.shape == (200, 3, 2) and np.allclose(np.einsum("pkq,pk->pq", s.B, mesh.face_normals[s.faces]), 0)


def test_closed_edge_span_counts_mesh_edges_along_a_closed_edge():
    """The span (closed-edge length in local mesh edge lengths) doubles when the mesh has four times the
    vertices; the advice appears below the measured threshold only, with fewer lines in proportion."""
    import numpy as np

    from smocknb.geometry.locate import TriangleLocator
    from smocknb.geometry.resolution import COARSE_SPAN, closed_edge_span, coarse_mesh_advice

    rng = np.random.default_rng(3)
    spans = []
    for nv in (600, 2400):
        mesh = realistic_surface("mixed", n_vertices=nv)
        P = rng.uniform(-0.5, 0.5, (300, 2))
        ends = np.concatenate([P, P + 0.15 * np.array([[0.6, 0.8]])])
        tri, bary = TriangleLocator(mesh.V[:, :2], mesh.F).locate(ends)  # a height field: straight down
        Z = np.einsum("pi,pik->pk", bary, mesh.V[mesh.F[tri]])
        pairs = np.column_stack([np.arange(300), 300 + np.arange(300)])
        spans.append(closed_edge_span(mesh.V, mesh.F, Z, pairs))
    assert 1.7 < spans[1] / spans[0] < 2.3, spans
    assert coarse_mesh_advice(COARSE_SPAN, 1000) == "" and coarse_mesh_advice(3.0, 1000) == ""
    text = coarse_mesh_advice(0.75, 1000)
    assert "coarser than the pattern" in text and "at most about 250 lines" in text and "4.0x the vertices" in text


def test_loop_subdivision_keeps_planes_and_disks():
    import numpy as np

    from smocknb.geometry.subdivision import loop_subdivide
    from smocknb.mesh import clean_mesh

    mesh = realistic_surface("shell", n_vertices=300)
    P = np.column_stack([mesh.V[:, :2], 0.3 * mesh.V[:, 0] - 0.2 * mesh.V[:, 1]])
    V, F = loop_subdivide(P, mesh.F, levels=2)
    assert len(F) == 16 * len(mesh.F)
    np.testing.assert_allclose(V[:, 2], 0.3 * V[:, 0] - 0.2 * V[:, 1], atol=1e-12)
    V, F = loop_subdivide(mesh.V, mesh.F)
    sub = clean_mesh(V, F)
    assert sub.is_disk and len(sub.V) == len(V)
    # smoothing: the z noise of the facets shrinks (second differences along edges)
    def roughness(Vx, Fx):
        n = np.cross(Vx[Fx[:, 1]] - Vx[Fx[:, 0]], Vx[Fx[:, 2]] - Vx[Fx[:, 0]])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return float(np.std(n[:, 2]))
    assert roughness(V, F) < roughness(mesh.V, mesh.F)


def test_taubin_smoothing_removes_facet_noise_and_keeps_the_rim():
    import numpy as np

    from smocknb.geometry.smoothing import taubin_smooth
    from smocknb.geometry.walk import face_neighbours

    noisy, clean = realistic_surface("bumpy_cap", n_vertices=800), realistic_surface("bumpy_cap", 800, noise=0.0)
    nb = face_neighbours(noisy.F)

    def dihedral(V):  # mean angle between the normals of adjacent faces (degrees)
        n = np.cross(V[noisy.F[:, 1]] - V[noisy.F[:, 0]], V[noisy.F[:, 2]] - V[noisy.F[:, 0]])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        f, g = np.repeat(np.arange(len(noisy.F)), 3), nb.ravel()
        c = np.sum(n[f[g >= 0]] * n[g[g >= 0]], axis=1)
        return float(np.degrees(np.arccos(np.clip(c, -1, 1))).mean())

    S = taubin_smooth(noisy.V, noisy.F, 10)
    assert dihedral(S) < 0.25 * dihedral(noisy.V) and dihedral(S) < 2 * dihedral(clean.V)  # measured 4.2, 22.9, 2.5
    assert np.abs(S - noisy.V).max() < 0.1  # a fraction of the 2-unit surface: no shrinking
    rim = np.unique(noisy.boundary_edges.ravel())
    np.testing.assert_array_equal(S[rim], noisy.V[rim])


def test_smooth_start_ends_with_closed_points_on_the_given_mesh(tmp_path):
    """optimize__smooth_start: the first rounds on a smoothed copy, the last ones on the mesh itself, so the
    closed points the pattern carries lie on the given mesh (checked from pattern.json)."""
    pipe, rep, data, chk = design(tmp_path, "bumpy_cap", "box", lines=100, n_vertices=600,
                                  optimize__smooth_start=5)
    its = [h.iteration for h in pipe.optimize.history]
    assert its == sorted(its) and len(set(its)) == len(its)
    assert_honest(pipe, rep, data, chk)


def test_chord_roughness_tells_rough_facets_from_a_smooth_surface():
    """The fallback's criterion: how much ten Taubin passes change the closed edges' chords (RMS, relative) —
    a fraction of a percent on a smooth built-in surface, about 10 % on the noisy realistic ones."""
    from smocknb.mesh import load_mesh
    from smocknb.stages.smooth_start import ROUGH_CHORDS, chord_roughness

    def roughness(mesh, lines):
        pipe = Pipeline(mesh=mesh, pattern="box", field__lines=lines)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            pipe.run(until="open")
        edges = pipe.cut.tangram.vertex_line[pipe.open.rigid_edges]
        return chord_roughness(pipe.cut.mesh, pipe.cut.Y_closed, edges)

    smooth = roughness(load_mesh("builtin:hemisphere"), 150)
    rough = roughness(realistic_surface("bumpy_cap", n_vertices=600), 100)
    assert smooth < 0.5 * ROUGH_CHORDS < 2 * ROUGH_CHORDS < rough, (smooth, rough)


def _fallback_run(snaps_a, snaps_b, good_a, good_b, monkeypatch):
    """iterate_with_fallback with stand-in runs: ``snaps_a`` (direct) and ``snaps_b`` (smooth start) are lists
    of E_shape values; ``good_*`` whether that run counts as converged."""
    from types import SimpleNamespace

    import numpy as np

    from smocknb.stages import smooth_start
    from smocknb.stages.base import Params
    from smocknb.stages.optimize import PARAMS, OptimizeSnapshot

    def iterate(inputs, params):
        run = snaps_b if params.smooth_start else snaps_a
        for k, e in enumerate(run):
            yield OptimizeSnapshot(k, e, 0.0, 0.0, np.full((3, 2), e), float(k), None)

    def result(inputs, params, snaps):
        good = good_b if snaps[0].iteration > 0 else good_a
        return SimpleNamespace(converged=good, validity=SimpleNamespace(valid=True), E_shape=snaps[-1].E_shape)

    monkeypatch.setattr(smooth_start, "chord_roughness", lambda *a, **k: 1.0)
    cut = SimpleNamespace(mesh=None, Y_closed=np.zeros((2, 3)), tangram=SimpleNamespace(vertex_line=np.arange(3)))
    op = SimpleNamespace(rigid_edges=np.array([[0, 1]]))
    out = list(smooth_start.iterate_with_fallback({"cut": cut, "open": op}, Params("optimize", PARAMS), PARAMS,
                                                  iterate, result))
    its = [s.iteration for s in out]
    assert its == sorted(its) and len(set(its)) == len(its)  # one history, numbered on
    return out


def test_fallback_keeps_the_better_of_the_two_runs(monkeypatch):
    out = _fallback_run([3e-3, 5e-4], [1e-3, 4e-5], False, True, monkeypatch)
    assert len(out) == 4 and out[-1].E_shape == 4e-5  # the smooth start converged: its result stands
    out = _fallback_run([3e-3, 5e-4], [1e-3, 8e-4], False, False, monkeypatch)
    assert len(out) == 5 and out[-1].E_shape == 5e-4 and out[-1].Y[0, 0] == 5e-4  # the direct run was better
    out = _fallback_run([3e-3, 5e-5], [1e-3, 8e-6], True, True, monkeypatch)
    assert len(out) == 2  # a converged run is final


def test_fallback_runs_the_smooth_start_on_a_rough_mesh_only(tmp_path):
    """A run that ends above the tolerance (here a tolerance no run reaches) on a rough mesh goes on with the
    smooth start and keeps the better fabric, closed points on the given mesh; on a smooth surface it does not."""
    short = {"optimize__tolerance": 1e-9, "optimize__schedule": "custom", "optimize__max_outer": 10}
    off, *_ = design(tmp_path / "off", "bumpy_cap", "box", lines=60, n_vertices=400, optimize__fallback="off",
                     **short)
    pipe, rep, data, chk = design(tmp_path / "auto", "bumpy_cap", "box", lines=60, n_vertices=400, **short)
    assert len(off.optimize.history) == 10 and len(pipe.optimize.history) > 10
    assert pipe.optimize.E_shape <= off.optimize.E_shape
    assert_honest(pipe, rep, data, chk)
    from smocknb.mesh import load_mesh

    smooth = Pipeline(mesh=load_mesh("builtin:hemisphere"), pattern="box", field__lines=60, **short)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        smooth.run(until="optimize")
    assert len(smooth.optimize.history) == 10 and not smooth.optimize.converged


def test_height_scale_scales_the_height_and_keeps_the_triangulation():
    """bench/brick_curvature.py runs one surface at several heights: the same outline and triangulation, the
    height function scaled (and a bad factor refused with its name)."""
    import numpy as np

    from smocknb.errors import ParameterError

    full = realistic_surface("monkey_saddle", n_vertices=300, noise=0.0)
    half = realistic_surface("monkey_saddle", n_vertices=300, noise=0.0, height_scale=0.5)
    assert np.array_equal(full.F, half.F) and np.allclose(full.V[:, :2], half.V[:, :2])
    assert np.allclose(half.V[:, 2], 0.5 * full.V[:, 2]) and np.ptp(full.V[:, 2]) > 0.3
    for bad in (-1.0, float("nan")):
        with pytest.raises(ParameterError, match="height_scale must be"):
            realistic_surface("monkey_saddle", n_vertices=300, height_scale=bad)


@pytest.mark.parametrize("a, noise", [(0.45, 0.0), (0.45, 0.15), (-0.45, 0.15)])
def test_cell_curvature_matches_the_analytic_gaussian_curvature(a, noise):
    """K h² from the weighted quadric fit on an uneven, noisy triangulation of z = a (x² + s y²): a saddle
    (s = −1) and a dome (s = 1, here a < 0 flips it over, K > 0 either way)."""
    import numpy as np

    from smocknb.geometry.resolution import cell_curvature, saddle_at_cell_scale
    from smocknb.surfaces import irregular_disk

    P, F = irregular_disk(1500, 0)
    s = -1.0 if a > 0 else 1.0
    V = np.column_stack([P, a * (P[:, 0] ** 2 + s * P[:, 1] ** 2)])
    E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    el = float(np.mean(np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)))
    V[:, 2] += noise * el * np.random.default_rng(1).standard_normal(len(V))
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, 9), np.linspace(-0.5, 0.5, 9))
    Z = np.column_stack([x.ravel(), y.ravel(), a * (x.ravel() ** 2 + s * y.ravel() ** 2)])
    h = 0.13
    want = s * 4 * a * a / (1 + 4 * a * a * (Z[:, 0] ** 2 + Z[:, 1] ** 2)) ** 2 * h * h
    ratio = cell_curvature(V, F, Z, h) / want  # one fit is noisy, the percentiles that the message quotes are not
    assert abs(np.median(ratio) - 1) < 0.1 and np.percentile(np.abs(ratio - 1), 80) < (0.15 if noise == 0 else 0.6)
    pairs = np.array([[i, i + 1] for i in range(len(Z) - 1) if (i + 1) % 9])
    neg = saddle_at_cell_scale(V, F, Z, pairs)
    assert (neg > 0.5 * np.percentile(-want, 90)) if s < 0 else (neg == 0.0)
