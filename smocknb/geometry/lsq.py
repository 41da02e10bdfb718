"""Sparse Levenberg–Marquardt for sums of squares with analytic Jacobians, and edge-length residuals.

Edges are lifted: ``(i, j, s)`` is the vector ``x_j + s @ T − x_i`` with period vectors ``T`` (rows) as
unknowns when ``periodic``. The unknown vector is ``z = [x.ravel(), T.ravel()]``.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from .ordering import PermutedFactor, matrix_order


@dataclass(frozen=True)
class LMResult:
    z: np.ndarray
    cost: float  # 0.5 * |r|^2
    iterations: int
    converged: bool
    message: str


def edge_vectors(x: np.ndarray, T: np.ndarray, i: np.ndarray, j: np.ndarray, s: np.ndarray) -> np.ndarray:
    """(e, 2) lifted edge vectors ``x_j + s @ T − x_i``."""
    return x[j] + s @ T - x[i]


def length_jacobian(d: np.ndarray, i: np.ndarray, j: np.ndarray, s: np.ndarray, n_x: int, periodic: bool,
                    row0: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """COO triplets of ``∂|d_e| / ∂z`` for lifted edges (rows ``row0 + e``)."""
    L = np.linalg.norm(d, axis=1)
    u = d / np.maximum(L, 1e-300)[:, None]
    e = np.arange(len(d)) + row0
    rows = [e, e, e, e]
    cols = [2 * j, 2 * j + 1, 2 * i, 2 * i + 1]
    vals = [u[:, 0], u[:, 1], -u[:, 0], -u[:, 1]]
    if periodic:
        for k in range(2):
            for c in range(2):
                rows.append(e)
                cols.append(np.full(len(d), 2 * n_x + 2 * k + c))
                vals.append(s[:, k] * u[:, c])
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def vector_jacobian(i: np.ndarray, j: np.ndarray, s: np.ndarray, n_x: int, periodic: bool,
                    row0: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """COO triplets of ``∂d_e / ∂z`` (two rows per edge: x then y)."""
    m = len(i)
    rows, cols, vals = [], [], []
    for c in range(2):
        r = row0 + 2 * np.arange(m) + c
        rows += [r, r]
        cols += [2 * j + c, 2 * i + c]
        vals += [np.ones(m), -np.ones(m)]
        if periodic:
            for k in range(2):
                rows.append(r)
                cols.append(np.full(m, 2 * n_x + 2 * k + c))
                vals.append(s[:, k].astype(np.float64))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def procrustes_2d(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` (2, 2) and translation ``t`` (2,) minimising ``|A @ R.T + t − B|`` (no reflection)."""
    ca, cb = A.mean(axis=0), B.mean(axis=0)
    H = (A - ca).T @ (B - cb)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, d]) @ U.T
    return R, cb - ca @ R.T


def spd_factor(A: sp.spmatrix, ordering: str = "MMD_AT_PLUS_A"):
    """Sparse LU of a symmetric positive definite matrix: symmetric ordering, no pivoting.

    Without pivoting SuperLU keeps the fill of a Cholesky factor (up to 10× less work on meshes than with its
    default threshold pivoting); an indefinite or singular matrix falls back to pivoting. ``ordering``:
    MMD on A + Aᵀ gives the least fill on Gauss–Newton systems; COLAMD orders some fabric Laplacians in
    0.05 s where MMD took 2.3 s (15K unknowns).
    """
    import scipy.sparse.linalg as spla  # only here: the closing's banded and dense solves do not need it

    A = sp.csc_matrix(A)
    try:
        return spla.splu(A, permc_spec=ordering, options={"SymmetricMode": True, "DiagPivotThresh": 0.0})
    except RuntimeError:
        return spla.splu(A, permc_spec=ordering, options={"SymmetricMode": True})


