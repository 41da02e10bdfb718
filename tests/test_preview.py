import json

import numpy as np
import pytest
import scipy.sparse as sp

from smocknb import Pipeline
from smocknb.cli import main
from smocknb.geometry.arap import ARAP, merge_map, subdivide


@pytest.fixture(scope="module")
def saddle():
    p = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=120, preview__subdivisions=1)
    p.run(until="preview")
    return p


def test_stitched_points_coincide_with_closed_positions(saddle):
    prev, cut = saddle.preview, saddle.cut
    pt = cut.tangram
    V = prev.V[: len(pt.X_open)]
    np.testing.assert_allclose(V, cut.Y_closed[pt.vertex_line], atol=1e-12)
    # all points of one stitching line are one point
    for ln in pt.lines[:20]:
        assert np.ptp(prev.V[ln], axis=0).max() < 1e-12


def test_energy_non_increasing_after_first_iteration(saddle):
    e = np.asarray(saddle.preview.energies)
    assert len(e) >= 3
    assert np.all(np.diff(e[1:]) <= 1e-9 * e[1])


def test_preview_is_close_to_target_relative_to_pleats(saddle):
    m = saddle.preview.metrics
    assert m["distance_mean"] < m["pleat_height_mean"]
    assert m["pleat_height_mean"] > 0  # pleats pop to the front
    back = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=120, preview__subdivisions=1,
                    preview__side="back").run(until="preview").preview
    assert back.metrics["pleat_height_mean"] > 0  # measured along the chosen side
    # the two sides differ: front pleats lie on the normal side of the surface
    assert not np.allclose(back.V, saddle.preview.V)


def _sheet(k):
    """A unit square of k × k cells, two triangles each: (P (n, 2), T (t, 3))."""
    t = np.linspace(0, 1, k + 1)
    x, y = np.meshgrid(t, t)
    P = np.stack([x.ravel(), y.ravel()], 1)
    i, j = np.meshgrid(np.arange(k), np.arange(k))
    a = (j * (k + 1) + i).ravel()
    T = np.concatenate([np.stack([a, a + 1, a + k + 2], 1), np.stack([a, a + k + 2, a + k + 1], 1)])
    return P, T


def test_flat_target_without_pleats_is_reproduced_exactly():
    """ARAP from a flat sheet to the same flat sheet (every vertex of a grid fixed on the boundary)."""
    P, T = _sheet(5)
    T, P = subdivide(T, P, levels=1)[:2]
    border = np.flatnonzero((P[:, 0] % 1 == 0) | (P[:, 1] % 1 == 0))
    X0 = np.column_stack([P, np.zeros(len(P))])
    X, rep = ARAP(P, T, fixed=border).solve(X0, iterations=3, tol=0)  # from the rest shape: stays there
    np.testing.assert_allclose(X, X0, atol=1e-12)
    assert max(rep.energies) < 1e-20
    noise = np.random.default_rng(0).normal(0, 0.01, X0.shape)
    noise[border] = 0
    noise[:, 2] = 0  # in-plane: out-of-plane bumps cost only fourth order in their height, so ARAP is slow there
    X, rep = ARAP(P, T, fixed=border).solve(X0 + noise, iterations=200, tol=0)  # and returns to it
    np.testing.assert_allclose(X, X0, atol=1e-8)


def test_seam_merge_is_watertight():
    """A flat sheet cut in two along x = 0.5, the right half laid out rotated by 30° in the fabric and
    rejoined by a seam: seamless ARAP gives one watertight sheet, the original one."""
    P, T = _sheet(8)
    # duplicate the seam column (x = 0.5) for the right half
    seam = np.flatnonzero(np.isclose(P[:, 0], 0.5))
    dup = np.arange(len(P), len(P) + len(seam))
    remap = np.arange(len(P))
    remap[seam] = dup
    right = P[T].mean(axis=1)[:, 0] > 0.5
    T2 = T.copy()
    T2[right] = remap[T[right]]
    P2 = np.concatenate([P, P[seam]])
    th = np.deg2rad(30)
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    moved = np.zeros(len(P2), dtype=bool)
    moved[np.unique(T2[right])] = True
    P2[moved] = (P2[moved] - [0.5, 0.0]) @ R.T + [3.0, 1.0]  # the right half elsewhere on the fabric
    pairs = np.stack([seam, dup], 1)
    fixed = np.flatnonzero(np.isclose(P[:, 0], 0.0) | np.isclose(P[:, 0], 1.0))
    fixed = np.concatenate([fixed[P[fixed, 0] < 0.5], remap[fixed[P[fixed, 0] > 0.5]]])
    target = np.zeros((len(P2), 3))
    target[: len(P), :2] = P
    target[dup, :2] = P[seam]
    start = target.copy()
    start[:, :2] += 0.02 * np.stack([np.sin(np.arange(len(P2))), np.cos(3 * np.arange(len(P2)))], 1)
    start[dup] = start[seam]
    start[fixed] = target[fixed]
    arap = ARAP(P2, T2, fixed=fixed, merge=pairs)
    X, _rep = arap.solve(start, iterations=200, tol=0)
    np.testing.assert_allclose(X[seam], X[dup], atol=1e-12)  # watertight: paired vertices are one point
    np.testing.assert_allclose(X[: len(P), :2], P, atol=1e-7)  # the rotated half came back into place
    np.testing.assert_allclose(X[:, 2], 0, atol=1e-9)
    assert merge_map(4, np.array([[0, 2]])).tolist() in ([0, 1, 0, 2], [0, 1, 0, 3])


