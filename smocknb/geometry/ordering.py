"""Fill-reducing orderings for the sparse factorizations of mesh systems: geometric nested dissection.

The unknowns of the preview's Laplacian and of the optimizer's Gauss–Newton systems sit at points of a
plane (or of space). Splitting them recursively at a coordinate median, with the vertices of one half that
touch the other half as the separator numbered after both halves, gives the classic nested dissection order
(George 1973): on planar meshes its Cholesky factor has O(n log n) entries, fewer than minimum-degree or
COLAMD orders give (the 119K-unknown normal equations of 20,000 lines: 11.9M entries against MMD's 14.8M,
``python bench/scaling.py --factor 20000``; ``tests/test_ordering.py`` against COLAMD).

Every level of the recursion is one pass over all of its segments at once. The points are sorted once per
axis; each level splits every segment at its median along each axis by rank, keeps the axis whose cut
(edges whose two endpoints fall in different halves) needs the smallest separator, and splits the per-axis
orders stably with a cumulative count, so no level sorts. The depth is about log₂(n / leaf), so the
ordering costs d sorts of n keys and a few passes over the points and edges per level.
"""

from __future__ import annotations

import ctypes
import threading
from typing import Any

import numpy as np
import scipy.sparse as sp


def _edges_of(n: int, edges: np.ndarray | sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """(i, j) endpoints of the off-diagonal edges, from an (e, 2) list or a sparse pattern (n, n)."""
    if sp.issparse(edges):
        C = sp.coo_matrix(edges)
        if C.shape != (n, n):
            raise ValueError(f"the sparsity pattern must have shape ({n}, {n}) for {n} points; got {C.shape}")
        i, j = C.row.astype(np.int64), C.col.astype(np.int64)
    else:
        E = np.asarray(edges)
        if E.size == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        if E.ndim != 2 or E.shape[1] != 2 or not np.issubdtype(E.dtype, np.integer):
            raise ValueError(f"edges must have shape (e, 2) of integer vertex indices; got {E.shape} {E.dtype}")
        i, j = E[:, 0].astype(np.int64), E[:, 1].astype(np.int64)
    if len(i) and (min(int(i.min()), int(j.min())) < 0 or max(int(i.max()), int(j.max())) >= n):
        raise ValueError(f"edges must index the {n} points (0 .. {n - 1})")
    off = i != j
    return i[off], j[off]


def nested_dissection(points: np.ndarray, edges: np.ndarray | sp.spmatrix, leaf: int = 8) -> np.ndarray:
    """Geometric nested-dissection order of ``n`` points joined by ``edges``.

    Parameters
    ----------
    points : (n, d) float64 — positions (d = 2 or 3; any d ≥ 1 works)
    edges : (e, 2) int64 vertex pairs, or an (n, n) sparse matrix whose off-diagonal entries are the edges
    leaf : int — segments of at most this many points are not split further

    Returns
    -------
    perm : (n,) int64 — the order: new unknown ``k`` is old unknown ``perm[k]`` (``A[perm][:, perm]``)

    Each segment is split at the median (by rank, so duplicate positions split too) of the axis that gives
    the smallest separator: the points of one half adjacent to the other half (the half with fewer of them),
    numbered after everything below it. Disconnected pieces need no care: a split between them has an
    empty separator.
    """
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2:
        raise ValueError(f"points must have shape (n, d); got {P.shape}")
    n = len(P)
    if n <= max(int(leaf), 1):
        return np.arange(n, dtype=np.int64)
    ei, ej = _edges_of(n, edges)
    keep = ei < ej  # each edge once (a symmetric pattern holds both orders; a list may hold either)
    ei, ej = np.concatenate([ei[keep], ej[~keep]]), np.concatenate([ej[keep], ei[~keep]])
    if n < 2**31:  # gathers with 32-bit indices move half the bytes
        ei, ej = ei.astype(np.int32), ej.astype(np.int32)
    leaf = max(int(leaf), 1)
    d = P.shape[1]
    depth_max = max(1, int(np.ceil(np.log2(n / leaf))) + 1)
    # node ids in heap numbering (root 1, children 2s and 2s + 1); a point keeps the node where it stops
    node = np.ones(n, dtype=np.int64)
    depth = np.zeros(n, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    # per axis, the active points grouped by segment (the same sequence of segments in every axis) and
    # sorted by that coordinate inside each segment: sorted once here, then split and filtered in place
    orders = [np.argsort(P[:, k], kind="stable").astype(np.int64) for k in range(d)]
    within = np.empty(n, dtype=np.int64)  # the order inside one node: first along the first axis
    within[orders[0]] = np.arange(n)
    segpt = np.zeros(n, dtype=np.int64)  # the segment of every active point (its index in this level)
    for level in range(depth_max):
        o0 = orders[0]
        seg = node[o0]
        starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
        counts = np.diff(np.r_[starts, len(o0)])
        split = counts > leaf
        if not split.any():
            break
        ns = len(starts)
        sid = np.repeat(np.arange(ns), counts)
        segpt[o0] = sid
        rank = np.arange(len(o0)) - starts[sid]
        moving = split[sid]
        half = rank >= (counts // 2)[sid]  # the second half of its segment, in the order of one axis
        # every axis is a candidate split of every segment: the one with the smallest separator is taken
        # (ties: the longest extent), so crowded and stretched pieces are cut where the cut is short
        ends = starts + counts - 1
        ext = np.stack([P[o[ends], k] - P[o[starts], k] for k, o in enumerate(orders)], axis=1)
        sides = np.empty((d, n), dtype=bool)
        score = np.empty((ns, d))
        for k, o in enumerate(orders):
            hk = sides[k]
            hk[o] = half
            cut = hk[ei] != hk[ej]  # the kept edges join points of one segment
            a, b = ei[cut], ej[cut]
            second_a = hk[a]
            mark = np.zeros((2, n), dtype=bool)
            mark[second_a.astype(np.int64), a] = True
            mark[(~second_a).astype(np.int64), b] = True
            c0 = np.bincount(segpt[mark[0]], minlength=ns)
            c1 = np.bincount(segpt[mark[1]], minlength=ns)
            score[:, k] = np.minimum(c0, c1) + 0.5 * (ext[:, k] < ext.max(axis=1))
        axis = np.argmin(score, axis=1)
        for k, o in enumerate(orders):
            sel = moving & (axis[sid] == k)
            om = o[sel]
            node[om] = 2 * node[om] + half[sel]
            depth[om] = level + 1
            within[om] = rank[sel]  # along the axis of the split
        # every order split stably: the first child's points keep their order, then the second child's
        n0 = np.where(split, counts // 2, counts)
        for k, o in enumerate(orders):
            second = moving & ((node[o] & 1) == 1)
            c1 = np.cumsum(second) - second  # second-child points before each, from the start of the order
            c1 -= c1[starts][sid]
            pos = np.where(second, starts[sid] + n0[sid] + c1, starts[sid] + rank - c1)
            out = np.empty_like(o)
            out[pos] = o
            orders[k] = out
        # separator: the points of one half with a neighbour in the other half. Only edges inside one
        # segment are kept from level to level, so an edge is cut when its endpoints' nodes now differ
        na, nb = node[ei], node[ej]
        cut = na != nb
        a, b = ei[cut], ej[cut]
        odd = (na[cut] & 1) == 1
        side0 = np.unique(np.where(odd, b, a))  # the cut edges' endpoints in the first child
        side1 = np.unique(np.where(odd, a, b))  # and in the second
        # a third candidate covers every cut edge by its endpoint with more cut edges (ties: the first
        # child's): often fewer points than either side on a zigzag boundary
        deg = np.bincount(a, minlength=n) + np.bincount(b, minlength=n)
        ea, eb = np.where(odd, b, a), np.where(odd, a, b)
        side2 = np.unique(np.where(deg[eb] > deg[ea], eb, ea))
        # per segment the smallest of the three is its separator (ties: the first)
        cs = np.stack([np.bincount(segpt[x], minlength=ns) for x in (side0, side1, side2)])
        pick = np.argmin(cs, axis=0)
        sep = np.concatenate([x[pick[segpt[x]] == k] for k, x in enumerate((side0, side1, side2))])
        if len(sep):
            node[sep] >>= 1  # the separator stays at the parent, numbered after both halves (once each)
            depth[sep] = level
            active[sep] = False
            orders = [o[active[o]] for o in orders]
        live = active & (depth == level + 1)  # points that may be split again
        inside = ~cut & live[ei] & live[ej]
        ei, ej = ei[inside], ej[inside]
    # post-order of the tree: a node's subtree covers the leaves [s << (D − k), (s + 1) << (D − k)) at depth
    # D; sort by the interval's right end, deeper nodes first on a tie (descendants before their ancestor);
    # inside a node along the axis of its last split
    D = int(depth.max())
    right = ((node + 1) << (D - depth)) - 1
    return np.lexsort((within, -depth, right)).astype(np.int64)


def expand_blocks(perm: np.ndarray, block: int) -> np.ndarray:
    """(n·block,) order of the unknowns when every point has ``block`` consecutive unknowns (x, y of a
    point: columns ``block·i … block·i + block − 1``), from the points' order ``perm`` (n,)."""
    perm = np.asarray(perm, dtype=np.int64)
    return (block * perm[:, None] + np.arange(block)[None, :]).ravel()


def matrix_order(A: sp.spmatrix, points: np.ndarray, group: np.ndarray | None = None, leaf: int = 8
                 ) -> np.ndarray:
    """Nested-dissection order (m,) of the unknowns of a symmetric sparse matrix ``A`` (m, m) whose unknowns
    sit at points.

    Parameters
    ----------
    A : (m, m) sparse — only its pattern is read
    points : (g, d) float64 — the positions of the points
    group : (m,) int64 — the point of every unknown (several unknowns may share one: x and y of a fabric
        point); an id outside ``0 … g − 1`` marks an unknown with no position, ordered last. Default: unknown
        ``k`` at point ``k``.

    The points are ordered by :func:`nested_dissection` over the edges the pattern makes between them; the
    unknowns of one point stay together, in their own order.
    """
    m = A.shape[0]
    P = np.asarray(points, dtype=np.float64)
    g = len(P)
    grp = np.arange(m, dtype=np.int64) if group is None else np.asarray(group, dtype=np.int64)
    if grp.shape != (m,):
        raise ValueError(f"group must have shape ({m},) (one point per unknown); got {grp.shape}")
    placed = (grp >= 0) & (grp < g)
    C = sp.coo_matrix(A)
    r, c = grp[C.row], grp[C.col]
    ok = placed[C.row] & placed[C.col] & (r != c)
    used = np.zeros(g, dtype=bool)
    used[grp[placed]] = True
    ids = np.flatnonzero(used)  # only the points that carry unknowns take part
    local = np.full(g, -1, dtype=np.int64)
    local[ids] = np.arange(len(ids))
    # one edge per pair of points (the entries of a point pair's block, in both triangles, are summed away)
    k = len(ids)
    G = sp.csr_matrix((np.ones(int(ok.sum())), (local[r[ok]], local[c[ok]])), shape=(k, k))
    G = sp.triu(G + G.T, 1, format="coo")
    edges = np.stack([G.row, G.col], axis=1)
    rank = np.empty(len(ids), dtype=np.int64)
    rank[nested_dissection(P[ids], edges, leaf=leaf)] = np.arange(len(ids))
    key = np.where(placed, rank[local[np.where(placed, grp, 0)]], len(ids))
    return np.lexsort((np.arange(m), key)).astype(np.int64)


# Entries of at most this magnitude may be factorized in single precision (float32 overflows near 3.4e38).
SINGLE_MAX_ENTRY = 1e30


class PermutedFactor:
    """Sparse Cholesky-like factor of an SPD matrix in a given order: SuperLU in symmetric mode without
    pivoting on ``A[perm][:, perm]`` in that order (no reordering of its own). ``solve(B)`` for (m,) or
    (m, c) ``B``; ``L_nnz``: the entries of its lower factor (built on request).

    Parameters
    ----------
    A : (m, m) sparse SPD; perm : (m,) int64 — the order, e.g. from :func:`matrix_order`
    single : bool — factorize in single precision (``approximate`` is then True): half the memory traffic of
        the factorization and of every solve, for a factor used only as a preconditioner. A matrix whose
        single-precision factorization meets a zero pivot, or whose entries are too large, is factorized in
        double precision instead (``approximate`` False).
    """

    def __init__(self, A: sp.spmatrix, perm: np.ndarray, single: bool = False) -> None:
        from .lsq import spd_factor

        self.perm = np.asarray(perm, dtype=np.int64)
        self.shape = A.shape
        Ac = sp.csc_matrix(A)
        Ap = sp.csc_matrix(Ac[self.perm][:, self.perm])
        self.approximate = False
        if single and Ap.nnz and float(np.abs(Ap.data).max()) <= SINGLE_MAX_ENTRY:
            import scipy.sparse.linalg as spla

            try:
                self.lu = spla.splu(Ap.astype(np.float32), permc_spec="NATURAL",
                                    options={"SymmetricMode": True, "DiagPivotThresh": 0.0})
                self.approximate = True
                return
            except RuntimeError:  # a zero pivot in single precision: the double-precision factor below
                pass
        self.lu = spd_factor(Ap, ordering="NATURAL")

    @property
    def L_nnz(self) -> int:
        return int(self.lu.L.nnz)

    def solve(self, B: np.ndarray) -> np.ndarray:
        B = np.asarray(B, dtype=np.float64)
        X = np.empty_like(B)
        Bp = B[self.perm]
        if not self.approximate:
            X[self.perm] = self.lu.solve(np.ascontiguousarray(Bp))
            return X
        # scaled to unit size first, so that small residuals late in CG neither underflow nor lose digits
        scale = float(np.abs(Bp).max()) if Bp.size else 0.0
        if not scale > 0.0 or not np.isfinite(scale):
            X[...] = 0.0 if scale == 0.0 else np.nan
            return X
        X[self.perm] = self.lu.solve(np.ascontiguousarray(Bp / scale, dtype=np.float32)).astype(np.float64) * scale
        return X


def factor_fill(A: sp.spmatrix, perm: np.ndarray | None = None) -> int:
    """Entries of the Cholesky factor ``L`` of the symmetric pattern of ``A`` in the order ``perm``
    (SuperLU's symmetric factorization without pivoting; a measure for tests and benches)."""
    from .lsq import spd_factor

    A = sp.csc_matrix(A)
    if perm is not None:
        A = sp.csc_matrix(A[perm][:, perm])
    lu = spd_factor(A, ordering="NATURAL" if perm is not None else "COLAMD")
    return int(lu.L.nnz)


# --- CHOLMOD in a given order -------------------------------------------------------------------------
#
# ``cholespy`` always lets CHOLMOD order by itself (METIS nested dissection): on the preview's 112K-unknown
# fabric Laplacian that takes most of its 1.2 CPU s, the symbolic and numeric factorization in a given
# order about 0.3 (``python bench/preview.py --sizes 100000 --phases``: METIS alone on all the unknowns
# 0.8). The wheel exports CHOLMOD's C functions, so this module calls them directly (``ctypes``) with an
# order of its own: for a subdivided mesh, METIS on the coarse mesh (:func:`subdivision_order_key`).

_c_int, _c_double, _c_size_t, _c_void_p = ctypes.c_int, ctypes.c_double, ctypes.c_size_t, ctypes.c_void_p


class _Sparse(ctypes.Structure):  # cholmod_sparse
    _fields_ = [("nrow", _c_size_t), ("ncol", _c_size_t), ("nzmax", _c_size_t), ("p", _c_void_p),
                ("i", _c_void_p), ("nz", _c_void_p), ("x", _c_void_p), ("z", _c_void_p), ("stype", _c_int),
                ("itype", _c_int), ("xtype", _c_int), ("dtype", _c_int), ("sorted", _c_int), ("packed", _c_int)]


class _Dense(ctypes.Structure):  # cholmod_dense
    _fields_ = [("nrow", _c_size_t), ("ncol", _c_size_t), ("nzmax", _c_size_t), ("d", _c_size_t),
                ("x", _c_void_p), ("z", _c_void_p), ("xtype", _c_int), ("dtype", _c_int)]


class _FactorHead(ctypes.Structure):  # the first fields of cholmod_factor
    _fields_ = [("n", _c_size_t), ("minor", _c_size_t)]


class _Method(ctypes.Structure):  # cholmod_common.method[k]
    _fields_ = [("lnz", _c_double), ("fl", _c_double), ("prune_dense", _c_double), ("prune_dense2", _c_double),
                ("nd_oksep", _c_double), ("other_1", _c_double * 4), ("nd_small", _c_size_t),
                ("other_2", _c_size_t * 4), ("aggressive", _c_int), ("order_for_lu", _c_int),
                ("nd_compress", _c_int), ("nd_camd", _c_int), ("nd_components", _c_int), ("ordering", _c_int),
                ("other_3", _c_size_t * 4)]


class _Common(ctypes.Structure):  # the leading fields of cholmod_common (CHOLMOD 3), up to ``postorder``
    _fields_ = [("dbound", _c_double), ("grow0", _c_double), ("grow1", _c_double), ("grow2", _c_size_t),
                ("maxrank", _c_size_t), ("supernodal_switch", _c_double), ("supernodal", _c_int),
                ("final_asis", _c_int), ("final_super", _c_int), ("final_ll", _c_int), ("final_pack", _c_int),
                ("final_monotonic", _c_int), ("final_resymbol", _c_int), ("zrelax", _c_double * 3),
                ("nrelax", _c_size_t * 3), ("prefer_zomplex", _c_int), ("prefer_upper", _c_int),
                ("quick_return_if_not_posdef", _c_int), ("prefer_binary", _c_int), ("print", _c_int),
                ("precise", _c_int), ("try_catch", _c_int), ("error_handler", _c_void_p), ("nmethods", _c_int),
                ("current", _c_int), ("selected", _c_int), ("method", _Method * 10), ("postorder", _c_int)]


_COMMON_BYTES = 1 << 16  # room for the whole cholmod_common (under 3 KB in CHOLMOD 3 to 5)
_CHOLMOD_GIVEN, _CHOLMOD_SIMPLICIAL = 1, 0


def _simplicial_common(lib: Any, ordering: int, ll: int) -> Any:
    """A started ``cholmod_common`` (a buffer of :data:`_COMMON_BYTES`, to ``cholmod_finish`` when done) that
    prints nothing, tries one ordering (``ordering``: a CHOLMOD code) and makes simplicial factors, ``LLᵀ``
    (``ll`` 1: a matrix that is not positive definite stops at its minor) or ``LDLᵀ`` (0)."""
    buf = ctypes.create_string_buffer(_COMMON_BYTES)
    lib.cholmod_start(buf)
    common = _Common.from_buffer(buf)
    common.print = 0
    common.nmethods = 1
    common.method[0].ordering = ordering
    common.supernodal = _CHOLMOD_SIMPLICIAL  # this wheel's reference BLAS makes a supernodal factor no faster
    common.final_ll = ll
    return buf


def _dense_solve(lib: Any, L: Any, buf: Any, lock: Any, cols: np.ndarray, complex_: bool) -> np.ndarray:
    """``L``'s solve (``A X = B``) of the right-hand sides ``cols`` (c, n), C-contiguous float64 or complex128,
    i.e. ``B`` column-major, in the workspace ``buf`` under ``lock``; returns X as (n, c), its own array."""
    c, n = cols.shape
    D = _Dense(n, c, n * c, n, cols.ctypes.data, None, 2 if complex_ else 1, 0)
    with lock:
        X = lib.cholmod_solve(0, L, ctypes.byref(D), buf)
        if not X:
            raise RuntimeError("CHOLMOD's solve failed")
        try:
            flat = np.ctypeslib.as_array(ctypes.cast(X.contents.x, ctypes.POINTER(ctypes.c_double)),
                                         shape=(c * n * (2 if complex_ else 1),))
            return (flat.view(np.complex128) if complex_ else flat).reshape(c, n).T.copy()
        finally:
            lib.cholmod_free_dense(ctypes.byref(X), buf)


_LIB: list[Any] = []  # [library or None], filled on first use


def _cholmod_library() -> Any:
    """CHOLMOD's C functions from the ``cholespy`` wheel, or None (no wheel, missing symbols, or a
    ``cholmod_common`` whose defaults are not where this module expects them — a CHOLMOD of another layout)."""
    if _LIB:
        return _LIB[0]
    lib = None
    try:
        import glob
        import os

        import cholespy

        paths = glob.glob(os.path.join(os.path.dirname(cholespy.__file__), "_cholespy_core*"))
        lib = ctypes.CDLL(paths[0])
        lib.cholmod_start.argtypes = [_c_void_p]
        lib.cholmod_finish.argtypes = [_c_void_p]
        lib.cholmod_metis.argtypes = [ctypes.POINTER(_Sparse), _c_void_p, _c_size_t, _c_int, _c_void_p, _c_void_p]
        lib.cholmod_analyze_p.restype = _c_void_p
        lib.cholmod_analyze_p.argtypes = [ctypes.POINTER(_Sparse), _c_void_p, _c_void_p, _c_size_t, _c_void_p]
        lib.cholmod_factorize.argtypes = [ctypes.POINTER(_Sparse), _c_void_p, _c_void_p]
        lib.cholmod_factorize.restype = _c_int
        lib.cholmod_solve.restype = ctypes.POINTER(_Dense)
        lib.cholmod_solve.argtypes = [_c_int, _c_void_p, ctypes.POINTER(_Dense), _c_void_p]
        lib.cholmod_free_dense.argtypes = [ctypes.POINTER(ctypes.POINTER(_Dense)), _c_void_p]
        lib.cholmod_free_factor.argtypes = [ctypes.POINTER(_c_void_p), _c_void_p]
        buf = ctypes.create_string_buffer(_COMMON_BYTES)
        lib.cholmod_start(buf)
        c = _Common.from_buffer(buf)
        expected = (c.grow0 == 1.2 and c.grow1 == 1.2 and c.grow2 == 5 and c.maxrank == 8
                    and c.supernodal_switch == 40.0 and list(c.zrelax) == [0.8, 0.1, 0.05]
                    and list(c.nrelax) == [4, 16, 48] and c.prefer_upper == 1 and c.nmethods == 0
                    and [c.method[k].ordering for k in range(3)] == [1, 2, 3] and c.method[0].nd_small == 200
                    and c.postorder == 1)
        lib.cholmod_finish(buf)
        if not expected:
            lib = None
    except (ImportError, OSError, AttributeError, IndexError):
        lib = None
    _LIB.append(lib)
    return lib


def stable_argsort(keys: np.ndarray) -> np.ndarray:
    """(n,) int64 — ``np.argsort(keys, kind="stable")`` of integer ``keys`` (n,), by radix sorts of 16-bit
    digits when the keys lie in [0, 2³²): numpy sorts 16-bit integers by a radix sort (one counting pass),
    wider ones by timsort, slower on unsorted keys (faster on presorted ones). The same permutation (a stable
    sort by the low digit, then a stable sort by the high digit, is a stable sort by the key)."""
    k = np.asarray(keys)
    if k.ndim != 1 or not np.issubdtype(k.dtype, np.integer) or len(k) == 0:
        return np.argsort(k, kind="stable").astype(np.int64)
    lo, hi = int(k.min()), int(k.max())
    if lo < 0 or hi >= 1 << 32:
        return np.argsort(k, kind="stable").astype(np.int64)
    k = k.astype(np.int64, copy=False)  # (8- and 16-bit keys: the masks below do not fit their type)
    order = np.argsort((k & 0xFFFF).astype(np.uint16), kind="stable")
    if hi >= 1 << 16:
        order = order[np.argsort((k[order] >> 16).astype(np.uint16), kind="stable")]
    return order.astype(np.int64)


def cholmod_direct_available() -> bool:
    """Whether :class:`CholmodFactor` can call CHOLMOD (the ``cholespy`` wheel's library, checked once)."""
    return _cholmod_library() is not None


def _symmetric_view(A: sp.csc_matrix) -> tuple[_Sparse, tuple[np.ndarray, ...]]:
    """A cholmod_sparse header over the CSC arrays of a symmetric ``A`` (upper triangle read), and the
    arrays it points into (keep them alive while CHOLMOD reads it)."""
    n = A.shape[0]
    if not A.has_canonical_format:  # the header says sorted, without duplicates
        A = A.copy()
        A.sum_duplicates()
    if A.nnz >= 2**31:
        raise ValueError(f"a matrix of {A.nnz} entries is beyond CHOLMOD's 32-bit indices")
    keep = (np.ascontiguousarray(A.indptr, dtype=np.int32), np.ascontiguousarray(A.indices, dtype=np.int32),
            np.ascontiguousarray(A.data, dtype=np.float64))
    return _Sparse(n, n, len(keep[2]), keep[0].ctypes.data, keep[1].ctypes.data, None, keep[2].ctypes.data,
                   None, 1, 0, 1, 0, 1, 1), keep


def metis_order(A: sp.spmatrix) -> np.ndarray:
    """(n,) int64 — CHOLMOD's METIS nested-dissection order of the symmetric pattern of ``A`` (postordered),
    ``A[perm][:, perm]``."""
    lib = _cholmod_library()
    if lib is None:
        raise ImportError("CHOLMOD (the cholespy wheel's library) is not available")
    C = sp.csc_matrix(A)
    n = C.shape[0]
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    S, keep = _symmetric_view(C)
    perm = np.empty(n, dtype=np.int32)
    buf = ctypes.create_string_buffer(_COMMON_BYTES)
    lib.cholmod_start(buf)
    _Common.from_buffer(buf).print = 0
    ok = lib.cholmod_metis(ctypes.byref(S), None, 0, 1, perm.ctypes.data, buf)
    lib.cholmod_finish(buf)
    del keep
    if not ok:
        raise RuntimeError("CHOLMOD's METIS ordering failed")
    return perm.astype(np.int64)


def group_order(A: sp.spmatrix, groups: np.ndarray) -> np.ndarray:
    """Fill-reducing order (m,) of the unknowns of a symmetric ``A`` (m, m) from a METIS order of the graph
    of their ``groups`` (m,) int64: two groups are adjacent when any of their unknowns are; the unknowns of a
    group are numbered together, in their own order.

    On a mesh refined by midpoint subdivision, the coarse cell of every vertex (its coarse vertex, edge or
    triangle: :func:`smocknb.geometry.arap.subdivide` with ``cells=True``) makes a graph with about 2/5 of
    the unknowns twice subdivided: METIS orders it in about two fifths of the time it takes on all the
    unknowns, the factor having about 7 % more entries (``python bench/preview.py --sizes 100000 --phases``);
    :func:`subdivision_order_key` is faster still."""
    g = np.asarray(groups, dtype=np.int64)
    m = A.shape[0]
    if g.shape != (m,):
        raise ValueError(f"groups must have shape ({m},) (one group per unknown); got {g.shape}")
    if m == 0:
        return np.zeros(0, dtype=np.int64)
    ids, g = np.unique(g, return_inverse=True)
    k = len(ids)
    C = sp.csr_matrix(A)
    rows = np.repeat(np.arange(m), np.diff(C.indptr))
    Q = sp.csc_matrix((np.ones(len(rows)), (g[C.indices], g[rows])), shape=(k, k))
    Q.sum_duplicates()
    rank = np.empty(k, dtype=np.int64)
    rank[metis_order(Q)] = np.arange(k)
    return np.argsort(rank[g], kind="stable").astype(np.int64)


def subdivision_order_key(T0: np.ndarray, n0: int, cells: np.ndarray) -> np.ndarray:
    """(n,) int64 — a sort key that orders the vertices of a mesh refined from the coarse triangles ``T0``
    (t0, 3) over ``n0`` vertices for a Cholesky factorization, from their coarse ``cells``
    (:func:`smocknb.geometry.arap.subdivide` with ``cells=True``).

    METIS orders the coarse mesh's vertex graph (nested dissection), and every cell is numbered with its
    lowest-ranked corner: a coarse separator separates the refined mesh too, because no coarse triangle
    has corners on both of its sides, so only the cells whose corners all lie in the separator (its
    vertices, the edges and triangles between them) take part in the refined separator. The fine graph is
    never ordered: at 112K unknowns the order costs a tenth of METIS on all of them for about 10 % more
    factor entries (``python bench/preview.py --sizes 100000 --phases``)."""
    T0 = np.asarray(T0, dtype=np.int64)
    c = np.asarray(cells, dtype=np.int64)
    E = np.sort(T0[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    key = np.unique(E[:, 0] * n0 + E[:, 1])  # the edges in the order of the first level's midpoints
    E = np.stack([key // n0, key % n0], axis=1)
    if len(c) and c.max() >= n0 + len(E) + len(T0):
        raise ValueError("cells do not belong to this coarse mesh (ids beyond its vertices, edges and triangles)")
    W = sp.csc_matrix((np.ones(2 * len(E) + n0), (np.concatenate([E[:, 0], E[:, 1], np.arange(n0)]),
                                                  np.concatenate([E[:, 1], E[:, 0], np.arange(n0)]))),
                      shape=(n0, n0))
    rank = np.empty(n0, dtype=np.int64)
    rank[metis_order(W)] = np.arange(n0)
    # within a corner's block: its triangles, then its edges, then the vertex itself
    cell_key = np.concatenate([3 * rank + 2, 3 * np.minimum(rank[E[:, 0]], rank[E[:, 1]]) + 1,
                               3 * rank[T0].min(axis=1)]) if len(T0) else 3 * rank + 2
    return cell_key[c]


class CholmodFactor:
    """Sparse Cholesky of an SPD matrix by CHOLMOD in a given order (its simplicial factor, postordered):
    ``solve(B)`` for (n,) or (n, c) ``B``.

    Raises ImportError when CHOLMOD cannot be called (:func:`cholmod_direct_available`), ValueError when the
    matrix is not positive definite or a right-hand side has another number of rows, RuntimeError when CHOLMOD
    fails otherwise. Threads may share a factor: its solves take turns in its CHOLMOD workspace. A copy of a
    factor is the factor itself (its workspace and factor are freed once)."""

    ll = 1

    def __init__(self, A: sp.spmatrix, perm: np.ndarray) -> None:
        lib = _cholmod_library()
        if lib is None:
            raise ImportError("CHOLMOD (the cholespy wheel's library) is not available")
        self._lib = lib
        C = sp.csc_matrix(A)
        C.sum_duplicates()
        C.sort_indices()
        self.n = C.shape[0]
        self.shape = C.shape
        self._L = None
        self._lock = threading.Lock()  # the workspace ``_buf`` is CHOLMOD's scratch space: one call at a time
        self._buf = _simplicial_common(lib, _CHOLMOD_GIVEN, self.ll)  # LLᵀ as cholespy
        S, keep = _symmetric_view(C)
        p = np.ascontiguousarray(perm, dtype=np.int32)
        if p.shape != (self.n,):
            raise ValueError(f"perm must have shape ({self.n},); got {p.shape}")
        self._L = lib.cholmod_analyze_p(ctypes.byref(S), p.ctypes.data, None, 0, self._buf)
        if not self._L:
            raise RuntimeError("CHOLMOD's symbolic analysis failed")
        self.L_nnz = int(_Common.from_buffer(self._buf).method[0].lnz)
        ok = lib.cholmod_factorize(ctypes.byref(S), self._L, self._buf)
        del keep
        if not ok:  # out of memory or another failure (a matrix not positive definite returns true)
            raise RuntimeError("CHOLMOD's numeric factorization failed")
        if _FactorHead.from_address(self._L).minor < self.n:
            raise ValueError("CHOLMOD: the matrix is not positive definite")

    def solve(self, B: np.ndarray) -> np.ndarray:
        B = np.asarray(B, dtype=np.float64)
        if B.ndim not in (1, 2) or B.shape[0] != self.n:
            raise ValueError(f"the right-hand side must have shape ({self.n},) or ({self.n}, c); got {B.shape}")
        cols = np.ascontiguousarray(B.reshape(self.n, -1).T)  # (c, n): column-major (n, c) for CHOLMOD
        return _dense_solve(self._lib, self._L, self._buf, self._lock, cols, False).reshape(B.shape)

    def __copy__(self) -> CholmodFactor:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> CholmodFactor:
        return self

    def __del__(self) -> None:
        lib, L = getattr(self, "_lib", None), getattr(self, "_L", None)
        if lib is None or not hasattr(self, "_buf"):
            return
        if L:
            ptr = _c_void_p(L)
            lib.cholmod_free_factor(ctypes.byref(ptr), self._buf)
        lib.cholmod_finish(self._buf)
        self._L = None
