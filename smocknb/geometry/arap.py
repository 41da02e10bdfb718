"""As-rigid-as-possible deformation of a flat fabric mesh into 3D (Sorkine & Alexa 2007), per-face rotations.

Each triangle has its own rotation (local step: batched 3×3 SVD with reflection fix); the global step is
one cotangent Poisson system whose factorization is made once and reused. Seams are handled by merging
the vertices paired across a seam into one unknown: with per-face rotations, the rest shape of every
triangle is intrinsic, so the one-rings on both sides of a seam are transported by the seam rotation
automatically, in the local and in the global step (the seamless ARAP of Sec. 6).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .lsq import cholmod_available, spd_factor
from .threads import serial_blas


def subdivide(T: np.ndarray, *fields: np.ndarray, labels: np.ndarray | None = None, levels: int = 1,
              cells: bool = False):
    """Midpoint subdivision, ``levels`` times. Returns (T, fields..., labels): per-vertex arrays get the
    midpoints of their edges, per-face ``labels`` are inherited by the four children.

    ``cells=True`` appends (n,) int64: the coarse cell every vertex lies in — its own id for the n0 vertices
    of ``T``, ``n0 + e`` for coarse edge ``e`` (in the order of the first level's midpoints), ``n0 + e0 + f``
    inside coarse triangle ``f``. They order the factorization of the refined mesh's Laplacian
    (:func:`smocknb.geometry.ordering.subdivision_order_key`)."""
    T = np.asarray(T, dtype=np.int64)
    F = [np.asarray(f, dtype=np.float64) for f in fields]
    lab = None if labels is None else np.asarray(labels)
    n0 = len(F[0]) if F else (int(T.max()) + 1 if T.size else 0)
    t0 = len(T)
    cell = np.arange(n0, dtype=np.int64) if cells else None
    e0 = 0
    for level in range(levels):
        n = len(F[0]) if F else int(T.max()) + 1
        E = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        if cell is not None:
            key, first, inv = np.unique(E[:, 0] * n + E[:, 1], return_index=True, return_inverse=True)
        else:
            key, inv = np.unique(E[:, 0] * n + E[:, 1], return_inverse=True)  # one integer per edge: fast unique
        uk = np.stack([key // n, key % n], axis=1)
        if cell is not None:
            if level == 0:
                e0 = len(key)
                cell = np.concatenate([cell, n0 + np.arange(e0)])
            else:
                # the midpoint of (a, b) lies in the cell of both ends, in the edge of a coarse vertex and a
                # point of that edge, and otherwise inside the coarse triangle of any face holding the edge
                # (child k·t + f of face f: the coarse triangle of face i is i mod t0)
                ca, cb = cell[uk[:, 0]], cell[uk[:, 1]]
                mid = np.where(ca == cb, ca, np.where(np.minimum(ca, cb) < n0, np.maximum(ca, cb),
                                                      n0 + e0 + (first // 3) % t0))
                cell = np.concatenate([cell, mid])
        inv = inv.reshape(-1, 3) + n
        # (np.take along the first axis: a gather of whole rows, several times faster than f[idx] on (n, d))
        F = [np.concatenate([f, 0.5 * (np.take(f, uk[:, 0], axis=0) + np.take(f, uk[:, 1], axis=0))]) for f in F]
        a, b, c = T[:, 0], T[:, 1], T[:, 2]
        ab, bc, ca_ = inv[:, 0], inv[:, 1], inv[:, 2]
        T = np.concatenate([np.stack([a, ab, ca_], 1), np.stack([ab, b, bc], 1), np.stack([ca_, bc, c], 1),
                            np.stack([ab, bc, ca_], 1)])
        if lab is not None:
            lab = np.tile(lab, 4)
    return (T, *F, lab) if cell is None else (T, *F, lab, cell)


def cotangent_weights(P: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(t, 3) — half cotangent of the angle opposite each half-edge (k → k+1) of every triangle."""
    P = np.asarray(P, dtype=np.float64)
    if P.shape[1] == 3 and not np.any(P[:, 2]):
        P = P[:, :2]  # the zero z does not take part: gathers of two coordinates
    return _cotangents(_half_edges(P, np.asarray(T, dtype=np.int64)))


def _half_edges(P: np.ndarray, T: np.ndarray, width: int | None = None) -> np.ndarray:
    """(t, 3, d) half-edge vectors ``p_k − p_(k+1)`` of every triangle; with ``width`` > d, (t, 3, width) with
    zeros beyond the d coordinates of ``P`` (a flat mesh's z).

    One coordinate at a time: a gather of scalars from a contiguous column and one subtraction over all the
    half-edges, instead of a gather of the corners' rows and subtractions whose innermost axis holds the d
    coordinates (numpy's loops then run d elements at a time: several times slower at 25K triangles)."""
    t, d = len(T), P.shape[1]
    Tn = T[:, [1, 2, 0]]  # the second vertex of every half-edge
    E = np.empty((t, 3, d)) if width is None or width <= d else np.zeros((t, 3, width))
    for k in range(d):
        c = np.ascontiguousarray(P[:, k])
        np.subtract(c[T], c[Tn], out=E[:, :, k])
    return E


def _cotangents(E: np.ndarray) -> np.ndarray:
    """(t, 3) half cotangents from the half-edge vectors ``E`` (t, 3, 2|3) of :func:`_half_edges`.

    The angle opposite half-edge k sits at corner k + 2, between ``p_k − p_(k+2) = −E_(k+2)`` and
    ``p_(k+1) − p_(k+2) = E_(k+1)``; the norm of their cross product is twice the triangle's area, the same
    at its three corners, so it is computed once."""
    if E.shape[2] == 2:
        cr = np.abs(E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0])
    else:
        cr = np.linalg.norm(np.cross(E[:, 0], E[:, 1]), axis=1)
    dots = np.empty(E.shape[:2])
    for k in range(3):  # E_(k+1) · E_(k+2)
        np.einsum("td,td->t", E[:, (k + 1) % 3], E[:, (k + 2) % 3], out=dots[:, k])
    dots *= -0.5
    dots /= np.maximum(cr, 1e-300)[:, None]
    return dots