def test_subdivide_counts_and_labels():
    T = np.array([[0, 1, 2], [1, 3, 2]])
    P = np.array([[0, 0], [1, 0], [0, 1], [1, 1.0]])
    T2, P2, lab = subdivide(T, P, labels=np.array([7, 9]), levels=2)
    assert len(T2) == 32 and len(P2) == 25
    assert sorted(set(lab.tolist())) == [7, 9] and (lab == 7).sum() == 16


def test_design_writes_preview_files(tmp_path):
    assert main(["design", "--lines", "60", "--subdivisions", "1", "--out", str(tmp_path)]) == 0
    for f in ("preview.obj", "preview.glb", "preview.html"):
        assert (tmp_path / f).stat().st_size > 1000
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["preview_vertices"] == report["preview"]["vertices"] > 0
    html = (tmp_path / "preview.html").read_text()
    assert "<canvas" in html and "http" not in html.split("<script>")[1]  # offline: nothing fetched
    n_v = sum(1 for ln in (tmp_path / "preview.obj").read_text().splitlines() if ln.startswith("v "))
    assert n_v == report["preview_vertices"]


def test_no_preview_flag(tmp_path):
    assert main(["design", "--lines", "40", "--no-preview", "--out", str(tmp_path)]) == 0
    assert not (tmp_path / "preview.obj").exists()
    assert json.loads((tmp_path / "report.json").read_text())["preview_vertices"] is None


def test_preview_html_draws_in_a_real_browser(tmp_path):
    """Headless Chromium (WebGL through SwiftShader) renders the mesh: count non-background pixels."""
    import shutil
    import subprocess

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed (.ci/run installs it)")
    from smocknb.viewer import mesh_html

    t = np.linspace(-1, 1, 20)
    x, y = np.meshgrid(t, t)
    V = np.stack([x.ravel(), y.ravel(), 0.3 * np.sin(3 * x.ravel())], 1)
    i, j = np.meshgrid(np.arange(19), np.arange(19))
    a = (j * 20 + i).ravel()
    F = np.concatenate([np.stack([a, a + 1, a + 21], 1), np.stack([a, a + 21, a + 20], 1)])
    page = tmp_path / "m.html"
    page.write_text(mesh_html(V, F, "test"))
    shot = tmp_path / "shot.png"
    subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                    "--disable-background-networking", "--disable-component-update", "--disable-sync",
                    "--use-gl=swiftshader", "--enable-unsafe-swiftshader", f"--user-data-dir={tmp_path / 'ud'}",
                    "--window-size=400,300", f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, timeout=120)
    import matplotlib.image

    img = matplotlib.image.imread(str(shot))[40:, :, :3]  # below the caption
    background = np.array([0.96, 0.96, 0.95])
    drawn = np.abs(img - background).sum(axis=2) > 0.1
    assert drawn.mean() > 0.05, drawn.mean()


