"""Directional fields and their integration into a parameterization (App. C, Alg. 2).

Tangent vectors of a face are complex numbers in a per-face frame ``(e1, e2)`` with ``e1`` along the face's
first edge. For translational patterns (N = 2 in the paper's sense) the field is a *coupled pair* of
singularity-free vector fields ``U, V``; on a disk-like surface a curl-free field is a gradient, so the
curl-free projection (Eq. 12) is a Poisson solve, factorized once and reused in every iteration.
"""

from __future__ import annotations

import ctypes
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


@dataclass(frozen=True)
class FaceFrames:
    """Per-face orthonormal frames and the intrinsic operators of a triangle mesh.

    Attributes
    ----------
    e1, e2, n : (m, 3) float64 — frame axes and unit normal
    area : (m,) float64
    G : (2m, n) sparse — gradient of a vertex function in frame coordinates (rows: x of all faces, then y)
    edge_f, edge_g : (k,) int64 — the two faces of every interior edge
    ef, eg : (k,) complex128 — unit direction of the shared edge in the frames of f and g
    w_edge : (k,) float64 — smoothness weights A_e = |e| / |e_dual| · (A_f + A_g) / 2 (App. C.1.7)
    """

    e1: np.ndarray
    e2: np.ndarray
    n: np.ndarray
    area: np.ndarray
    G: sp.csr_matrix
    edge_f: np.ndarray
    edge_g: np.ndarray
    ef: np.ndarray
    eg: np.ndarray
    w_edge: np.ndarray

    def to_complex(self, vec3: np.ndarray) -> np.ndarray:
        """(m, 3) tangent vectors -> (m,) complex in the face frames."""
        return np.einsum("ij,ij->i", vec3, self.e1) + 1j * np.einsum("ij,ij->i", vec3, self.e2)

    def to_world(self, z: np.ndarray) -> np.ndarray:
        """(m,) complex -> (m, 3) world vectors."""
        return z.real[:, None] * self.e1 + z.imag[:, None] * self.e2

    def gradient(self, u: np.ndarray) -> np.ndarray:
        """(n,) vertex function -> (m,) complex per-face gradient."""
        g = self.G @ u
        m = len(self.area)
        return g[:m] + 1j * g[m:]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (np.cross's axis handling costs more than the arithmetic)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _row_norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", a, a))


def _interior_edges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ef, eg, ev) of :func:`.meshops.interior_edges` (the same edges in the same order) with one stable
    sort of the half-edges' keys: the half-edges of an edge are then adjacent, in the order of their faces."""
    H = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    lo, hi = np.minimum(H[:, 0], H[:, 1]), np.maximum(H[:, 0], H[:, 1])
    key = lo * (int(hi.max(initial=0)) + 1) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    start = np.flatnonzero(np.concatenate([[True], ks[1:] != ks[:-1]]))
    cnt = np.diff(np.append(start, len(ks)))
    s = start[cnt == 2]
    h1, h2 = order[s], order[s + 1]
    return h1 // 3, h2 // 3, H[h1]


def face_frames(V: np.ndarray, F: np.ndarray) -> FaceFrames:
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    m, n = len(F), len(V)
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    d01 = p1 - p0
    cr = _cross(d01, p2 - p0)
    dbl = _row_norm(cr)
    nrm = cr / dbl[:, None]
    e1 = d01 / _row_norm(d01)[:, None]
    e2 = _cross(nrm, e1)
    area = 0.5 * dbl
    # gradient: ∇u = Σ_i u_i (n × e_i) / (2A), e_i the edge opposite vertex i (counter-clockwise); in the
    # frame, (n × e)·e1 = −e·e2 and (n × e)·e2 = e·e1 (e1, e2, n right-handed)
    gx = np.empty((m, 3))
    gy = np.empty((m, 3))
    for i, (a, b) in enumerate(((p1, p2), (p2, p0), (p0, p1))):
        ei = b - a
        gx[:, i] = -np.einsum("ij,ij->i", ei, e2) / dbl
        gy[:, i] = np.einsum("ij,ij->i", ei, e1) / dbl
    # CSR directly: three entries per row (x rows of all faces, then y rows), columns sorted within a row
    order = np.argsort(F, axis=1, kind="stable")
    cols = np.take_along_axis(F, order, axis=1)
    data = np.concatenate([np.take_along_axis(gx, order, axis=1), np.take_along_axis(gy, order, axis=1)]).ravel()
    G = sp.csr_matrix((data, np.concatenate([cols, cols]).ravel(), np.arange(0, 6 * m + 1, 3)), shape=(2 * m, n))
    # interior edges and their directions in both frames
    f, g, ev = _interior_edges(F)
    a, b = V[ev[:, 0]], V[ev[:, 1]]
    E = b - a
    length = _row_norm(E)
    E = E / length[:, None]
    ef = np.einsum("ij,ij->i", E, e1[f]) + 1j * np.einsum("ij,ij->i", E, e2[f])
    eg = np.einsum("ij,ij->i", E, e1[g]) + 1j * np.einsum("ij,ij->i", E, e2[g])
    # App. C.1.7 (after Verhoeven et al. 2022): A_e = |e| / |e_dual| · (A_f + A_g) / 2, with |e_dual| the
    # lengths from the two face centroids to the edge's midpoint
    mid = 0.5 * (a + b)
    cen = (p0 + p1 + p2) / 3.0
    dual = _row_norm(cen[f] - mid) + _row_norm(cen[g] - mid)
    w_edge = length / np.maximum(dual, 1e-300) * (area[f] + area[g]) / 2.0
    return FaceFrames(e1, e2, nrm, area, G, f, g, ef, eg, w_edge)


