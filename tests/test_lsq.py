"""The sparse least-squares building blocks of the optimize loop: identities against plain scipy."""

import numpy as np
import pytest
import scipy.sparse as sp

from smocknb.geometry.lsq import NormalEquations, ReusedFactorSolver, procrustes_2d
from smocknb.stages.optimize import FloatingPlacer


def _random_jacobian(rng, m=60, n=40, per_row=(2, 4, 6)):
    rows, cols, vals = [], [], []
    for r in range(m):
        k = per_row[r % len(per_row)]
        c = rng.choice(n, size=k, replace=False)
        rows += [r] * k
        cols += list(c)
        vals += list(rng.normal(size=k))
    return np.array(rows), np.array(cols), np.array(vals)


def test_normal_equations_equal_the_sparse_product_over_free_columns():
    rng = np.random.default_rng(1)
    rows, cols, vals = _random_jacobian(rng)
    free = np.setdiff1d(np.arange(40), [0, 7, 8])
    ne = NormalEquations(free, 40)
    for fmt in ("coo", "csc", "csr"):
        vals = rng.normal(size=len(vals))
        J = sp.coo_matrix((vals, (rows, cols)), shape=(60, 40)).asformat(fmt)
        r = rng.normal(size=60)
        H, g = ne.assemble(J, r)
        Jf = sp.csc_matrix(J)[:, free]
        assert abs(H - (Jf.T @ Jf)).max() < 1e-12
        assert np.allclose(g, Jf.T @ r)
    # a new pattern (another residual block) is analysed again
    J2 = sp.vstack([J, sp.coo_matrix(([1.0], ([0], [5])), shape=(1, 40))])
    H2, _ = ne.assemble(J2, np.ones(61))
    Jf2 = sp.csc_matrix(J2)[:, free]
    assert abs(H2 - Jf2.T @ Jf2).max() < 1e-12


def test_reused_factor_solver_solves_a_drifting_sequence():
    rng = np.random.default_rng(2)
    A0 = sp.random(200, 200, density=0.02, random_state=3)
    A0 = (A0 @ A0.T + sp.eye(200)).tocsc()
    s = ReusedFactorSolver(rtol=1e-10, max_cg=50)
    for k in range(5):
        A = A0 + sp.eye(200) * (0.1 * k)
        b = rng.normal(size=200)
        x = s.solve(A, b)
        assert np.linalg.norm(A @ x - b) <= 1e-8 * np.linalg.norm(b)
    assert s.factorizations == 1 and s.solves == 5


def test_floating_placer_matches_procrustes_line_by_line():
    rng = np.random.default_rng(0)
    X0 = rng.random((30, 2))
    lines = [np.arange(i, i + 3) for i in range(0, 30, 3)]
    floating = rng.random(30) < 0.4
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    Y = X0 @ R.T + [1, 2] + 0.01 * rng.random((30, 2))
    out = FloatingPlacer(X0, lines, floating)(Y)
    ref = Y.copy()
    for ln in lines:
        f = floating[ln]
        if not f.any() or f.all():
            continue
        fixed = ln[~f]
        if len(fixed) == 1:
            ref[ln[f]] = X0[ln[f]] - X0[fixed[0]] + Y[fixed[0]]
        else:
            Rr, t = procrustes_2d(X0[fixed], Y[fixed])
            ref[ln[f]] = X0[ln[f]] @ Rr.T + t
    assert np.abs(out - ref).max() < 1e-12
    assert not out.flags.writeable


def test_reused_factor_solver_gives_the_same_steps_with_either_factorization():
    rng = np.random.default_rng(4)
    A0 = sp.random(150, 150, density=0.03, random_state=5)
    A0 = (A0 @ A0.T + sp.eye(150)).tocsc()
    b = rng.normal(size=150)
    xs = {m: ReusedFactorSolver(rtol=1e-12, max_cg=50, method=m).solve(A0, b) for m in ("superlu", "cholmod", "auto")}
    for x in xs.values():
        assert np.linalg.norm(A0 @ x - b) <= 1e-9 * np.linalg.norm(b)
    # an indefinite matrix: 'auto' falls back to SuperLU (pivoting) instead of failing
    C = sp.csc_matrix(np.diag([1.0, -2.0, 3.0]))
    s = ReusedFactorSolver(method="auto")
    np.testing.assert_allclose(s.solve(C, np.ones(3)), [1.0, -0.5, 1 / 3])
    assert s.factorizations == 1