def _uneven_sheet(seed: int, n: int, stretch: tuple[float, float], wave: tuple[float, int, int], shrink: float,
                  n_first: int, lift: float) -> tuple[np.ndarray, ...]:
    """A Delaunay sheet of ``n`` random points (stretched), its hull held, and a start: the sheet waved in z
    (amplitude, x and y frequencies), the hull shrunk, ``n_first`` interior points lifted (the first-iteration
    hints). Returns P (n, 2), T (t, 3), hull, first, X0 (n, 3)."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    P = rng.uniform(-1, 1, size=(n, 2)) * np.asarray(stretch)
    tri = Delaunay(P)
    hull = np.unique(tri.convex_hull)
    X0 = np.pad(P, ((0, 0), (0, 1)))
    X0[:, 2] = wave[0] * np.sin(wave[1] * X0[:, 0]) * np.cos(wave[2] * X0[:, 1])
    X0[hull, :2] *= shrink
    first = rng.choice(np.setdiff1d(np.arange(n), hull), n_first, replace=False)
    X0[first, 2] += lift
    return P, tri.simplices, hull, first, X0


def test_arap_energy_decreases_monotonically_on_an_uneven_mesh():
    """Per-face rotations make every local step exact, so the energy cannot rise even where cotangent
    weights are negative (obtuse, stretched triangles of an uneven triangulation)."""

    from smocknb.geometry.arap import cotangent_weights

    P, T, hull, first, X0 = _uneven_sheet(1, 400, (3.0, 1.0), (0.3, 2, 3), 0.8, 10, 0.5)
    assert (cotangent_weights(np.pad(P, ((0, 0), (0, 1))), T) < 0).sum() > 100
    _X, rep = ARAP(P, T, fixed=hull, first_fixed=first).solve(X0, iterations=30, tol=0)
    e = np.array(rep.energies)
    assert len(e) == 30 and np.all(np.diff(e) <= 1e-12 * e[:-1])


@pytest.mark.parametrize("method", ["cholmod", "superlu"])
def test_laplacian_factor_solves_the_fabric_system(method):
    """Both factorizations of the global step solve the cotangent system of a refined sheet exactly."""
    from smocknb.geometry.arap import laplacian_factor

    P, T = _sheet(6)
    T, P = subdivide(T, P, levels=1)[:2]
    a = ARAP(P, T, fixed=[0, 7])
    free = np.setdiff1d(np.arange(a.m), a.fixed)
    A = a.L[free][:, free]
    B = np.random.default_rng(0).normal(size=(len(free), 3))
    X = laplacian_factor(A, method).solve(B)
    np.testing.assert_allclose(A @ X, B, atol=1e-10)
    np.testing.assert_allclose(laplacian_factor(A, method).solve(B[:, 0]), X[:, 0], atol=1e-10)


@pytest.mark.parametrize("flat", [True, False])
def test_energy_after_local_step_equals_edge_sum(flat):
    """The energy from the local step's covariance equals Σ w |e1 − R e0|² summed edge by edge."""
    P, T = _sheet(5)
    P3 = np.column_stack([P, np.zeros(len(P)) if flat else 0.3 * np.sin(3 * P[:, 0])])
    a = ARAP(P3, T, fixed=[0])
    X = P3 + 0.1 * np.random.default_rng(1).normal(size=P3.shape)
    R = a.rotations(X)
    d = (X[T] - X[np.roll(T, -1, axis=1)]) - np.einsum("tkb,tab->tka", a.E0, R)
    direct = float(np.sum(a.W * np.sum(d * d, axis=2)))
    assert a.energy(X, R) == pytest.approx(direct, rel=1e-9)
    assert a.energy(X.copy(), R) == pytest.approx(direct, rel=1e-12)  # another array: summed edge by edge


def test_laplacian_factor_of_a_singular_matrix_raises_as_superlu_does():
    """A free part with no fixed vertex (a singular Laplacian) is not solved silently by either path."""
    import scipy.sparse as sp

    from smocknb.geometry.arap import laplacian_factor

    n = 6
    L = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tolil()
    L[0, 0] = L[n - 1, n - 1] = 1.0  # path-graph Laplacian: constant vectors in its kernel
    with pytest.raises(RuntimeError, match="singular"):
        laplacian_factor(L.tocsr(), "auto")
    with pytest.raises(ValueError):
        laplacian_factor(L.tocsr(), "cholmod")


