"""The closing's linear algebra on non-uniform grids: banded Cholesky in reverse Cuthill–McKee order for
large sparse normal equations, and the early end of solves that reach a positive minimum."""

import numpy as np
import pytest
import scipy.sparse as sp

from smocknb import close_tangram, load_pattern
from smocknb.geometry.lsq import BandedCholesky
from smocknb.pattern import FinitePattern


def radial(m: int, n: int, sweep_deg: float = 300.0) -> FinitePattern:
    """BRAID tiled ``m × n`` and bent into a sector of an annulus whose rings grow geometrically (a radial
    grid of uneven cells, as in the forward-design tool's radial braid)."""
    p = load_pattern("braid").tile(m, n)
    V = np.asarray(p.vertices, dtype=float)
    th = (V[:, 0] - V[:, 0].min()) / np.ptp(V[:, 0]) * np.deg2rad(sweep_deg)
    r = 4.0 * 1.09 ** (V[:, 1] - V[:, 1].min())
    W = np.stack([r * np.cos(th), r * np.sin(th)], axis=1)
    return FinitePattern(name=f"radial_{m}x{n}", vertices=W, faces=p.faces, lines=p.lines)


def _spd_structure(rng: np.random.Generator, n: int, k: int) -> sp.csc_matrix:
    """A random sparse SPD matrix: a shuffled band of half-width ``k`` made diagonally dominant."""
    B = sp.random(n, n, density=0.0, format="lil")
    for d in range(1, k + 1):
        B.setdiag(rng.normal(size=n - d), d)
    A = (B + B.T).tocsc()
    A = A + sp.diags(np.abs(A).sum(axis=1).A.ravel() + 1.0)
    perm = rng.permutation(n)
    return sp.csc_matrix(A[perm][:, perm])


def test_banded_cholesky_solves_like_a_dense_solve():
    rng = np.random.default_rng(3)
    A = _spd_structure(rng, 80, 4)
    A.sort_indices()
    bc = BandedCholesky.of(A.indices, A.indptr, 80)
    assert bc is not None and bc.width <= 12  # reverse Cuthill–McKee recovers a narrow band
    shift = rng.uniform(0.0, 2.0, size=80)
    b = rng.normal(size=80)
    x = bc.solve(A.data, shift, b)
    assert np.allclose((A + sp.diags(shift)) @ x, b, atol=1e-10)


def test_banded_cholesky_refuses_an_indefinite_matrix_and_a_wide_band():
    rng = np.random.default_rng(4)
    A = _spd_structure(rng, 40, 3)
    A.sort_indices()
    bc = BandedCholesky.of(A.indices, A.indptr, 40)
    assert bc is not None
    with pytest.raises(np.linalg.LinAlgError):
        bc.solve(-A.data, np.zeros(40), np.ones(40))
    assert BandedCholesky.of(A.indices, A.indptr, 40, max_work=1.0) is None  # sparse LU is used instead


def test_radial_grid_closes_alike_banded_and_by_sparse_lu(monkeypatch):
    """A radial grid of 512 unknowns is solved banded; sparse LU gives the same verdict and configuration
    (the choice of factorization is a cost choice, never a change of result)."""
    import smocknb.geometry.lsq as lsq

    p = radial(16, 4)
    banded = close_tangram(p)
    monkeypatch.setattr(lsq, "BAND_MAX_WORK", 0)
    lu = close_tangram(p)
    assert 2 * len(banded.tangram.underlay) > lsq.DENSE_MAX  # the sparse branch is taken
    assert banded.well_constrained and lu.well_constrained
    assert banded.area_ratio == pytest.approx(lu.area_ratio, abs=1e-7)


def test_ill_constrained_radial_grid_gets_its_verdict_with_the_residuals():
    """A radial grid whose rings grow too fast for its braid to close: the verdict is ill-constrained with
    the residuals that remain, found by the continuation and the restarts."""
    res = close_tangram(radial(12, 3))
    assert not res.well_constrained and "no closed configuration" in res.reason
    assert max(res.stitch_residual, res.rigid_residual) > 1e-4


def test_band_order_is_never_wider_than_reverse_cuthill_mckee():
    """The banded solver's order: reverse Cuthill–McKee or a breadth-first order from a pseudo-peripheral
    vertex, whichever is narrower — on a shuffled long grid (the shape of a radial or letter-shaped pattern)
    about the grid's short side."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    from smocknb.geometry.lsq import _band_order, _bandwidth

    rng = np.random.default_rng(7)
    m, k = 6, 70
    idx = np.arange(m * k).reshape(k, m)
    pairs = np.concatenate([np.stack([idx[:, :-1].ravel(), idx[:, 1:].ravel()], 1),
                            np.stack([idx[:-1].ravel(), idx[1:].ravel()], 1),
                            np.stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel()], 1)])
    perm0 = rng.permutation(m * k)
    a, b = perm0[pairs[:, 0]], perm0[pairs[:, 1]]
    n = m * k
    A = sp.csc_matrix((np.ones(2 * len(a) + n), (np.r_[a, b, np.arange(n)], np.r_[b, a, np.arange(n)])),
                      shape=(n, n))
    A.sort_indices()
    col = np.repeat(np.arange(n), np.diff(A.indptr))
    perm, width = _band_order(A.indices, A.indptr, col, n)
    assert sorted(perm.tolist()) == list(range(n))
    assert width == _bandwidth(perm, A.indices, col, n)
    rcm = np.asarray(reverse_cuthill_mckee(A.tocsr(), symmetric_mode=True))
    assert width <= _bandwidth(rcm, A.indices, col, n)
    assert width <= 2 * m
