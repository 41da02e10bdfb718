import numpy as np
import pytest

from smocknb import Pipeline
from smocknb.errors import MeshError, ParameterError
from smocknb.geometry.field import (
    Poisson,
    coupled_curl_free_fields,
    distortion,
    face_frames,
    orthogonalize,
    smoothest_field,
    smoothness_operator,
)
from smocknb.geometry.locate import TriangleLocator
from smocknb.mesh import Mesh, builtin_mesh, clean_mesh


@pytest.fixture(scope="module")
def saddle():
    return builtin_mesh("saddle", resolution=12)


def test_frames_are_orthonormal_and_tangent(saddle):
    fr = face_frames(saddle.V, saddle.F)
    for a, b in [(fr.e1, fr.e1), (fr.e2, fr.e2), (fr.n, fr.n)]:
        np.testing.assert_allclose(np.einsum("ij,ij->i", a, b), 1.0)
    np.testing.assert_allclose(np.einsum("ij,ij->i", fr.e1, fr.e2), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", fr.e1, fr.n), 0.0, atol=1e-12)


def test_gradient_of_linear_function_is_exact():
    m = builtin_mesh("flat", resolution=6)
    fr = face_frames(m.V, m.F)
    g = fr.gradient(2.0 * m.V[:, 0] - 3.0 * m.V[:, 1])
    np.testing.assert_allclose(fr.to_world(g), np.tile([2.0, -3.0, 0.0], (len(m.F), 1)), atol=1e-12)


def test_laplacian_identity(saddle):
    """GᵀMG is the symmetric cotangent Laplacian: constants in its kernel."""
    fr = face_frames(saddle.V, saddle.F)
    M = np.concatenate([fr.area, fr.area])
    L = (fr.G.T @ (M[:, None] * fr.G.toarray()))
    np.testing.assert_allclose(L, L.T, atol=1e-12)
    np.testing.assert_allclose(L @ np.ones(len(saddle.V)), 0.0, atol=1e-10)


def test_poisson_integrates_a_gradient(saddle):
    fr = face_frames(saddle.V, saddle.F)
    f = np.sin(saddle.V[:, 0]) + saddle.V[:, 1] ** 2
    u = Poisson(fr)(fr.gradient(f))
    np.testing.assert_allclose(u - u[0], f - f[0], atol=1e-9)


def test_smoothest_field_is_parallel_on_a_plane():
    m = builtin_mesh("flat", resolution=6)
    fr = face_frames(m.V, m.F)
    U = smoothest_field(fr, smoothness_operator(fr))
    W = fr.to_world(U)
    np.testing.assert_allclose(np.abs(W @ W[0]), 1.0, atol=1e-6)


def test_orthogonalize_gives_orthonormal_positive_pairs():
    rng = np.random.default_rng(0)
    U = np.exp(1j * rng.uniform(-3, 3, 50))
    V = U * np.exp(1j * rng.uniform(0.3, 2.8, 50))
    Un, Vn = orthogonalize(U, V)
    np.testing.assert_allclose(np.abs(Un), 1)
    np.testing.assert_allclose(Vn, 1j * Un)


def test_flat_target_parameterization_is_isometric():
    m = builtin_mesh("flat", resolution=8)
    fr = face_frames(m.V, m.F)
    u, v, _ = coupled_curl_free_fields(fr, smoothest_field(fr, smoothness_operator(fr)))
    d = distortion(fr, u, v)
    assert d.area_max < 1e-8 and d.angle_max < 1e-8 and d.flipped == 0


def test_curved_target_is_near_isometric(saddle):
    fr = face_frames(saddle.V, saddle.F)
    u, v, _hist = coupled_curl_free_fields(fr, smoothest_field(fr, smoothness_operator(fr)))
    d = distortion(fr, u, v)
    assert d.flipped == 0 and d.stretch_mean < 0.1 and d.angle_mean < 0.1


def test_locator_finds_points_and_rejects_outside():
    m = builtin_mesh("flat", resolution=10)
    loc = TriangleLocator(m.V[:, :2], m.F)
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, (500, 2))
    tri, bary = loc.locate(q)
    assert (tri >= 0).all()
    np.testing.assert_allclose(np.einsum("pk,pkd->pd", bary, m.V[m.F[tri]][:, :, :2]), q, atol=1e-12)
    tri, _ = loc.locate(np.array([[1.5, 0.0], [0.0, -1.2]]))
    assert (tri == -1).all()