def test_flat_local_step_matches_the_svd_of_the_edge_covariance():
    """The closed-form local step of a flat rest mesh gives the rotations of the batched SVD of
    Σ_k w_k e0_k e1_kᵀ built edge by edge (covariance from corner positions, polar factor in closed form)."""
    from smocknb.geometry.arap import _svd_rotations

    P, T = _sheet(6)
    P3 = np.column_stack([P, np.zeros(len(P))])
    a = ARAP(P3, T, fixed=[0])
    rng = np.random.default_rng(3)
    X = np.column_stack([P, 0.4 * np.sin(2 * P[:, 0]) * np.cos(P[:, 1])]) + 0.05 * rng.normal(size=P3.shape)
    R = a.rotations(X)
    E1 = X[T] - X[np.roll(T, -1, axis=1)]
    S = np.einsum("tk,tka,tkb->tab", a.W, a.E0, E1)  # (t, 3, 3) Σ w e0 e1ᵀ
    np.testing.assert_allclose(R, _svd_rotations(S), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


@pytest.mark.parametrize("flat", [True, False])
def test_rhs_equals_the_half_edge_sum(flat):
    """The global step's right-hand side (one sparse product with the covariance matrix on flat rest
    meshes) equals b_i = Σ w_ij R_f (p_i − p_j) summed half-edge by half-edge."""
    P, T = _sheet(5)
    P3 = np.column_stack([P, np.zeros(len(P)) if flat else 0.3 * np.sin(3 * P[:, 0])])
    a = ARAP(P3, T, fixed=[0])
    X = P3 + 0.1 * np.random.default_rng(2).normal(size=P3.shape)
    R = a.rotations(X)
    r = a.W[:, :, None] * np.einsum("tkb,tab->tka", a.E0, R)  # (t, 3, 3) w R e0 per half-edge
    b = np.zeros((len(P3), 3))
    np.add.at(b, T.ravel(), r.reshape(-1, 3))
    np.add.at(b, np.roll(T, -1, axis=1).ravel(), -r.reshape(-1, 3))
    np.testing.assert_allclose(a.rhs(R), b, atol=1e-12)
    np.testing.assert_allclose(a.rhs(R.copy()), b, atol=1e-12)  # rotations not from the last local step


def test_iteration_without_assembled_rotations_matches_the_public_steps():
    """The loop's local step (first two rotation columns only) gives the energies and positions of the
    public ``rotations`` / ``rhs`` / ``energy`` steps iterated by hand."""
    P, T = _sheet(6)
    P3 = np.column_stack([P, np.zeros(len(P))])
    fixed = np.array([0, 5, 30, 35])
    X0 = np.column_stack([P, 0.3 * np.sin(2 * P[:, 0])])
    a = ARAP(P3, T, fixed=fixed)
    V, rep = a.solve(X0, iterations=4, tol=0)
    b = ARAP(P3, T, fixed=fixed)
    free, fx, lu, Lfk = b._system(False)
    X = X0.copy()
    R = b.rotations(X)
    energies = []
    for _ in range(4):
        X[free] = lu.solve(np.ascontiguousarray(b.rhs(R)[free] - Lfk @ X[fx]))
        R = b.rotations(X)
        energies.append(b.energy(X, R))
    np.testing.assert_allclose(V, X, atol=1e-12)
    np.testing.assert_allclose(rep.energies, energies, rtol=1e-10)


def test_collapsed_triangles_turn_about_the_target_normal_whatever_the_round_off():
    """Triangles that the deformation collapses to a segment or a point get proper rotations that are still
    best rotations (tr(R S) maximal), put the fabric's normal along the given normal (with the sign of the other
    triangles), and do not change when the input moves by round-off — where the SVD's completion did."""
    P, T = _sheet(4)
    P3 = np.column_stack([P, np.zeros(len(P))])
    t = len(T)
    normals = np.tile([0.0, 0.6, 0.8], (t, 1))
    a = ARAP(P3, T, fixed=[0], normals=normals)
    # a tilted copy of the sheet (its plane normal to (0, 0.6, 0.8)), then a strip collapsed onto a segment
    # and a triangle collapsed to a point
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.8, -0.6])
    X = P[:, :1] * e1 + P[:, 1:] * e2
    seg = T[0]
    X[seg[2]] = 0.5 * (X[seg[0]] + X[seg[1]])  # triangle 0: a segment (rank 1)
    pt = T[t - 1]
    X[pt] = X[pt[0]]  # the last triangle: a point (rank 0)
    R = a.rotations(X)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    np.testing.assert_allclose(np.einsum("tab,tac->tbc", R, R), np.broadcast_to(np.eye(3), R.shape), atol=1e-9)
    for f in (0, t - 1):  # collapsed: R e_z along the normal, as the good triangles have it (here +n)
        np.testing.assert_allclose(R[f][:, 2], normals[f], atol=1e-9)
    # still a best rotation: tr(R S) reaches the nuclear norm of the covariance S = Σ w e0 e1ᵀ
    E1 = X[T] - X[np.roll(T, -1, axis=1)]
    S = np.einsum("tk,tka,tkb->tab", a.W, a.E0, E1)
    best = np.linalg.svd(S, compute_uv=False).sum(axis=1)
    np.testing.assert_allclose(np.einsum("tab,tba->t", R, S), best, rtol=1e-9, atol=1e-12)
    rng = np.random.default_rng(0)
    R2 = ARAP(P3, T, fixed=[0], normals=normals).rotations(X * (1 + 1e-15 * rng.normal(size=X.shape)))
    np.testing.assert_allclose(R2, R, atol=1e-6)
    # the sign comes from the other triangles: with the normals reversed, the collapsed ones follow the rest
    R3 = ARAP(P3, T, fixed=[0], normals=-normals).rotations(X)
    np.testing.assert_allclose(R3[[0, t - 1]], R[[0, t - 1]], atol=1e-9)


def test_preview_stage_does_not_move_with_round_off(saddle, monkeypatch):
    """The stage's reported distance, pleat height and ARAP energy stay the same (relative 1e-6) when its
    input moves by 1e-14 relative: collapsed triangles no longer take a round-off completion (which moved
    these figures by up to 5 % before; what a user calls the same is far wider than this tolerance)."""
    import smocknb.stages.preview as pv

    inputs = {k: getattr(saddle, k) for k in ("closing", "cut", "optimize", "open", "field")}
    params = saddle.params("preview")
    base = pv.preview_smocking(inputs, params).metrics
    orig = pv.ARAP.solve
    rng = np.random.default_rng(5)

    def nudged(self, X0, *args, **kw):
        return orig(self, X0 * (1 + 1e-14 * rng.normal(size=X0.shape)), *args, **kw)

    monkeypatch.setattr(pv.ARAP, "solve", nudged)
    moved = pv.preview_smocking(inputs, params).metrics
    for key in ("distance_mean", "distance_max", "pleat_height_mean", "pleat_height_max", "arap_energy"):
        assert moved[key] == pytest.approx(base[key], rel=1e-6), key