def _complex_to_real(A: sp.spmatrix) -> sp.csr_matrix:
    """Real (2r × 2c) form of a complex sparse matrix acting on [Re z; Im z]."""
    A = sp.csr_matrix(A)
    R, Im = A.real, A.imag
    return sp.bmat([[R, -Im], [Im, R]]).tocsr()


def smoothness_operator(fr: FaceFrames) -> sp.csr_matrix:
    """Complex D (k × m) with ``E_smooth(U) = |D U|²`` for a vector field (N = 1 of Eq. 17)."""
    k = len(fr.edge_f)
    w = np.sqrt(fr.w_edge)
    rows = np.concatenate([np.arange(k), np.arange(k)])
    cols = np.concatenate([fr.edge_f, fr.edge_g])
    vals = np.concatenate([w * np.conj(fr.ef), -w * np.conj(fr.eg)])
    return sp.coo_matrix((vals, (rows, cols)), shape=(k, len(fr.area))).tocsr()


def smoothest_field(fr: FaceFrames, D: sp.csr_matrix, factors: ShiftedFactors | None = None) -> np.ndarray:
    """Unit-norm (area-weighted) minimiser of E_smooth: the lowest generalised eigenvector.

    ``factors``: the :class:`ShiftedFactors` of ``(Dᴴ D, fr.area)`` when the caller has them (Alg. 2 uses
    the same ones; the ordering is then computed once for both), else they are made here.
    """
    m = len(fr.area)
    S = D.conj().T @ D if factors is None else factors.S  # (the product the factors were made of)
    shift = eigen_shift(S)
    # shift-invert solves with (A + shift M) − σ M = A + 2 shift M (A the real form of S), as the complex
    # Hermitian matrix of half the size factorized without pivoting, instead of a pivoting LU of the real form
    lu = (ShiftedFactors(S, fr.area, first=(1.0, 2.0 * shift)) if factors is None
          else factors).factor(1.0, 2.0 * shift)
    z = _shift_invert_lanczos(lu, fr.area)
    if z is not None:
        return z / np.maximum(np.abs(z), 1e-300)
    A = _complex_to_real(S)
    M = sp.diags(np.concatenate([fr.area, fr.area]))

    def opinv(x: np.ndarray) -> np.ndarray:
        z = lu.solve(x[:m] + 1j * x[m:])
        return np.concatenate([z.real, z.imag])

    try:
        v0 = np.ones(2 * m)  # deterministic start (ARPACK would pick a random one)
        OPinv = spla.LinearOperator((2 * m, 2 * m), matvec=opinv, dtype=np.float64)
        _vals, vecs = spla.eigsh(A + shift * M, k=1, M=M, sigma=-shift, which="LM", v0=v0, OPinv=OPinv)
        x = vecs[:, 0]
    except Exception:  # pragma: no cover - an eigsh failure falls back to inverse iteration
        lu = spla.splu((A + shift * M).tocsc())
        x = np.ones(2 * m)
        for _ in range(50):
            x = lu.solve(M @ x)
            x /= np.sqrt(x @ (M @ x))
    z = x[:m] + 1j * x[m:]
    return z / np.maximum(np.abs(z), 1e-300)


def eigen_shift(S: sp.spmatrix) -> float:
    """The shift of :func:`smoothest_field`'s eigen-solve for ``S = Dᴴ D``: 1e-8 of its mean diagonal (which
    is also the mean diagonal of its real form)."""
    return 1e-8 * float(np.mean(S.diagonal().real))


LANCZOS_ROWS = 24  # basis vectors reserved by _shift_invert_lanczos before it grows the basis


def _shift_invert_lanczos(lu: Any, area: np.ndarray, max_iterations: int = 40,
                          tol: float = 1e-14) -> np.ndarray | None:
    """The lowest generalised eigenvector of ``(S, M)`` (``M = diag(area)``) by Lanczos on ``lu⁻¹ M``, ``lu``
    the factor of ``S + 2 shift M`` (the operator of ARPACK's shift-invert solve, in complex form).

    The Krylov space of ``x₀, lu⁻¹ M x₀, …`` (``x₀`` constant, ARPACK's deterministic start) is the one
    inverse iteration walks through; Rayleigh–Ritz on it (an M-orthonormal basis, orthogonalised twice
    against all earlier vectors, and the largest eigenpair of ``Qᴴ M lu⁻¹ M Q``: the operator's own, well
    separated, so no loss to the conditioning of ``S``) converges like a Chebyshev polynomial of the gap
    instead of a power of it: about half the solves of inverse iteration on the reference meshes
    (``python bench/field_factor.py --alternatives``). It stops when the Ritz vector's error bound, its
    residual ``β |s_k|`` over the gap to the next Ritz value, is below ``tol`` (M-norm; the global phase is
    the caller's to fix), or the space becomes invariant; ``None`` when ``max_iterations`` solves do not get
    there (the caller then runs ARPACK)."""
    m = len(area)
    # rows: the M-orthonormal basis, row k written before it is read; reserved for LANCZOS_ROWS vectors and
    # doubled when a solve needs more (8–17 solves on the reference meshes and realistic disks:
    # python bench/field_factor.py --eigen), not for max_iterations + 1 of them
    Q = np.empty((min(LANCZOS_ROWS, max_iterations + 1), m), dtype=np.complex128)
    T = np.zeros((max_iterations + 1, max_iterations + 1), dtype=np.complex128)
    Q[0] = 1.0 / np.sqrt(area.sum())
    for k in range(1, max_iterations + 1):
        if k == len(Q):
            grown = np.empty((min(2 * k, max_iterations + 1), m), dtype=np.complex128)
            grown[:k] = Q
            Q = grown
        y = lu.solve(area * Q[k - 1])
        Qk = Q[:k]
        h = np.conj(Qk @ np.conj(area * y))  # Qᴴ M y, without a conjugated copy of Q
        y -= h @ Qk
        h2 = np.conj(Qk @ np.conj(area * y))  # the second pass: orthogonal to round-off
        y -= h2 @ Qk
        T[:k, k - 1] = h + h2
        beta = float(np.sqrt(area @ (y.real**2 + y.imag**2)))
        T[k, k - 1] = beta
        Tk = T[:k, :k]
        theta, W = np.linalg.eigh(0.5 * (Tk + Tk.conj().T))
        gap = float(theta[-1] - theta[-2]) if k > 1 else 0.0
        if beta <= 1e-14 * abs(float(theta[-1])) or (gap > 0 and beta * abs(W[-1, -1]) < tol * gap):
            x = W[:, -1] @ Qk  # the Ritz vector: converged, or the Krylov space is invariant
            return x / np.sqrt(float(area @ (x.real**2 + x.imag**2)))
        Q[k] = y / beta
    return None