def test_closed_genus0_surface_is_refused_and_a_cylinder_is_cut():
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=2)
    sphere = clean_mesh(s.vertices, s.faces, name="sphere")
    with pytest.raises(MeshError, match=r"closed surface of genus 0.*leave a part of it open"):
        Pipeline(mesh=sphere, pattern="arrow").run(until="field")
    c = trimesh.creation.cylinder(radius=1, height=2, sections=24)
    tube = trimesh.Trimesh(c.vertices, c.faces[np.abs(c.face_normals[:, 2]) < 0.5], process=True)
    tube = tube.subdivide().subdivide()
    cyl = clean_mesh(tube.vertices, tube.faces, name="tube", largest_component=True)
    assert len(cyl.boundary_loops) == 2
    f = Pipeline(mesh=cyl, pattern="arrow", field__lines=120).run(until="field").field
    assert f.uv_faces is not None and len(f.seam_vertices) == 1 and f.n_lines > 60


def test_rotational_symmetry_and_ill_constrained_patterns_are_refused():
    with pytest.raises(ParameterError, match="rotational"):
        Pipeline(mesh="builtin:saddle", pattern="arrow", field__symmetry=3).run(until="field")
    with pytest.raises(ParameterError, match="ill-constrained"):
        Pipeline(mesh="builtin:saddle", pattern="flower").run(until="field")


def test_lines_parameter_sets_density():
    for n in (60, 240):
        p = Pipeline(mesh="builtin:saddle", pattern="braid", field__lines=n).run(until="field")
        assert abs(p.field.n_lines - n) <= 0.1 * n + 2


def test_rotation_and_shift_move_the_tiling():
    a = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=80).run(until="field").field
    b = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=80, field__rotation=30.0).run(until="field").field
    c = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=80, field__shift_u=0.5).run(until="field").field
    ka, kb, kc = (x.line_xyz[x.keep] for x in (a, b, c))
    assert not np.allclose(ka[:10], kb[:10]) and not np.allclose(ka[:10], kc[:10])


def test_alignment_to_a_world_direction():
    m = builtin_mesh("flat", resolution=6)
    for deg in (0.0, 35.0):
        p = Pipeline(mesh=m, pattern="braid", field__lines=40, field__align="direction", field__direction=deg)
        p.run(until="field")
        from smocknb.geometry.field import face_frames

        W = face_frames(m.V, m.F).to_world(p.field.U)
        ang = np.rad2deg(np.arctan2(W[:, 1], W[:, 0]))
        np.testing.assert_allclose(ang, deg, atol=1e-6)