def test_cotangent_weights_match_the_angles_at_every_corner():
    """The half cotangents (shared twice-area per triangle) against arctan of each corner's angle, 2D and 3D."""
    from smocknb.geometry.arap import cotangent_weights

    rng = np.random.default_rng(3)
    P, T = _sheet(6)
    P = P + 0.04 * rng.standard_normal(P.shape)
    P3 = np.column_stack([P, 0.3 * np.sin(3 * P[:, 0]) * P[:, 1]])
    for Q in (P, P3):
        W = cotangent_weights(Q, T)
        for k in range(3):
            u = Q[T[:, k]] - Q[T[:, (k + 2) % 3]]
            v = Q[T[:, (k + 1) % 3]] - Q[T[:, (k + 2) % 3]]
            cos = np.einsum("ij,ij->i", u, v) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
            np.testing.assert_allclose(W[:, k], 0.5 / np.tan(np.arccos(np.clip(cos, -1, 1))), rtol=1e-9, atol=1e-12)


def test_pleat_centres_are_inner_vertices_of_one_group_nearest_its_centroid():
    """Against the definition: a vertex all of whose faces carry one label ≥ 0 (not underlay), per group the
    one nearest the group's face-centroid mean."""
    from smocknb.stages.preview import _pleat_centres

    rng = np.random.default_rng(5)
    P, T = _sheet(8)
    lab0 = rng.integers(-1, 6, len(T))
    T, P, lab = subdivide(T, P, labels=lab0, levels=2)
    n_under = 20
    got = _pleat_centres(T, lab, P, n_under)
    want = []
    for g in range(int(lab.max()) + 1):
        inner = [v for v in range(n_under, len(P))
                 if np.any(T == v) and set(lab[np.any(T == v, axis=1)]) == {g}]
        if inner:
            cen = P[T[lab == g]].mean(axis=1).mean(axis=0)
            want.append(inner[int(np.argmin(np.linalg.norm(P[inner] - cen, axis=1)))])
    assert len(want) > 3
    np.testing.assert_array_equal(np.sort(got), np.sort(want))


def test_warm_started_conjugate_gradients_reach_the_same_solution_in_fewer_iterations():
    """The first ARAP system's CG may start from the current positions: the same solution as from zero, and
    from a start near it fewer iterations."""
    import scipy.sparse as sp

    from smocknb.geometry.arap import _PreconditionedSolve, laplacian_factor

    n = 60
    main_d = np.full(n, 2.2)
    L = sp.diags([main_d, -np.ones(n - 1), -np.ones(n - 1)], [0, -1, 1], format="csr")
    pos = np.arange(5, n)  # a principal submatrix: the first five unknowns held fixed
    A = L[pos][:, pos].tocsr()
    lu = laplacian_factor(sp.diags(np.full(n, 2.2)) + 0.5 * (L - sp.diags(main_d)))  # an inexact preconditioner
    B = np.random.default_rng(0).normal(size=(len(pos), 2))
    cg = _PreconditionedSolve(A, lu, pos, n)
    cold = cg.solve(B)
    cold_its = cg.iterations
    exact = sp.linalg.spsolve(A.tocsc(), B)
    np.testing.assert_allclose(cold, exact, rtol=1e-8, atol=1e-10)
    warm = cg.solve(B, exact + 1e-6 * np.random.default_rng(1).normal(size=B.shape))
    np.testing.assert_allclose(warm, exact, rtol=1e-8, atol=1e-10)
    assert cg.iterations < cold_its


def test_first_system_solved_loosely_gives_the_preview_of_the_tight_solve():
    """The hinted first system is solved by CG to a relative residual of 1e-5 only (its solution starts the
    next local step): after the iterations the result is that of the same ARAP with that system solved to
    1e-10, and the loose solve stops in fewer CG iterations."""
    P, T, hull, first, X0 = _uneven_sheet(3, 600, (1.0, 1.0), (0.2, 3, 2), 0.85, 25, 0.3)
    runs = []
    for rtol in (None, 1e-10):
        a = ARAP(P, T, fixed=hull, first_fixed=first)
        cg = a._system(True)[2]
        assert cg.rtol == 1e-5  # the tolerance the preview uses
        if rtol is not None:
            cg.rtol = rtol
        X, rep = a.solve(X0, iterations=15, tol=0)
        runs.append((X, rep.energies, cg.iterations))
    (Xl, el, itl), (Xt, et, itt) = runs
    assert itl < itt
    np.testing.assert_allclose(Xl, Xt, atol=1e-5 * np.ptp(P))
    np.testing.assert_allclose(el[-1], et[-1], rtol=1e-6)