def _grid_laplacian(k, shift):
    """The (k², k²) graph Laplacian of a k × k grid plus ``shift`` on the diagonal, numbered row by row."""
    i = np.arange(k * k).reshape(k, k)
    e = np.concatenate([np.stack([i[:, :-1].ravel(), i[:, 1:].ravel()], 1),
                        np.stack([i[:-1].ravel(), i[1:].ravel()], 1)])
    W = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(k * k, k * k))
    W = W + W.T
    return (sp.diags(np.asarray(W.sum(axis=1)).ravel() + shift) - W).tocsc()


def test_banded_factors_solve_exactly_keep_their_order_and_give_way_when_wide_or_indefinite(monkeypatch):
    """'band' and, for small narrow systems, 'auto' factorize by banded Cholesky in a reverse Cuthill–McKee
    order (bandwidth about the grid's side, not its size), kept for the next matrix of the same size; a
    randomly numbered grid solves the same; a system too wide for ``SMALL_BAND_WORK`` and an indefinite one
    go to the other factorizations."""
    from smocknb.geometry import lsq

    rng = np.random.default_rng(7)
    L = _grid_laplacian(12, 0.5)
    p = rng.permutation(144)
    Lp = sp.csc_matrix(L[p][:, p])
    b = rng.normal(size=144)
    for method in ("band", "auto"):
        s = ReusedFactorSolver(rtol=1e-12, max_cg=50, method=method)
        F = s._factor(Lp)
        assert isinstance(F, lsq.BandFactor) and F.width <= 2 * 12
        np.testing.assert_allclose(Lp @ F.solve(b), b, atol=1e-10)
        B = np.stack([b, 2 * b], axis=1)
        np.testing.assert_allclose(F.solve(B), np.stack([F.solve(b), 2 * F.solve(b)], axis=1), atol=1e-12)
        perm = s._band_perm
        G = s._factor(sp.csc_matrix(Lp + sp.diags(rng.uniform(0, 1, 144))))
        assert isinstance(G, lsq.BandFactor) and s._band_perm is perm  # the order is kept
    monkeypatch.setattr(lsq, "SMALL_BAND_WORK", 10.0)
    s = ReusedFactorSolver(method="auto")
    assert not isinstance(s._factor(Lp), lsq.BandFactor)
    assert s._band_off == 144  # not tried again for systems of this size
    C = sp.csc_matrix(np.diag([1.0, -2.0, 3.0]))
    s = ReusedFactorSolver(method="band")
    assert lsq.BandFactor.of(C, np.arange(3)) is None
    np.testing.assert_allclose(s.solve(C, np.ones(3)), [1.0, -0.5, 1 / 3])


def test_a_kept_band_order_is_chosen_again_once_its_band_has_grown_wide():
    """A matrix of the kept order's size whose band in that order is wider than ``BAND_REGROW`` times the
    order's width gets a new reverse Cuthill–McKee order, with 'band' (no work limit) as with 'auto'; one
    whose band stays within it keeps the order."""
    from smocknb.geometry import lsq

    L = _grid_laplacian(12, 0.5)
    n = L.shape[0]
    # the same grid with every vertex numbered row by row, and vertex 0 coupled to vertex 143 (far apart
    # in the grid's order): its band in the grid's order is the whole matrix
    far = sp.csc_matrix(([-0.1, -0.1], ([0, n - 1], [n - 1, 0])), shape=(n, n))
    for method in ("band", "auto"):
        s = ReusedFactorSolver(method=method)
        F = s._factor(L)
        assert isinstance(F, lsq.BandFactor) and F.width <= 2 * 12
        perm, width = s._band_perm, s._band_width
        assert width == F.width
        G = s._factor(sp.csc_matrix(L + sp.diags(np.full(n, 0.1))))  # same pattern: the order is kept
        assert isinstance(G, lsq.BandFactor) and s._band_perm is perm
        inv = np.empty(n, dtype=np.int64)
        inv[perm] = np.arange(n)
        grown = abs(int(inv[0]) - int(inv[n - 1]))
        assert grown > lsq.BAND_REGROW * width  # the coupling widens the kept order's band
        H = s._factor(sp.csc_matrix(L + far))
        assert isinstance(H, lsq.BandFactor) and s._band_perm is not perm and H.width < grown
        b = np.random.default_rng(3).normal(size=n)
        np.testing.assert_allclose((L + far) @ H.solve(b), b, atol=1e-10)