def _smoothness_matrix(fr: FaceFrames, factors: Any) -> sp.csr_matrix:
    """``S = Dᴴ D`` (CSR) of the smoothness energy: the one ``factors`` keep, else made from ``fr``."""
    S = getattr(factors, "S", None)
    if S is None:
        D = smoothness_operator(fr)
        S = (D.conj().T @ D).tocsr()
    return sp.csr_matrix(S)


class Poisson:
    """Least-squares integration ``min Σ A_f |∇u − X_f|²`` with one vertex pinned; factorized once."""

    def __init__(self, fr: FaceFrames) -> None:
        m = len(fr.area)
        self.fr = fr
        # Gᵀ W (W the areas, twice): G's rows scaled, transposed (the same products as the sparse product's)
        G = sp.csr_matrix(fr.G)
        Gw = sp.csr_matrix((G.data * np.repeat(np.concatenate([fr.area, fr.area]), np.diff(G.indptr)), G.indices,
                            G.indptr), shape=G.shape)
        self.GtW = Gw.T.tocsr()
        L = (self.GtW @ fr.G).tocsc()
        n = L.shape[0]
        self.keep = np.arange(1, n)
        K = L[1:, 1:]  # (a slice: the matrix of indexing with keep, several times cheaper)
        self.lu = _cholesky_once(K) or field_factor(K)
        self.n = n
        self.m = m

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """(m,) complex target gradient(s) -> (n,) function; (m, c) -> (n, c)."""
        X = np.asarray(X)
        single = X.ndim == 1
        Xs = X[:, None] if single else X
        rhs = self.GtW @ np.concatenate([Xs.real, Xs.imag], axis=0)
        out = np.zeros((self.n, Xs.shape[1]))
        out[1:] = self.lu.solve(np.ascontiguousarray(rhs[1:]))  # vertex 0 pinned
        return out[:, 0] if single else out


# SuperLU's panel width and relaxed-supernode size for the field's factors (Alg. 2's smoothing systems on the
# dual graph of the faces, the Poisson system on the vertices): these factors are thin (a dozen nonzeros per
# column of L): panels of 2 columns and no relaxed supernodes factor them faster than SuperLU's own sizes
# (python bench/field_factor.py --panels times the whole field stage both ways), to round-off the same
SUPERLU_PANELS: dict[str, int] = {"panel_size": 2, "relax": 1}


def field_factor(A: sp.spmatrix, ordering: str = "MMD_AT_PLUS_A") -> Any:
    """:func:`.lsq.spd_factor` (symmetric ordering, no pivoting; pivoting if that fails) with the field's
    :data:`SUPERLU_PANELS`."""
    A = sp.csc_matrix(A)
    try:
        return spla.splu(A, permc_spec=ordering, options={"SymmetricMode": True, "DiagPivotThresh": 0.0},
                         **SUPERLU_PANELS)
    except RuntimeError:
        return spla.splu(A, permc_spec=ordering, options={"SymmetricMode": True}, **SUPERLU_PANELS)


# CHOLMOD's ordering codes (cholmod_common.method[k].ordering) and value types
_CHOLMOD_AMD = 2
_CHOLMOD_REAL, _CHOLMOD_COMPLEX = 1, 2


def _cholmod() -> Any:
    """CHOLMOD's library (:func:`.ordering._cholmod_library`) with the two functions this module adds
    (``cholmod_analyze``, ``cholmod_copy_factor``) declared, or None when it cannot be called."""
    from .ordering import _cholmod_library

    lib = _cholmod_library()
    if lib is None:
        return None
    try:
        lib.cholmod_analyze.restype = ctypes.c_void_p
        lib.cholmod_analyze.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        lib.cholmod_copy_factor.restype = ctypes.c_void_p
        lib.cholmod_copy_factor.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    except AttributeError:  # pragma: no cover - a CHOLMOD without them
        return None
    return lib