def spd_solve(A: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """Solve ``A x = b`` for a symmetric positive definite sparse ``A``."""
    return spd_factor(A).solve(np.ascontiguousarray(b))


def sorted_unique(key: np.ndarray, return_inverse: bool = False) -> Any:
    """``np.unique`` of an integer array (k,) by one sort: the sorted distinct values (u,) and, with
    ``return_inverse``, the index (k,) of every entry among them.

    NumPy's own ``unique`` hashes integer arrays first; on the pair keys of the normal equations (10⁵–10⁷
    int64) that costs several times a sort (``python bench/scaling.py --profile 20000``: 3.8 of the analysis'
    4.1 CPU s)."""
    key = np.asarray(key)
    if not return_inverse:
        sk = np.sort(key)
        return sk[np.r_[True, sk[1:] != sk[:-1]]] if len(sk) else sk
    order = np.argsort(key)
    sk = key[order]
    first = np.r_[True, sk[1:] != sk[:-1]] if len(sk) else np.zeros(0, dtype=bool)
    inv = np.empty(len(key), dtype=np.int64)
    inv[order] = np.cumsum(first) - 1
    return sk[first], inv


try:
    from scipy.sparse._sparsetools import coo_tocsr as _coo_tocsr
except ImportError:  # a scipy that moved its kernels: numpy's sort
    _coo_tocsr = None


def lex_order(major: np.ndarray, minor: np.ndarray, n: int) -> np.ndarray:
    """(k,) int64 — the stable order of the pairs ``(major, minor)`` (k,) each, integers in ``[0, n)``,
    by ``major`` and then ``minor``: two counting sorts (scipy's COO-to-CSR kernel, which moves a payload with
    its rows, stably), O(k + n) instead of a comparison sort of the keys ``major · n + minor``.

    The analysis of the optimize loop's normal equations that uses it is timed by ``python
    bench/optimize_case.py --parts`` ("normal analysis")."""
    major = np.asarray(major, dtype=np.int64)
    minor = np.asarray(minor, dtype=np.int64)
    k = len(major)
    if len(minor) != k or (k and (min(major.min(), minor.min()) < 0 or max(major.max(), minor.max()) >= n)):
        raise ValueError(f"lex_order: {k} pairs must have both keys in [0, {n})")  # (the kernel does not check)
    if _coo_tocsr is None or k == 0:
        return np.lexsort((minor, major)).astype(np.int64)
    # the kernel's column input and output are one array of zeros (it copies zeros onto zeros), and the first
    # pass's payload takes the second pass's result: three arrays of k instead of five
    zeros = np.zeros(k, dtype=np.int64)
    ids, by_minor, ptr = np.arange(k, dtype=np.int64), np.empty(k, dtype=np.int64), np.empty(n + 1, dtype=np.int64)
    _coo_tocsr(n, 1, k, minor, zeros, ids, ptr, zeros, by_minor)  # by minor
    _coo_tocsr(n, 1, k, major[by_minor], zeros, by_minor, ptr, zeros, ids)  # then by major, stably
    return ids


def _counting_order(key: np.ndarray, n: int) -> np.ndarray:
    """(k,) int64 — the stable order of the integers ``key`` (k,) in ``[0, n)`` (the caller guarantees the
    range): one counting sort (scipy's COO-to-CSR kernel), numpy's stable sort without the kernel."""
    k = len(key)
    if _coo_tocsr is None or k == 0:
        return np.argsort(key, kind="stable").astype(np.int64)
    zeros, out = np.zeros(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    _coo_tocsr(n, 1, k, np.asarray(key, dtype=np.int64), zeros, np.arange(k, dtype=np.int64),
               np.empty(n + 1, dtype=np.int64), zeros, out)  # (zeros copied onto zeros: one array for both)
    return out


@functools.cache
def _triu(k: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(k)``, read-only, made once per ``k`` (rows hold a few distinct numbers of entries)."""
    p, q = np.triu_indices(k)
    p.flags.writeable = q.flags.writeable = False
    return p, q


class NormalEquations:
    """``JᵀJ`` and ``Jᵀr`` over a subset of columns for Jacobians that keep one sparsity pattern.

    The pattern of ``J`` (any scipy sparse format) is analysed once: every pair of entries in a row that
    meets in ``JᵀJ`` gets its slot in a fixed CSC structure of the result (the diagonal always included).
    Each call then costs two weighted ``bincount``s instead of a sparse matrix product, a column slice and
    format conversions. A new pattern (another residual block) is analysed again, so callers need not care.

    Parameters
    ----------
    free : (f,) int64 — the columns of ``J`` that are unknowns (others are held fixed)
    n_cols : int — number of columns of ``J``
    """

    def __init__(self, free: np.ndarray, n_cols: int) -> None:
        self.free = np.asarray(free, dtype=np.int64)
        self.colmap = np.full(n_cols, -1, dtype=np.int64)
        self.colmap[self.free] = np.arange(len(self.free))
        self._row: np.ndarray | None = None
        self._col: np.ndarray | None = None

    def _analyse(self, row: np.ndarray, col: np.ndarray, m: int, full: bool = True, keep: bool = True) -> None:
        """The fixed structure of ``JᵀJ`` for entries at ``(row, col)``. ``full``: also the index arrays of
        every pair (``ia``, ``ib``, ``pos``, both triangles; the dense and banded solvers use them); without it
        only the pairs on or above the diagonal are formed, which halves the analysis. ``keep``: remember the
        pattern, which :meth:`assemble` compares its Jacobians with (a caller that never assembles skips the
        copies)."""
        nf = len(self.free)
        cmap = self.colmap[col]  # the free column of every entry (−1: held fixed)
        if not full:
            a, b = self._upper_pairs(row, cmap, m)
            self._upper_structure(a, b, cmap[a], cmap[b], nf)
            gc = cmap
            self.gsel = np.flatnonzero(gc >= 0)
            self.gcol = gc[self.gsel]
            if keep:
                self._row, self._col = row.copy(), col.copy()
            return
        order = np.argsort(row, kind="stable")
        counts = np.bincount(row, minlength=m)
        starts = np.concatenate([[0], np.cumsum(counts)])
        ia: list[np.ndarray] = []
        ib: list[np.ndarray] = []
        ja: list[np.ndarray] = []
        jb: list[np.ndarray] = []
        for k in np.unique(counts[counts > 0]):
            rs = np.flatnonzero(counts == k)
            E = order[starts[rs][:, None] + np.arange(k)]  # (rows, k) entry ids of the rows of length k
            CE = cmap[E]  # and their free columns: gathered per entry, not per pair
            p, q = np.repeat(np.arange(k), k), np.tile(np.arange(k), k)
            # only the pairs of two free columns, in the row-major order of (row, pair) that filtering every pair
            # afterwards kept: each array gathered once at its kept pairs (half of the optimize loop's pairs
            # meet a held column)
            free_e = CE >= 0
            kept = np.flatnonzero(free_e[:, p] & free_e[:, q])
            r_k, s_k = np.divmod(kept, len(p))
            fp, fq = r_k * k + p[s_k], r_k * k + q[s_k]  # flat positions in the (rows, k) arrays
            del kept, r_k, s_k, free_e
            for out, X, at in ((ia, E, fp), (ib, E, fq), (ja, CE, fp), (jb, CE, fq)):
                out.append(X.ravel()[at])
        e0 = np.zeros(0, dtype=np.int64)

        def joined(parts: list[np.ndarray]) -> np.ndarray:  # the parts freed at once (the peak memory at scale)
            out = np.concatenate(parts) if parts else e0
            parts.clear()
            return out

        a, b, ca, cb = joined(ia), joined(ib), joined(ja), joined(jb)
        diag = np.arange(nf, dtype=np.int64) * (nf + 1)
        self.ia, self.ib = a, b
        key = np.concatenate([cb * nf + ca, diag])
        uniq, inv = sorted_unique(key, return_inverse=True)
        self.pos = inv[: len(self.ia)]
        self.diagpos = inv[len(self.ia):]
        # JᵀJ is symmetric: only the pairs on or above the diagonal are summed, the slots below copy their
        # mirror (the same products in the same row order, so the values are those of the full sum)
        upper = ca <= cb
        self.ia_u, self.ib_u, self.pos_u = self.ia[upper], self.ib[upper], self.pos[upper]
        srow, scol = uniq % nf, uniq // nf
        self.src = np.where(srow <= scol, np.arange(len(uniq)), np.searchsorted(uniq, srow * nf + scol))
        self.n_upper = len(uniq)
        self.nnz = len(uniq)
        self.indices = (uniq % nf).astype(np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(uniq // nf, minlength=nf))]).astype(np.int32)
        gc = cmap
        self.gsel = np.flatnonzero(gc >= 0)
        self.gcol = gc[self.gsel]
        if keep:
            self._row, self._col = row.copy(), col.copy()

    @staticmethod
    def _upper_pairs(row: np.ndarray, cmap: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
        """The pairs ``p ≤ q`` of entries of one row of ``J`` whose columns are both free (``cmap`` ≥ 0), as two
        entry-index arrays, in the order that summing every row's pairs by row length makes: rows of fewer
        entries first (ties by row), each row's pairs ``(p, q)`` lexicographically by the entries' order.

        Only the free entries are paired (the optimize loop's rows hold as many entries of columns held fixed
        as of free ones): one counting sort by the rows' rank in that order gives every row's free entries; the
        rows grouped by their count of free entries give their pairs, each row's written at its place in the
        order above (the order the normal equations' sums are made in, so the sums are the same bit for bit)."""
        e0 = np.zeros(0, dtype=np.int64)
        if not len(row):
            return e0, e0
        counts = np.bincount(row, minlength=m)
        m = len(counts)  # (rows beyond ``m``, should a caller count fewer, take their own ranks)
        rorder = _counting_order(counts, int(counts.max()) + 1)  # the rows by their length, stably
        rank = np.empty(m, dtype=np.int64)
        rank[rorder] = np.arange(m, dtype=np.int64)
        fe = np.flatnonzero(cmap >= 0)
        rf = rank[row[fe]]
        E = fe[_counting_order(rf, m)]  # the free entries by the rows' rank, in their own order within a row
        kr = np.bincount(rf, minlength=m)  # free entries of the row of every rank
        starts = np.cumsum(kr) - kr
        npairs = kr * (kr + 1) // 2
        total = int(npairs.sum())
        at = np.cumsum(npairs) - npairs  # the first pair of every rank's row in the result
        a, b = np.empty(total, dtype=np.int64), np.empty(total, dtype=np.int64)
        for k in np.flatnonzero(np.bincount(kr)[1:]) + 1:
            rs = np.flatnonzero(kr == k)  # the ranks of the rows of k free entries, ascending
            EE = E[starts[rs][:, None] + np.arange(k)]
            p, q = _triu(int(k))
            dest = (at[rs][:, None] + np.arange(len(p))).ravel()  # each row's pairs at its place in the order
            a[dest] = EE[:, p].ravel()
            b[dest] = EE[:, q].ravel()
        return a, b

    def _upper_structure(self, a: np.ndarray, b: np.ndarray, ca: np.ndarray, cb: np.ndarray, nf: int) -> None:
        """The slots of the pairs ``(a, b)`` of entries in free columns ``(ca, cb)`` on or above the diagonal of
        the CSC structure of ``JᵀJ`` (both triangles stored, every slot reading its upper twin)."""
        # each pair oriented to the upper triangle (row ≤ column): the product is the same
        # a column twice in one row (p < q, the same column) meets itself twice in the full product
        twice = (ca == cb) & (a != b)
        if twice.any():
            a, b, ca, cb = (np.concatenate([x, x[twice]]) for x in (a, b, ca, cb))
        self.ia_u, self.ib_u = a, b
        # the distinct slots (column hi, row lo) in CSC order, by two counting sorts instead of a sort of
        # the pairs' keys (:func:`lex_order`; the same slots and the same inverse as ``sorted_unique``); the
        # pairs' (lo, hi) written into the sort's keys in place, the diagonal's slots after them
        k = len(a)
        H, L = np.empty(k + nf, dtype=np.int64), np.empty(k + nf, dtype=np.int64)
        np.minimum(ca, cb, out=L[:k])
        np.maximum(ca, cb, out=H[:k])
        H[k:] = L[k:] = np.arange(nf, dtype=np.int64)
        perm = lex_order(H, L, nf)
        sh, sl = H[perm], L[perm]
        first = np.ones(len(perm), dtype=bool)
        np.not_equal(sh[1:], sh[:-1], out=first[1:])
        first[1:] |= sl[1:] != sl[:-1]
        rank = np.cumsum(first)
        rank -= 1
        inv_u = np.empty(len(perm), dtype=np.int64)
        inv_u[perm] = rank
        self.pos_u = inv_u[:k]
        ucol, urow = sh[first], sl[first]
        off = np.flatnonzero(urow != ucol)
        # the full structure in CSC order; every slot reads the sum of its upper twin. Column c holds its upper
        # slots (rows ≤ c, in order, the diagonal last) and then the mirrors of the upper slots in row c (rows
        # > c: their columns, in order), which one stable counting sort of the off-diagonal slots by row finds
        n_up = np.bincount(ucol, minlength=nf)
        by_row = off[_counting_order(urow[off], nf)]
        n_lo = np.bincount(urow[off], minlength=nf)
        ptr = np.zeros(nf + 1, dtype=np.int64)
        np.cumsum(n_up + n_lo, out=ptr[1:])
        up_start = np.cumsum(n_up) - n_up  # the first upper slot of every column
        lo_start = np.cumsum(n_lo) - n_lo  # the first of every row's slots in ``by_row``
        at_up = np.arange(len(ucol), dtype=np.int64) + (ptr[:-1] - up_start)[ucol]
        lrow = urow[by_row]
        at_lo = np.arange(len(by_row), dtype=np.int64) + (ptr[:-1] + n_up - lo_start)[lrow]
        self.nnz = int(ptr[-1])
        self.src = np.empty(self.nnz, dtype=np.int64)
        self.src[at_up] = np.arange(len(ucol), dtype=np.int64)
        self.src[at_lo] = by_row
        indices = np.empty(self.nnz, dtype=np.int32)
        indices[at_up] = urow
        indices[at_lo] = ucol[by_row]
        self.indices = indices
        self.diagpos = ptr[:-1] + n_up - 1  # one diagonal slot per column (its last upper one), in column order
        self.n_upper = len(ucol)
        self.indptr = ptr.astype(np.int32)

    def assemble(self, J: sp.spmatrix, r: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
        """(f, f) CSC ``JᵀJ`` and (f,) ``Jᵀr`` over the free columns."""
        C = J if isinstance(J, sp.coo_matrix) else sp.coo_matrix(J)
        row, col, v = C.row, C.col, C.data
        if (self._row is None or self._col is None or len(row) != len(self._row)
                or not np.array_equal(row, self._row) or not np.array_equal(col, self._col)):
            self._analyse(row.astype(np.int64), col.astype(np.int64), C.shape[0])
        nf = len(self.free)
        data = np.bincount(self.pos_u, weights=v[self.ia_u] * v[self.ib_u], minlength=self.n_upper)[self.src]
        H = sp.csc_matrix((data, self.indices, self.indptr), shape=(nf, nf))
        g = np.bincount(self.gcol, weights=v[self.gsel] * r[row[self.gsel]], minlength=nf)
        return H, g


try:
    from scipy.sparse._sparsetools import csc_matvec as _csc_matvec
except ImportError:  # a scipy that moved its kernels: the public product
    _csc_matvec = None


class DampedNormal:
    """The damped normal equations ``(JᵀJ + diag(shift)) x = b`` of a Jacobian in two blocks, as an operator.

    The first block keeps one sparsity pattern ``(rows, cols)`` for the whole optimization (shape, pleat and
    anchor terms): its ``JᵀJ`` is the data vector of a fixed CSC structure, assembled by the symbolic product of
    :class:`NormalEquations` (analysed once). The second block (barrier, collapse and seam rows) changes its
    rows from step to step and is usually small: it enters products and the diagonal from its COO triplets,
    and is multiplied out only when a factorization is made. No sparse matrix is constructed per round.

    Parameters
    ----------
    free : (f,) int64 — the columns that are unknowns
    n_cols : int — columns of ``J``
    rows, cols : (k,) int64 — positions of the fixed block's entries (rows ``0 … m − 1``)
    m : int — rows of the fixed block
    """

    def __init__(self, free: np.ndarray, n_cols: int, rows: np.ndarray, cols: np.ndarray, m: int) -> None:
        self.ne = NormalEquations(free, n_cols)
        self.rows = np.asarray(rows, dtype=np.int64)
        self.ne._analyse(self.rows, np.asarray(cols, dtype=np.int64), m, full=False, keep=False)
        self.nf = len(self.ne.free)
        self.grow = self.rows[self.ne.gsel]  # the row of every entry that enters ``Jᵀr``
        # the fixed block's JᵀJ on the structure ``ne.indices``, ``ne.indptr``
        self.data: np.ndarray = np.zeros(self.ne.nnz)
        self._empty = np.zeros(0, dtype=np.int64)
        self.br = self.bc = self._empty
        self.bv = np.zeros(0)
        self.mb = 0

    def load(self, v: np.ndarray, r: np.ndarray, brows: np.ndarray, bcols: np.ndarray, bvals: np.ndarray,
             rb: np.ndarray, distinct: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Take the fixed block's entries ``v`` (k,) with residuals ``r`` (m,) and the variable block's
        triplets with residuals ``rb``; returns ``g = Jᵀr`` (f,) and ``diag(JᵀJ)`` (f,) over the free columns.
        ``distinct``: the caller knows that no (row, column) pair of the variable block comes twice."""
        ne, nf = self.ne, self.nf
        data = np.bincount(ne.pos_u, weights=v[ne.ia_u] * v[ne.ib_u], minlength=ne.n_upper)[ne.src]
        self.data = data
        g = np.bincount(ne.gcol, weights=v[ne.gsel] * r[self.grow], minlength=nf)
        D = data[ne.diagpos]
        cm = ne.colmap[bcols]
        sel = cm >= 0
        self.br, self.bc, self.bv, self.mb = brows[sel], cm[sel], bvals[sel], len(rb)
        if len(self.bv):
            g = g + np.bincount(self.bc, weights=self.bv * rb[self.br], minlength=nf)
            # diag(JᵀJ): per column the sum over rows of (the row's entries in that column)², duplicates summed
            if distinct:
                D = D + np.bincount(self.bc, weights=self.bv * self.bv, minlength=nf)
            else:
                key = self.br * nf + self.bc
                uniq, inv = sorted_unique(key, return_inverse=True)
                sums = np.bincount(inv.ravel(), weights=self.bv)
                D = D + np.bincount(uniq % nf, weights=sums * sums, minlength=nf)
        return g, D

    def matvec(self, p: np.ndarray) -> np.ndarray:
        """``JᵀJ p`` over the free columns (f,)."""
        out = np.zeros(self.nf)
        if _csc_matvec is not None:  # scipy's kernel without the operator's checks (a third of a small product)
            _csc_matvec(self.nf, self.nf, self.ne.indptr, self.ne.indices, self.data, p, out)
        else:
            out = self.H @ p
        if len(self.bv):
            q = np.bincount(self.br, weights=self.bv * p[self.bc], minlength=self.mb)
            out += np.bincount(self.bc, weights=self.bv * q[self.br], minlength=self.nf)
        return out

    @property
    def H(self) -> sp.csc_matrix:
        """The fixed block's ``JᵀJ`` (f, f) CSC of the last :meth:`load` (made when asked: the loop uses its data
        vector alone)."""
        return sp.csc_matrix((self.data, self.ne.indices, self.ne.indptr), shape=(self.nf, self.nf))

    def solve(self, solver: ReusedFactorSolver, shift: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``(JᵀJ + diag(shift))⁻¹ b`` by ``solver`` (after :meth:`load`)."""
        def damped(p: np.ndarray) -> np.ndarray:  # the product's own array takes the shift (one temporary fewer)
            out = self.matvec(p)
            out += shift * p
            return out

        return solver.solve_operator(damped, lambda: self.matrix(shift), b, self.ne.free)

    def matrix(self, shift: np.ndarray) -> sp.csc_matrix:
        """``JᵀJ + diag(shift)`` (f, f) CSC, canonical (for a factorization)."""
        data = self.data.copy()
        data[self.ne.diagpos] += shift
        A = sp.csc_matrix((data, self.ne.indices, self.ne.indptr), shape=(self.nf, self.nf))
        if len(self.bv):
            Jb = sp.csc_matrix((self.bv, (self.br, self.bc)), shape=(self.mb, self.nf))
            A = (A + (Jb.T @ Jb)).tocsc()
            A.sum_duplicates()
        return A


def _pcg(A: sp.spmatrix | Callable[[np.ndarray], np.ndarray], b: np.ndarray,
         precond: Callable[[np.ndarray], np.ndarray], rtol: float, maxiter: int,
         hopeless: float = 0.0) -> tuple[np.ndarray, int, bool]:
    """Preconditioned conjugate gradients from zero; returns (x, iterations, converged). ``A``: a matrix or
    the function ``p ↦ A p``.

    ``hopeless`` > 0: give up (not converged) after an iteration ``k ≥ 2`` whose relative residual ``ρ_k``
    exceeds ``(hopeless · rtol)^(k / maxiter)``: at the mean rate of reduction of its first ``k`` iterations
    the run would still be ``hopeless`` times above its tolerance after ``maxiter`` (:data:`HOPELESS`).

    Written out (rather than ``scipy.sparse.linalg.cg``) to keep the per-iteration overhead to the two
    products that matter. Dot products go to BLAS: the optimize loop runs with one BLAS thread
    (``geometry.threads.serial_blas``), where they cost a fraction of a ``np.sum`` of the product.
    """
    x = np.zeros_like(b)
    r = b.copy()
    bn = float(np.sqrt(np.dot(b, b)))
    if bn == 0.0:
        return x, 0, True
    z = precond(r)
    p = z.copy()
    rz = float(np.dot(r, z))
    # the residual above which each iteration gives up (none at the first, nor without ``hopeless``)
    give_up = (bn * (hopeless * rtol) ** (np.arange(maxiter + 1) / maxiter) if hopeless > 0.0 and maxiter > 0
               else np.full(maxiter + 1, np.inf)).tolist()
    give_up[:2] = [np.inf] * min(2, len(give_up))
    for it in range(1, maxiter + 1):
        Ap = A(p) if callable(A) else A @ p
        pAp = float(np.dot(p, Ap))
        if not pAp > 0.0:
            return x, it, False
        alpha = rz / pAp
        x += alpha * p
        Ap *= alpha  # in place: the same products and sums as ``r -= alpha * Ap``, one temporary fewer
        r -= Ap
        rn = float(np.sqrt(np.dot(r, r)))
        if rn <= rtol * bn:
            return x, it, True
        if rn > give_up[it]:
            return x, it, False
        z = precond(r)
        rz_new = float(np.dot(r, z))
        p *= rz_new / rz  # ``p = z + β p`` in place (the same rounding: one product, one sum per entry)
        p += z
        rz = rz_new
    return x, maxiter, False


@functools.cache
def cholmod_available() -> bool:
    """Whether ``cholespy`` (CHOLMOD) imports (asked once, when a factorization first needs to know).

    Without it 'auto' factorizations use the nested-dissection order of the unknowns' points when they are
    known: SuperLU's own orders (MMD, COLAMD) give it more fill and a slower factorization."""
    try:
        import cholespy  # noqa: F401
    except ImportError:
        return False
    return True


# 'auto' factorizes the systems of at least this many unknowns in the nested-dissection order of their
# points (when it has them), smaller ones by CHOLMOD: in that order the optimize loop of 3,000 lines (17.6K
# unknowns) costs a little more (3.35 against 3.11 CPU s), of 10,000 lines (59K) less (14.8 against 17.0), of
# 20,000 (119K) less (37.7 against 44.7), run side by side beside other jobs (``bench/scaling.py --lines
# 3000,10000,20000 --method nd|auto|cholmod``)
ND_MIN_UNKNOWNS = 50_000

# Factors in nested-dissection order are made in single precision (``ReusedFactorSolver(single=)``): they
# only precondition CG. On the 119K-unknown normal equations of 20,000 lines a factorization took 1.25 CPU s
# against 2.20 and a solve 0.073 against 0.084 (``python bench/scaling.py --factor 20000``), the whole loop 23.6
# against 25.4 CPU s and 910 against 1,100 MB (medians of four alternating runs of ``python bench/scaling.py
# --lines 20000`` and ``--lines 20000 --nd-double``, one core to itself, the other busy with one job).
ND_SINGLE = True

# The system a new single-precision factor was made for is solved by CG preconditioned with it to this
# relative residual (a double-precision factor solves it exactly; the later systems go to ``rtol``).
FIRST_RTOL = 1e-8
FIRST_MAX_CG = 10  # the iterations it may take: about four at 20,000 lines (``bench/scaling.py --lines 20000``
# with and without ``--nd-double``: 147 CG iterations against 132 over the same 4 factorizations)

# A CG run preconditioned with the last factor gives up as soon as its mean rate of reduction would leave it
# this many times above its tolerance after its cap (``_pcg(hopeless=)``): it would most likely fail, and the
# system is then factorized at once instead of after the cap's iterations. CG preconditioned with a factor
# of a nearby matrix converges faster as it goes on (the rate is a pessimistic guess); over 36 design cases
# (the reference cases and 8 patterns on 4 built-in surfaces at 300 lines), 3 gives up 104 of the 168 runs
# that failed, 352 of their 1,008 iterations sooner, and none that would have converged (2: 4 of them;
# ``python bench/optimize_factor.py --cg``)
HOPELESS = 3.0

# 'auto' factorizes systems of at most this many unknowns by banded Cholesky (:class:`BandFactor`) when their
# bandwidth ``w`` keeps ``n · w²`` below ``SMALL_BAND_WORK`` multiply-adds. CHOLMOD (``cholespy``) analyses the
# matrix anew for every factorization, and at this size that costs more than the band's arithmetic; its
# solves are a little faster (``python bench/optimize_case.py --factor`` prints both on a design case)
SMALL_BAND_MAX = 6000
SMALL_BAND_WORK = 1e8
# the kept band order is chosen again (reverse Cuthill–McKee of the new matrix, the narrower of the two kept)
# once its band has grown wider than this many times its width when it was chosen: the barrier's rows couple
# vertices that the start layout's order placed far apart, and a factorization costs n · w²
BAND_REGROW = 1.5


class ReusedFactorSolver:
    """Solve a sequence of SPD systems whose matrices change slowly (Gauss–Newton steps).

    Each system is solved by conjugate gradients preconditioned with the last sparse factorization, to a
    relative residual ``rtol`` (an inexact Gauss–Newton step: the step is accepted or rejected by the
    caller's cost test anyway); a new factorization is made only when CG needs more than ``max_cg``
    iterations, or as soon as its rate of reduction says it would (``hopeless``). ``factorizations``,
    ``solves`` and ``cg_iterations`` count the work.

    On large systems a factorization costs far more preconditioned CG iterations than ``max_cg`` (the first
    Gauss–Newton system of the optimize loop: 17.6K unknowns 0.26 s against 0.006 s per triangular solve,
    119K unknowns 10.9 s against 0.044 s; ``python bench/scaling.py --factor N``), so CG may go on for up to
    ``n / per_iteration`` iterations on ``n`` unknowns before a new factorization is made: about a quarter of a
    factorization's cost at both sizes. A count, not a clock, so that the steps (and the results) do not
    depend on the machine's load.

    ``method``: 'auto' ('nd' for systems of at least ``ND_MIN_UNKNOWNS`` unknowns when ``points`` are
    given, and for all of them when ``cholespy`` does not import; banded Cholesky for systems of at most
    ``SMALL_BAND_MAX`` unknowns whose band is narrow, ``n · w² ≤ SMALL_BAND_WORK``; otherwise CHOLMOD through
    ``cholespy`` when it imports and finds the matrix positive definite, SuperLU if not), 'cholmod',
    'superlu' (SuperLU's MMD order), 'band' (:class:`BandFactor` in a reverse Cuthill–McKee order kept
    while it stays narrow, whatever the width; 'auto' if the matrix is not positive definite) or 'nd'
    (SuperLU in the geometric nested-dissection order of the unknowns' points, :mod:`.ordering`; computed
    once per sparsity pattern). ``points`` (p, 2|3): the positions of the points
    whose unknowns are the columns ``block·i … block·i + block − 1`` of ``z`` (the fabric points, x and y);
    columns beyond them are ordered last. ``cholespy`` orders by METIS nested dissection and factors
    simplicially: its solves are 1.4–7× faster than SuperLU's, its factorizations slower. A factor in
    nested-dissection order is therefore kept for fewer CG iterations (``n / nd_per_iteration``): on the
    119K-unknown normal equations of 20,000 lines the loop then makes 4 factorizations and 132 CG
    iterations instead of 2 and 389 with double-precision factors, 147 CG iterations with the default
    single-precision ones (``python bench/scaling.py --factor 20000`` prints the costs of one
    factorization and one solve of each method, ``--lines 20000 --method nd|cholmod`` the loop's totals).
    ``single`` (default ``ND_SINGLE``): make the nested-dissection factors in single precision; the system
    a new one is made for is then solved by CG to ``min(FIRST_RTOL, rtol)`` instead of exactly.
    ``hopeless`` (default ``HOPELESS``; 0: never): a CG run with the last factor whose mean rate of reduction
    would leave it that many times above ``rtol`` at its cap is given up at once and the system factorized
    (``failed_cg`` counts the runs that did not converge, ``given_up`` those of them given up early).
    """

    def __init__(self, max_cg: int = 6, rtol: float = 1e-2, method: str = "auto", per_iteration: int = 2500,
                 points: np.ndarray | None = None, block: int = 2, nd_per_iteration: int = 12000,
                 single: bool | None = None, hopeless: float | None = None) -> None:
        if method not in self.METHODS:
            raise ValueError(f"Unknown factorization method {method!r}; choose one of {', '.join(self.METHODS)}.")
        if method == "nd" and points is None:
            raise ValueError("method 'nd' orders by the unknowns' positions: pass points (p, 2|3).")
        self.max_cg = max_cg
        self.rtol = rtol
        self.method = method
        self.per_iteration = per_iteration
        self.nd_per_iteration = nd_per_iteration
        self.single = ND_SINGLE if single is None else bool(single)
        self.points = None if points is None else np.array(points, dtype=np.float64)
        self.block = block
        self.lu: Any = None
        self.factorizations = 0
        self.solves = 0
        self.cg_iterations = 0
        self.failed_cg = 0  # CG runs with the last factor that did not converge (the system then factorized)
        self.given_up = 0  # of them, those given up before their cap (``hopeless``)
        self.hopeless = HOPELESS if hopeless is None else float(hopeless)
        self.order_s = 0.0  # CPU seconds spent on orderings
        self.orderings = 0  # orderings computed (nested dissection, banded)
        self._order: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._band_perm: np.ndarray | None = None  # the banded factors' order (kept while it stays narrow)
        self._band_width = 0  # the band's width in that order when it was chosen
        self._band_off = -1  # the size of systems found too wide for a band (not tried again)
        # the structure (indptr, indices) of the last banded factorization and its band map in the kept order
        self._band_kept: tuple[np.ndarray, np.ndarray, BandedCholesky] | None = None

    METHODS = ("auto", "cholmod", "superlu", "nd", "band")

    def _nd_order(self, A: sp.csc_matrix, columns: np.ndarray | None) -> np.ndarray:
        """The nested-dissection order of ``A``'s unknowns (kept while the pattern and columns stay)."""
        cols = np.arange(A.shape[0]) if columns is None else np.asarray(columns, dtype=np.int64)
        o = self._order
        if (o is not None and len(o[0]) == len(A.indptr) and np.array_equal(o[0], A.indptr)
                and np.array_equal(o[1], A.indices) and np.array_equal(o[2], cols)):
            return o[3]
        assert self.points is not None
        c0 = time.process_time()
        perm = matrix_order(A, self.points, cols // self.block)
        self.order_s += time.process_time() - c0
        self.orderings += 1
        self._order = (A.indptr.copy(), A.indices.copy(), cols.copy(), perm)
        return perm

    def _factor(self, A: sp.csc_matrix, columns: np.ndarray | None = None) -> Any:
        """A factorization of ``A`` by ``method``; ``columns`` (f,): the unknowns' columns of ``z`` (their
        points are ``points[columns // block]``), for the nested-dissection order."""
        method = self.method
        if method == "auto" and self.points is not None and (A.shape[0] >= ND_MIN_UNKNOWNS
                                                             or not cholmod_available()):
            method = "nd"
        if method == "nd" and self.points is not None and A.shape[0] > 0:
            A = sp.csc_matrix(A)
            A.sum_duplicates()
            A.sort_indices()
            try:
                return PermutedFactor(A, self._nd_order(A, columns), single=self.single)
            except RuntimeError:  # singular: SuperLU's own order and its pivoting fallback
                pass
        if method == "band" or (method == "auto" and 0 < A.shape[0] <= SMALL_BAND_MAX
                                and A.shape[0] != self._band_off):
            band = self._band_factor(A, limit=np.inf if method == "band" else SMALL_BAND_WORK)
            if band is not None:
                return band
            if method == "band":
                method = "auto"
        if method in ("auto", "cholmod"):
            from .arap import _CholmodFactor  # arap imports this module

            try:
                return _CholmodFactor(A)
            except (ImportError, ValueError):
                if method == "cholmod":
                    raise
        return spd_factor(A)

    def _band_factor(self, A: sp.csc_matrix, limit: float) -> BandFactor | None:
        """A banded Cholesky factor of ``A`` in the kept order, or in a new reverse Cuthill–McKee order when the
        kept one is missing, gives ``n · w²`` above ``limit`` or a band more than ``BAND_REGROW`` times as wide
        as when it was chosen (the narrower of the two orders is kept then); None when no order is narrow
        enough (systems of this size are then not tried again) or ``A`` is not positive definite (they are:
        the next matrix may be). Reverse Cuthill–McKee alone, not :func:`_band_order`'s search for a
        narrower one: on the optimize loop's systems that search costs several times the order and narrows
        the band by 0–11 % (``python bench/optimize_case.py --factor`` prints both widths)."""
        A = sp.csc_matrix(A)
        A.sum_duplicates()
        A.sort_indices()
        n = A.shape[0]
        kb = self._band_kept
        if (kb is not None and kb[2].perm is self._band_perm and len(kb[0]) == len(A.indptr)
                and len(kb[1]) == len(A.indices) and np.array_equal(kb[0], A.indptr)
                and np.array_equal(kb[1], A.indices) and n * float(kb[2].width) ** 2 <= limit):
            return kb[2].factor(A.data)  # the structure of the last factorization: its band map again
        col = np.repeat(np.arange(n), np.diff(A.indptr))
        bands: list[BandedCholesky] = []
        if self._band_perm is not None and len(self._band_perm) == n:
            kept = BandedCholesky.in_order(A.indices, n, self._band_perm, col, limit)
            if kept is not None and kept.width <= BAND_REGROW * max(self._band_width, 1):
                self._band_kept = (A.indptr.copy(), A.indices.copy(), kept)
                return kept.factor(A.data)
            bands += [kept] if kept is not None else []
        c0 = time.process_time()
        perm = _rcm_order(A)
        self.order_s += time.process_time() - c0
        self.orderings += 1
        fresh = BandedCholesky.in_order(A.indices, n, perm, col, limit)
        bands += [fresh] if fresh is not None else []
        if not bands:
            self._band_off = n
            return None
        band = min(bands, key=lambda b: b.width)  # the kept order on a tie: its width is the new reference
        self._band_perm, self._band_width = band.perm, band.width
        self._band_kept = (A.indptr.copy(), A.indices.copy(), band)
        return band.factor(A.data)

    def solve(self, A: sp.spmatrix, b: np.ndarray) -> np.ndarray:
        A = sp.csc_matrix(A)
        return self.solve_operator(lambda p: A @ p, lambda: A, b)

    def solve_operator(self, matvec: Callable[[np.ndarray], np.ndarray], matrix: Callable[[], sp.csc_matrix],
                       b: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
        """Solve ``A x = b`` given ``matvec(p) = A p``; ``matrix()`` builds ``A`` (CSC) only when a new
        factorization is needed; ``columns``: as in :meth:`_factor`."""
        self.solves += 1
        if self.lu is not None and self.lu.shape[0] == len(b):
            lu = self.lu
            per = self.nd_per_iteration if isinstance(lu, PermutedFactor) else self.per_iteration
            cap = max(self.max_cg, min(200, len(b) // max(per, 1)))
            x, its, ok = _pcg(matvec, b, lambda v: lu.solve(np.ascontiguousarray(v)), self.rtol, cap,
                              self.hopeless)
            self.cg_iterations += its
            if ok:
                return x
            self.failed_cg += 1
            self.given_up += its < cap
        A = matrix()
        lu_new = self._factor(A, columns)
        self.factorizations += 1
        if getattr(lu_new, "approximate", False):
            # a single-precision factor (relative error ~1e-4 on these systems): the system it was made for is
            # solved by CG preconditioned with it, to FIRST_RTOL (a few iterations), in place of the
            # exact solve of a double-precision factor; should CG not get there, the factor is remade in double
            x, its, ok = _pcg(matvec, b, lambda v: lu_new.solve(np.ascontiguousarray(v)),
                              min(FIRST_RTOL, self.rtol), FIRST_MAX_CG)
            self.cg_iterations += its
            if ok:
                self.lu = lu_new
                return x
            lu_new = PermutedFactor(A, lu_new.perm)
            self.factorizations += 1
        self.lu = lu_new
        return lu_new.solve(np.ascontiguousarray(b))


# Normal equations of at most this many unknowns are solved dense (Cholesky): below it a sparse factorization
# costs more in setup than the dense one in arithmetic (measured on the closing, bench/pattern_table.py).
DENSE_MAX = 300


# A sparse symmetric system whose bandwidth ``w`` (in the order of ``_band_order``) keeps ``n · w²`` below this many
# multiply-adds is solved by banded Cholesky (LAPACK ``pbtrf``) instead of sparse LU: on radial and
# letter-shaped full patterns SuperLU's ordering and set-up per call cost more than the band's arithmetic
# (bench/closing_factor.py closes radial grids both ways).
BAND_MAX_WORK = 30_000_000


class BandedCholesky:
    """Banded Cholesky of a symmetric matrix of one fixed sparsity structure, in a narrow-band order.

    The ordering, the bandwidth and the place of every stored entry in LAPACK's lower band storage are
    computed once; each :meth:`solve` scatters the values, factors and solves.

    Parameters
    ----------
    perm : (n,) int64 — new index ``i`` holds old unknown ``perm[i]``
    sel : (k,) int64 — entries of the CSC data vector on or below the diagonal in the new order
    flat : (k,) int64 — their flat positions in the (w + 1, n) band array
    width : int — bandwidth ``w``
    """

    def __init__(self, perm: np.ndarray, sel: np.ndarray, flat: np.ndarray, width: int) -> None:
        self.perm, self.sel, self.flat, self.width = perm, sel, flat, width
        self.n = len(perm)

    @classmethod
    def of(cls, indices: np.ndarray, indptr: np.ndarray, n: int,
           max_work: float | None = None) -> BandedCholesky | None:
        """The banded solver for a symmetric CSC structure, or None when ``n · w²`` exceeds ``max_work``
        (default ``BAND_MAX_WORK``) and sparse LU is the cheaper factorization."""
        limit = BAND_MAX_WORK if max_work is None else max_work
        if n == 0:
            return None
        indices = np.asarray(indices, dtype=np.int64)
        col = np.repeat(np.arange(n), np.diff(indptr))
        perm, width = _band_order(indices, np.asarray(indptr), col, n)
        if n * float(width) ** 2 > limit:
            return None
        return cls.in_order(indices, n, perm, col)

    @classmethod
    def in_order(cls, indices: np.ndarray, n: int, perm: np.ndarray, col: np.ndarray,
                 max_work: float = np.inf) -> BandedCholesky | None:
        """The banded solver for a symmetric CSC structure (row ``indices`` and column ``col`` of every
        stored entry) in the given order ``perm``, or None when ``n · w²`` exceeds ``max_work``."""
        inv = np.empty(n, dtype=np.int64)
        inv[perm] = np.arange(n)
        row, col = inv[indices], inv[col]
        sel = np.flatnonzero(row >= col)
        width = int((row[sel] - col[sel]).max(initial=0))
        if n * float(width) ** 2 > max_work:
            return None
        # LAPACK's lower band storage in Fortran order: entry (i, j), i >= j, at ab[i - j, j]
        return cls(np.asarray(perm, dtype=np.int64), sel, col[sel] * (width + 1) + (row[sel] - col[sel]), width)

    def factor(self, data: np.ndarray, shift: np.ndarray | None = None) -> BandFactor | None:
        """The factor of ``A + diag(shift)`` for ``A`` given by its CSC data vector (k,), or None when the
        matrix is not positive definite."""
        dpbtrf = _pbtrf_pbtrs()[0]
        flat = np.zeros((self.width + 1) * self.n)
        flat[self.flat] = data[self.sel]
        ab = flat.reshape(self.n, self.width + 1).T  # (w + 1, n), Fortran-ordered: LAPACK takes it as is
        if shift is not None:
            ab[0] += shift[self.perm]
        c, info = dpbtrf(ab, lower=1, overwrite_ab=1)
        return None if info != 0 else BandFactor(c, self.perm)

    def solve(self, data: np.ndarray, shift: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Solve ``(A + diag(shift)) x = b`` for ``A`` given by its CSC data vector (k,); raises
        ``np.linalg.LinAlgError`` when the matrix is not positive definite."""
        factor = self.factor(data, shift)
        if factor is None:
            raise np.linalg.LinAlgError("banded matrix not positive definite (pbtrf)")
        return factor.solve(b)


class BandFactor:
    """The banded Cholesky factor (LAPACK ``pbtrf``) of one symmetric positive definite matrix in a given
    order: ``solve(b)`` for (n,) or (n, c) ``b``, like the other factors of :class:`ReusedFactorSolver`.

    Parameters
    ----------
    c : (w + 1, n) float64 — the factor in LAPACK's lower band storage, in the order ``perm``
    perm : (n,) int64 — new index ``i`` holds old unknown ``perm[i]``
    """

    def __init__(self, c: np.ndarray, perm: np.ndarray) -> None:
        self.c, self.perm = c, perm
        self.n = len(perm)
        self.shape = (self.n, self.n)
        self.width = c.shape[0] - 1
        self._inv: np.ndarray | None = None

    @classmethod
    def of(cls, A: sp.csc_matrix, perm: np.ndarray, col: np.ndarray | None = None,
           limit: float = np.inf) -> BandFactor | None:
        """The factor of the canonical CSC matrix ``A`` (n, n) in the order ``perm`` (``col``: the column of
        every stored entry, when the caller has it); None when ``n · w²`` exceeds ``limit`` or ``A`` is not
        positive definite (:meth:`BandedCholesky.in_order`, :meth:`BandedCholesky.factor`)."""
        n = A.shape[0]
        if col is None:
            col = np.repeat(np.arange(n), np.diff(A.indptr))
        band = BandedCholesky.in_order(A.indices, n, perm, col, limit)
        return None if band is None else band.factor(A.data)

    def solve(self, b: np.ndarray) -> np.ndarray:
        dpbtrs = _pbtrf_pbtrs()[1]
        if self._inv is None:  # the inverse order, once: the result is gathered back instead of scattered
            self._inv = np.empty(self.n, dtype=np.int64)
            self._inv[self.perm] = np.arange(self.n)
        # the permuted copy is LAPACK's to overwrite (no second copy in the wrapper)
        x, info = dpbtrs(self.c, np.take(np.asarray(b, dtype=np.float64), self.perm, axis=0), lower=1,
                         overwrite_b=1)
        if info != 0:  # pragma: no cover - only for an illegal argument
            raise np.linalg.LinAlgError(f"banded solve failed (pbtrs info {info})")
        return np.take(x, self._inv, axis=0)


def _rcm_order(A: sp.csc_matrix) -> np.ndarray:
    """(n,) int64 — scipy's reverse Cuthill–McKee order of the symmetric structure of ``A``."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee

    n = A.shape[0]
    pattern = sp.csr_matrix((np.ones(len(A.indices)), A.indices, A.indptr), shape=(n, n))
    return np.asarray(reverse_cuthill_mckee(pattern, symmetric_mode=True), dtype=np.int64)


def _bandwidth(perm: np.ndarray, indices: np.ndarray, col: np.ndarray, n: int) -> int:
    inv = np.empty(n, dtype=np.int64)
    inv[perm] = np.arange(n)
    return int(np.max(np.abs(inv[indices] - inv[col]), initial=0))


def _band_order(indices: np.ndarray, indptr: np.ndarray, col: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """An order of narrow bandwidth for a symmetric structure: ``(perm (n,) int64, width)``.

    Reverse Cuthill–McKee (scipy's, started at a vertex of least degree), or a breadth-first order from a
    pseudo-peripheral vertex (George–Liu: repeated searches from a vertex of least degree in the last level,
    while the eccentricity grows), whichever is narrower. On the radial braid of the forward-design tool the
    second halves the bandwidth of the closing's normal equations (25 against 47), so each factorization
    costs about a third.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order, reverse_cuthill_mckee, shortest_path

    pattern = csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    perm = np.asarray(reverse_cuthill_mckee(pattern, symmetric_mode=True), dtype=np.int64)
    best = (_bandwidth(perm, indices, col, n), perm)
    degree = np.diff(indptr)
    start, ecc = int(np.argmin(degree)), -1
    for _ in range(6):
        order = breadth_first_order(pattern, start, directed=False, return_predecessors=False)
        if len(order) < n:  # several components: keep reverse Cuthill–McKee, which orders them all
            break
        depth = shortest_path(pattern, unweighted=True, indices=start)
        order = np.asarray(order, dtype=np.int64)
        w = _bandwidth(order, indices, col, n)
        if w < best[0]:
            best = (w, order)
        if int(depth.max()) <= ecc:
            break
        ecc = int(depth.max())
        last = np.flatnonzero(depth == depth.max())
        start = int(last[np.argmin(degree[last])])
    return best[1], best[0]


@functools.cache
def _pbtrf_pbtrs() -> tuple[Any, Any]:
    """LAPACK's banded Cholesky factorization and solve, imported once (not at import of this module)."""
    from scipy.linalg.lapack import dpbtrf, dpbtrs

    return dpbtrf, dpbtrs


@functools.cache
def _potrf_potrs() -> tuple[Any, Any]:
    """LAPACK's dense Cholesky factorization and solve, imported once (not at import of this module)."""
    from scipy.linalg.lapack import dpotrf, dpotrs

    return dpotrf, dpotrs


class _FixedNormal:
    """``JᵀJ`` and ``Jᵀr`` for one fixed COO structure ``(rows, cols)`` of ``J``, dense or in fixed CSC."""

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n: int) -> None:
        ne = NormalEquations(np.arange(n), n)
        ne._analyse(np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64), int(rows.max(initial=-1)) + 1)
        self.n, self.ne, self.rows = n, ne, np.asarray(rows, dtype=np.int64)
        self.grow = self.rows[ne.gsel]  # the row of every entry that enters ``Jᵀr``
        self.dense = n <= DENSE_MAX
        if self.dense:  # flat positions of every pair in the (n, n) matrix, both triangles
            c = np.asarray(cols, dtype=np.int64)
            self.flat = c[ne.ib] * n + c[ne.ia]
        self.band = None if self.dense else BandedCholesky.of(ne.indices, ne.indptr, n)
        if not self.dense:  # column of every stored entry: H @ x as one bincount (no sparse matrix per call)
            self.entry_col = np.repeat(np.arange(n), np.diff(ne.indptr))

    def assemble(self, vals: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(H, g): ``H`` the (n, n) dense array or the CSC data vector (nnz,), ``g`` (n,) = ``Jᵀr``."""
        ne = self.ne
        g = np.bincount(ne.gcol, weights=vals[ne.gsel] * r[self.grow], minlength=self.n)
        w = vals[ne.ia] * vals[ne.ib]
        if self.dense:
            return np.bincount(self.flat, weights=w, minlength=self.n * self.n).reshape(self.n, self.n), g
        return np.bincount(ne.pos, weights=w, minlength=ne.nnz), g

    def diagonal(self, H: np.ndarray) -> np.ndarray:
        return np.diagonal(H).copy() if self.dense else H[self.ne.diagpos]

    def matvec(self, H: np.ndarray, x: np.ndarray) -> np.ndarray:
        if self.dense:
            return H @ x
        return np.bincount(self.ne.indices, weights=H * x[self.entry_col], minlength=self.n)

    def solve_damped(self, H: np.ndarray, shift: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Solve ``(H + diag(shift)) x = b``; raises ``np.linalg.LinAlgError`` when it is not positive definite."""
        if self.dense:
            # LAPACK's potrf/potrs directly: what ``cho_factor``/``cho_solve`` call (bit for bit the same), without
            # their wrappers' checks, which cost more than the factorization of the closing's small systems
            dpotrf, dpotrs = _potrf_potrs()
            A = H.copy()
            diag = A.reshape(-1)[:: self.n + 1]  # a view of A's diagonal (A is a fresh contiguous copy)
            diag += shift
            c, info = dpotrf(A, lower=1, clean=0, overwrite_a=1)
            if info != 0:
                raise np.linalg.LinAlgError(f"the damped normal equations are not positive definite ({info})")
            x, info = dpotrs(c, b, lower=1)
            if info != 0:  # pragma: no cover - only for an illegal argument
                raise np.linalg.LinAlgError(f"potrs failed ({info})")
            return x
        if self.band is not None:
            return self.band.solve(H, shift, b)
        data = H.copy()
        data[self.ne.diagpos] += shift
        A = sp.csc_matrix((data, self.ne.indices, self.ne.indptr), shape=(self.n, self.n))
        try:
            return spd_factor(A).solve(np.ascontiguousarray(b))
        except RuntimeError as exc:
            raise np.linalg.LinAlgError(str(exc)) from exc


def levenberg_marquardt_fixed(
    fun: Callable[[np.ndarray], tuple[np.ndarray, Any]],
    z0: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    max_iterations: int = 200,
    ftol: float = 1e-30,
    gtol: float = 1e-15,
    xtol: float = 1e-15,
    stall_window: int = 25,
    stall_rtol: float = 1e-6,
    positive_floor: float = np.inf,
    positive_rtol: float = 1e-3,
    positive_window: int | None = None,
    normal: _FixedNormal | None = None,
    damping: float = 1e-4,
) -> LMResult:
    """Minimise ``0.5 |r(z)|²`` by Levenberg–Marquardt for a Jacobian of one fixed sparsity structure.

    ``fun(z)`` returns the residuals (m,) and the values (k,) of the Jacobian entries at ``(rows, cols)``
    (k,) — no sparse matrix object is built per step, which dominated the cost of small systems — or, instead
    of the values, a function of no arguments that returns them: it is called for the start and accepted steps
    only, so a refused trial step costs its residuals alone. The normal
    equations are assembled into a fixed structure (dense up to ``DENSE_MAX`` unknowns, solved by Cholesky;
    above, banded Cholesky when :class:`BandedCholesky` finds a narrow band, else sparse LU). The damping
    ``λ`` (Marquardt-scaled by ``diag(JᵀJ)``) is divided by 3 after an accepted step and multiplied by 4 after
    a refused one. (Nielsen's gain-ratio rule refused fewer steps but led the
    continuation of TWISTED_SQUARE into another local minimum at η = 0.8; the fixed factors keep the
    trajectories of the earlier sparse-matrix loop.) Stops when the cost or gradient is
    below tolerance, a step below ``xtol``, less than ``stall_rtol`` relative decrease over ``stall_window``
    iterations, or no decrease the model predicts. ``positive_floor``: a cost above which the solve also ends
    when it has fallen by less than ``positive_rtol`` (relative) over ``positive_window`` iterations (default
    ``stall_window``) — a positive minimum approached slowly, which the caller knows is far from zero (a
    cheaper verdict than creeping on to ``max_iterations``). ``normal``: the :class:`_FixedNormal` of
    ``(rows, cols)`` when the caller keeps one for repeated solves on the same structure. ``damping``: the
    initial ``λ`` (a start known to be near a solution converges in fewer steps from a smaller one).
    """
    z = np.array(z0, dtype=np.float64)
    if normal is None:
        normal = _FixedNormal(rows, cols, len(z))
    pwin = stall_window if positive_window is None else positive_window
    r, v = fun(z)
    if callable(v):
        v = v()
    cost = 0.5 * float(r @ r)
    lam = damping
    message = "maximum iterations reached"
    converged = False
    it = 0
    history: list[float] = []
    for it in range(1, max_iterations + 1):  # noqa: B007
        history.append(cost)
        if len(history) > stall_window:
            old = history[-stall_window - 1]
            if old - cost <= stall_rtol * old:
                message = "stalled: no progress over the last iterations"
                break
        if cost > positive_floor and len(history) > pwin:
            old = history[-pwin - 1]
            if old - cost <= positive_rtol * old:
                message = "stalled: a positive minimum approached slowly"
                break
        H, g = normal.assemble(v, r)
        if cost <= ftol or (float(np.abs(g).max()) if len(g) else 0.0) <= gtol:
            converged, message = True, "gradient or cost below tolerance"
            break
        D = normal.diagonal(H)
        D = np.maximum(D, 1e-12 * max(float(D.max(initial=0.0)), 1.0))
        accepted = False
        flat = False
        for _ in range(30):
            try:
                dz = -normal.solve_damped(H, lam * D, g)
            except np.linalg.LinAlgError:
                lam = min(lam * 10.0, 1e30)
                continue
            z_new = z + dz
            r_new, v_new = fun(z_new)
            cost_new = 0.5 * float(r_new @ r_new)
            if math.isfinite(cost_new) and cost_new < cost:
                step = math.sqrt(float(dz @ dz))  # np.linalg.norm's own formula, without its checks
                z = z_new
                r, v = r_new, (v_new() if callable(v_new) else v_new)
                rel = (cost - cost_new) / max(cost, 1e-300)
                cost = cost_new
                lam = max(lam / 3.0, 1e-15)
                accepted = True
                if step <= xtol * (1.0 + math.sqrt(float(z @ z))) or (rel < 1e-15 and cost < 1e-20):
                    converged, message = True, "step below tolerance"
                break
            # the decrease the model predicts, needed for a refused step only
            predicted = -float(g @ dz) - 0.5 * float(dz @ normal.matvec(H, dz))
            if predicted <= 1e-13 * cost:
                flat = True
                break
            lam = min(lam * 4.0, 1e30)
        if not accepted:
            converged = cost <= 1e-20
            message = "no further decrease" + (" (the model predicts none)" if flat else "")
            break
        if converged:
            break
    return LMResult(z=z, cost=cost, iterations=it, converged=converged, message=message)