def test_an_indefinite_matrix_does_not_turn_the_band_off():
    """'auto' gives up banded factors for a size only when the band is too wide: an indefinite matrix goes
    to the other factorizations once, and the next positive definite one of that size is banded again."""
    from smocknb.geometry import lsq

    L = _grid_laplacian(6, 0.5)
    n = L.shape[0]
    s = ReusedFactorSolver(method="auto")
    assert isinstance(s._factor(L), lsq.BandFactor)
    bad = sp.csc_matrix(L - sp.diags(np.full(n, 50.0)))
    assert s._band_factor(bad, lsq.SMALL_BAND_WORK) is None  # not positive definite
    assert s._band_off == -1
    assert not isinstance(s._factor(bad), lsq.BandFactor)
    assert s._band_off == -1
    assert isinstance(s._factor(L), lsq.BandFactor)


def test_damped_normal_equals_the_sparse_product_of_both_blocks():
    """The operator form (fixed block by its symbolic product, variable block from triplets, duplicates
    included) gives the same products, gradient, diagonal and matrix as scipy's JᵀJ over the free columns."""
    from smocknb.geometry.lsq import DampedNormal

    rng = np.random.default_rng(5)
    rows, cols, vals = _random_jacobian(rng)
    free = np.setdiff1d(np.arange(40), [3, 11, 12])
    dn = DampedNormal(free, 40, rows, cols, 60)
    for nb in (0, 7):
        vals = rng.normal(size=len(vals))
        r = rng.normal(size=60)
        bi = np.repeat(np.arange(nb), 4)
        bj = rng.integers(0, 40, size=len(bi))
        bj[:2] = bj[2] if nb else bj[:2]  # a duplicate (row, column) pair
        bv, rb = rng.normal(size=len(bi)), rng.normal(size=nb)
        g, D = dn.load(vals, r, bi, bj, bv, rb)
        if nb == 0:
            assert np.allclose(dn.load(vals, r, bi, bj, bv, rb, distinct=True)[1], D)
        else:  # told wrongly that the pairs are distinct, the duplicate's entries are squared apart
            assert not np.allclose(dn.load(vals, r, bi, bj, bv, rb, distinct=True)[1], D)
            g, D = dn.load(vals, r, bi, bj, bv, rb)
        J = sp.vstack([sp.coo_matrix((vals, (rows, cols)), shape=(60, 40)),
                       sp.coo_matrix((bv, (bi, bj)), shape=(nb, 40))]).tocsc()[:, free]
        H = (J.T @ J).toarray()
        rr = np.concatenate([r, rb])
        assert np.allclose(g, J.T @ rr)
        assert np.allclose(D, np.diag(H))
        p = rng.normal(size=len(free))
        assert np.allclose(dn.matvec(p), H @ p)
        shift = rng.random(len(free))
        assert np.allclose(dn.matrix(shift).toarray(), H + np.diag(shift))


def test_reused_factor_solver_takes_an_operator():
    rng = np.random.default_rng(6)
    A0 = sp.random(120, 120, density=0.03, random_state=4)
    A0 = (A0 @ A0.T + sp.eye(120)).tocsc()
    s = ReusedFactorSolver(rtol=1e-10, max_cg=50)
    built = []
    for k in range(4):
        A = (A0 + sp.eye(120) * (0.1 * k)).tocsc()
        b = rng.normal(size=120)
        x = s.solve_operator(lambda p, M=A: M @ p, lambda M=A: built.append(1) or M, b)
        assert np.linalg.norm(A @ x - b) <= 1e-8 * np.linalg.norm(b)
    assert s.factorizations == len(built) == 1 and s.solves == 4