def merge_map(n: int, pairs: np.ndarray | None) -> np.ndarray:
    """(n,) — representative unknown of every vertex once seam pairs are merged (0 .. m−1)."""
    if pairs is None or len(pairs) == 0:
        return np.arange(n)
    pairs = np.asarray(pairs, dtype=np.int64)
    G = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, lab = connected_components(G, directed=False)
    return lab


def _svd_rotations(S: np.ndarray) -> np.ndarray:
    """Rotations maximising tr(R S) for covariances S (t, 3, 3) = Σ w e_rest e_defᵀ, reflection fixed."""
    U, _, Vt = np.linalg.svd(S)
    R = np.transpose(Vt, (0, 2, 1)) @ np.transpose(U, (0, 2, 1))
    bad = np.linalg.det(R) < 0
    if bad.any():
        Vt2 = Vt[bad].copy()
        Vt2[:, 2, :] *= -1
        R[bad] = np.transpose(Vt2, (0, 2, 1)) @ np.transpose(U[bad], (0, 2, 1))
    return R


def _assemble_rotations(Q0: np.ndarray, Q1: np.ndarray) -> np.ndarray:
    """(t, 3, 3) rotations from their first two columns (3, t) each; the third is their cross product."""
    R = np.empty((Q0.shape[1], 3, 3))
    R[:, :, 0] = Q0.T
    R[:, :, 1] = Q1.T
    R[:, 0, 2] = Q0[1] * Q1[2] - Q0[2] * Q1[1]
    R[:, 1, 2] = Q0[2] * Q1[0] - Q0[0] * Q1[2]
    R[:, 2, 2] = Q0[0] * Q1[1] - Q0[1] * Q1[0]
    return R


try:
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:  # a scipy that moved its kernels: the public product
    _csr_matvec = None


def _covariance_product(C: sp.csr_matrix, Xs: np.ndarray, out: np.ndarray) -> None:
    """``out[a] = C @ Xs[a]`` for the rows ``a`` of ``Xs`` (3, m), written into ``out`` (3, r) without an
    output array per row and their stacking (SciPy's CSR kernel, which adds into its output: the same sums in
    the same order as ``C @ x``)."""
    if _csr_matvec is None:
        for a in range(len(Xs)):
            out[a] = C @ Xs[a]
        return
    out.fill(0.0)
    r, m = C.shape
    for a in range(len(Xs)):
        _csr_matvec(r, m, C.indptr, C.indices, C.data, Xs[a], out[a])


class _CholmodFactor:
    """Sparse Cholesky of an SPD matrix by CHOLMOD (``cholespy``): ``solve(B)`` for (n,) or (n, c) ``B``.

    On the fabric Laplacians of the preview (110K unknowns) it factorizes in half the time of SuperLU and
    solves five times faster (``python bench/preview.py --compare``)."""

    def __init__(self, A: sp.spmatrix) -> None:
        from cholespy import CholeskySolverD, MatrixType

        C = sp.csr_matrix(A)
        C.sum_duplicates()
        C.sort_indices()
        self.n = C.shape[0]
        self.shape = C.shape
        self._s = CholeskySolverD(self.n, C.indptr.astype(np.int32), C.indices.astype(np.int32),
                                  np.ascontiguousarray(C.data, dtype=np.float64), MatrixType.CSR)

    def solve(self, B: np.ndarray) -> np.ndarray:
        B = np.ascontiguousarray(B, dtype=np.float64)
        X = np.empty_like(B)
        self._s.solve(B, X)
        return X