def test_subdivision_cells_hold_their_vertices():
    """``subdivide(..., cells=True)``: a vertex of the coarse mesh is its own cell, a vertex inside a coarse
    edge lies on that edge, one inside a coarse triangle strictly inside it; the mesh and the fields are
    those of the subdivision without cells."""
    rng = np.random.default_rng(2)
    from scipy.spatial import Delaunay

    P = rng.uniform(size=(40, 2))
    T = Delaunay(P).simplices
    plain = subdivide(T, P, levels=3)
    T3, P3, _lab, cell = subdivide(T, P, levels=3, cells=True)
    np.testing.assert_array_equal(T3, plain[0])
    np.testing.assert_array_equal(P3, plain[1])
    n0 = len(P)
    E = np.unique(np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)  # the first level's edge order
    assert cell.shape == (len(P3),) and cell.max() < n0 + len(E) + len(T)
    np.testing.assert_array_equal(cell[:n0], np.arange(n0))
    on_edge = (cell >= n0) & (cell < n0 + len(E))
    a, b = P[E[cell[on_edge] - n0, 0]], P[E[cell[on_edge] - n0, 1]]
    x = P3[on_edge]
    s = np.einsum("ij,ij->i", x - a, b - a) / np.einsum("ij,ij->i", b - a, b - a)
    np.testing.assert_allclose(a + s[:, None] * (b - a), x, atol=1e-12)
    assert np.all((s > 1e-9) & (s < 1 - 1e-9))
    inside = cell >= n0 + len(E)
    f = cell[inside] - n0 - len(E)
    C = P[T[f]]  # (q, 3, 2) corners of the coarse triangle
    M = np.stack([C[:, 1] - C[:, 0], C[:, 2] - C[:, 0]], axis=2)
    uv = np.linalg.solve(M, (P3[inside] - C[:, 0])[:, :, None])[:, :, 0]
    bary = np.column_stack([1 - uv.sum(axis=1), uv])
    assert inside.sum() > 0 and np.all(bary > 1e-9)


def test_factorization_in_the_coarse_grid_order_gives_the_preview_of_cholmods_own_order(saddle):
    """Ordering the global step's factorization from the coarse grid (the subdivision's cells) changes its
    order, not its solution: the preview equals that of the factor in CHOLMOD's own order (cholespy)."""
    from smocknb.geometry.arap import laplacian_factor
    from smocknb.geometry.ordering import CholmodFactor, cholmod_direct_available, subdivision_order_key

    if not cholmod_direct_available():
        pytest.skip("CHOLMOD cannot be called directly here")
    P0, T0 = _sheet(9)
    T, P, _lab, cells = subdivide(T0, P0, levels=2, cells=True)
    key = subdivision_order_key(T0, len(P0), cells)
    fixed = np.flatnonzero((P[:, 0] == P[:, 0].min()) | (P[:, 0] == P[:, 0].max()))
    X0 = np.column_stack([P[:, 0] * 0.8, P[:, 1], 0.1 * np.sin(4 * P[:, 0])])
    keyed, plain = ARAP(P, T, fixed=fixed, order_key=key), ARAP(P, T, fixed=fixed)
    free, _fx, lu, _Lfk = keyed._system(False)
    assert isinstance(lu, CholmodFactor)
    assert not isinstance(plain._system(False)[2], CholmodFactor)
    Xg, rg = keyed.solve(X0, iterations=6, tol=0)
    Xp, rp = plain.solve(X0, iterations=6, tol=0)
    np.testing.assert_allclose(Xg, Xp, atol=1e-10)
    np.testing.assert_allclose(rg.energies, rp.energies, rtol=1e-9)
    Lff = keyed.L[free][:, free]
    assert isinstance(laplacian_factor(Lff, "cholmod", order_key=key[free]), CholmodFactor)
    assert type(laplacian_factor(Lff, "superlu", order_key=key[free])).__name__ != "CholmodFactor"
    assert saddle.preview.metrics["vertices"] > 0


def test_coarse_grid_order_keeps_the_fill_of_metis_on_all_unknowns():
    """The order from METIS on the coarse mesh (every cell at its lowest-ranked corner) is a fill-reducing
    order of the refined mesh: its factor has at most a quarter more entries than METIS ordering all the
    unknowns, and far fewer than the refinement's own vertex order; the key rejects cells of another mesh."""
    from scipy.spatial import Delaunay

    from smocknb.geometry.ordering import CholmodFactor, cholmod_direct_available, metis_order, subdivision_order_key

    if not cholmod_direct_available():
        pytest.skip("CHOLMOD cannot be called directly here")
    P0 = np.random.default_rng(7).uniform(size=(400, 2)) * [2.0, 1.0]
    T0 = Delaunay(P0).simplices
    T, P, _lab, cells = subdivide(T0, P0, levels=2, cells=True)
    a = ARAP(P, T, fixed=np.arange(0, len(P0), 7))
    free = a._system(False)[0]
    A = a.L[free][:, free].tocsr()
    key = subdivision_order_key(T0, len(P0), cells)
    perm = np.argsort(key[free], kind="stable")
    assert np.array_equal(np.sort(perm), np.arange(len(free)))
    nnz_key = CholmodFactor(A, perm).L_nnz
    assert nnz_key <= 1.25 * CholmodFactor(A, metis_order(A)).L_nnz
    assert nnz_key < 0.5 * CholmodFactor(A, np.arange(len(free))).L_nnz
    with pytest.raises(ValueError, match="do not belong"):
        subdivision_order_key(T0[:10], len(P0), cells)