def test_upper_analysis_equals_the_full_one_with_repeated_columns():
    """The analysis of the upper pairs only gives the same JᵀJ as the full one, also for a row that holds a
    column twice (summed in the product)."""
    rng = np.random.default_rng(8)
    rows, cols, vals = _random_jacobian(rng)
    rows, cols = np.append(rows, [60, 60, 60]), np.append(cols, [5, 9, 5])  # column 5 twice in row 60
    vals = rng.normal(size=len(rows))
    free = np.setdiff1d(np.arange(40), [1, 2])
    full, upper = NormalEquations(free, 40), NormalEquations(free, 40)
    full._analyse(rows, cols, 61)
    upper._analyse(rows, cols, 61, full=False)
    J = sp.coo_matrix((vals, (rows, cols)), shape=(61, 40)).tocsc()[:, free]
    want = (J.T @ J).toarray()
    for ne in (full, upper):
        data = np.bincount(ne.pos_u, weights=vals[ne.ia_u] * vals[ne.ib_u], minlength=ne.n_upper)[ne.src]
        H = sp.csc_matrix((data, ne.indices, ne.indptr), shape=(len(free), len(free))).toarray()
        assert np.allclose(H, want)
        assert np.allclose(data[ne.diagpos], np.diag(want))


def test_reused_factor_solver_keeps_its_factor_longer_on_larger_systems():
    """The CG cap grows with the number of unknowns (n / per_iteration, at least max_cg): the same drifting
    sequence refactorizes at every step with the small cap and never with the large one."""
    rng = np.random.default_rng(4)
    n = 300
    A0 = sp.random(n, n, density=0.02, random_state=5)
    A0 = (A0 @ A0.T + sp.eye(n)).tocsc()
    counts = {}
    for per in (10**6, 3):  # cap max_cg = 1, then n // 3 = 100
        s = ReusedFactorSolver(rtol=1e-10, max_cg=1, per_iteration=per)
        for _ in range(4):
            A = A0 + sp.diags(rng.uniform(0, 2.0, n))
            b = rng.normal(size=n)
            x = s.solve(A, b)
            assert np.linalg.norm(A @ x - b) <= 1e-8 * np.linalg.norm(b)
        counts[per] = s.factorizations
    assert counts[10**6] == 4 and counts[3] == 1


def test_sorted_unique_equals_numpy_unique():
    from smocknb.geometry.lsq import sorted_unique

    rng = np.random.default_rng(3)
    for key in (rng.integers(0, 50, size=400), rng.integers(-10**12, 10**12, size=300), np.array([7, 7, 7]),
                np.array([5]), np.zeros(0, dtype=np.int64), np.arange(20)[::-1]):
        u, inv = np.unique(key, return_inverse=True)
        u2, inv2 = sorted_unique(key, return_inverse=True)
        assert np.array_equal(u, u2) and np.array_equal(inv.ravel(), inv2)
        assert np.array_equal(sorted_unique(key), u)


def test_lex_order_is_numpys_stable_lexsort():
    from smocknb.geometry.lsq import lex_order

    rng = np.random.default_rng(11)
    for n, k in ((1, 5), (3, 200), (50, 1000), (1000, 300), (7, 0)):
        major, minor = rng.integers(0, n, size=k), rng.integers(0, n, size=k)
        got = lex_order(major, minor, n)
        assert got.dtype == np.int64
        assert np.array_equal(got, np.lexsort((minor, major)))  # stable: ties keep their order


def test_lex_order_refuses_keys_out_of_range_and_falls_back_without_the_kernel(monkeypatch):
    """A key outside [0, n) would make the unchecked kernel write out of bounds: refused. Without the kernel
    (a SciPy that moved it) numpy's lexsort gives the same order."""
    from smocknb.geometry import lsq

    for major, minor in (([1, 0, 1], [0, 3, 1]), ([1, -1, 0], [0, 1, 1]), ([0, 1], [0])):
        with pytest.raises(ValueError, match="lex_order"):
            lsq.lex_order(np.array(major), np.array(minor), 2)
    rng = np.random.default_rng(13)
    major, minor = rng.integers(0, 9, 400), rng.integers(0, 9, 400)
    want = lsq.lex_order(major, minor, 9)
    monkeypatch.setattr(lsq, "_coo_tocsr", None)
    assert np.array_equal(lsq.lex_order(major, minor, 9), want)