class PatternCholesky:
    """CHOLMOD's simplicial Cholesky (``LLᴴ``) of Hermitian (or real symmetric) positive definite matrices of
    one sparsity pattern: the fill-reducing order (CHOLMOD's AMD) and the symbolic analysis are made once,
    every :meth:`factor` is a numeric factorization of new values alone.

    On the field's systems (the smoothing system of Alg. 2 on the faces' dual graph, complex Hermitian; the
    Poisson system on the vertices, real) a numeric factorization costs 40–50 % of SuperLU's numeric ``LU``
    of the same matrix in its already computed order, a solve about as much as SuperLU's, and the analysis
    about half of one SuperLU factorization (``python bench/field_factor.py --cholesky``): ``LLᴴ`` has half
    the entries of ``LU`` and no pivot search.

    Parameters
    ----------
    U : (n, n) sparse — the upper triangle (diagonal included) of the pattern: CSC, canonical (sorted rows,
        no duplicates); its values are not read
    complex_values : bool — complex Hermitian values (else real symmetric)

    Raises ImportError when CHOLMOD cannot be called, RuntimeError when its analysis fails. One CHOLMOD
    workspace serves the pattern's factors, so their factorizations and solves are serialised by a lock (threads
    that share one, e.g. a notebook's, take turns; CHOLMOD releases the GIL and would corrupt the workspace).
    """

    def __init__(self, U: sp.csc_matrix, complex_values: bool) -> None:
        from .ordering import _simplicial_common

        if U.nnz >= 2**31:
            raise ValueError(f"a pattern of {U.nnz} entries is beyond CHOLMOD's 32-bit indices")
        self._lock = threading.Lock()

        lib = _cholmod()
        if lib is None:
            raise ImportError("CHOLMOD (the cholespy wheel's library) is not available")
        self._lib = lib
        self.n = U.shape[0]
        self.nnz = U.nnz
        self.dtype = np.complex128 if complex_values else np.float64
        self.xtype = _CHOLMOD_COMPLEX if complex_values else _CHOLMOD_REAL
        self.indptr = np.ascontiguousarray(U.indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(U.indices, dtype=np.int32)
        self._symbolic = None
        # simplicial (the field's factors are thin: about a dozen entries per column), LLᴴ
        self._buf = _simplicial_common(lib, _CHOLMOD_AMD, 1)
        values = np.zeros(self.nnz, dtype=self.dtype)
        A, keep = self._header(values)
        self._symbolic = lib.cholmod_analyze(ctypes.byref(A), self._buf)
        del keep
        if not self._symbolic:
            raise RuntimeError("CHOLMOD's symbolic analysis failed")

    def _header(self, values: np.ndarray) -> tuple[Any, np.ndarray]:
        from .ordering import _Sparse

        x = np.ascontiguousarray(values, dtype=self.dtype)
        if x.shape != (self.nnz,):
            raise ValueError(f"values must have shape ({self.nnz},); got {x.shape}")
        return _Sparse(self.n, self.n, self.nnz, self.indptr.ctypes.data, self.indices.ctypes.data, None,
                       x.ctypes.data, None, 1, 0, self.xtype, 0, 1, 1), x

    def factor(self, values: np.ndarray) -> _CholeskySolve | None:
        """The factor of the matrix with these values (``(nnz,)``, in the pattern's order), or None when it
        is not positive definite (or CHOLMOD fails: the caller factorizes another way)."""
        from .ordering import _FactorHead

        lib = self._lib
        L = lib.cholmod_copy_factor(self._symbolic, self._buf)
        if not L:
            return None
        out = _CholeskySolve(self, L)  # frees L when dropped
        A, keep = self._header(values)
        with self._lock:
            ok = lib.cholmod_factorize(ctypes.byref(A), L, self._buf)
        del keep
        if not ok or _FactorHead.from_address(L).minor < self.n:
            return None
        return out

    def __del__(self) -> None:
        lib = getattr(self, "_lib", None)
        if lib is None or not hasattr(self, "_buf"):
            return
        if self._symbolic:
            ptr = ctypes.c_void_p(self._symbolic)
            lib.cholmod_free_factor(ctypes.byref(ptr), self._buf)
            self._symbolic = None
        lib.cholmod_finish(self._buf)

    def __copy__(self) -> PatternCholesky:
        return self  # the workspace is owned once (a copy would free it twice); the factors are read-only

    def __deepcopy__(self, memo: dict[int, Any]) -> PatternCholesky:
        return self


class _CholeskySolve:
    """``solve(B)`` for (n,) or (n, c) ``B`` with one numeric factor of a :class:`PatternCholesky` (which it
    keeps alive: the factor lives in its CHOLMOD workspace)."""

    def __init__(self, owner: PatternCholesky, L: int) -> None:
        self.owner, self.L = owner, L

    def solve(self, B: np.ndarray) -> np.ndarray:
        from .ordering import _dense_solve

        o = self.owner
        B = np.asarray(B)
        if B.ndim not in (1, 2) or B.shape[0] != o.n:
            raise ValueError(f"right-hand side of shape {B.shape} for a factor of order {o.n}")
        dtype = np.result_type(B.dtype, o.dtype)
        if dtype != o.dtype and o.dtype == np.float64:  # complex right-hand sides of a real factor
            return self.solve(B.real) + 1j * self.solve(B.imag)
        cols = np.ascontiguousarray(B.reshape(o.n, -1).T, dtype=o.dtype)  # (c, n): column-major (n, c)
        return _dense_solve(o._lib, self.L, o._buf, o._lock, cols, o.xtype == _CHOLMOD_COMPLEX).reshape(B.shape)

    def __del__(self) -> None:
        o = getattr(self, "owner", None)
        if o is not None and self.L and o._buf is not None:
            ptr = ctypes.c_void_p(self.L)
            with o._lock:
                o._lib.cholmod_free_factor(ctypes.byref(ptr), o._buf)
            self.L = 0

    def __copy__(self) -> _CholeskySolve:
        return self  # one numeric factor, freed once; solves do not change it

    def __deepcopy__(self, memo: dict[int, Any]) -> _CholeskySolve:
        return self


def upper_pattern(A: sp.spmatrix) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
    """(U, take, diag): the upper triangle of ``A``'s pattern with every diagonal slot present (CSC,
    canonical, values unused), the position in ``U.data`` of each stored entry of ``csc(A)`` in its upper
    triangle (``-1`` below the diagonal) and the (n,) positions of the diagonal slots in ``U.data``.

    ``U``'s values for ``A`` are then ``vals[take >= 0]`` summed into ``take[take >= 0]`` (an entry per slot
    in a canonical ``A``: an assignment)."""
    C = sp.csc_matrix(A)
    C.sum_duplicates()
    n = C.shape[0]
    cols = np.repeat(np.arange(n, dtype=np.int64), np.diff(C.indptr))
    rows = C.indices.astype(np.int64)
    up = rows <= cols
    on = rows[up] == cols[up]
    if int(on.sum()) == n:  # every diagonal slot stored (the field's systems): the upper entries in CSC order
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(cols[up], minlength=n), out=indptr[1:])
        U = sp.csc_matrix((np.zeros(int(up.sum())), rows[up], indptr), shape=(n, n))
        take = np.full(len(rows), -1, dtype=np.int64)
        take[up] = np.arange(int(up.sum()))
        return U, take, np.flatnonzero(on)
    diag = np.arange(n, dtype=np.int64)
    key = np.concatenate([cols[up] * n + rows[up], diag * n + diag])
    uniq, inv = np.unique(key, return_inverse=True)  # column-major order: CSC, rows sorted in each column
    ucol, urow = uniq // n, uniq % n
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(ucol, minlength=n), out=indptr[1:])
    U = sp.csc_matrix((np.zeros(len(uniq)), urow, indptr), shape=(n, n))
    take = np.full(len(rows), -1, dtype=np.int64)
    take[up] = inv[: int(up.sum())]
    return U, take, inv[int(up.sum()):]


