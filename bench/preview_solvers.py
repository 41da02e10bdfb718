"""The preview's global step: one CHOLMOD factorization against conjugate gradients with a two-grid
preconditioner built from the subdivision levels (README "Measured", preview).

    python bench/preview_solvers.py [--target 100000] [--blas PATH]

The fabric grid of ARROW on ``builtin:saddle`` is subdivided twice, as the preview stage does, and the
cotangent system of its free vertices (the underlay vertices held) is solved for three right-hand sides:
directly (factorization once, then a solve), and by CG preconditioned with one damped-Jacobi sweep, a
coarse-grid correction (the Galerkin operator ``Pᵀ A P`` of the linear prolongation of midpoint subdivision,
factorized by CHOLMOD) and a second sweep, with the coarse grid one or two levels down. Printed: CPU seconds
of the set-up, CG iterations and CPU seconds of one solve from zero to a relative residual of 1e-6 and 1e-10.
The ARAP loop needs one such solve per iteration. Two more rows: SciPy's SuperLU in symmetric mode (the
fallback of :func:`smocknb.geometry.arap.laplacian_factor`), and, when ``pyamg`` is installed (it is not a
dependency), CG preconditioned by one smoothed-aggregation V-cycle per iteration (``pyamg``'s own solver,
one column at a time).

``--blas PATH`` loads a BLAS/LAPACK shared library (for example a system OpenBLAS) into the global symbol
scope before CHOLMOD is first used, so that the ``cholespy`` wheel's calls of ``dgemm_``, ``dpotrf_``, …
bind to it instead of the reference BLAS the wheel bundles (check with ``LD_DEBUG=bindings``): the direct
row then shows what an optimized BLAS changes in the factorization.
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import time
import warnings

import numpy as np
import scipy.sparse as sp

import smocknb
from smocknb.geometry.arap import ARAP, laplacian_factor
from smocknb.whole import fabric_grid


def subdivide_with_prolongation(T: np.ndarray, P: np.ndarray, levels: int):
    """Midpoint subdivision as :func:`smocknb.geometry.arap.subdivide` (same vertex order), with the (n_fine,
    n_coarse) prolongation of every level: identity on the old vertices, 1/2 · 1/2 on the midpoints."""
    T = np.asarray(T, dtype=np.int64)
    prolong = []
    for _ in range(levels):
        n = len(P)
        E = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        key, inv = np.unique(E[:, 0] * n + E[:, 1], return_inverse=True)
        uk = np.stack([key // n, key % n], axis=1)
        ne = len(uk)
        rows = np.concatenate([np.arange(n), n + np.arange(ne), n + np.arange(ne)])
        cols = np.concatenate([np.arange(n), uk[:, 0], uk[:, 1]])
        vals = np.concatenate([np.ones(n), np.full(2 * ne, 0.5)])
        prolong.append(sp.csr_matrix((vals, (rows, cols)), shape=(n + ne, n)))
        inv = inv.reshape(-1, 3) + n
        P = np.concatenate([P, 0.5 * (P[uk[:, 0]] + P[uk[:, 1]])])
        a, b, c = T[:, 0], T[:, 1], T[:, 2]
        ab, bc, ca = inv[:, 0], inv[:, 1], inv[:, 2]
        T = np.concatenate([np.stack([a, ab, ca], 1), np.stack([ab, b, bc], 1), np.stack([ca, bc, c], 1),
                            np.stack([ab, bc, ca], 1)])
    return T, P, prolong


def pcg(A: sp.csr_matrix, B: np.ndarray, prec, rtol: float, maxiter: int = 300) -> tuple[np.ndarray, int]:
    """Block CG (one independent CG per column) from zero; returns (X, iterations)."""
    X = np.zeros_like(B)
    R = B.copy()
    Z = prec(R)
    D = Z.copy()
    rz = np.sum(R * Z, axis=0)
    bn = np.linalg.norm(B, axis=0)
    it = 0
    while np.any(np.linalg.norm(R, axis=0) > rtol * bn) and it < maxiter:
        AD = A @ D
        al = rz / np.sum(D * AD, axis=0)
        X += al * D
        R -= al * AD
        Z = prec(R)
        rzn = np.sum(R * Z, axis=0)
        D = Z + (rzn / rz) * D
        rz = rzn
        it += 1
    return X, it


def amg_rows(A: sp.csr_matrix, B: np.ndarray) -> None:
    """Rows of smoothed-aggregation AMG + CG (``pyamg``), when it is installed."""
    try:
        import pyamg
    except ImportError:
        print("| AMG-preconditioned CG | (pyamg not installed) | – | – | – | – |")
        return
    c0 = time.process_time()
    ml = pyamg.smoothed_aggregation_solver(A, symmetry="symmetric", max_coarse=500)
    c1 = time.process_time()
    coarse = ml.levels[1].A.shape[0] if len(ml.levels) > 1 else 0
    for rtol in (1e-4, 1e-6, 1e-10):
        c2 = time.process_time()
        its = []
        for k in range(B.shape[1]):
            res: list[float] = []
            ml.solve(B[:, k], x0=np.zeros(len(B)), tol=rtol, accel="cg", residuals=res, maxiter=300)
            its.append(len(res) - 1)
        c3 = time.process_time()
        print(f"| AMG-preconditioned CG (smoothed aggregation, {len(ml.levels)} levels) | {coarse} | "
              f"{c1 - c0:.3f} | {rtol:.0e} | {max(its)} | {c3 - c2:.3f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--target", type=int, default=100000)
    ap.add_argument("--blas", default=None, help="BLAS/LAPACK library to bind CHOLMOD's calls to")
    args = ap.parse_args()
    if args.blas:
        if "cholespy" in sys.modules:
            raise SystemExit("--blas: cholespy is already loaded; its BLAS can no longer be replaced")
        ctypes.CDLL(args.blas, mode=ctypes.RTLD_GLOBAL)
    p = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=max(50, int(args.target / 16 / 3.2)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    fg = fabric_grid(p.closing.tangram, p.cut.tangram)
    T, P, prolong = subdivide_with_prolongation(fg.triangles, fg.positions(p.optimize.Y_open), 2)
    arap = ARAP(P, T, fixed=np.arange(fg.n_underlay))
    held = np.zeros(arap.m, dtype=bool)
    held[arap.fixed] = True
    free = np.flatnonzero(~held)
    A = arap.L[free][:, free].tocsr()
    X_true = np.random.default_rng(0).standard_normal((len(free), 3))
    B = A @ X_true
    print(f"{len(free)} free unknowns of {arap.m} vertices\n")
    print("| solver | coarse unknowns | set-up CPU s | rtol | CG iterations | solve CPU s |")
    print("|---|---|---|---|---|---|")
    c0 = time.process_time()
    lu = laplacian_factor(A)
    c1 = time.process_time()
    lu.solve(np.ascontiguousarray(B))
    c2 = time.process_time()
    blas = " with --blas" if args.blas else ""
    print(f"| direct ({type(lu).__name__}{blas}) | – | {c1 - c0:.3f} | – | – | {c2 - c1:.3f} |")
    c0 = time.process_time()
    slu = laplacian_factor(A, "superlu")
    c1 = time.process_time()
    slu.solve(np.ascontiguousarray(B))
    c2 = time.process_time()
    print(f"| direct (SuperLU, symmetric mode, COLAMD) | – | {c1 - c0:.3f} | – | – | {c2 - c1:.3f} |", flush=True)
    amg_rows(A, B)
    for name, Pl in (("two-grid, one level down", prolong[1]), ("two-grid, two levels down", prolong[1] @ prolong[0])):
        c0 = time.process_time()
        cfree = np.flatnonzero(~held[: Pl.shape[1]])  # the held vertices are coarse vertices (ids kept)
        Pf = Pl[free][:, cfree].tocsr()
        PfT = Pf.T.tocsr()
        coarse = laplacian_factor((PfT @ A @ Pf).tocsr())
        dinv = (0.8 / A.diagonal())[:, None]

        def prec(R: np.ndarray, Pf=Pf, PfT=PfT, coarse=coarse, dinv=dinv) -> np.ndarray:
            X = dinv * R
            X = X + Pf @ coarse.solve(np.ascontiguousarray(PfT @ (R - A @ X)))
            return X + dinv * (R - A @ X)

        c1 = time.process_time()
        for rtol in (1e-6, 1e-10):
            c2 = time.process_time()
            _, it = pcg(A, B, prec, rtol)
            c3 = time.process_time()
            print(f"| {name} | {len(cfree)} | {c1 - c0:.3f} | {rtol:.0e} | {it} | {c3 - c2:.3f} |", flush=True)


if __name__ == "__main__":
    main()