def test_upper_analysis_has_the_full_analysis_structure():
    """The counting-sort analysis of the upper pairs finds the CSC structure, the diagonal's slots and, for every
    slot, its upper twin that the sort-based full analysis finds (columns held fixed, a column twice in a row)."""
    rng = np.random.default_rng(12)
    for _ in range(20):
        m, n = int(rng.integers(1, 40)), int(rng.integers(2, 30))
        rows = np.repeat(np.arange(m), rng.integers(0, 7, m))
        cols = rng.integers(0, n, len(rows))
        free = np.sort(rng.choice(n, int(rng.integers(1, n + 1)), replace=False))
        full, upper = NormalEquations(free, n), NormalEquations(free, n)
        full._analyse(rows, cols, m)
        upper._analyse(rows, cols, m, full=False)
        assert np.array_equal(full.indices, upper.indices) and np.array_equal(full.indptr, upper.indptr)
        assert np.array_equal(full.diagpos, upper.diagpos)
        # the slot of every upper pair, read back through the structure: its (row, column) with row ≤ column
        col = np.repeat(np.arange(len(free)), np.diff(upper.indptr))
        slot_of_upper = np.flatnonzero(upper.indices <= col)
        assert np.array_equal(upper.src[slot_of_upper], np.arange(upper.n_upper))
        ca, cb = upper.colmap[cols[upper.ia_u]], upper.colmap[cols[upper.ib_u]]
        s = slot_of_upper[upper.pos_u]
        assert np.array_equal(upper.indices[s], np.minimum(ca, cb)) and np.array_equal(col[s], np.maximum(ca, cb))
        # a lower slot reads its mirror
        lower = np.flatnonzero(upper.indices > col)
        twin = slot_of_upper[upper.src[lower]]
        assert np.array_equal(upper.indices[twin], col[lower]) and np.array_equal(col[twin], upper.indices[lower])


def test_a_kept_band_map_serves_a_matrix_of_the_same_structure_only():
    """A matrix of the last banded factorization's structure reuses its band map (the factor equal bit for
    bit to one from a fresh map); a matrix of another structure of the same size gets a map of its own."""
    from smocknb.geometry import lsq

    rng = np.random.default_rng(11)
    L = _grid_laplacian(10, 0.5)
    n = L.shape[0]
    s = ReusedFactorSolver(method="band")
    s._factor(L)
    kept = s._band_kept
    assert kept is not None
    M = sp.csc_matrix(L + sp.diags(rng.uniform(0, 1, n)))
    F = s._factor(M)
    assert s._band_kept is kept  # the same structure: the same map
    col = np.repeat(np.arange(n), np.diff(M.indptr))
    fresh = lsq.BandedCholesky.in_order(M.indices, n, s._band_perm, col).factor(M.data)
    assert fresh is not None and np.array_equal(F.c, fresh.c)
    b = rng.normal(size=n)
    assert np.array_equal(F.solve(b), fresh.solve(b))
    near = sp.csc_matrix(([-0.1, -0.1], ([0, 11], [11, 0])), shape=(n, n))  # a new entry, inside the band
    N = sp.csc_matrix(L + near)
    G = s._factor(N)
    assert s._band_kept is not kept and s._band_kept[2].perm is s._band_perm
    np.testing.assert_allclose(N @ G.solve(b), b, atol=1e-10)