# Factor the field's systems by CHOLMOD (:class:`PatternCholesky`) when its library can be called; False:
# SuperLU alone (the previous path, to round-off the same factors: python bench/field_factor.py --cholesky)
FIELD_CHOLESKY = True


class ShiftedFactors:
    """Factors of ``a S + b M`` (``S`` Hermitian positive semi-definite, ``M`` diagonal positive) for any
    weights ``a, b > 0``, all of one sparsity pattern.

    With :data:`FIELD_CHOLESKY` (and CHOLMOD callable) the pattern's upper triangle is analysed once by
    :class:`PatternCholesky` and every factorization is CHOLMOD's numeric ``LLᴴ`` of the weighted sum's values.
    Otherwise (or for weights whose matrix CHOLMOD does not find positive definite) SuperLU factors it: the
    fill-reducing ordering (minimum degree on ``S + Sᴴ``, what :func:`.lsq.spd_factor` picks) depends on the
    pattern alone, so it is computed once: both terms are permuted once, and every factorization is a numeric
    one in natural order of the weighted sum's data (no ordering, no sparse addition, no pivoting). Either
    factor equals that of :func:`.lsq.spd_factor` on ``a S + b M`` to round-off. Alg. 2 needs one per
    iteration (its ``λ_s`` decays), on the faces' dual graph.

    Parameters
    ----------
    S : (m, m) sparse complex Hermitian
    M : (m,) float64 — the positive diagonal
    first : (a, b) or None — SuperLU only: the weights of the first factor the caller will ask for: the
        ordering is then taken from that factorization (which :meth:`factor` hands out for those weights),
        instead of from one of the pattern alone made for it.
    """

    def __init__(self, S: sp.spmatrix, M: np.ndarray, first: tuple[float, float] | None = None) -> None:
        self.m = S.shape[0]
        self.M = np.asarray(M, dtype=np.float64)
        self.S = sp.csr_matrix(S, dtype=np.complex128, copy=True)  # the caller's order (CG rounds, SuperLU)
        self._S_in = S
        self._first_weights = first
        self._first: tuple[tuple[float, float], Any] | None = None
        self._superlu_ready = False
        self.cholesky: PatternCholesky | None = None
        if FIELD_CHOLESKY:
            try:
                U, take, self._c_diag = upper_pattern(S)
                self.cholesky = PatternCholesky(U, complex_values=True)
            except (ImportError, RuntimeError):
                self.cholesky = None
            else:
                Sc = sp.csc_matrix(S, dtype=np.complex128)
                Sc.sum_duplicates()
                self._c_s = np.zeros(U.nnz, dtype=np.complex128)
                self._c_s[take[take >= 0]] = Sc.data[take >= 0]
        if self.cholesky is None:
            self._superlu()

    def _superlu(self) -> None:
        """The SuperLU path's ordering and permuted pattern (made on first use)."""
        if self._superlu_ready:
            return
        S, M, first, m = self._S_in, self.M, self._first_weights, self.m
        if first is None:
            # the pattern of S with every diagonal slot present (the M term lives there)
            P = sp.csc_matrix(S, dtype=np.complex128) + sp.identity(m, dtype=np.complex128, format="csc")
            P.sort_indices()
            order = field_factor(P).perm_c  # column i of P goes to position perm_c[i]
        else:  # the same pattern (M fills every diagonal slot), the ordering of the same minimum degree
            P = (first[0] * sp.csc_matrix(S, dtype=np.complex128) + sp.diags(first[1] * M.astype(np.complex128))
                 ).tocsc()
            P.sort_indices()
            lu0 = field_factor(P)
            order = lu0.perm_c
            self._first = ((float(first[0]), float(first[1])), lu0)
        self.old = np.argsort(order)  # (m,) new position -> old index
        # S's entries and every diagonal slot (the M term lives there; slots absent from S hold 0), moved to
        # their permuted places: the permuted pattern, structurally (explicit zeros are kept, no value can
        # cancel a slot), canonical after SciPy's linear-time conversion and per-column sort (a diagonal
        # entry of S plus its slot's 0 is that entry exactly)
        Sc = sp.csc_matrix(S, dtype=np.complex128)
        Sc.sum_duplicates()  # (a no-op on the canonical CSC of a product)
        diag = np.arange(m, dtype=np.int64)
        rows = order[np.concatenate([Sc.indices.astype(np.int64), diag])]
        cols = order[np.concatenate([np.repeat(diag, np.diff(Sc.indptr)), diag])]
        vals = np.concatenate([Sc.data, np.zeros(m, dtype=np.complex128)])
        P = sp.csc_matrix((vals, (rows, cols)), shape=(m, m))
        P.sum_duplicates()
        self.s_data = P.data
        self.indices = P.indices.astype(np.int32)
        self.indptr = P.indptr.astype(np.int32)
        col = np.repeat(diag, np.diff(self.indptr))
        self.diag = np.flatnonzero(self.indices == col)  # (m,) diagonal slots, in column order
        self.m_diag = M[self.old]
        self._superlu_ready = True

    def matrix(self, a: float, b: float) -> sp.csc_matrix:
        """``a S + b M`` in SuperLU's permuted order (the matrix that path factorizes)."""
        self._superlu()
        data = a * self.s_data
        data[self.diag] += b * self.m_diag
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.m, self.m))

    def factor(self, a: float, b: float) -> _CholeskySolve | _PermutedSolve | _Solve:
        """Factor of ``a S + b M`` with ``solve(B)`` for (m,) or (m, c) right-hand sides."""
        if self.cholesky is not None:
            data = a * self._c_s
            data[self._c_diag] += b * self.M
            f = self.cholesky.factor(data)
            if f is not None:
                return f
        self._superlu()
        if self._first is not None and self._first[0] == (float(a), float(b)):
            return _Solve(self._first[1])
        return _PermutedSolve(field_factor(self.matrix(a, b), "NATURAL"), self.old)


