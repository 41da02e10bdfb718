"""Geometric nested dissection (smocknb.geometry.ordering) and the factorizations that use it."""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import Delaunay

from smocknb.geometry.ordering import (
    PermutedFactor,
    expand_blocks,
    factor_fill,
    matrix_order,
    nested_dissection,
)


def _laplacian(n: int, E: np.ndarray, shift: float = 1e-3) -> sp.csc_matrix:
    W = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    W = (W + W.T).tocsr()
    W.data[:] = 1.0
    return sp.csc_matrix(sp.diags(np.asarray(W.sum(axis=1)).ravel() + shift) - W)


def _delaunay_edges(P: np.ndarray) -> np.ndarray:
    T = Delaunay(P).simplices
    E = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    return np.unique(E, axis=0)


def _uneven_points(n: int, seed: int = 0) -> np.ndarray:
    """Random points much denser in one corner than elsewhere, in a stretched rectangle."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(size=(n, 2)) ** 3  # crowded towards the origin
    return u * np.array([3.0, 1.0])


def _is_permutation(p: np.ndarray, n: int) -> bool:
    return p.dtype == np.int64 and p.shape == (n,) and np.array_equal(np.sort(p), np.arange(n))


@pytest.mark.parametrize("leaf", [4, 16, 64])
def test_order_is_a_permutation_of_a_mesh(leaf):
    P = _uneven_points(3000, seed=1)
    E = _delaunay_edges(P)
    assert _is_permutation(nested_dissection(P, E, leaf=leaf), len(P))
    # a pattern instead of an edge list: the same order (both triangles, a diagonal and duplicates in it)
    A = _laplacian(len(P), E)
    np.testing.assert_array_equal(nested_dissection(P, A, leaf=leaf), nested_dissection(P, E, leaf=leaf))


def test_fill_below_colamd_on_an_uneven_mesh():
    """The reason for the module: the factor in nested-dissection order has fewer entries than SuperLU's
    COLAMD order gives, on an uneven planar triangulation and on its 3D lift."""
    P = _uneven_points(20000, seed=2)
    E = _delaunay_edges(P)
    A = _laplacian(len(P), E)
    colamd = factor_fill(A)
    nd = factor_fill(A, nested_dissection(P, E))
    assert nd < 0.9 * colamd, (nd, colamd)
    P3 = np.column_stack([P, np.sin(3 * P[:, 0]) * 0.3])
    nd3 = factor_fill(A, nested_dissection(P3, E))
    assert nd3 < 0.9 * colamd, (nd3, colamd)


def test_separators_come_after_the_halves_they_separate():
    """On a path (points on a line) the root separator is one point, numbered last, splitting the path in
    two halves that come first, each in one block."""
    n = 41
    P = np.column_stack([np.arange(n, dtype=float), np.zeros(n)])
    E = np.column_stack([np.arange(n - 1), np.arange(1, n)])
    p = nested_dissection(P, E, leaf=8)
    last = p[-1]
    left, right = set(range(last)), set(range(last + 1, n))
    assert 15 <= last <= 25
    first_half = set(p[: len(left)].tolist())
    assert first_half in (left, right)
    # the Laplacian of the path factors without fill beyond the separators' few columns
    A = _laplacian(n, E)
    assert factor_fill(A, p) < 3 * n


def test_disconnected_pieces_and_duplicate_positions():
    rng = np.random.default_rng(3)
    P1 = rng.uniform(size=(500, 2))
    P2 = rng.uniform(size=(500, 2)) + [5.0, 0.0]
    E = np.concatenate([_delaunay_edges(P1), _delaunay_edges(P2) + 500])
    P = np.concatenate([P1, P2])
    p = nested_dissection(P, E, leaf=16)
    assert _is_permutation(p, 1000)
    # the first split falls between the pieces: the first piece's points come first, no separator needed
    assert set(p[:500].tolist()) == set(range(500)) or set(p[:500].tolist()) == set(range(500, 1000))
    # every point at one position (and the same edges): still a permutation, the splits by rank
    same = np.zeros((1000, 2))
    assert _is_permutation(nested_dissection(same, E, leaf=16), 1000)
    # points with no edges at all
    assert _is_permutation(nested_dissection(P, np.zeros((0, 2), dtype=np.int64), leaf=16), 1000)


@pytest.mark.parametrize("n", [0, 1, 2, 5])
def test_tiny_inputs(n):
    P = np.arange(2 * n, dtype=float).reshape(n, 2)
    E = np.column_stack([np.arange(max(n - 1, 0)), np.arange(1, n)]).astype(np.int64)
    assert _is_permutation(nested_dissection(P, E, leaf=1), n)
    assert _is_permutation(nested_dissection(P, E), n)


def test_bad_inputs_are_rejected():
    P = np.zeros((4, 2))
    with pytest.raises(ValueError, match="edges must have shape"):
        nested_dissection(P, np.array([[0.5, 1.0]]), leaf=1)
    with pytest.raises(ValueError, match="index the 4 points"):
        nested_dissection(P, np.array([[0, 4]]), leaf=1)
    with pytest.raises(ValueError, match="must have shape"):
        nested_dissection(P, sp.eye(5), leaf=1)
    with pytest.raises(ValueError, match="group must have shape"):
        matrix_order(sp.eye(4), P, np.zeros(3, dtype=np.int64))


def test_blocks_of_unknowns_stay_together():
    perm = np.array([2, 0, 1])
    np.testing.assert_array_equal(expand_blocks(perm, 2), [4, 5, 0, 1, 2, 3])
    # matrix_order: two unknowns per point (columns 2i, 2i + 1), a few columns held out, two without a point
    P = _uneven_points(800, seed=4)
    E = _delaunay_edges(P)
    n = len(P)
    L = _laplacian(n, E)
    A = sp.csc_matrix(sp.kron(L, np.array([[2.0, 0.5], [0.5, 1.0]])))
    extra = sp.random(2 * n + 2, 2, density=0.01, random_state=0)
    A = sp.bmat([[A, None], [None, sp.eye(2)]]) + 0.01 * (extra @ extra.T)
    columns = np.setdiff1d(np.arange(2 * n + 2), [0, 1, 7])
    A = sp.csc_matrix(A[columns][:, columns])
    perm = matrix_order(A, P, columns // 2, leaf=16)
    assert _is_permutation(perm, len(columns))
    pts = (columns // 2)[perm]
    assert np.all(pts[-2:] == n)  # the unknowns of no point are last
    first = np.r_[True, pts[1:] != pts[:-1]]
    assert first.sum() == len(np.unique(pts))  # each point's unknowns are consecutive
    # and the factor in that order solves the system
    b = np.random.default_rng(5).normal(size=A.shape[0])
    F = PermutedFactor(A, perm)
    np.testing.assert_allclose(A @ F.solve(b), b, atol=1e-9 * np.abs(b).max())
    B = np.column_stack([b, 2 * b])
    np.testing.assert_allclose(F.solve(B)[:, 1], 2 * F.solve(b), rtol=1e-10, atol=1e-12)
    assert F.L_nnz < factor_fill(A)  # below COLAMD's fill here too


def test_reused_factor_solver_and_laplacian_factor_in_nested_dissection_order():
    from smocknb.geometry.arap import laplacian_factor
    from smocknb.geometry.lsq import ReusedFactorSolver

    P = _uneven_points(1500, seed=6)
    E = _delaunay_edges(P)
    L = _laplacian(len(P), E)
    b = np.random.default_rng(7).normal(size=len(P))
    x = laplacian_factor(L, "nd", points=P).solve(b)
    np.testing.assert_allclose(L @ x, b, atol=1e-9)
    A = sp.csc_matrix(sp.kron(L, np.eye(2)))
    bb = np.repeat(b, 2)
    s = ReusedFactorSolver(rtol=1e-12, max_cg=50, method="nd", points=P, single=False)
    y = s.solve(A, bb)
    np.testing.assert_allclose(A @ y, bb, atol=1e-9)
    assert type(s.lu).__name__ == "PermutedFactor" and s.factorizations == 1
    # a second factorization of the same pattern reuses the order
    order = s._order
    s.lu = None
    s.solve(A * 2.0, bb)
    assert s._order is order and s.factorizations == 2
    with pytest.raises(ValueError, match="Unknown factorization method 'metis'"):
        ReusedFactorSolver(method="metis")
    with pytest.raises(ValueError, match="Unknown factorization method"):
        laplacian_factor(L, "metis")
    # an indefinite matrix is still solved, by either precision's factor
    C = sp.csc_matrix(np.diag([1.0, -2.0, 3.0]))
    for single in (False, True):
        s = ReusedFactorSolver(method="nd", points=np.zeros((3, 2)), block=1, single=single)
        np.testing.assert_allclose(s.solve(C, np.ones(3)), [1.0, -0.5, 1 / 3])
        assert s.lu.approximate == single


def test_auto_orders_by_nested_dissection_without_cholmod(monkeypatch):
    """Without ``cholespy`` the 'auto' factorizations take the nested-dissection order when the points are
    known (SuperLU's own order otherwise); 'nd' without points is refused."""
    from smocknb.geometry import arap, lsq

    P = _uneven_points(600, seed=8)
    L = _laplacian(len(P), _delaunay_edges(P))
    b = np.ones(len(P))
    monkeypatch.setattr(lsq, "cholmod_available", lambda: False)
    monkeypatch.setattr(arap, "cholmod_available", lambda: False)
    F = arap.laplacian_factor(L, "auto", points=P)
    assert isinstance(F, PermutedFactor)
    np.testing.assert_allclose(L @ F.solve(b), b, atol=1e-9)
    assert not isinstance(arap.laplacian_factor(L, "auto"), PermutedFactor)
    s = lsq.ReusedFactorSolver(method="auto", points=P, block=1)
    s.solve(L, b)
    assert isinstance(s.lu, PermutedFactor)
    with pytest.raises(ValueError, match="pass points"):
        arap.laplacian_factor(L, "nd")
    with pytest.raises(ValueError, match="pass points"):
        lsq.ReusedFactorSolver(method="nd")


def test_large_systems_take_the_nested_dissection_order_and_its_own_cg_cap(monkeypatch):
    """'auto' orders systems of at least ND_MIN_UNKNOWNS unknowns by nested dissection when the points are
    known (CHOLMOD below, or without points), and a factor in that order is kept for at most
    n / nd_per_iteration conjugate-gradient iterations (its solves cost more than CHOLMOD's)."""
    from smocknb.geometry import lsq

    P = _uneven_points(300, seed=9)
    L = _laplacian(len(P), _delaunay_edges(P), shift=1.0)
    monkeypatch.setattr(lsq, "ND_MIN_UNKNOWNS", 200)
    assert isinstance(lsq.ReusedFactorSolver(points=P, block=1)._factor(L), PermutedFactor)
    assert not isinstance(lsq.ReusedFactorSolver()._factor(L), PermutedFactor)
    small = sp.csc_matrix(L[:150][:, :150])
    assert not isinstance(lsq.ReusedFactorSolver(points=P, block=1)._factor(small), PermutedFactor)
    rng = np.random.default_rng(10)
    counts = {}
    for per in (10**6, 3):  # cap max_cg = 1, then n // 3 = 100
        s = lsq.ReusedFactorSolver(rtol=1e-10, max_cg=1, points=P, block=1, per_iteration=3, nd_per_iteration=per)
        for _ in range(4):
            A = L + sp.diags(rng.uniform(0, 2.0, len(P)))
            b = rng.normal(size=len(P))
            x = s.solve(A, b)
            assert np.linalg.norm(A @ x - b) <= 1e-8 * np.linalg.norm(b)
        assert isinstance(s.lu, PermutedFactor)
        counts[per] = s.factorizations
    assert counts[10**6] == 4 and counts[3] == 1


def test_a_single_precision_factor_preconditions_to_the_first_tolerance_and_falls_back_to_double(monkeypatch):
    from smocknb.geometry import lsq

    P = _uneven_points(1500, seed=8)
    L = _laplacian(len(P), _delaunay_edges(P))
    A = sp.csc_matrix(sp.kron(L, np.eye(2)))
    b = np.random.default_rng(9).normal(size=A.shape[0])
    perm = matrix_order(A, P, np.arange(A.shape[0]) // 2)
    F = PermutedFactor(A, perm, single=True)
    assert F.approximate and F.lu.L.dtype == np.float32
    err = np.linalg.norm(A @ F.solve(b) - b) / np.linalg.norm(b)
    assert 1e-12 < err < 1e-3  # a preconditioner, not a solver
    # the solver meets FIRST_RTOL on the system it factorized, then rtol on the next ones
    s = lsq.ReusedFactorSolver(method="nd", points=P, single=True)
    x = s.solve(A, b)
    assert s.lu.approximate and s.factorizations == 1 and s.cg_iterations >= 1
    assert np.linalg.norm(A @ x - b) <= lsq.FIRST_RTOL * np.linalg.norm(b)
    # CG that cannot reach the tolerance with it: the factor is remade in double precision and solves exactly
    monkeypatch.setattr(lsq, "FIRST_RTOL", 0.0)
    s = lsq.ReusedFactorSolver(method="nd", points=P, single=True)
    x = s.solve(A, b)
    assert not s.lu.approximate and s.factorizations == 2
    np.testing.assert_allclose(A @ x, b, atol=1e-9 * np.abs(b).max())
    # right-hand sides far below float32's range are scaled, not flushed to zero
    exact = PermutedFactor(A, perm).solve(b)
    for k in (0, -50):  # 1e-50 is below float32's smallest subnormal
        err = np.linalg.norm(F.solve(b * 10.0**k) * 10.0**-k - exact) / np.linalg.norm(exact)
        assert err < 1e-2
    assert not F.solve(np.zeros_like(b)).any()
    # entries float32 cannot hold: double precision from the start
    G = PermutedFactor(A * 1e35, perm, single=True)
    assert not G.approximate
    np.testing.assert_allclose((A * 1e35) @ G.solve(b), b, atol=1e-9 * np.abs(b).max())


def test_the_optimizer_orders_sliding_unknowns_at_their_lines_not_last(monkeypatch):
    """With closed points sliding on the surface, their unknowns (after the fabric's) get the centroid of
    their line's fabric vertices as position, so the nested dissection places them among the fabric's."""
    import warnings

    import smocknb
    from smocknb.geometry import lsq

    made: list = []
    init = lsq.ReusedFactorSolver.__init__

    def keep(self, *a, **k):
        init(self, *a, **k)
        made.append(self)

    monkeypatch.setattr(lsq.ReusedFactorSolver, "__init__", keep)
    monkeypatch.setattr(lsq, "ND_MIN_UNKNOWNS", 0)
    p = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=100, optimize__slide="always")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    assert p.optimize.converged
    s = made[-1]
    n, m = len(p.open.X_open), len(p.cut.Y_closed)
    assert s.points.shape == (n + m, 2)
    assert s._order is not None
    cols, perm = s._order[2], s._order[3]  # the free unknowns' columns of z, their order
    sliding = cols[perm] >= 2 * n
    assert sliding.sum() == 2 * m
    assert np.flatnonzero(sliding).min() < len(perm) // 2  # some sliding unknowns early in the order


def test_cholmod_factor_in_a_given_order_solves_and_refuses_an_indefinite_matrix():
    """CHOLMOD called directly in a METIS order (of the unknowns, or of groups of them) solves an SPD
    system exactly, for one and for several right-hand sides; the group order is a permutation that keeps
    a group's unknowns together; a matrix that is not positive definite raises ValueError."""
    from smocknb.geometry.ordering import CholmodFactor, cholmod_direct_available, group_order, metis_order

    if not cholmod_direct_available():
        pytest.skip("CHOLMOD cannot be called directly here")
    P = _uneven_points(1200, seed=3)
    L = _laplacian(len(P), _delaunay_edges(P))
    B = np.random.default_rng(4).normal(size=(len(P), 3))
    groups = np.random.default_rng(5).integers(0, 300, size=len(P))
    perm = group_order(L, groups)
    assert _is_permutation(perm, len(P))
    assert len(np.unique(groups)) < len(P)  # groups of several unknowns
    starts = np.flatnonzero(np.concatenate([[True], groups[perm][1:] != groups[perm][:-1]]))
    assert len(starts) == len(np.unique(groups))  # every group's unknowns are consecutive
    for p in (metis_order(L), perm):
        assert _is_permutation(p, len(P))
        F = CholmodFactor(L, p)
        X = F.solve(B)
        np.testing.assert_allclose(L @ X, B, atol=1e-9 * np.abs(B).max())
        np.testing.assert_allclose(F.solve(B[:, 1]), X[:, 1], rtol=1e-12, atol=1e-14)
        assert F.L_nnz >= L.nnz // 2
    with pytest.raises(ValueError, match="positive definite"):
        CholmodFactor(sp.csc_matrix(np.diag([1.0, -2.0, 3.0])), np.arange(3))


def test_cholmod_factor_refuses_a_wrong_right_hand_side_and_is_shared_by_threads():
    """A right-hand side whose rows are not the matrix's (one that a reshape would silently accept, too) is
    refused instead of solved; two threads solving with one factor take turns in its CHOLMOD workspace and get
    the answers one thread gets; a copy of a factor is the factor itself (freed once)."""
    import copy
    import threading

    from smocknb.geometry.ordering import CholmodFactor, cholmod_direct_available, metis_order

    if not cholmod_direct_available():
        pytest.skip("CHOLMOD cannot be called directly here")
    P = _uneven_points(900, seed=6)
    L = _laplacian(len(P), _delaunay_edges(P))
    n = len(P)
    F = CholmodFactor(L, metis_order(L))
    for bad in (np.ones(2 * n), np.ones((n + 1, 2)), np.ones((n, 2, 2)), np.ones((2, n))):
        with pytest.raises(ValueError, match="right-hand side"):
            F.solve(bad)
    assert copy.copy(F) is F and copy.deepcopy(F) is F
    rng = np.random.default_rng(8)
    Bs = [rng.normal(size=(n, 3)), rng.normal(size=n)]
    want = [F.solve(B) for B in Bs]
    errors: list[float] = []

    def work(i):
        for _ in range(200):
            errors.append(float(np.abs(F.solve(Bs[i]) - want[i]).max()))

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(errors) == 400 and max(errors) == 0.0


def test_laplacian_factor_refuses_an_order_key_of_another_length():
    """A sort key that does not give every unknown a rank is a caller's error, not a reason to factorize in
    another order; a matrix whose CSC arrays are not canonical still gets its METIS order."""
    from smocknb.geometry.arap import laplacian_factor
    from smocknb.geometry.ordering import cholmod_direct_available, metis_order

    P = _uneven_points(300, seed=3)
    L = _laplacian(len(P), _delaunay_edges(P))
    with pytest.raises(ValueError, match="order_key must have one entry per unknown"):
        laplacian_factor(L, "auto", order_key=np.arange(len(P) - 1))
    b = np.random.default_rng(1).normal(size=len(P))
    np.testing.assert_allclose(L @ laplacian_factor(L, "auto", order_key=P[:, 0]).solve(b), b, atol=1e-9)
    if cholmod_direct_available():
        C = sp.csc_matrix(L)
        dup = np.repeat(np.arange(C.nnz), 2)  # every entry twice, at half its value
        twice = sp.csc_matrix((C.data[dup] / 2, C.indices[dup], 2 * C.indptr), shape=C.shape)
        assert not twice.has_canonical_format
        perm = metis_order(twice)
        assert np.array_equal(np.sort(perm), np.arange(len(P)))


@pytest.mark.parametrize("high", [0, 7, 65535, 65536, 300_000, 2**32 - 1])
def test_stable_argsort_is_numpys_stable_argsort(high):
    """The radix sort of 16-bit digits gives numpy's stable argsort of the keys (ties in their own order),
    for keys below 2¹⁶, below 2³² (two digits), and falls back beyond (negative or wider keys)."""
    from smocknb.geometry.ordering import stable_argsort

    rng = np.random.default_rng(high)
    for n in (0, 1, 50, 20_000):
        keys = rng.integers(0, high + 1, n)
        for k in (keys, keys.astype(np.int32) if high < 2**31 else keys.astype(np.uint32)):
            got = stable_argsort(k)
            assert got.dtype == np.int64
            np.testing.assert_array_equal(got, np.argsort(k, kind="stable"))
    wide = np.array([2**40, 3, -1, 2**40, 3])
    np.testing.assert_array_equal(stable_argsort(wide), np.argsort(wide, kind="stable"))
    small = rng.integers(0, 100, 300)
    for dtype in (np.int8, np.uint8, np.int16, np.uint16):  # narrow keys: the 16-bit mask must not overflow
        np.testing.assert_array_equal(stable_argsort(small.astype(dtype)), np.argsort(small, kind="stable"))