def test_anderson_acceleration_keeps_the_energy_falling_and_needs_far_fewer_iterations():
    """Accelerated iterations: the energy falls at every iteration after the first (a mixed point without
    descent is replaced by the plain step), ends lower than plain steps after as many iterations, and 120 of
    them end below the energy of 1,000 plain steps (plain local/global steps still creep down there)."""
    P, T, hull, first, X0 = _uneven_sheet(3, 500, (3.0, 1.0), (0.3, 2, 3), 0.8, 10, 0.5)
    a = ARAP(P, T, fixed=hull, first_fixed=first)
    _Xp, plain = a.solve(X0, iterations=15, tol=0)
    _Xa, acc = a.solve(X0, iterations=15, tol=0, accelerate=5)
    e = np.array(acc.energies)
    assert len(e) == 15 and np.all(np.diff(e) < 0)
    assert e[0] == pytest.approx(plain.energies[0], rel=1e-12)  # the first (hinted) iteration is not mixed
    assert e[-1] < 0.9 * plain.energies[-1]
    _X, ref = a.solve(X0, iterations=1000, tol=0)
    _X, long = a.solve(X0, iterations=120, tol=0, accelerate=5)
    assert long.energies[-1] < ref.energies[-1]


def test_preview_stage_acceleration_lowers_the_energy_of_the_same_iterations(saddle):
    """``preview__acceleration`` 5 against the default plain steps (0): the same iterations, a lower energy,
    the stitched points where they were."""
    plain = saddle.preview
    assert saddle.params("preview").acceleration == 0
    accelerated = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=120, preview__subdivisions=1,
                           preview__acceleration=5).run(until="preview").preview
    assert accelerated.metrics["iterations"] == plain.metrics["iterations"]
    assert accelerated.metrics["arap_energy"] < plain.metrics["arap_energy"]
    pt = saddle.cut.tangram
    np.testing.assert_allclose(accelerated.V[: len(pt.X_open)], plain.V[: len(pt.X_open)], atol=1e-12)