def _cholesky_once(A: sp.spmatrix) -> _CholeskySolve | None:
    """CHOLMOD's factor of a real symmetric positive definite ``A`` (:class:`PatternCholesky`), or None
    (:data:`FIELD_CHOLESKY` off, CHOLMOD not callable, or ``A`` not positive definite)."""
    if not FIELD_CHOLESKY:
        return None
    try:
        U, take, _diag = upper_pattern(A)
        pc = PatternCholesky(U, complex_values=False)
    except (ImportError, RuntimeError):
        return None
    C = sp.csc_matrix(A, dtype=np.float64)
    C.sum_duplicates()
    vals = np.zeros(U.nnz)
    vals[take[take >= 0]] = C.data[take >= 0]
    return pc.factor(vals)


def shifted_factors(fr: FaceFrames, D: sp.csr_matrix | None = None) -> ShiftedFactors:
    """The :class:`ShiftedFactors` of ``Dᴴ D`` (the smoothness energy, ``D`` from :func:`smoothness_operator`
    unless given) and the face areas: :func:`smoothest_field` and every iteration of
    :func:`coupled_curl_free_fields` factor weighted sums of these two, so one ordering serves all (taken from
    the eigen-solve's factorization, the first one made)."""
    D = smoothness_operator(fr) if D is None else D
    S = (D.conj().T @ D).tocsc()
    return ShiftedFactors(S, fr.area, first=(1.0, 2.0 * eigen_shift(S)))


class _Solve:
    """``solve(B)`` with a SuperLU factor of the matrix in its own order, complex results."""

    def __init__(self, lu: Any) -> None:
        self.lu = lu

    def solve(self, B: np.ndarray) -> np.ndarray:
        return self.lu.solve(np.ascontiguousarray(B, dtype=np.complex128))


class _PermutedSolve:
    """Solve with the factor of a symmetrically permuted matrix ``A[old][:, old]``."""

    def __init__(self, lu: Any, old: np.ndarray) -> None:
        self.lu, self.old = lu, old

    def solve(self, B: np.ndarray) -> np.ndarray:
        out = np.empty(B.shape, dtype=np.result_type(B, np.complex128))
        out[self.old] = self.lu.solve(np.ascontiguousarray(B[self.old], dtype=np.complex128))
        return out


@dataclass(frozen=True)
class Distortion:
    """Per-face singular values of the parameterization's Jacobian and their summaries (Fig. 30)."""

    sigma: np.ndarray  # (m, 2) σ1 ≥ σ2 (signed σ2 < 0 for flipped faces)
    area_mean: float  # area-weighted mean |σ1 σ2 − 1|
    area_max: float
    angle_mean: float  # area-weighted mean σ1/|σ2| − 1
    angle_max: float
    stretch_mean: float  # area-weighted mean of max(|σ1 − 1|, |σ2 − 1|)
    flipped: int

    def as_dict(self) -> dict[str, float]:
        return {"area_mean": self.area_mean, "area_max": self.area_max, "angle_mean": self.angle_mean,
                "angle_max": self.angle_max, "stretch_mean": self.stretch_mean, "flipped_faces": self.flipped}