@pytest.mark.parametrize("full", [False, True])
def test_the_analysis_keeps_the_pairs_of_free_columns_in_the_order_of_all_pairs(full):
    """The pairs the analysis keeps for a subset of free columns are those of the analysis over every column
    whose two columns are free, in the same order (the order the normal equations' sums are made in)."""
    rng = np.random.default_rng(5)
    m, n_cols = 40, 25
    rows = np.repeat(np.arange(m), rng.integers(1, 7, m))
    cols = rng.integers(0, n_cols, len(rows))
    free = np.sort(rng.choice(n_cols, 15, replace=False))
    every = NormalEquations(np.arange(n_cols), n_cols)
    every._analyse(rows, cols, m, full=full)
    some = NormalEquations(free, n_cols)
    some._analyse(rows, cols, m, full=full)
    a, b = (every.ia, every.ib) if full else (every.ia_u, every.ib_u)
    keep = (some.colmap[cols[a]] >= 0) & (some.colmap[cols[b]] >= 0)
    assert keep.sum() < len(keep)  # some pairs meet a held column
    got = (some.ia, some.ib) if full else (some.ia_u, some.ib_u)
    assert np.array_equal(got[0], a[keep]) and np.array_equal(got[1], b[keep])


def _drifting_system(n=200, seed=9):
    rng = np.random.default_rng(seed)
    A0 = sp.random(n, n, density=0.03, random_state=seed)
    A0 = (A0 @ A0.T + sp.eye(n)).tocsc()
    return rng, A0


def test_pcg_gives_up_a_hopeless_run_early_and_keeps_a_converging_one():
    """With ``hopeless``, CG preconditioned by a poor factor stops after a few iterations (not converged); one
    preconditioned by the system's own factor returns the same iterate as without the rule."""
    from smocknb.geometry.lsq import _pcg, spd_factor

    rng, A0 = _drifting_system()
    b = rng.normal(size=A0.shape[0])
    far = (A0 + sp.diags(rng.uniform(0, 50.0, A0.shape[0]))).tocsc()  # its factor preconditions A0 poorly
    lu_far, lu_own = spd_factor(far), spd_factor((A0 + 1e-3 * sp.eye(A0.shape[0])).tocsc())
    _, its0, ok0 = _pcg(A0, b, lu_far.solve, 1e-2, 6)
    _, its1, ok1 = _pcg(A0, b, lu_far.solve, 1e-2, 6, hopeless=3.0)
    assert not ok0 and its0 == 6
    assert not ok1 and 2 <= its1 < 6
    y0, jts0, good0 = _pcg(A0, b, lu_own.solve, 1e-2, 6)
    y1, jts1, good1 = _pcg(A0, b, lu_own.solve, 1e-2, 6, hopeless=3.0)
    assert good0 and good1 and jts0 == jts1 and np.array_equal(y0, y1)


def test_reused_factor_solver_gives_up_hopeless_cg_with_the_same_solutions():
    """A drifting sequence whose old factor fails: the solver with the rule gives up those CG runs sooner and
    factorizes the same systems, so its solutions are bit for bit those of the solver without it."""
    rng, A0 = _drifting_system()
    n = A0.shape[0]
    systems = [((A0 + sp.diags(rng.uniform(0, 30.0 * (k % 3), n))).tocsc(), rng.normal(size=n)) for k in range(9)]
    solvers = {h: ReusedFactorSolver(rtol=1e-2, max_cg=6, method="superlu", hopeless=h) for h in (0.0, 3.0)}
    xs = {h: [s.solve(A, b) for A, b in systems] for h, s in solvers.items()}
    off, on = solvers[0.0], solvers[3.0]
    assert off.given_up == 0 and on.given_up >= 1 and on.failed_cg == off.failed_cg >= 1
    assert on.factorizations == off.factorizations and on.cg_iterations < off.cg_iterations
    assert all(np.array_equal(a, b) for a, b in zip(xs[0.0], xs[3.0], strict=True))


def test_counting_order_is_numpys_stable_argsort(monkeypatch):
    """The one-pass counting sort that mirrors the upper slots of JᵀJ orders keys as a stable argsort does
    (ties in their order), with the kernel and without it."""
    from smocknb.geometry import lsq

    rng = np.random.default_rng(21)
    for n, k in ((1, 4), (5, 300), (200, 50), (9, 0)):
        key = rng.integers(0, n, size=k)
        want = np.argsort(key, kind="stable")
        got = lsq._counting_order(key, n)
        assert got.dtype == np.int64 and np.array_equal(got, want)
        monkeypatch.setattr(lsq, "_coo_tocsr", None)
        assert np.array_equal(lsq._counting_order(key, n), want)
        monkeypatch.undo()