def laplacian_factor(A: sp.spmatrix, method: str = "auto", points: np.ndarray | None = None,
                     order_key: np.ndarray | None = None) -> Any:
    """Factor of an SPD (cotangent Laplacian) matrix with ``solve(B)``.

    ``method``: 'cholmod' (CHOLMOD's Cholesky through ``cholespy``, in METIS' nested-dissection order),
    'superlu' (SciPy's SuperLU in symmetric mode, COLAMD ordering), 'nd' (SuperLU in the geometric
    nested-dissection order of ``points`` (n, 2|3), the unknowns' positions: :mod:`.ordering`) or 'auto'
    (CHOLMOD when ``cholespy`` imports; otherwise 'nd' with ``points``, SuperLU without; and SuperLU — with
    its pivoting fallback and its error for a singular matrix — when CHOLMOD finds the matrix not positive
    definite). On the preview's 117K-vertex system 'nd' factorizes a little slower than CHOLMOD and twice
    as fast as SuperLU's COLAMD order, but its solves cost about three times CHOLMOD's, so CHOLMOD stays first
    (``python bench/preview.py --sizes 100000 --compare --phases``).

    ``order_key`` (n,) int64 — for 'auto' and 'cholmod': CHOLMOD is called directly and factorizes the
    unknowns in the order of increasing key (ties in their own order; for a subdivided mesh
    :func:`.ordering.subdivision_order_key`) instead of ordering them itself, which is most of
    ``cholespy``'s factorization time on the preview's systems (``python bench/preview.py --phases``);
    through ``cholespy`` as without a key when CHOLMOD cannot be called directly."""
    if method not in LAPLACIAN_METHODS:
        raise ValueError(f"Unknown factorization method {method!r}; choose one of {', '.join(LAPLACIAN_METHODS)}.")
    if method == "nd" and points is None:
        raise ValueError("method 'nd' orders by the unknowns' positions: pass points (n, 2|3).")
    if method == "auto" and points is not None and not cholmod_available():
        method = "nd"
    if method == "nd" and points is not None and A.shape[0] > 0:  # (points checked above)
        from .ordering import PermutedFactor, matrix_order

        C = sp.csc_matrix(A)
        try:
            return PermutedFactor(C, matrix_order(C, points))
        except RuntimeError:  # singular: SuperLU's own order and its pivoting fallback (or its error)
            pass
    if order_key is not None and np.shape(order_key) != (A.shape[0],):
        raise ValueError(f"order_key must have one entry per unknown, shape ({A.shape[0]},); "
                         f"got {np.shape(order_key)}")
    if method in ("auto", "cholmod") and A.shape[0] > 0 and order_key is not None:
        from .ordering import CholmodFactor, cholmod_direct_available, stable_argsort

        if cholmod_direct_available():
            try:
                return CholmodFactor(A, stable_argsort(order_key))
            except ValueError:  # not positive definite: as cholespy's factor would report it
                if method == "cholmod":
                    raise
                return spd_factor(sp.csc_matrix(A), ordering="COLAMD")
            except RuntimeError:
                pass
    if method in ("auto", "cholmod") and A.shape[0] > 0:
        try:
            return _CholmodFactor(A)
        except (ImportError, ValueError):
            if method == "cholmod":
                raise
    return spd_factor(sp.csc_matrix(A), ordering="COLAMD")


LAPLACIAN_METHODS = ("auto", "cholmod", "superlu", "nd")


class _PreconditionedSolve:
    """Solve ``A X = B`` (columns) for a principal submatrix ``A`` of a factorized SPD matrix by conjugate
    gradients, the factor (with zeros at the extra fixed unknowns) as preconditioner."""

    def __init__(self, A: sp.csr_matrix, lu: Any, pos: np.ndarray, n_full: int, rtol: float = 1e-10,
                 maxiter: int = 60) -> None:
        self.A, self.lu, self.pos, self.n_full = A, lu, pos, n_full
        k = len(pos)  # the leading unknowns of the factorized system: a slice, no gather and scatter
        self._at: Any = slice(0, k) if k and pos[-1] == k - 1 else pos
        self.rtol, self.maxiter = rtol, maxiter
        self._fallback: Any = None
        self.iterations = 0  # conjugate-gradient iterations of the last solve
        self._full: np.ndarray | None = None  # the preconditioner's right-hand side, zero off ``pos``

    def _precond(self, R: np.ndarray) -> np.ndarray:
        # one zero-filled buffer for all applications: only the rows ``pos`` are ever written
        if self._full is None or self._full.shape[1] != R.shape[1]:
            self._full = np.zeros((self.n_full, R.shape[1]))
        self._full[self._at] = R
        return self.lu.solve(self._full)[self._at]

    def solve(self, B: np.ndarray, X0: np.ndarray | None = None) -> np.ndarray:
        """``X`` (k, c) with ``A X = B``; ``X0``: the start of the conjugate gradients (zero if None)."""
        B = np.asarray(B, dtype=np.float64).reshape(len(self.pos), -1)
        self.iterations = 0
        if self._fallback is None:
            X = np.zeros(B.shape) if X0 is None else np.array(X0, dtype=np.float64).reshape(B.shape)
            R = B.copy() if X0 is None else B - self.A @ X
            Z = self._precond(R)
            P = Z.copy()
            # column dot products by einsum: one pass, no (k, c) temporary and no strided sum over axis 0
            rz = np.einsum("ia,ia->a", R, Z)
            bn = np.sqrt(np.einsum("ia,ia->a", B, B))
            for k in range(self.maxiter):
                self.iterations = k + 1
                AP = self.A @ P
                alpha = rz / np.maximum(np.einsum("ia,ia->a", P, AP), 1e-300)
                X += alpha * P
                R -= alpha * AP
                if np.all(np.sqrt(np.einsum("ia,ia->a", R, R)) <= self.rtol * np.maximum(bn, 1e-300)):
                    return X
                Z = self._precond(R)
                rz_new = np.einsum("ia,ia->a", R, Z)
                P = Z + (rz_new / np.maximum(rz, 1e-300)) * P
                rz = rz_new
            self._fallback = laplacian_factor(self.A)
        return self._fallback.solve(np.ascontiguousarray(B))


@dataclass
class ARAPReport:
    energies: list[float]
    iterations: int