def singular_values_2x2(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                                             np.ndarray]:
    """(σ1, σ2, det) of every 2 × 2 matrix ``[[a, b], [c, d]]`` (each (m,)) in closed form, σ1 ≥ σ2 ≥ 0.

    With ``p = |(a + d, c − b)|`` and ``q = |(a − d, b + c)|`` (the matrix's conformal and anti-conformal
    parts), ``σ1 = (p + q) / 2`` and ``σ2 = |p − q| / 2``: no cancellation under a square root, so as accurate
    as LAPACK's batched SVD and a few array passes instead of one small SVD per face."""
    p = np.hypot(a + d, c - b)
    q = np.hypot(a - d, b + c)
    return 0.5 * (p + q), 0.5 * np.abs(p - q), a * d - b * c


def distortion(fr: FaceFrames, u: np.ndarray, v: np.ndarray) -> Distortion:
    gu, gv = fr.gradient(u), fr.gradient(v)
    s1, s_2, det = singular_values_2x2(gu.real, gu.imag, gv.real, gv.imag)  # rows ∇u, ∇v of the Jacobian
    s = np.stack([s1, s_2], axis=1)
    s2 = np.where(det < 0, -s[:, 1], s[:, 1])
    w = fr.area / fr.area.sum()
    area_d = np.abs(s[:, 0] * s2 - 1)
    ang = s[:, 0] / np.maximum(np.abs(s2), 1e-300) - 1
    stretch = np.maximum(np.abs(s[:, 0] - 1), np.abs(s[:, 1] - 1))
    return Distortion(np.stack([s[:, 0], s2], 1), float(w @ area_d), float(area_d.max()), float(w @ ang),
                      float(ang.max()), float(w @ stretch), int((det <= 0).sum()))


@dataclass(frozen=True)
class FieldIteration:
    iteration: int
    lambda_s: float
    curl_residual: float  # area-weighted |Y − proj(Y)| before projection
    unit_residual: float  # area-weighted ||∇u| − 1| after projection
    change: float = float("nan")  # area-weighted RMS change of the projected pair (the stopping test's measure)


_ROT_M45 = complex(np.exp(-0.25j * np.pi))