def test_loop_energy_from_the_solve_is_the_energy_of_its_positions():
    """After a factorized global step the loop takes Xᵀ L X from the solve's right-hand side (fixed rows
    added): its energies are those computed with the whole Laplacian at the same positions (an error that
    makes the difference cancel is caught by the energy's edge-by-edge fallback, one that raises it here)."""
    n = 24
    xs, ys = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float))
    P = np.c_[xs.ravel(), ys.ravel()]
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    T = np.r_[np.c_[a, b, d], np.c_[a, d, c]]
    rng = np.random.default_rng(3)
    X0 = np.c_[1.3 * P, 2.0 * np.sin(P[:, 0] / 4)] + 0.1 * rng.standard_normal((n * n, 3))
    fixed = np.r_[idx[0], idx[-1]]
    energies = []
    for iterations in (2, 3, 5):
        arap = ARAP(P, T, fixed=fixed, first_fixed=idx[n // 2])
        X, rep = arap.solve(X0, iterations=iterations, tol=0.0)
        assert rep.iterations == iterations
        check = ARAP(P, T, fixed=fixed)
        e = check.energy(X, check.rotations(X))
        assert rep.energies[-1] == pytest.approx(e, rel=1e-9)
        energies.append(e)
    assert energies[0] > energies[1] > energies[2] > 0


def test_the_loops_numbering_makes_slices_and_keeps_the_solution():
    """The stage numbers its fabric for the ARAP loop (free vertices first, then the first-iteration hints,
    then the held underlay; triangles by their lowest corner): the free unknowns of both global steps are
    then leading ranges (slices), and ARAP on the renumbered fabric gives the positions and energies of ARAP
    on the fabric's own numbering (whose free unknowns are not leading: index arrays)."""
    from smocknb.geometry.ordering import cholmod_direct_available, subdivision_order_key
    from smocknb.stages.preview import _loop_order

    P0, T0 = _sheet(7)
    T, P, _lab, cells = subdivide(T0, P0, levels=1, cells=True)
    n, n_under = len(P), 12  # the first vertices are the underlay, as in the fabric grid
    centres = np.arange(n_under + 3, n, 17)
    key = subdivision_order_key(T0, len(P0), cells) if cholmod_direct_available() else None
    order, tri, at, Tl = _loop_order(T, n, n_under, centres, key)
    group = np.zeros(n, dtype=np.int64)
    group[centres] = 1
    group[:n_under] = 2
    assert np.all(np.diff(group[order]) >= 0)
    np.testing.assert_array_equal(at[order], np.arange(n))
    np.testing.assert_array_equal(order[Tl], T[tri])
    np.testing.assert_array_equal(np.sort(tri), np.arange(len(T)))
    X0 = np.column_stack([P * [0.8, 1.0], 0.2 * np.sin(3 * P[:, 0]) * np.cos(2 * P[:, 1])])
    X0[centres, 2] += 0.1
    own = ARAP(P, T, fixed=np.arange(n_under), first_fixed=centres, order_key=key)
    loop = ARAP(P[order], Tl, fixed=at[:n_under], first_fixed=at[centres],
                order_key=None if key is None else key[order])
    for first in (False, True):
        assert all(isinstance(s, slice) for s in loop._split(*loop._system(first)[:2]))
        assert not any(isinstance(s, slice) for s in own._split(*own._system(first)[:2]))
    Vo, ro = own.solve(X0, iterations=6, tol=0)
    Vl, rl = loop.solve(X0[order], iterations=6, tol=0)
    np.testing.assert_allclose(Vl[at], Vo, atol=1e-10)
    np.testing.assert_allclose(rl.energies, ro.energies, rtol=1e-9)


def test_the_loops_numbering_keeps_seams_normals_and_collapsed_triangles():
    """The loop's numbering with what the stage also renumbers: seam pairs merged (``at[merge]``), a target
    normal per triangle (``normals[tri]``) and triangles collapsed to a point or a segment at the start (whose
    rotations the normals decide): the same positions and energies as ARAP on the fabric's own numbering, to
    round-off. No first-iteration hints here: their system is solved by conjugate gradients (to 1e-10), whose
    iterates depend on the numbering at that tolerance (the test above covers the hints)."""
    from smocknb.stages.preview import _loop_order

    k = 8
    P0, T0 = _sheet(k)
    T, P, _lab, _cells = subdivide(T0, P0, levels=1, cells=True)
    n, n_under = len(P), 10
    centres = np.array([], dtype=np.int64)
    order, tri, at, Tl = _loop_order(T, n, n_under, centres, None)
    # seams: the left and right edges of the sheet sewn together (a tube), pairs of vertices at the same height
    left = np.flatnonzero(np.isclose(P[:, 0], 0.0))
    right = np.flatnonzero(np.isclose(P[:, 0], 1.0))
    left, right = left[np.argsort(P[left, 1])], right[np.argsort(P[right, 1])]
    merge = np.stack([left, right], 1)
    # the target: the sheet rolled into a tube, with a small wave, and two triangles collapsed
    ang = 2 * np.pi * P[:, 0]
    X0 = np.column_stack([np.cos(ang) / (2 * np.pi), np.sin(ang) / (2 * np.pi), P[:, 1] * 1.1])
    X0[:, 2] += 0.02 * np.sin(5 * P[:, 1])
    a, b = T[len(T) // 3], T[2 * len(T) // 3]
    X0[a] = X0[a].mean(axis=0)  # collapsed to a point
    X0[b[1]] = 0.5 * (X0[b[0]] + X0[b[2]])  # collapsed to a segment
    E = X0[T]
    nrm = np.cross(E[:, 1] - E[:, 0], E[:, 2] - E[:, 0])
    ln = np.linalg.norm(nrm, axis=1)
    radial = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n)])[T].mean(axis=1)
    nrm[ln < 1e-12] = radial[ln < 1e-12]  # the collapsed triangles: the tube's outward normal
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    fixed = np.arange(n_under)
    own = ARAP(P, T, fixed=fixed, merge=merge, first_fixed=centres, normals=nrm)
    loop = ARAP(P[order], Tl, fixed=at[fixed], merge=at[merge], first_fixed=at[centres], normals=nrm[tri])
    assert own.m == loop.m == n - len(merge)
    Vo, ro = own.solve(X0, iterations=6, tol=0)
    Vl, rl = loop.solve(X0[order], iterations=6, tol=0)
    np.testing.assert_allclose(Vl[at], Vo, atol=1e-13)
    np.testing.assert_allclose(rl.energies, ro.energies, rtol=1e-10)
    # and the seams stay sewn: both vertices of every pair at one place
    np.testing.assert_allclose(Vl[at[merge[:, 0]]], Vl[at[merge[:, 1]]], atol=1e-14)


@pytest.mark.parametrize("kernel", [True, False])
def test_covariance_product_is_the_sparse_product(kernel, monkeypatch):
    """The local step's covariances written into one array (SciPy's CSR kernel adding into it, or the public
    product where the kernel is missing) are the rows of ``C @ x``, bit for bit, whatever the array held."""
    from smocknb.geometry import arap as arap_module

    if not kernel:
        monkeypatch.setattr(arap_module, "_csr_matvec", None)
    rng = np.random.default_rng(5)
    C = sp.random(40, 25, density=0.2, random_state=6, format="csr")
    Xs = rng.normal(size=(3, 25))
    out = np.full((3, 40), np.nan)
    arap_module._covariance_product(C, Xs, out)
    for a in range(3):
        np.testing.assert_array_equal(out[a], C @ Xs[a])