class ARAP:
    """Precomputed ARAP of a rest mesh ``(P, T)`` (2D or 3D rest positions) with fixed vertices.

    Parameters
    ----------
    P : (n, 2|3) rest positions; T : (t, 3) triangles; fixed : (k,) vertex ids held in place;
    merge : (m, 2) vertex pairs that are one point (seams); first_fixed : (q,) extra vertices held only in
        the first iteration (the pleat direction hints of Sec. 6).
    order_key : (n,) int64 or None — the factorization of the global step numbers the vertices by increasing
        key (a subdivided mesh: :func:`.ordering.subdivision_order_key`); see :func:`laplacian_factor`. Only
        the order of the factorization depends on it, not the result.
    normals : (t, 3) or None — a unit normal per triangle of the target (flat rest meshes only). A triangle
        that the deformation collapses to a segment or a point (covariance of rank ≤ 1: its best rotation is
        not unique) then turns the fabric's plane to the plane normal to it, as the other triangles are
        turned (the sign is theirs), instead of taking whatever completion round-off gives the SVD.
    """

    factor_method = "auto"  # see :func:`laplacian_factor`

    def __init__(self, P: np.ndarray, T: np.ndarray, fixed: np.ndarray, merge: np.ndarray | None = None,
                 first_fixed: np.ndarray | None = None, normals: np.ndarray | None = None,
                 order_key: np.ndarray | None = None) -> None:
        P = np.asarray(P, dtype=np.float64)
        self.P = np.pad(P, ((0, 0), (0, 3 - P.shape[1]))) if P.shape[1] < 3 else P
        self.T = np.asarray(T, dtype=np.int64)
        self.flat = bool(np.all(self.P[:, 2] == 0))
        n = len(self.P)
        self._no_merge = merge is None or len(merge) == 0  # rep is the identity
        if self._no_merge:
            self.rep = np.arange(n)
            Tm = self.T
        else:
            _, self.rep = np.unique(merge_map(n, merge), return_inverse=True)
            Tm = self.rep[self.T]
        m = int(self.rep.max()) + 1 if n else 0
        self.m = m
        self.order_key: np.ndarray | None = None
        if order_key is not None:  # a merged unknown takes the smallest key of its vertices
            g = np.asarray(order_key, dtype=np.int64)
            if len(self.rep) and self.m < n:
                self.order_key = np.full(m, int(g.max()) + 1, dtype=np.int64)
                np.minimum.at(self.order_key, self.rep, g)
            else:
                self.order_key = np.empty(m, dtype=np.int64)
                self.order_key[self.rep] = g
        # rest half-edge vectors (t, 3, 3), and the cotangent weights from them
        # (a flat mesh: the z differences are zero, only x and y are subtracted)
        # (a flat mesh: (t, 3, 2), not kept — :attr:`E0`)
        E0 = _half_edges(self.P[:, :2] if self.flat else self.P, self.T)
        self._E0: np.ndarray | None = None if self.flat else E0
        self.W = _cotangents(E0)
        # off-diagonal −w per half-edge (both orders), the diagonal as m entries of the summed weights
        self._Tnext = np.empty_like(Tm)  # the second vertex of every half-edge
        self._Tnext[:, :2] = Tm[:, 1:]
        self._Tnext[:, 2] = Tm[:, 0]
        i, j = Tm.ravel(), self._Tnext.ravel()
        w = self.W.ravel()
        diag = np.bincount(i, w, minlength=m) + np.bincount(j, w, minlength=m)
        self.L = sp.coo_matrix((np.concatenate([-w, -w, diag]),
                                (np.concatenate([i, j, np.arange(m)]), np.concatenate([j, i, np.arange(m)]))),
                               shape=(m, m)).tocsr()
        self.Tm = Tm
        t = len(self.T)
        # weighted rest edges w e0 (t, 3, 2|3): the covariance, the energy and the right-hand side are one
        # batched small matrix product each with them
        WE0 = self.W[:, :, None] * E0
        self._WE0: Any = None if self.flat else WE0  # (a flat mesh's loop uses its coordinate-major copy)
        self._rest_sq = 0.0  # Σ_f Σ_k w_k |e0_k|², set below with the per-triangle sizes
        self._cov: tuple[Any, np.ndarray, np.ndarray] | None = None  # (X, covariance, R) of the last local step
        # flat rest mesh: the local step works on coordinate-major (…, t) arrays, one contiguous row per
        # coordinate and half-edge, so every operation is a plain elementwise pass over the triangles
        w0 = np.ascontiguousarray(WE0.transpose(1, 2, 0)) if self.flat else None  # (3 k, 2, t)
        # Σ_k (x_k − x_(k+1)) w0_k = Σ_k x_k (w0_k − w0_(k−1)): the covariance from the corners' positions,
        # three gathers per coordinate instead of six
        wc = None if w0 is None else w0.copy()
        if wc is not None and w0 is not None:
            wc[1:] -= w0[:-1]
            wc[0] -= w0[2]
        del w0, WE0  # only the sparse matrix below keeps them (a flat mesh): less memory for the loop
        if wc is not None:
            # the covariance as one sparse product: row j·t + f of C holds wc_(k, j, f) at the corners
            # T[f, k], so M = C X (the 2 × 3 block of every triangle), and the right-hand side
            # b_i = Σ w_ij R_f (p_i − p_j) = Σ_k R_f wc_k at the corner i = T[f, k] is b = Cᵀ [Q0; Q1]
            self._C = sp.csr_matrix((wc.transpose(1, 2, 0).reshape(-1), np.tile(Tm, (2, 1)).reshape(-1),
                                     np.arange(0, 6 * t + 1, 3)), shape=(2 * t, m))
        else:
            # b = D r: half-edge k of triangle f adds r to its first vertex and subtracts it from its second
            hrows = np.concatenate([Tm[:, k] for k in range(3)] + [Tm[:, (k + 1) % 3] for k in range(3)])
            hcols = np.concatenate([k * t + np.arange(t) for k in range(3)] * 2)  # column k·t + f: half-edge k
            hvals = np.concatenate([np.ones(3 * t), -np.ones(3 * t)])
            self.D = sp.coo_matrix((hvals, (hrows, hcols)), shape=(m, 3 * t)).tocsr()
        self._Lk: tuple[Any, sp.csr_matrix] | None = None  # (fx, rows fx of L), see :meth:`_fixed_rows`
        self._CT: sp.csr_matrix | None = None  # Cᵀ as CSR, for the right-hand side (built at its first use)
        self._soa: tuple[Any, ...] | None = None  # (X, R, [Q0 Q1] (3, 2t), M (3, 2, t), Q0, Q1) of the last step
        self._M: np.ndarray | None = None  # the local step's covariances (3, 2t), see :meth:`_flat_local`
        self.fixed = np.unique(self.rep[np.asarray(fixed, dtype=np.int64)])
        self.first_fixed = (np.setdiff1d(np.unique(self.rep[np.asarray(first_fixed, dtype=np.int64)]), self.fixed)
                            if first_fixed is not None and len(first_fixed) else np.zeros(0, dtype=np.int64))
        self._systems: dict[bool, tuple[np.ndarray, np.ndarray, object, sp.csr_matrix]] = {}
        self.normals = None if normals is None else np.ascontiguousarray(np.asarray(normals, dtype=np.float64).T)
        # per triangle Σ_k w_k |e0_k|²: the size of its covariance when it keeps its shape (|M| of a rigid motion)
        wsq = np.einsum("tk,tk->t", self.W, np.einsum("tkd,tkd->tk", E0, E0))
        self._rest_sq = float(np.sum(wsq))
        self._cov_scale = np.abs(wsq)
        self._cov_floor = (1e-6 * self._cov_scale) ** 2  # below it a covariance has collapsed to a point

    @property
    def E0(self) -> np.ndarray:
        """(t, 3, 3) rest half-edge vectors ``p_k − p_(k+1)`` of every triangle (a flat mesh: z = 0). The loop
        of a flat rest mesh does not read them: they are not kept (1.8 MB at 25K triangles, memory the rest
        of the preview then reuses instead of taking fresh pages), and made when first asked for."""
        if self._E0 is None:  # (kept once asked for: the edge-by-edge energy reads them at every call)
            self._E0 = _half_edges(self.P[:, :2], self.T, width=3) if self.flat else _half_edges(self.P, self.T)
        return self._E0

    def _system(self, with_first: bool):
        """(free, fixed, solver, L_free,fixed) of the global step. The system that also holds the
        first-iteration vertices is not factorized: it is solved by conjugate gradients preconditioned with
        the factor of the main system (a few iterations; a factorization only if CG fails)."""
        if with_first not in self._systems:
            held = np.zeros(self.m, dtype=bool)
            held[self.fixed] = True
            if with_first:
                held[self.first_fixed] = True
            fx, free = np.flatnonzero(held), np.flatnonzero(~held)
            fs, ks = self._split(free, fx)
            if isinstance(fs, slice):  # the leading unknowns: slices of L, no sorting of fancy indices
                Lff, Lfk = self.L[fs, fs], self.L[fs, ks]
            else:
                Lf = self.L[free]
                Lff, Lfk = Lf[:, free].tocsr(), Lf[:, fx]
            if with_first:
                free0, _, lu0, _ = self._system(False)
                pos = np.searchsorted(free0, free)  # free of the first system inside the main one
                # its solution only starts the next local step (the hints are released after it), so a
                # relative residual of 1e-5 is enough: from zero 4 instead of 7 iterations at 112K unknowns,
                # the preview the same to four digits (`bench/preview.py --phases` prints the iterations)
                solver: Any = _PreconditionedSolve(Lff, lu0, pos, len(free0), rtol=1e-5)
            else:
                # L is symmetric: the CSR arrays of L_ff are its CSC arrays (the factorizations take CSC)
                Lsym = sp.csc_matrix((Lff.data, Lff.indices, Lff.indptr), shape=Lff.shape)
                solver = laplacian_factor(Lsym, self.factor_method, self._points()[free],
                                          order_key=None if self.order_key is None else self.order_key[free])
            self._systems[with_first] = (free, fx, solver, Lfk.tocsr())
        return self._systems[with_first]

    def _split(self, free: np.ndarray, fx: np.ndarray) -> tuple[Any, Any]:
        """``free, fx`` of :meth:`_system` as slices when the free unknowns are the leading ones and the
        held ones the rest (the preview numbers its fabric so): views instead of gathers and scatters."""
        nf = len(free)
        if nf and free[-1] == nf - 1 and len(fx) == self.m - nf:  # free is increasing and unique
            return slice(0, nf), slice(nf, self.m)
        return free, fx

    def _fixed_rows(self, fx: Any) -> sp.csr_matrix:
        """The rows ``fx`` (indices or a slice) of L (CSR, kept for the last ``fx``): the fixed unknowns'
        part of ``L X``."""
        kept = None if self._Lk is None else self._Lk[0]
        if self._Lk is None or not (kept is fx or (isinstance(fx, slice) and isinstance(kept, slice) and kept == fx)):
            self._Lk = (fx, self.L[fx].tocsr())
        return self._Lk[1]

    def _points(self) -> np.ndarray:
        """(m, 2|3) rest position of every unknown (the mean of the vertices a seam merges into it)."""
        P = self.P[:, :2] if self.flat else self.P
        if self.m == len(P):
            out = np.empty_like(P)
            out[self.rep] = P
            return out
        cnt = np.bincount(self.rep, minlength=self.m)[:, None]
        return np.stack([np.bincount(self.rep, P[:, k], minlength=self.m) for k in range(P.shape[1])], 1) / cnt

    def rotations(self, X: np.ndarray) -> np.ndarray:
        """Local step: (t, 3, 3) best rotations of every triangle from rest to ``X`` (merged ids).

        For a flat rest mesh (z = 0) the covariance has rank 2: the first two columns of the rotation are
        the polar factor ``M (MᵀM)^(-1/2)`` of the 3 × 2 block (closed form for 2 × 2), the third their cross
        product, so the result is always a proper rotation. Otherwise: batched SVD with reflection fix.
        """
        if self.flat:
            return self._flat_rotations(X)
        E1 = self._deformed_edges(X)
        S = np.matmul(self._WE0.transpose(0, 2, 1), E1)  # Σ_k w_k e0_k e1_kᵀ
        R = _svd_rotations(S)
        self._cov = (X, S.transpose(0, 2, 1), R)
        return R

    def _flat_rotations(self, X: np.ndarray) -> np.ndarray:
        """Local step of a flat rest mesh, coordinate-major: (t, 3, 3) rotations."""
        self._flat_local(X)
        assert self._soa is not None
        R = _assemble_rotations(self._soa[4], self._soa[5])
        self._soa = (X, R, *self._soa[2:])
        return R

    def _flat_local(self, X: np.ndarray) -> object:
        """Local step of a flat rest mesh without assembling the (t, 3, 3) rotations: the first two columns
        ``Q0, Q1`` (3, t) of every rotation (the third is their cross product), kept with the covariance for
        :meth:`energy` and :meth:`rhs`. Returns a token that stands for the rotations in those two calls."""
        t = len(self.T)
        Xs = np.ascontiguousarray(X.T)
        # Σ_k x_k wc_k, written into one (3, 2t) array kept for the loop (no stack of three products; the
        # last step's M is only read with its own token, which the next step replaces)
        if self._M is None:
            self._M = np.empty((3, 2 * t))
        _covariance_product(self._C, Xs, self._M)
        M = self._M.reshape(3, 2, t)
        a00 = np.einsum("at,at->t", M[:, 0], M[:, 0])
        a11 = np.einsum("at,at->t", M[:, 1], M[:, 1])
        a01 = np.einsum("at,at->t", M[:, 0], M[:, 1])
        # s = √det A, d = √(tr A + 2 s) (elementwise passes in place: no temporary per operation)
        s = a00 * a11
        s -= a01 * a01
        np.maximum(s, 0.0, out=s)
        np.sqrt(s, out=s)
        tr = a00 + a11
        d = 2.0 * s
        d += tr
        np.maximum(d, 1e-300, out=d)
        np.sqrt(d, out=d)
        # rank-deficient: polar factor not unique. With normals the tests sit above the round-off floor (a
        # collapsed triangle has s ~ 1e-8 tr from round-off alone), without them where they always were
        np.maximum(tr, 1e-300, out=tr)
        if self.normals is not None:  # collapsed to a segment (σ2 ≪ σ1) or to a point (|M| ≪ its rest size)
            bad = (s <= 1e-6 * tr) | (tr <= self._cov_floor)
        else:
            bad = s <= 1e-10 * tr
        collapsed = (a00[bad], a11[bad], a01[bad]) if bad.any() else None
        # (MᵀM)^(1/2) = (A + s I) / d, det(A + s I) = s d²: its inverse is adj(A + s I) / (s d)
        f = s * d
        np.divide(1.0, f, out=f, where=~bad)
        f[bad] = 0.0
        a11 += s
        a11 *= f  # i00
        a00 += s
        a00 *= f  # i11
        a01 *= f  # −i01
        # (3, t) each: first two columns of R = M (MᵀM)^(-1/2), written side by side into one (3, 2t) block,
        # the layout of the right-hand side's product (no concatenation there)
        Q = np.empty((3, 2 * t))
        Q0, Q1 = Q[:, :t], Q[:, t:]
        np.multiply(M[:, 0], a11, out=Q0)
        Q0 -= M[:, 1] * a01
        np.multiply(M[:, 1], a00, out=Q1)
        Q1 -= M[:, 0] * a01
        if collapsed is not None and self.normals is not None:
            self._collapsed_rotations(M, Q0, Q1, bad, *collapsed)
        elif collapsed is not None:
            Mb = M[:, :, bad].transpose(2, 1, 0)  # (q, 2, 3) = Mᵀ
            Rb = _svd_rotations(np.concatenate([Mb, np.zeros((len(Mb), 1, 3))], axis=1))
            Q0[:, bad] = Rb[:, :, 0].T
            Q1[:, bad] = Rb[:, :, 1].T
        token = object()
        self._soa = (X, token, Q, M, Q0, Q1)
        return token

    def _collapsed_rotations(self, M: np.ndarray, Q0: np.ndarray, Q1: np.ndarray, bad: np.ndarray,
                             a00: np.ndarray, a11: np.ndarray, a01: np.ndarray) -> None:
        """Rotations (first two columns, written into ``Q0, Q1`` at ``bad``) of triangles whose covariance
        ``M`` (3 × 2) has rank ≤ 1: ``M = σ a bᵀ`` fixes ``R b = a``; the free turn about ``a`` is chosen so
        that the triangle's normal ``R e_z`` lies along the target normal (projected off ``a``), with the
        sign the well-defined triangles take. A triangle collapsed to a point (``σ = 0``) lies in the plane
        normal to its target normal, its first axis along the target plane's projection of +x. ``a00, a11,
        a01`` (q,): the entries of ``MᵀM`` of the triangles at ``bad``."""
        assert self.normals is not None
        good = ~bad
        n = self.normals[:, bad]  # (3, q)
        if good.any():  # the orientation of the fabric on the target: R e_z = Q0 × Q1 against the normals
            # (over all triangles, without gathering the good ones: Q0 and Q1 are still zero at ``bad``)
            # (the components of Q0 × Q1 written out: np.cross along the first axis moves it last and back)
            z = self.normals
            o = float(np.einsum("t,t->", Q0[1] * Q1[2] - Q0[2] * Q1[1], z[0]))
            o += float(np.einsum("t,t->", Q0[2] * Q1[0] - Q0[0] * Q1[2], z[1]))
            o += float(np.einsum("t,t->", Q0[0] * Q1[1] - Q0[1] * Q1[0], z[2]))
            if o < 0:
                n = -n
        theta = 0.5 * np.arctan2(2 * a01, a00 - a11)  # dominant right singular vector b of M
        bx, by = np.cos(theta), np.sin(theta)
        Mb = M[:, 0, bad] * bx + M[:, 1, bad] * by  # (3, q) = σ a
        sig = np.linalg.norm(Mb, axis=0)
        point = sig <= 1e-6 * self._cov_scale[bad]
        a = Mb / np.maximum(sig, 1e-300)
        if point.any():  # no direction at all: the projection of +x (or +y) onto the target plane
            ex = np.zeros((3, int(point.sum())))
            ex[0] = 1.0
            npnt = n[:, point]
            px = ex - npnt * npnt[0]
            weak = np.linalg.norm(px, axis=0) < 0.5
            px[:, weak] = -npnt[:, weak] * npnt[1, weak]
            px[1, weak] += 1.0
            a[:, point] = px / np.linalg.norm(px, axis=0)
            bx[point], by[point] = 1.0, 0.0
        c = np.cross(n, a, axis=0)  # ⊥ a, with a × c along n projected off a
        cn = np.linalg.norm(c, axis=0)
        along = cn < 1e-9  # the normal along a: any axis ⊥ a
        if along.any():
            aa = a[:, along]
            e = np.zeros_like(aa)
            e[np.argmin(np.abs(aa), axis=0), np.arange(aa.shape[1])] = 1.0
            c[:, along] = np.cross(aa, e, axis=0)
            cn[along] = np.linalg.norm(c[:, along], axis=0)
        c /= cn
        # R = a bᵀ + c b⊥ᵀ with b⊥ = (−by, bx): R b = a, R b⊥ = c, R e_z = a × c
        Q0[:, bad] = a * bx - c * by
        Q1[:, bad] = a * by + c * bx

    def _deformed_edges(self, X: np.ndarray) -> np.ndarray:
        """(t, 3, 3) deformed half-edge vectors (kept for the energy of the same ``X``)."""
        self._E1 = X[self.Tm] - X[self._Tnext]
        self._E1_of = X
        return self._E1

    def _rotated_rest(self, R: np.ndarray) -> np.ndarray:
        """(t, 3, 3) ``R_f (p_i − p_j)`` per half-edge (the rest mesh is flat: two columns of R suffice)."""
        if self.flat:
            return self.E0[:, :, 0:1] * R[:, None, :, 0] + self.E0[:, :, 1:2] * R[:, None, :, 1]
        return np.einsum("tkb,tab->tka", self.E0, R)

    def energy(self, X: np.ndarray, R: Any, quad: float | None = None) -> float:
        """ARAP energy ``Σ_f Σ_(i,j) w_ij |(x_i − x_j) − R_f (p_i − p_j)|²``.

        Right after the local step of the same ``X`` it is ``Σ w|x_i − x_j|² + Σ w|p_i − p_j|² − 2 Σ_f ⟨R_f,
        C_f⟩`` with the covariance ``C_f`` of that step (the rotations keep lengths), no per-edge pass; when
        that difference cancels to below 1e-8 of its terms it is summed edge by edge. ``R``: (t, 3, 3)
        rotations, or the token that the loop's local step returned for them. ``quad``: ``Xᵀ L X`` if the
        caller has it (the loop after a factorized global step), else it is computed (one product with L)."""
        if self._soa is not None and self._soa[0] is X and self._soa[1] is R:
            _, _, _, M, Q0, Q1 = self._soa
            # Σ w|x_i − x_j|² over the half-edges is the cotangent Laplacian's quadratic form
            sq = (float(np.einsum("ia,ia->", X, self.L @ X)) if quad is None else quad) + self._rest_sq
            en = sq - 2.0 * (float(np.einsum("at,at->", Q0, M[:, 0])) + float(np.einsum("at,at->", Q1, M[:, 1])))
            if en > 1e-8 * sq:
                return en
            if not isinstance(R, np.ndarray):  # a token of :meth:`_flat_local`: the rotations it stands for
                R = _assemble_rotations(Q0, Q1)
        E1 = self._E1 if getattr(self, "_E1_of", None) is X else X[self.Tm] - X[self._Tnext]
        if self._cov is not None and self._cov[0] is X and self._cov[2] is R:
            C = self._cov[1]
            sq = float(np.einsum("tk,tk->", self.W, np.einsum("tka,tka->tk", E1, E1))) + self._rest_sq
            e = sq - 2.0 * float(np.einsum("tab,tab->", R[:, :, : C.shape[2]], C))
            if e > 1e-8 * sq:
                return e
        d = E1 - self._rotated_rest(R)
        return float(np.sum(self.W * np.sum(d * d, axis=2)))

    def energy_scale(self) -> float:
        """``Σ_f Σ_(i,j) w_ij |p_i − p_j|²`` of the rest mesh: dividing the ARAP energy by it gives a number
        that does not depend on the units (the energy of a uniform 2× stretch is 1)."""
        return self._rest_sq

    def rhs(self, R: Any) -> np.ndarray:
        """Global-step right-hand side ``b_i = Σ w_ij R_f (p_i − p_j)`` (one sparse product), (m, 3); ``R`` as
        in :meth:`energy`."""
        if self.flat:
            if self._soa is not None and self._soa[1] is R and self._soa[2] is not None:
                Q = self._soa[2]  # (3, 2t): [Q0 Q1], one contiguous row per coordinate
            else:
                Q = np.concatenate([R[:, :, 0].T, R[:, :, 1].T], axis=1)
            # Cᵀ kept as CSR (built once): a row-wise gather per coordinate rather than the CSC
            # scatter of the transposed view; the same sums in the same order
            if self._CT is None:
                self._CT = self._C.T.tocsr()
            CT = self._CT
            return np.stack([CT @ Q[0], CT @ Q[1], CT @ Q[2]], axis=1)
        r = np.matmul(self._WE0, R.transpose(0, 2, 1))  # (t, 3, 3): w R e0 per half-edge
        return self.D @ r.transpose(1, 0, 2).reshape(-1, 3)

    def solve(self, X0: np.ndarray, iterations: int = 10, tol: float = 1e-6,
              callback: Any = None, accelerate: int = 0) -> tuple[np.ndarray, ARAPReport]:
        """Iterate local/global steps from ``X0`` (n, 3); fixed (and first-iteration) vertices keep their
        ``X0`` positions. Returns the deformed (n, 3) positions and the energy per iteration.

        ``accelerate`` > 0: Anderson acceleration of the local/global map from the second iteration on (the
        first-iteration vertices released), mixing the last ``accelerate`` steps; a mixed point is kept only
        if its energy is below the previous iterate's, otherwise the plain step is taken and the history
        cleared, so the energy still falls at every iteration (Peng et al. 2018, "Anderson acceleration for
        geometry optimization and physics simulation")."""
        X0 = np.asarray(X0, dtype=np.float64)
        if self._no_merge and X0.shape == (self.m, 3):  # no seams: every vertex is its own unknown
            X = X0 + 0.0  # (a copy, −0 turned into +0 as the sum over merged vertices below would)
        else:
            X = np.zeros((self.m, 3))
            np.add.at(X, self.rep, X0)
            X /= np.bincount(self.rep, minlength=self.m)[:, None]
        with serial_blas():
            return self._iterate(X, iterations, tol, callback, int(accelerate))

    def _iterate(self, X: np.ndarray, iterations: int, tol: float,
                 callback: Any, window: int = 0) -> tuple[np.ndarray, ARAPReport]:
        target = X.copy()
        energies: list[float] = []
        it = 0
        local = self._flat_local if self.flat else self.rotations  # the loop needs no (t, 3, 3) rotations
        R: Any = local(X)
        # Anderson: the last ``window`` differences of the residuals G(x) − x and of the steps G(x), as rows
        dF = np.empty((max(window, 0), 0))
        dG = np.empty_like(dF)
        k = slot = 0  # rows in use, the row the next pair goes to
        last: tuple[np.ndarray, np.ndarray] | None = None  # (residual, step) of the previous iteration
        for it in range(1, iterations + 1):
            # the first global step also holds the first-iteration vertices; they are released after it
            first = it == 1 and len(self.first_fixed) > 0
            free, fx, lu, Lfk = self._system(first)
            free, fx = self._split(free, fx)
            b = self.rhs(R)
            X[fx] = target[fx]
            rhs = np.ascontiguousarray(b[free] - Lfk @ X[fx])
            # the first system's conjugate gradients start from the current positions (fewer iterations)
            G = lu.solve(rhs, X[free]) if isinstance(lu, _PreconditionedSolve) else lu.solve(rhs)
            mixed = False
            if window > 0 and not first and energies:
                g = G.ravel()
                f = g - X[free].ravel()
                if dF.shape[1] != len(f):
                    dF, dG, k, slot = np.empty((window, len(f))), np.empty((window, len(f))), 0, 0
                if last is not None:  # row ``slot`` takes the newest pair (their order does not matter)
                    np.subtract(f, last[0], out=dF[slot])
                    np.subtract(g, last[1], out=dG[slot])
                    slot, k = (slot + 1) % window, min(k + 1, window)
                last = (f, g)
                if k:
                    gamma = np.linalg.lstsq(dF[:k] @ dF[:k].T, dF[:k] @ f, rcond=1e-12)[0]
                    X[free] = (g - gamma @ dG[:k]).reshape(-1, 3)
                    Rm = local(X)
                    Em = self.energy(X, Rm)
                    if Em < energies[-1]:
                        R, mixed = Rm, True
                        energies.append(Em)
                    else:  # no descent: the plain step, and a fresh history
                        k = slot = 0
            if not mixed:
                X[free] = G
                quad = None
                if not isinstance(lu, _PreconditionedSolve):
                    # a factorized step solves L_ff X_f = b_f − L_fk X_k to round-off, so the free rows of
                    # L X are b_f: Xᵀ L X = X_f · b_f + X_k · (L X)_k, no product with the whole of L
                    Lk = self._fixed_rows(fx)
                    quad = float(np.einsum("ia,ia->", G, b[free])) + float(np.einsum("ia,ia->", X[fx], Lk @ X))
                R = local(X)  # local step of the next iteration, also measures this one's energy
                energies.append(self.energy(X, R, quad))
            if callback is not None:
                callback(it, energies[-1])
            if it > 2 and abs(energies[-2] - energies[-1]) <= tol * max(energies[-2], 1e-300):
                break
        return X[self.rep], ARAPReport(energies, it)


def harmonic_extension(P: np.ndarray, T: np.ndarray, fixed: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Extend ``values`` (k, d) given at vertices ``fixed`` to all vertices by the cotangent Laplacian of the
    rest mesh ``(P, T)`` (harmonic interpolation); returns (n, d)."""
    a = ARAP(P, T, fixed=fixed)
    free, fx, lu, Lfk = a._system(False)
    out = np.zeros((a.m, values.shape[1]))
    out[a.rep[np.asarray(fixed)]] = values
    out[free] = lu.solve(np.ascontiguousarray(-(Lfk @ out[fx])))
    return out[a.rep]