def test_damped_normal_keeps_the_fixed_block_as_data_and_makes_its_matrix_when_asked():
    """DampedNormal keeps no copy of the pattern (it never assembles) and its fixed block's JᵀJ as a data vector
    on the analysed structure; ``H`` is that matrix, equal to scipy's product."""
    from smocknb.geometry.lsq import DampedNormal

    rng = np.random.default_rng(22)
    rows, cols, vals = _random_jacobian(rng)
    free = np.setdiff1d(np.arange(40), [0, 1, 7])
    dn = DampedNormal(free, 40, rows, cols, 60)
    assert dn.ne._row is None and dn.ne._col is None
    dn.load(vals, rng.normal(size=60), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0),
            np.zeros(0))
    J = sp.coo_matrix((vals, (rows, cols)), shape=(60, 40)).tocsc()[:, free]
    assert dn.data.shape == (dn.ne.nnz,)
    np.testing.assert_allclose(dn.H.toarray(), (J.T @ J).toarray(), rtol=1e-13, atol=1e-13)


def _pairs_by_row_length(rows: np.ndarray, cmap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The upper pairs of entries in free columns, row by row (rows of fewer entries first, ties by row; pairs
    (p ≤ q) by the entries' order in the row): the order the normal equations sum in, written out."""
    a, b = [], []
    counts = np.bincount(rows) if len(rows) else np.zeros(0, dtype=np.int64)
    for k in sorted(set(counts[counts > 0].tolist())):
        for r in np.flatnonzero(counts == k):
            e = np.flatnonzero(rows == r)
            for p in range(len(e)):
                for q in range(p, len(e)):
                    if cmap[e[p]] >= 0 and cmap[e[q]] >= 0:
                        a.append(e[p])
                        b.append(e[q])
    return np.array(a, dtype=np.int64), np.array(b, dtype=np.int64)


def test_the_upper_pairs_are_those_of_the_rows_in_order_of_length():
    """The upper analysis pairs only the free entries, by counting sorts, yet gives the pairs of the plain loop
    over the rows by length (the order the sums are made in), on shuffled rows, rows with columns held fixed
    and rows of one column twice; the sums equal the full analysis'."""
    rng = np.random.default_rng(21)
    for trial in range(30):
        m, n = int(rng.integers(1, 50)), int(rng.integers(2, 40))
        rows = np.repeat(np.arange(m), rng.integers(0, 9, m))
        rows = rows[rng.permutation(len(rows))] if trial % 2 else rows
        cols = rng.integers(0, n, len(rows))
        free = np.sort(rng.choice(n, int(rng.integers(1, n + 1)), replace=False))
        upper = NormalEquations(free, n)
        upper._analyse(rows, cols, m, full=False)
        a, b = _pairs_by_row_length(rows, upper.colmap[cols])
        twice = (cols[a] == cols[b]) & (a != b)
        assert np.array_equal(upper.ia_u, np.concatenate([a, a[twice]]))
        assert np.array_equal(upper.ib_u, np.concatenate([b, b[twice]]))
        full = NormalEquations(free, n)
        full._analyse(rows, cols, m)
        v = rng.normal(size=len(rows))
        got = np.bincount(upper.pos_u, weights=v[upper.ia_u] * v[upper.ib_u], minlength=upper.n_upper)[upper.src]
        want = np.bincount(full.pos_u, weights=v[full.ia_u] * v[full.ib_u], minlength=full.n_upper)[full.src]
        assert np.array_equal(upper.indptr, full.indptr) and np.array_equal(upper.indices, full.indices)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_the_upper_analysis_takes_rows_beyond_the_given_count():
    """A caller that counts fewer rows than the entries reach gets the same pairs as with the right count."""
    rng = np.random.default_rng(22)
    rows = rng.permutation(np.repeat(np.arange(12), 3))
    cols = rng.integers(0, 10, len(rows))
    free = np.arange(1, 10)
    short, right = NormalEquations(free, 10), NormalEquations(free, 10)
    short._analyse(rows, cols, 5, full=False)
    right._analyse(rows, cols, 12, full=False)
    for name in ("ia_u", "ib_u", "pos_u", "src", "indices", "indptr"):
        assert np.array_equal(getattr(short, name), getattr(right, name)), name
