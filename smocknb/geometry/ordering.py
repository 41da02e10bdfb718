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