def orthogonalize(U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closest orthonormal, positively oriented pair per face: keep the bisector, open the angle to 90°."""
    U = U / np.maximum(np.abs(U), 1e-300)
    V = V / np.maximum(np.abs(V), 1e-300)
    W = V * np.conj(U)  # V relative to U: its angle φ ∈ (−π, π] is the angle from U to V
    W[W == 0] = 1.0  # a zero vector: angles of 0, as np.angle(0) says
    U[U == 0] = 1.0
    # the bisector U e^{iφ/2} (the principal square root halves φ) turned back by 45°: the bisector of a
    # positively oriented orthonormal pair sits at +45° from its first vector. No trigonometry.
    Un = U * np.sqrt(W) * _ROT_M45
    return Un, 1j * Un


# Rounds of Alg. 2 whose λ_s / λ_c is at most this are solved by conjugate gradients (preconditioned with the
# diagonal, started from the last round's solution) instead of a factorization: there the closeness term keeps
# the system well conditioned, and 10–40 CG iterations per field cost less than one numeric factorization
# (python bench/field_factor.py --cg). Unit-free: E_smooth and the face areas scale alike.
CG_RATIO = 1.0
CG_RTOL = 1e-12  # relative residual of every column: the field to about 1e-11, far below anything downstream
CG_MAX = 200  # iterations before CG gives up on a round and it is factorized (a count, not a clock)


class DiagonalCG:
    """Conjugate gradients for ``(a S + b diag(area)) X = B``, preconditioned with the matrix's diagonal.

    Each column of ``B`` runs its own recurrence on contiguous vectors (SciPy's sparse product with a few
    columns, and reductions over the first axis of an (m, 2) array, cost several times one vector's each).

    Parameters
    ----------
    S : (m, m) sparse complex Hermitian positive semi-definite
    area : (m,) float64 — the positive diagonal ``M``
    """

    def __init__(self, S: sp.spmatrix, area: np.ndarray) -> None:
        S = sp.csr_matrix(S, dtype=np.complex128)
        S.sum_duplicates()
        S.sort_indices()
        self.S = S
        self.s_diag = S.diagonal().real
        self.area = np.asarray(area, dtype=np.float64)

    def solve(self, a: float, b: float, B: np.ndarray, X0: np.ndarray | None = None, rtol: float = CG_RTOL,
              max_iterations: int = CG_MAX) -> tuple[np.ndarray | None, int]:
        """Solve for ``B`` (m, c) complex128 from ``X0`` (m, c) or zero.

        Returns ``(X, iterations)``: X (m, c) complex128 with every column's residual at most ``rtol`` times
        its right-hand side's norm, or None when a column needs more than ``max_iterations`` (the caller
        factorizes instead); ``iterations`` summed over the columns."""
        A = sp.csr_matrix((a * self.S.data, self.S.indices, self.S.indptr), shape=self.S.shape)
        shift = b * self.area
        inv = 1.0 / (a * self.s_diag + shift)
        Bt = np.ascontiguousarray(np.asarray(B, dtype=np.complex128).T)  # (c, m)
        Xt = np.zeros_like(Bt) if X0 is None else np.array(np.asarray(X0).T, dtype=np.complex128, order="C")
        total = 0
        for j in range(len(Bt)):
            its = _cg_column(A, shift, inv, Bt[j], Xt[j], rtol, max_iterations)
            if its is None:
                return None, total + max_iterations
            total += its
        return np.ascontiguousarray(Xt.T), total


def _cg_column(A: sp.csr_matrix, shift: np.ndarray, inv: np.ndarray, b: np.ndarray, x: np.ndarray, rtol: float,
               max_iterations: int) -> int | None:
    """Diagonally preconditioned CG on ``(A + diag(shift)) x = b``, in place from ``x``: the iterations taken,
    or None when the residual is still above ``rtol |b|`` after ``max_iterations``."""
    goal = rtol**2 * np.vdot(b, b).real
    r = b - (A @ x + shift * x)
    z = inv * r
    p = z.copy()
    rz = np.vdot(r, z).real
    for k in range(max_iterations + 1):
        if np.vdot(r, r).real <= goal:
            return k
        if k == max_iterations:
            break
        ap = A @ p
        ap += shift * p
        alpha = rz / max(np.vdot(p, ap).real, 1e-300)
        x += alpha * p
        r -= alpha * ap
        np.multiply(inv, r, out=z)
        rz_new = np.vdot(r, z).real
        p *= rz_new / max(rz, 1e-300)
        p += z
        rz = rz_new
    return None


def quarter_angle(t: np.ndarray, U: np.ndarray) -> np.ndarray:
    """(m,) — the angle (in (−π/4, π/4]) from ``U`` to the nearest of ``t, i t, −t, −i t`` (complex, per face)."""
    z = (t * np.conj(U)) ** 4
    return np.angle(z) / 4


def coupled_curl_free_fields(
    fr: FaceFrames,
    U0: np.ndarray,
    iterations: int = 30,
    lambda_s: float = 10.0,
    lambda_c: float = 0.1,
    decay: float = 0.8,
    tol: float = 1e-4,
    poisson: Any = None,
    grad_frames: FaceFrames | None = None,
    factors: ShiftedFactors | None = None,
    cg_ratio: float = 0.0,
    stats: dict[str, int] | None = None,
    pull: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, list[FieldIteration]]:
    """Alg. 2: a coupled pair of unit, orthogonal, smooth, curl-free fields; returns (u, v, history).

    Each iteration minimises ``λ_s E_smooth + λ_c E_closeness`` for both fields (one complex Hermitian
    system: the orthonormal pair's targets are ``U_k`` and ``i U_k``, so V's minimiser is ``i`` times U's and
    one right-hand side is solved), makes the pair orthonormal face by face (the orthogonality term, taken
    as a projection), and projects onto curl-free fields by integration (the Poisson system is factorized
    once for all iterations). The smoothing system's ordering is computed once (:class:`ShiftedFactors`);
    each iteration only refactors its values numerically. A round whose ``λ_s / λ_c`` is at most ``cg_ratio``
    (0, the default: none; the disk field stage passes :data:`CG_RATIO`) is solved by conjugate gradients
    from the last round's smoothed pair instead (:class:`DiagonalCG`; factorized when CG does not get there
    within its iteration budget). ``λ_s`` decays by ``decay`` per iteration; it stops when the projected
    field changes by less than ``tol`` (area-weighted RMS). ``stats``, when given, receives the counts
    ``factorizations``, ``cg_rounds`` and ``cg_iterations``.

    ``poisson`` replaces the exact projection on a disk by another integration (the periodic one of
    :mod:`.periodic` on cylinders and tori); ``grad_frames`` are then the frames of its (cut) mesh, whose
    faces are those of ``fr``. The returned ``u, v`` live on that mesh's vertices. ``factors``: the
    :class:`ShiftedFactors` of ``E_smooth`` and the face areas, if already made (see :func:`shifted_factors`).
    """
    if factors is None:
        factors = shifted_factors(fr)
    poisson = Poisson(fr) if poisson is None else poisson
    gf = fr if grad_frames is None else grad_frames
    w = fr.area / fr.area.sum()
    uv = poisson(np.stack([U0, 1j * U0], axis=1))
    U, V = gf.gradient(uv[:, 0]), gf.gradient(uv[:, 1])
    hist: list[FieldIteration] = []
    count = {"factorizations": 0, "cg_rounds": 0, "cg_iterations": 0}
    cg: DiagonalCG | None = None
    X: np.ndarray | None = None
    for k in range(iterations):
        Uk, _ = orthogonalize(U, V)
        if pull is not None:
            Uk = Uk * np.exp(1j * pull[1] * quarter_angle(pull[0], Uk))
        # the pair is (Uk, i Uk) and the system is complex-linear, so V's solution is i times U's: one column
        rhs = np.ascontiguousarray((lambda_c * fr.area * Uk)[:, None])
        Xn = None
        if X is not None and lambda_s <= cg_ratio * lambda_c:
            if cg is None:
                cg = DiagonalCG(_smoothness_matrix(fr, factors), fr.area)
            Xn, its = cg.solve(lambda_s, lambda_c, rhs, X)
            count["cg_iterations"] += its
            count["cg_rounds"] += Xn is not None
        if Xn is None:
            Xn = factors.factor(lambda_s, lambda_c).solve(rhs)
            count["factorizations"] += 1
        X = Xn
        Un, Vn = orthogonalize(X[:, 0], 1j * X[:, 0])
        uv = poisson(np.stack([Un, Vn], axis=1))
        Up, Vp = gf.gradient(uv[:, 0]), gf.gradient(uv[:, 1])
        curl = float(np.sqrt(w @ (np.abs(Un - Up) ** 2 + np.abs(Vn - Vp) ** 2)))
        unit = float(w @ (np.abs(np.abs(Up) - 1) + np.abs(np.abs(Vp) - 1)) / 2)
        change = float(np.sqrt(w @ (np.abs(Up - U) ** 2 + np.abs(Vp - V) ** 2)))
        hist.append(FieldIteration(k, lambda_s, curl, unit, change))
        U, V = Up, Vp
        lambda_s *= decay
        if change < tol:
            break
    if stats is not None:
        stats.update(count)
    return uv[:, 0], uv[:, 1], hist