def _irregular_cap(n_in: int = 260, n_rim: int = 48, seed: int = 5):
    """A disk with an uneven Delaunay triangulation (denser on one side), mixed curvature and noise."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(0, 0.9, n_in)) * (1 + 0.1 * rng.uniform(-1, 1, n_in))
    t = rng.uniform(0, 2 * np.pi, n_in)
    t = t + 0.6 * np.sin(t)  # denser where cos t < 0
    P = np.concatenate([np.stack([r * np.cos(t), r * np.sin(t)], 1),
                        np.stack([np.cos(a := np.linspace(0, 2 * np.pi, n_rim, endpoint=False)), np.sin(a)], 1)])
    F = Delaunay(P).simplices
    z = 0.5 * (1 - (P ** 2).sum(1)) + 0.25 * P[:, 0] * P[:, 1] + 0.01 * rng.standard_normal(len(P))
    return clean_mesh(np.column_stack([P, z]), F, name="irregular cap")


def test_shifted_factors_solve_the_weighted_sum():
    """Factors of a S + b M for several weights solve the system the direct way would, including a face with
    no interior edge (an empty column of S)."""
    import scipy.sparse as sp

    from smocknb.geometry.field import ShiftedFactors

    m = _irregular_cap()
    fr = face_frames(m.V, m.F)
    D = smoothness_operator(fr)
    S = (D.conj().T @ D).tolil()
    S[3, :] = 0  # a face with no interior edge: no slot of S in its row and column
    S[:, 3] = 0
    S = S.tocsc()
    S.eliminate_zeros()
    sf = ShiftedFactors(S, fr.area)
    rng = np.random.default_rng(1)
    B = rng.standard_normal((len(fr.area), 2)) + 1j * rng.standard_normal((len(fr.area), 2))
    for a, b in [(10.0, 0.1), (0.3, 0.1), (1e-3, 2.0)]:
        A = (a * S + b * sp.diags(fr.area)).tocsc()
        X = sf.factor(a, b).solve(B)
        np.testing.assert_allclose(X, sp.linalg.spsolve(A, B), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(A @ X, B, atol=1e-10)


def test_field_with_one_ordering_equals_fresh_factorizations(monkeypatch):
    """Alg. 2 with its smoothing system ordered once gives the field of a fresh factorization per iteration
    (the reference path) to round-off, on an unevenly triangulated curved disk."""
    import scipy.sparse as sp

    import smocknb.geometry.field as gf
    from smocknb.geometry.lsq import spd_factor

    m = _irregular_cap()
    fr = face_frames(m.V, m.F)
    U0 = smoothest_field(fr, smoothness_operator(fr))
    u, v, hist = coupled_curl_free_fields(fr, U0)

    class Fresh:  # the reference: a full factorization (ordering included) of λ_s S + λ_c M every iteration
        def __init__(self, S, area, first=None):
            self.S, self.M = S, sp.diags(area.astype(np.complex128))

        def factor(self, a, b):
            return spd_factor(a * self.S + b * self.M)

    monkeypatch.setattr(gf, "ShiftedFactors", Fresh)
    u_ref, v_ref, hist_ref = coupled_curl_free_fields(fr, U0)
    assert len(hist) == len(hist_ref) > 3
    scale = np.ptp(u_ref)
    np.testing.assert_allclose(u, u_ref, atol=1e-12 * scale)
    np.testing.assert_allclose(v, v_ref, atol=1e-12 * scale)
    assert distortion(fr, u, v).flipped == 0


def test_smoothest_field_is_the_lowest_generalised_eigenvector():
    """The shift-invert solve through the complex factor finds the lowest eigenvector of (E_smooth, M)
    (checked against a dense generalised eigen-solve; the eigenspace is that of z and i z)."""
    import scipy.linalg as sla

    from smocknb.geometry.field import _complex_to_real

    m = _irregular_cap(n_in=120, n_rim=32)
    fr = face_frames(m.V, m.F)
    D = smoothness_operator(fr)
    U = smoothest_field(fr, D)
    A = _complex_to_real(D.conj().T @ D).toarray()
    Md = np.concatenate([fr.area, fr.area])
    w, X = sla.eigh(A, np.diag(Md))
    assert w[1] - w[0] < 1e-9 * w[2] and w[2] > 1e-6 * abs(w[-1])  # a 2D lowest eigenspace, then a gap
    z0 = X[: len(U), 0] + 1j * X[len(U):, 0]  # the eigenspace is {α z0 : α complex}
    rel = U * np.conj(z0 / np.abs(z0))  # so U is z0's direction field up to one global phase
    np.testing.assert_allclose(rel, rel[0], atol=1e-6)


def test_orthogonalize_equals_the_angle_formula():
    """The pair from the principal square root of V Ū equals the bisector formula with angles (U's and V's
    phases, φ/2 − 45°) to round-off, also where V = −U (φ = ±π), V ⊥ U, and a vector is zero."""
    rng = np.random.default_rng(4)
    U = rng.normal(size=2000) + 1j * rng.normal(size=2000)
    V = rng.normal(size=2000) + 1j * rng.normal(size=2000)
    V[:5], V[5:10], V[10], U[11], U[12], V[12] = -U[:5], 1j * U[5:10], 0, 0, 0, 0
    Un, Vn = orthogonalize(U, V)
    u, v = U / np.maximum(np.abs(U), 1e-300), V / np.maximum(np.abs(V), 1e-300)
    ref = np.exp(1j * (np.angle(u) + np.angle(v * np.conj(u)) / 2 - np.pi / 4))
    close = np.abs(Un - ref) < 1e-12
    # V = −U exactly: φ = +π or −π by the sign of a zero, both bisectors are right; elsewhere the same
    assert close[5:].all() and (close[:5] | (np.abs(Un[:5] + ref[:5]) < 1e-12)).all()
    np.testing.assert_allclose(Vn, 1j * Un)


def test_history_records_the_change_that_stops_alg2(saddle):
    """Every round records the RMS change of the projected pair; Alg. 2 stops at the first round whose
    change is below ``tol`` and not before."""
    fr = face_frames(saddle.V, saddle.F)
    U0 = smoothest_field(fr, smoothness_operator(fr))
    _, _, full = coupled_curl_free_fields(fr, U0, iterations=30, tol=0.0)
    changes = np.array([h.change for h in full])
    assert len(full) == 30 and np.all(np.isfinite(changes)) and np.all(changes > 0)
    tol = float(np.median(changes))
    _, _, hist = coupled_curl_free_fields(fr, U0, iterations=30, tol=tol)
    first = int(np.flatnonzero(changes < tol)[0])
    assert len(hist) == first + 1
    np.testing.assert_allclose([h.change for h in hist], changes[: first + 1], rtol=1e-9)


def test_smoothest_field_by_own_lanczos_equals_arpack(monkeypatch):
    """The shift-invert Lanczos solve that `smoothest_field` tries first gives ARPACK's field (up to the global
    phase, which the field stage fixes) to round-off, and a smaller generalised eigenvalue than any other
    vector tried; when it cannot converge within its step budget it returns None and ARPACK runs."""
    import smocknb.geometry.field as gf

    m = _irregular_cap()
    fr = face_frames(m.V, m.F)
    D = smoothness_operator(fr)
    U = smoothest_field(fr, D)
    sf = gf.shifted_factors(fr, D)
    shift = 1e-8 * float(gf._complex_to_real(D.conj().T @ D).diagonal().mean())
    lu = sf.factor(1.0, 2.0 * shift)
    assert gf._shift_invert_lanczos(lu, fr.area, max_iterations=2) is None
    z = gf._shift_invert_lanczos(lu, fr.area)
    S = (D.conj().T @ D).tocsr()

    def rayleigh(x):
        return float(np.vdot(x, S @ x).real / (fr.area @ np.abs(x) ** 2))

    rng = np.random.default_rng(0)
    others = [z + 1e-3 * (rng.normal(size=len(z)) + 1j * rng.normal(size=len(z))) for _ in range(3)]
    assert all(rayleigh(z) < rayleigh(o) for o in others)
    monkeypatch.setattr(gf, "LANCZOS_ROWS", 2)  # the basis grown (doubled) from two rows: the same vector
    assert np.array_equal(gf._shift_invert_lanczos(lu, fr.area), z)
    monkeypatch.setattr(gf, "_shift_invert_lanczos", lambda lu, area: None)  # the ARPACK path alone
    U_ref = smoothest_field(fr, D)
    ph = np.vdot(U, U_ref)
    np.testing.assert_allclose(U * ph / abs(ph), U_ref, atol=1e-11)


def test_fast_schedule_ends_where_the_paper_schedule_ends_and_gives_its_field():
    """The default disk schedule takes λ_s to the paper's 30th-round value in 6 rounds; on an unevenly
    triangulated curved disk its parameterization is that of the paper's schedule to a small fraction of one
    cell, just as isometric and no less smooth, with no flipped face."""
    from smocknb.stages.field import FAST_ROUNDS, disk_schedule

    rounds, decay = disk_schedule("fast", 30)
    assert rounds == FAST_ROUNDS < 30
    assert np.isclose(10.0 * decay ** (rounds - 1), 10.0 * 0.8**29, rtol=1e-12)
    assert disk_schedule("paper", 17) == (17, 0.8)
    m = _irregular_cap()
    res = {s: Pipeline(mesh=m, pattern="arrow", field__lines=150, field__schedule=s).run(until="field").field
           for s in ("paper", "fast")}
    paper, fast = res["paper"], res["fast"]
    assert len(fast.history) == FAST_ROUNDS and len(paper.history) > FAST_ROUNDS
    assert np.abs(fast.uv - paper.uv).max() < 0.15 * paper.scale
    assert fast.distortion.flipped == 0
    assert fast.distortion.area_mean < 1.05 * paper.distortion.area_mean
    assert fast.distortion.angle_mean < 1.05 * paper.distortion.angle_mean
    fr = face_frames(m.V, m.F)
    D = smoothness_operator(fr)

    def e_smooth(uv):
        return sum(np.linalg.norm(D @ fr.gradient(uv[:, k])) ** 2 for k in range(2))

    assert e_smooth(fast.uv) < 1.05 * e_smooth(paper.uv)
    with pytest.raises(ParameterError, match="schedule"):
        Pipeline(mesh=m, pattern="arrow", field__schedule="quick").run(until="field")


def test_diagonal_cg_solves_the_weighted_sum_or_gives_up():
    """Conjugate gradients on a S + b M reach the direct solution (a face with no interior edge included), from
    zero and from a start; a budget too small to get there returns None (the caller factorizes)."""
    import scipy.sparse as sp

    from smocknb.geometry.field import DiagonalCG

    m = _irregular_cap()
    fr = face_frames(m.V, m.F)
    D = smoothness_operator(fr)
    S = (D.conj().T @ D).tolil()
    S[3, :] = 0
    S[:, 3] = 0
    S = S.tocsr()
    S.eliminate_zeros()
    cg = DiagonalCG(S, fr.area)
    rng = np.random.default_rng(2)
    B = (rng.standard_normal((len(fr.area), 2)) + 1j * rng.standard_normal((len(fr.area), 2))) * fr.area[:, None]
    for a, b in [(0.1, 0.1), (0.02, 0.1)]:
        A = (a * S + b * sp.diags(fr.area)).tocsc()
        ref = sp.linalg.spsolve(A, B)
        X, its = cg.solve(a, b, B)
        assert X is not None and its > 0
        np.testing.assert_allclose(X, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
        X2, its2 = cg.solve(a, b, B, X0=ref * (1 + 1e-6))
        assert X2 is not None and its2 < its
        np.testing.assert_allclose(X2, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
    assert cg.solve(0.1, 0.1, B, max_iterations=1) == (None, 1)


def test_alg2_with_cg_rounds_gives_the_factorized_field():
    """Alg. 2 solving its well-conditioned late rounds by conjugate gradients gives the field of a
    factorization in every round to far below anything downstream, on an unevenly triangulated curved disk;
    the counts say which rounds took which."""
    from smocknb.geometry.field import CG_RATIO

    m = _irregular_cap()
    fr = face_frames(m.V, m.F)
    U0 = smoothest_field(fr, smoothness_operator(fr))
    st: dict[str, int] = {}
    u, v, hist = coupled_curl_free_fields(fr, U0, cg_ratio=CG_RATIO, stats=st)
    st0: dict[str, int] = {}
    u0, v0, hist0 = coupled_curl_free_fields(fr, U0, stats=st0)
    n_cg = sum(h.lambda_s <= CG_RATIO * 0.1 for h in hist[1:])
    assert len(hist) == len(hist0) and n_cg >= 3
    assert st == {"factorizations": len(hist) - n_cg, "cg_rounds": n_cg, "cg_iterations": st["cg_iterations"]}
    assert st["cg_iterations"] > 0 and st0 == {"factorizations": len(hist), "cg_rounds": 0, "cg_iterations": 0}
    scale = np.ptp(u0)
    np.testing.assert_allclose(u, u0, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(v, v0, rtol=0, atol=1e-9 * scale)


def test_closed_form_singular_values_equal_lapacks():
    """σ1 ≥ σ2 ≥ 0 and the determinant of 2 × 2 matrices in closed form are LAPACK's, also for reflections,
    rank-one, zero, conformal and anti-conformal matrices."""
    from smocknb.geometry.field import singular_values_2x2

    rng = np.random.default_rng(5)
    J = rng.normal(size=(500, 2, 2))
    J[0] = [[1.0, 2.0], [2.0, 4.0]]  # rank one
    J[1] = 0.0
    J[2] = [[3.0, -1.0], [1.0, 3.0]]  # conformal: σ1 = σ2
    J[3] = [[3.0, 1.0], [1.0, -3.0]]  # anti-conformal (a reflection)
    J[4] = [[1e-9, 0.0], [0.0, 1e9]]
    s1, s2, det = singular_values_2x2(J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1])
    ref = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(s1, ref[:, 0], rtol=1e-13, atol=0)
    np.testing.assert_allclose(s2, ref[:, 1], rtol=1e-9, atol=1e-15 * ref[:, 0].max())
    np.testing.assert_allclose(det, np.linalg.det(J), rtol=1e-12, atol=1e-14)
    assert np.all(s1 >= s2) and np.all(s2 >= 0)


def test_boundary_alignment_turns_the_field_to_the_rim():
    """field__align='boundary' on a disk: the applied rotation makes the field's 4-fold directions follow the
    boundary tangents better than the canonical orientation does, and a square's rim exactly."""

    for mesh in (builtin_mesh("saddle", 16), builtin_mesh("hemisphere", 12)):
        f = _field(mesh, field__lines=120, field__align="boundary")
        base = _field(mesh, field__lines=120)
        fr = face_frames(mesh.V, mesh.F)
        H = mesh.F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        B = {tuple(e) for e in mesh.boundary_edges.tolist()}
        h = np.array([i for i, e in enumerate(H.tolist()) if tuple(e) in B])
        E = mesh.V[H[h, 1]] - mesh.V[H[h, 0]]
        t = np.einsum("ij,ij->i", E, fr.e1[h // 3]) + 1j * np.einsum("ij,ij->i", E, fr.e2[h // 3])

        def fit(U, t=t, h=h):
            return float(np.mean(np.cos(4 * np.angle(t / U[h // 3]))))  # 1: every tangent along ±U or ±V

        assert f.rotation != 0.0
        assert fit(f.U) > fit(base.U)
    k = 13  # a square grid turned by 0.3 rad in the xy-plane, its bounding box's longest side along x
    x, y = np.meshgrid(np.linspace(0.0, 1.0, k), np.linspace(0.0, 1.0, k))
    P = np.column_stack([x.ravel(), y.ravel()]) @ np.array([[np.cos(0.3), np.sin(0.3)], [-np.sin(0.3), np.cos(0.3)]])
    q = (np.arange(k - 1)[:, None] * k + np.arange(k - 1)[None, :]).ravel()
    F = np.concatenate([np.stack([q, q + 1, q + k + 1], 1), np.stack([q, q + k + 1, q + k], 1)])
    flat = Mesh(np.column_stack([P, np.zeros(len(P))]), F)
    f = _field(flat, field__lines=40, field__align="boundary")
    assert abs(f.rotation) > 0.05
    W = face_frames(flat.V, flat.F).to_world(f.U)  # in the plane of the square
    assert float(np.cos(4 * (np.arctan2(W[:, 1], W[:, 0]) - 0.3)).min()) > 1 - 1e-6  # along its sides everywhere


def _field(mesh, **kw):
    return Pipeline(mesh=mesh, pattern="arrow", **kw).run(until="field").field


def _cholmod_or_skip():
    from smocknb.geometry.ordering import cholmod_direct_available

    if not cholmod_direct_available():
        pytest.skip("CHOLMOD (the cholespy wheel's library) cannot be called here")


def _cap_factors():
    """The irregular cap's face frames, smoothness operator ``D``, energy ``S = Dᴴ D`` and their shifted factors
    (skipped where CHOLMOD cannot be called)."""
    import smocknb.geometry.field as gf

    _cholmod_or_skip()
    m = _irregular_cap()
    fr = face_frames(m.V, m.F)
    D = smoothness_operator(fr)
    S = (D.conj().T @ D).tocsc()
    return fr, D, S, gf.ShiftedFactors(S, fr.area)


def test_cholesky_factors_of_the_weighted_sum_and_of_poisson_solve_their_systems():
    """The field's CHOLMOD factors (one analysis, a numeric factorization per weight) solve a S + b M (complex
    Hermitian) and the pinned Poisson system (real) to 1e-10 relative, for one and several right-hand sides
    and for weights far apart (the eigen-solve's near-singular shift, the first and last rounds')."""
    import scipy.sparse as sp

    import smocknb.geometry.field as gf

    fr, _, S, sf = _cap_factors()
    assert sf.cholesky is not None
    rng = np.random.default_rng(3)
    B = rng.standard_normal((len(fr.area), 3)) + 1j * rng.standard_normal((len(fr.area), 3))
    for a, b in [(1.0, 2.0 * gf.eigen_shift(S)), (10.0, 0.1), (0.0155, 0.1)]:
        A = (a * S + b * sp.diags(fr.area)).tocsc()
        f = sf.factor(a, b)
        assert isinstance(f, gf._CholeskySolve)
        for rhs in (B, B[:, 0]):
            X = f.solve(rhs)
            ref = sp.linalg.spsolve(A, rhs)
            assert X.shape == rhs.shape
            assert np.abs(X - ref).max() <= 1e-10 * np.abs(ref).max()
    P = Poisson(fr)
    assert isinstance(P.lu, gf._CholeskySolve)
    W = sp.diags(np.concatenate([fr.area, fr.area]))
    K = (fr.G.T @ W @ fr.G).tocsc()[1:, 1:]
    r = rng.standard_normal((K.shape[0], 2))
    ref = sp.linalg.spsolve(K, r)
    assert np.abs(P.lu.solve(r) - ref).max() <= 1e-10 * np.abs(ref).max()
    zr = r[:, 0] + 1j * r[:, 1]  # a complex right-hand side of the real factor: both parts
    np.testing.assert_allclose(P.lu.solve(zr), ref[:, 0] + 1j * ref[:, 1], rtol=0, atol=1e-10 * np.abs(ref).max())


def test_a_matrix_cholesky_rejects_is_factorized_by_superlu(monkeypatch):
    """Weights whose sum is not positive definite: CHOLMOD stops at its minor and the SuperLU path solves the
    system (its ordering made then); with FIELD_CHOLESKY off every factor is SuperLU's and Alg. 2's field is
    the CHOLMOD one to round-off."""
    import scipy.sparse as sp

    import smocknb.geometry.field as gf

    fr, D, S, sf = _cap_factors()
    U, _take, diag = gf.upper_pattern(S)
    data = np.zeros(U.nnz, dtype=np.complex128)
    data[diag] = -1.0
    assert sf.cholesky.factor(data) is None  # negative definite: rejected at its first column
    a, b = 1.0, -0.5 * float(np.median(S.diagonal().real / fr.area))  # indefinite
    f = sf.factor(a, b)
    assert not isinstance(f, gf._CholeskySolve)
    rng = np.random.default_rng(5)
    B = rng.standard_normal(len(fr.area)) + 1j * rng.standard_normal(len(fr.area))
    A = (a * S + b * sp.diags(fr.area)).tocsc()
    np.testing.assert_allclose(A @ f.solve(B), B, rtol=0, atol=1e-8 * np.abs(B).max())
    U0 = smoothest_field(fr, D)
    u, v, _ = coupled_curl_free_fields(fr, U0)
    monkeypatch.setattr(gf, "FIELD_CHOLESKY", False)
    sf_lu = gf.ShiftedFactors(S, fr.area)
    assert sf_lu.cholesky is None and not isinstance(Poisson(fr).lu, gf._CholeskySolve)
    assert not isinstance(sf_lu.factor(10.0, 0.1), gf._CholeskySolve)
    u_lu, v_lu, _ = coupled_curl_free_fields(fr, smoothest_field(fr, D))
    scale = np.ptp(u_lu)
    np.testing.assert_allclose(u, u_lu, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(v, v_lu, rtol=0, atol=1e-12 * scale)


def test_cholesky_factors_refuse_a_wrong_right_hand_side_and_share_their_workspace_between_threads():
    """A right-hand side of the wrong length is refused (as SuperLU does) instead of reshaped; threads that
    factor and solve with one set of factors take turns in its CHOLMOD workspace (the same answers as one
    thread); a copy of a factor is the factor itself (its workspace is freed once)."""
    import copy
    import threading

    import scipy.sparse as sp

    import smocknb.geometry.field as gf

    fr, _, S, sf = _cap_factors()
    f = sf.factor(10.0, 0.1)
    assert isinstance(f, gf._CholeskySolve)
    n = len(fr.area)
    for bad in (np.ones(2 * n), np.ones((n + 1, 2)), np.ones((n, 2, 2))):
        with pytest.raises(ValueError, match="right-hand side"):
            f.solve(bad)
    assert copy.deepcopy(f) is f and copy.copy(sf.cholesky) is sf.cholesky
    rng = np.random.default_rng(9)
    B = rng.standard_normal((n, 4)) + 1j * rng.standard_normal((n, 4))
    factors = [sf.factor(1.0, 0.5), sf.factor(2.0, 0.1)]
    want = [sp.linalg.spsolve((w[0] * S + w[1] * sp.diags(fr.area)).tocsc(), B) for w in ((1.0, 0.5), (2.0, 0.1))]
    errors: list[float] = []

    def work(i):
        for _ in range(100):
            x = factors[i].solve(B)
            errors.append(float(np.abs(x - want[i]).max() / np.abs(want[i]).max()))
            sf.factor(1.0 + i, 0.3)  # numeric factorizations in the shared workspace too

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(errors) == 200 and max(errors) <= 1e-10
