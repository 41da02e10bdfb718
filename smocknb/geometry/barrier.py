"""An injectivity barrier for flat fabric layouts: keeps every vertex away from the segments it is not on.

Two segments of a continuously moving layout can only begin to cross when an endpoint of one touches the
other. So a residual per (vertex, segment) pair that grows as their distance ``d`` falls below ``δ``,

    r = √w · (1 − d / δ)    for d < δ,   0 otherwise,

pushes stitching lines and underlay edges apart before they meet (its square is C¹ in the layout). The
optimizer's line search rejects any step that crosses anyway, so the barrier only has to steer. Pairs that
are already closer than ``δ`` in the start layout, a vertex and a segment of the same underlay triangle
(the flip guard covers those) and a vertex on the segment's own stitching line are left out, unless that vertex
is on an underlay edge: folding onto its line's segment it would take that edge across it.

Candidate pairs come from one grid search with a margin (:func:`point_box_pairs`: every vertex in a segment's
box widened by reach and margin) and are reused while no vertex has moved by more than half of it (the same
reasoning as :class:`smocknb.validity.CrossingGuard`), moves measured after the rigid motion that best aligns
the layout with the reference (:func:`rigidly_onto`); all of it is vectorised.
The reference is kept per vertex: when a few vertices have moved farther, only their reference and the
pairs they take part in (as the vertex, or as an end of the segment) are renewed. A layout that has only
deformed smoothly since the reference keeps its candidates whatever its vertices' moves
(:func:`drift_bound`: nearby vertices move together, so no pair that is not a candidate has come within reach).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

from .lsq import sorted_unique


def point_segment_distance(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                               np.ndarray]:
    """Distances (k,) of points P to segments AB (all (k, 2)), the parameter t (k,) of the closest point
    ``A + t (B − A)`` and the unit vector (k, 2) from it to P."""
    # per coordinate: numpy's reductions over the short axis of a (k, 2) array are many times slower
    abx, aby = B[:, 0] - A[:, 0], B[:, 1] - A[:, 1]
    apx, apy = P[:, 0] - A[:, 0], P[:, 1] - A[:, 1]
    t = np.clip((apx * abx + apy * aby) / np.maximum(abx * abx + aby * aby, 1e-300), 0.0, 1.0)
    wx, wy = P[:, 0] - (A[:, 0] + t * abx), P[:, 1] - (A[:, 1] + t * aby)
    d = np.sqrt(wx * wx + wy * wy)
    dd = np.maximum(d, 1e-300)
    return d, t, np.stack([wx / dd, wy / dd], axis=1)


def median(x: np.ndarray) -> float:
    """``float(np.median(x))`` of a 1-D float array ``x`` (the same value, NaN included: the middle one, or
    the mean of the middle two), by one partition: several times faster on the short arrays of a candidate
    search, where ``np.median``'s own checks cost more than its partition."""
    n = len(x)
    if n == 0:
        return float(np.median(x))  # (nan, with numpy's warning)
    h = n // 2
    # the last position too: the largest entry, NaN if there is one (a NaN makes the median NaN)
    p = np.partition(x, (h - 1, h, n - 1) if n % 2 == 0 else (h, n - 1))
    if np.isnan(p[-1]):
        return float("nan")
    return float(p[h]) if n % 2 else float((p[h - 1] + p[h]) / 2)


def row_norms(D: np.ndarray) -> np.ndarray:
    """(k,) lengths of the rows of ``D`` (k, 2) (per coordinate: faster than ``np.linalg.norm(D, axis=1)``)."""
    x, y = D[:, 0], D[:, 1]
    return np.sqrt(x * x + y * y)


def rigidly_onto(Y: np.ndarray, R: np.ndarray, within: float) -> np.ndarray:
    """(n, 2) — the layout ``Y`` moved by the rigid motion (rotation and translation, least squares) that
    brings it closest to the reference ``R`` (n, 2), or ``Y`` itself when that leaves more vertices farther
    than ``within`` from their reference (a few far moves can turn the least-squares fit a little).

    Distances and crossings do not change under a rigid motion, so candidate pairs found at ``R`` may be
    tested against the moved layout. An optimizer's layout drifts as a whole (its gauge pins one vertex,
    and a small turn about it moves the far side of a large fabric by many segment lengths: measured with
    ARROW at 3,000 lines, up to 10 % of the vertices per round beyond half the margin, none once aligned), so
    measured this way far fewer steps count as far moves that renew the candidates."""
    if len(Y) < 3:
        return Y
    Y = np.asarray(Y, dtype=np.float64)
    R = np.asarray(R, dtype=np.float64)
    # a dozen whole-array operations, the sums by BLAS: on the ~1,000 vertices of a small design the calls'
    # fixed cost, not their arithmetic, is what a fit costs (per coordinate it took three times as many)
    w = np.full(len(Y), 1.0 / len(Y))
    cr = w @ R
    A, B = Y - w @ Y, R - cr
    M = A.T @ B  # Σ a_i b_j over the vertices (2, 2)
    # the 2D rotation minimising |A Qᵀ − B|: angle of (Σ a × b, Σ a · b)
    th = np.arctan2(float(M[0, 1] - M[1, 0]), float(M[0, 0] + M[1, 1]))
    c, s = float(np.cos(th)), float(np.sin(th))
    moved = A @ np.array([[c, s], [-s, c]]) + cr
    w2 = within * within
    D = moved - R
    far = np.count_nonzero(np.einsum("ij,ij->i", D, D) > w2)
    if far == 0:  # (no vertex of Y itself can be fewer)
        return moved
    E = Y - R
    return moved if far <= np.count_nonzero(np.einsum("ij,ij->i", E, E) > w2) else Y


def point_box_pairs(P: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All pairs (v, s) of points ``P`` (n, 2) and axis-aligned boxes ``[lo_s, hi_s]`` (k, 2) with the point in
    the (closed) box, as two (m,) int64 arrays in no particular order.

    A uniform grid (cell about the median box side, coarsened while the boxes would fill more than about 8·k
    cell entries) holds the points sorted by cell once, with every cell's first position; every box is entered
    in the cells it covers and takes the points of each; an exact containment test keeps the pairs. Each point
    lies in one cell, so no pair is found twice. Numpy only (cheaper than KD-tree queries at the boxes' radii)."""
    k, n = len(lo), len(P)
    empty = np.zeros(0, dtype=np.int64)
    if k == 0 or n == 0:
        return empty, empty
    # per coordinate and contiguous: reductions over the short axis and gathers from strided columns are slow
    px, py = np.ascontiguousarray(P[:, 0]), np.ascontiguousarray(P[:, 1])
    lx, ly = np.ascontiguousarray(lo[:, 0]), np.ascontiguousarray(lo[:, 1])
    hx, hy = np.ascontiguousarray(hi[:, 0]), np.ascontiguousarray(hi[:, 1])
    ox, oy = min(float(px.min()), float(lx.min())), min(float(py.min()), float(ly.min()))
    span = max(max(float(px.max()), float(hx.max())) - ox, max(float(py.max()), float(hy.max())) - oy)
    side = np.maximum(hx - lx, hy - ly)
    h = max(median(side), span / (2.0 * np.sqrt(max(k, n))), 1e-300)
    while True:
        c0x, c1x = np.floor((lx - ox) / h).astype(np.int64), np.floor((hx - ox) / h).astype(np.int64)
        c0y, c1y = np.floor((ly - oy) / h).astype(np.int64), np.floor((hy - oy) / h).astype(np.int64)
        nx = c1x - c0x + 1
        cells = nx * (c1y - c0y + 1)
        if int(cells.sum()) <= 8 * k or h >= span:
            break
        h *= 2.0
    qx, qy = np.floor((px - ox) / h).astype(np.int64), np.floor((py - oy) / h).astype(np.int64)
    width = max(int(c1x.max()), int(qx.max())) + 1
    ncell = (max(int(c1y.max()), int(qy.max())) + 1) * width  # at most about 4·max(k, n) cells
    pkey = qy * width + qx
    po = np.argsort(pkey, kind="stable")
    start = np.zeros(ncell + 1, dtype=np.int64)  # the points of cell c: po[start[c]:start[c + 1]]
    np.cumsum(np.bincount(pkey, minlength=ncell), out=start[1:])
    box = np.repeat(np.arange(k), cells)
    local = np.arange(len(box)) - np.repeat(np.cumsum(cells) - cells, cells)
    nxb = nx.take(box)
    key = (c0y.take(box) + local // nxb) * width + c0x.take(box) + local % nxb
    first = start.take(key)
    count = start.take(key + 1) - first
    s = np.repeat(box, count)
    v = po.take(np.arange(len(s)) + np.repeat(first - (np.cumsum(count) - count), count))
    vx, vy = px.take(v), py.take(v)
    inside = np.flatnonzero((lx.take(s) <= vx) & (vx <= hx.take(s)) & (ly.take(s) <= vy) & (vy <= hy.take(s)))
    return v.take(inside), s.take(inside)


def _frame(R: np.ndarray) -> tuple[list[np.ndarray], list[float], float, float]:
    """``R`` (n, 2)'s coordinate columns (contiguous), its lower corner, its extent (the larger side) and its
    largest absolute coordinate: what every level of :func:`drift_bound` takes from the reference."""
    cols = [np.ascontiguousarray(R[:, c]) for c in range(2)]
    lo = [float(c.min()) for c in cols]
    hi = [float(c.max()) for c in cols]
    span = max(hi[c] - lo[c] for c in range(2))
    return cols, lo, span, float(np.abs(np.array(lo + hi)).max())  # (NaN if R has one, as np.abs(R).max())


def _block_grid(R: np.ndarray, side: float, frame: tuple[Any, ...] | None = None
                ) -> tuple[float, np.ndarray, int, int, int]:
    """The cells of :func:`block_spread` over ``R`` (n, 2) for ``side``: ``(the side used, the cell of every
    coordinate (2n,) — x then y, the y ones offset by the cells' count —, cells, columns, rows)``. They depend
    on the reference alone: :func:`drift_bound` keeps them while it does not change (``grids``), and its
    :func:`_frame` (``frame``)."""
    cols, lo, span, _ = _frame(R) if frame is None else frame
    side = max(float(side), span / (2.0 * np.sqrt(len(R))), 1e-300)  # at most ~4 n cells
    cx, cy = (np.minimum(np.floor((cols[c] - lo[c]) / side), 1e9).astype(np.int64) for c in range(2))
    nx, ny = int(cx.max()) + 2, int(cy.max()) + 2  # an empty column and row beyond the last
    cid = cy * nx + cx
    return side, np.concatenate([cid, cid + nx * ny]), nx * ny, nx, ny


def block_spread(R: np.ndarray, U: np.ndarray, side: float,
                 grid: tuple[float, np.ndarray, int, int, int] | None = None,
                 spread: bool = True) -> tuple[float, float, float]:
    """How much the displacements ``U`` (n, 2) of points at ``R`` (n, 2) differ within every block of 2 × 2
    cells of a grid of square cells of ``side`` over ``R``, and over all points: ``(largest block spread,
    spread, the side used)`` (wider than ``side`` where that would make more than about 4 n cells). The spread
    of a set of displacements is half the diagonal of their bounding box: each of them lies that close to the
    box's centre, one common translation.

    Two points at ``R`` whose per-axis distances are below ``side`` lie in one block, so their distance changes
    by at most twice the largest block spread; farther points by at most twice the spread. An optimizer's
    layout deforms smoothly as its weights change: its far parts drift apart by more than a guard's margin
    (and no rigid motion brings them back) while nearby vertices keep their distances, so the block spread
    stays small where the distance of every vertex from its reference does not. ``spread=False``: the spread
    over all points is not measured (nan in its place), for a caller that has it."""
    if len(R) == 0:
        return 0.0, 0.0, float(side)
    # per coordinate (see :func:`row_norms`); both coordinates in one array of 2 × cells (``grid``: the cells of
    # :func:`_block_grid` for ``R`` and ``side``, when the caller kept them)
    side, cid, cells, nx, ny = grid if grid is not None else _block_grid(R, side)
    u = U.T.ravel()  # x then y, like ``cid``
    lo_flat, hi_flat = np.full(2 * cells, np.inf), np.full(2 * cells, -np.inf)
    np.minimum.at(lo_flat, cid, u)
    np.maximum.at(hi_flat, cid, u)
    mn, mx = lo_flat.reshape(2, ny, nx), hi_flat.reshape(2, ny, nx)
    bmn = np.minimum(np.minimum(mn[:, :-1, :-1], mn[:, 1:, :-1]), np.minimum(mn[:, :-1, 1:], mn[:, 1:, 1:]))
    bmx = np.maximum(np.maximum(mx[:, :-1, :-1], mx[:, 1:, :-1]), np.maximum(mx[:, :-1, 1:], mx[:, 1:, 1:]))
    w = np.where(bmx >= bmn, bmx - bmn, 0.0)  # an empty block: no spread
    blocks = 0.5 * float(np.sqrt(np.max(w[0] * w[0] + w[1] * w[1])))
    return blocks, _spread(U) if spread else np.nan, side


def _spread(U: np.ndarray) -> float:
    """Half the diagonal of the bounding box of the displacements ``U`` (n, 2)."""
    wx, wy = float(U[:, 0].max() - U[:, 0].min()), float(U[:, 1].max() - U[:, 1].min())
    return 0.5 * float(np.sqrt(wx * wx + wy * wy))


def drift_bound(R: np.ndarray, U: np.ndarray, extra: float, gap: float, unit: float, need: float = 0.0,
                grids: dict[Any, Any] | None = None) -> float:
    """A lower bound, after the displacements ``U`` (n, 2) of the points ``R`` (n, 2), of the distance of any
    two point sets (segments, a vertex and a segment) that were at least ``gap`` apart at ``R`` and span at
    most their distance plus ``extra`` along each axis there (negative: no bound). ``need``: the bound the
    caller asks for; once the bound is no larger, the levels left are not measured (it can only fall) and
    the bound so far is returned.

    Blocks of :func:`block_spread` over cells of sides ``s_k = extra + unit · 4^k`` (k = 0, 1, …, up to the
    layout's extent): a pair that shares no block of side ``s_(k−1)`` was at least ``s_(k−1) − extra`` apart,
    and a pair in one block of side ``s_k`` comes closer by at most twice that level's largest block spread.
    The bound is the least over the levels (the last: all points, one block). A layout that deforms smoothly
    has small block spreads on the small levels and large distances on the large ones, so it keeps its bound
    while its far parts drift apart by more than ``gap``.

    ``grids``: a dict the caller keeps for one reference ``R`` (and empties when ``R`` changes, also in place):
    the levels' cells and ``R``'s extent, which depend on ``R`` alone, are kept there for the next call."""
    if len(R) == 0:
        return float(gap)
    sw = _spread(U)
    if not np.isfinite(sw):  # a step that left the layout undefined somewhere: no bound
        return -np.inf
    grids = {} if grids is None else grids
    if "frame" not in grids:
        grids["frame"] = _frame(R)
    frame = grids["frame"]
    span = frame[2]
    # a rounding slack on the safe side
    slack = 1e-12 * (frame[3] + float(np.abs(U).max()))
    if gap - 2.0 * sw > need:  # all points as one block: enough
        return (gap - 2.0 * sw) * (1 - 1e-9) - slack
    bound, near = np.inf, float(gap)  # ``near``: how far apart a pair not in one block of the last level was
    k = 0
    while True:
        side = extra + unit * 4.0 ** k
        if side not in grids:
            grids[side] = _block_grid(R, side, frame)
        sb, _, side = block_spread(R, U, side, grids[side], spread=False)  # the spread of all: ``sw``
        bound = min(bound, near - 2.0 * sb)
        if bound <= need:
            break
        near = max(float(gap), side - extra)
        # every later level's bound is at least near − 2 sw (no block spreads more than all points)
        if side >= span or near - 2.0 * sw >= bound:
            bound = min(bound, near - 2.0 * sw)
            break
        k += 1
    return bound * (1 - 1e-9) - slack


class InjectivityBarrier:
    """Barrier residuals of a layout with ``n`` vertices over its segments ``S`` (s, 2).

    Parameters
    ----------
    Y0 : (n, 2) float64 start layout (must be valid: no crossings)
    S : (s, 2) int64 segments (stitching-line segments and underlay edges)
    owner : (s,) int64 — the stitching line of a segment, −1 for underlay edges
    vertex_line : (n,) int64 — the stitching line of each vertex (−1: none)
    triangles : (t, 3) int64 underlay triangles
    delta : float — the barrier's reach (layout units)
    weight : float — w
    """

    REFRESH = 0.05  # largest fraction of moved vertices whose pairs are renewed alone (more: a full search)
    MARGIN = 4.0  # the candidates' margin beyond the reach, in reaches (2: 10 % slower at 241 and 3,000 lines)
    # also search afresh when only the reference's age keeps the clearance bound from answering steps of
    # RENEW_STEPS times the size just made (on against off, python bench/optimize_case.py --without renew on the
    # reference cases, paired CPU ratios beside other jobs: TWISTED_SQUARE 0.91,
    # LEAF 0.96, but ARROW 1.02-1.06 and ARROW at 3,000 lines on builtin:saddle 1.06: off)
    RENEW_CLEAR = False
    RENEW_STEPS = 1.0

    def __init__(self, Y0: np.ndarray, S: np.ndarray, owner: np.ndarray, vertex_line: np.ndarray,
                 triangles: np.ndarray, delta: float, weight: float = 1.0) -> None:
        self.S = np.asarray(S, dtype=np.int64).reshape(-1, 2)
        self._S0, self._S1 = np.ascontiguousarray(self.S[:, 0]), np.ascontiguousarray(self.S[:, 1])
        self.owner = np.asarray(owner, dtype=np.int64)
        self.vline = np.asarray(vertex_line, dtype=np.int64)
        self.n = len(Y0)
        # a vertex on an underlay edge keeps its pairs with its own line's other segments: passing through one,
        # it takes its edges across that segment, a crossing the optimizer's line search rejects
        self._edged = np.zeros(self.n, dtype=bool)
        self._edged[self.S[self.owner < 0].ravel()] = True
        self.delta = float(delta)
        self.sw = float(np.sqrt(weight))
        ns = len(self.S)
        T = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        # (vertex, segment) keys of a triangle's vertex and its opposite edge, in both edge directions
        seg_key = {}
        if ns:
            a = np.minimum(self.S[:, 0], self.S[:, 1])
            b = np.maximum(self.S[:, 0], self.S[:, 1])
            seg_key = {"keys": a * self.n + b, "ids": np.arange(ns)}
        excl = []
        if len(T) and ns:
            order = np.argsort(seg_key["keys"])
            sk = seg_key["keys"][order]
            for k in range(3):
                v, e0, e1 = T[:, k], T[:, (k + 1) % 3], T[:, (k + 2) % 3]
                key = np.minimum(e0, e1) * self.n + np.maximum(e0, e1)
                pos = np.clip(np.searchsorted(sk, key), 0, len(sk) - 1)
                hit = sk[pos] == key
                excl.append(v[hit] * ns + seg_key["ids"][order[pos[hit]]])
        self._ns = ns
        self._margin = 0.0
        self._ref: np.ndarray | None = None
        self._grids: dict[Any, Any] = {}  # :func:`drift_bound`'s cells over the reference (emptied when it changes)
        self._lmax = 0.0  # the longest segment at the reference
        self._v = self._s = np.zeros(0, dtype=np.int64)
        self._excluded = sorted_unique(np.concatenate(excl)) if excl else np.zeros(0, dtype=np.int64)
        # a lower bound of the distance of every pair that is not a candidate, at the layout the candidates were
        # last renewed for (:meth:`_candidates`), and the last layout with no pair within reach with half its
        # clearance beyond the reach (:meth:`triplets`)
        self._far = np.inf
        self._clear: tuple[np.ndarray, float] | None = None
        e0 = np.zeros(0, dtype=np.int64)
        self._none = (np.zeros(0), e0, e0, np.zeros(0))
        Y0 = np.asarray(Y0, dtype=np.float64)
        v, s = self._candidates(Y0)
        # rows gathered by ``take``: the values of ``Y0[v]``, several times faster on an (n, 2) array
        d = point_segment_distance(Y0.take(v, axis=0), Y0.take(self._S0[s], axis=0), Y0.take(self._S1[s], axis=0))[0]
        near = d < self.delta
        self._excluded = sorted_unique(np.concatenate([self._excluded, v[near] * ns + s[near]]))
        # the candidates at Y0 without the newly excluded pairs: what a second search at Y0 would find
        self._v, self._s = v[~near], s[~near]

    def _candidates(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The candidate pairs for ``Y`` (n, 2), renewed as needed; sets ``_far``, a lower bound of the distance
        at ``Y`` of every pair that is not one (their distance at the per-vertex reference exceeds reach +
        margin, and each vertex has moved at most ``drift`` from it: at least reach + margin − 2 · drift)."""
        if self._ns == 0 or self.n == 0:
            self._far = np.inf
            return self._v, self._s
        if self._ref is not None:
            Ya = rigidly_onto(Y, self._ref, 0.5 * self._margin)  # the pairs' distances are those of Y
            drift = row_norms(Ya - self._ref)
            moved = drift > 0.5 * self._margin
            k = int(moved.sum())
            if k == 0:
                self._far = self.delta + self._margin - 2.0 * float(drift.max(initial=0.0))
                return self._v, self._s
            # or no pair that is not a candidate has come within reach (a smooth deformation: drift_bound), which
            # cannot be shown once a segment's length has changed by the margin or more: its two ends lie in one
            # block, whose spread is at least half their relative displacement, so the bound is at most reach +
            # margin less that change (a rounding slack on the side of trying)
            R = self._ref
            change = float(np.abs(row_norms(Y.take(self._S1, axis=0) - Y.take(self._S0, axis=0))
                                  - row_norms(R.take(self._S1, axis=0) - R.take(self._S0, axis=0))).max(initial=0.0))
            bound = -np.inf if change >= self._margin * (1 + 1e-6) + 1e-12 * self._lmax else \
                drift_bound(R, Ya - R, self._lmax, self.delta + self._margin, self._margin, need=self.delta,
                            grids=self._grids)
            if bound > self.delta:
                self._far = bound
                return self._v, self._s
            if k <= self.REFRESH * self.n and k * (self._ns + 6 * self.n) <= 4_000_000:
                self._refresh(Ya, moved)
                self._far = self.delta + self._margin - 2.0 * float(row_norms(Ya - self._ref).max(initial=0.0))
                return self._v, self._s
        self._search(Y)
        self._far = self.delta + self._margin
        return self._v, self._s

    def _search(self, Y: np.ndarray) -> None:
        """The full search: every pair within reach and margin at ``Y`` (n, 2), which becomes the reference."""
        A, B = Y[self.S[:, 0]], Y[self.S[:, 1]]
        # a wider margin than the reach: rebuilt less often; the pairs kept are filtered by their distance, so
        # the pairs evaluated on every step stay few
        self._margin = max(self.MARGIN * self.delta, 1e-300)
        pad = self.delta + self._margin
        # every pair within ``pad`` has its vertex in the segment's box widened by ``pad`` (a grid of the
        # vertices against the boxes, :func:`point_box_pairs`; cheaper than KD-tree queries at the segments'
        # half-lengths plus ``pad``, which long segments widen); each vertex moves ≤ margin / 2 before the next
        # search, so a pair farther than reach + margin now cannot come within reach
        v, s = point_box_pairs(Y, np.minimum(A, B) - pad, np.maximum(A, B) + pad)
        self._set(*self._keep(Y, v, s))
        self._ref = Y.copy()
        self._grids = {}
        self._lmax = float(row_norms(B - A).max(initial=0.0))

    def _set(self, v: np.ndarray, s: np.ndarray) -> None:
        """Keep the pairs in (vertex, segment) order: the residuals' order then does not depend on when the
        candidates were searched."""
        o = np.argsort(v * self._ns + s)
        self._v, self._s = v[o], s[o]

    def _keep(self, R: np.ndarray, v: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Of the pairs (v, s), those of a vertex off the segment and off its line (unless the vertex is on an
        underlay edge), within reach + margin at ``R`` and not excluded."""
        # gathers with ``take`` from contiguous columns (strided (k, 2) columns cost several times as much);
        # the distance's arithmetic is :func:`point_segment_distance`'s
        S0, S1 = self._S0, self._S1
        own = self.owner.take(s)
        ok = np.flatnonzero((S0.take(s) != v) & (S1.take(s) != v)
                            & ~((own >= 0) & (own == self.vline.take(v)) & ~self._edged.take(v)))
        v, s = v.take(ok), s.take(ok)
        rx, ry = np.ascontiguousarray(R[:, 0]), np.ascontiguousarray(R[:, 1])
        a, b = S0.take(s), S1.take(s)
        ax, ay, px, py = rx.take(a), ry.take(a), rx.take(v), ry.take(v)
        abx, aby = rx.take(b) - ax, ry.take(b) - ay
        apx, apy = px - ax, py - ay
        t = np.clip((apx * abx + apy * aby) / np.maximum(abx * abx + aby * aby, 1e-300), 0.0, 1.0)
        wx, wy = px - (ax + t * abx), py - (ay + t * aby)
        ok = np.flatnonzero(np.sqrt(wx * wx + wy * wy) <= self.delta + self._margin)
        v, s = v.take(ok), s.take(ok)
        key = v * self._ns + s
        ex = self._excluded  # sorted: a binary search instead of ``np.isin``'s hashing
        ok = ex[np.minimum(np.searchsorted(ex, key), len(ex) - 1)] != key if len(ex) else np.ones(len(key), dtype=bool)
        return v[ok], s[ok]

    def _refresh(self, Y: np.ndarray, moved: np.ndarray) -> None:
        """Renew the reference of the ``moved`` vertices (n,) bool and every pair they take part in."""
        assert self._ref is not None
        R = self._ref
        R[moved] = Y[moved]
        self._grids = {}
        touched = moved[self.S[:, 0]] | moved[self.S[:, 1]]
        keep = ~(moved[self._v] | touched[self._s])
        A, B = R[self.S[:, 0]], R[self.S[:, 1]]
        pad = self.delta + self._margin
        lo, hi = np.minimum(A, B) - pad, np.maximum(A, B) + pad
        mv, ts = np.flatnonzero(moved), np.flatnonzero(touched)
        P = R[mv]  # moved vertices against every segment's box
        p, s1 = np.nonzero((lo[None, :, 0] <= P[:, None, 0]) & (P[:, None, 0] <= hi[None, :, 0])
                           & (lo[None, :, 1] <= P[:, None, 1]) & (P[:, None, 1] <= hi[None, :, 1]))
        s2, v2 = np.nonzero((lo[ts, None, 0] <= R[None, :, 0]) & (R[None, :, 0] <= hi[ts, None, 0])
                            & (lo[ts, None, 1] <= R[None, :, 1]) & (R[None, :, 1] <= hi[ts, None, 1]))
        other = ~moved[v2]  # a moved vertex's pairs were all found above
        v, s = self._keep(R, np.concatenate([mv[p], v2[other]]), np.concatenate([s1, ts[s2[other]]]))
        self._lmax = max(self._lmax, float(row_norms(B[ts] - A[ts]).max(initial=0.0)))
        self._set(np.concatenate([self._v[keep], v]), np.concatenate([self._s[keep], s]))

    def residuals(self, Y: np.ndarray, n_unknowns: int, row0: int = 0
                  ) -> tuple[np.ndarray, sp.coo_matrix]:
        """Active residuals (k,) at ``Y`` (n, 2) and their (k, n_unknowns) Jacobian over ``Y.ravel()``."""
        r, rows, cols, vals = self.triplets(Y)
        return r, sp.coo_matrix((vals, (rows, cols)), shape=(len(r), n_unknowns))

    def triplets(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Active residuals (k,) and their Jacobian as COO triplets ``rows, cols, vals`` (6k,) each, no
        duplicate (row, column) pairs: what :meth:`residuals` returns without building a sparse matrix.

        A layout with no pair within reach is kept with its clearance ``c`` (a lower bound of every pair's
        distance: the candidates' measured, the others' ``_far``); while every vertex of ``Y`` lies less than
        ``(c − δ) / 2`` from it, ``Y`` has none either (a vertex and every point of a segment move less than
        that, so a pair's distance falls by less than ``c − δ``) and is answered without renewing the
        candidates or measuring them (late in an optimization most steps are that small). The answer is the
        same either way: the active pairs are every pair within reach (the candidates are complete)."""
        step = np.inf  # how far ``Y`` lies from the layout kept with its clearance
        if self._clear is not None:
            Yc, half = self._clear
            if Yc.shape == Y.shape:
                step = float(row_norms(Y - Yc).max(initial=0.0))
                if step < half:
                    return self._none
        v, s = self._candidates(Y)
        a, b = self.S[s, 0], self.S[s, 1]
        d, t, u = point_segment_distance(Y[v], Y[a], Y[b])
        dmin = float(d.min(initial=np.inf))
        if self.RENEW_CLEAR and dmin > self.delta and self._far < dmin \
                and 2.0 * self.RENEW_STEPS * step < min(dmin, self.delta + self._margin) - self.delta:
            # the candidates' own distances leave room, the others' bound (an aged reference) does not, and a
            # clearance at a fresh reference would have answered this step: a full search makes ``Y`` the
            # reference, so that the next steps of this size are answered by the clearance
            self._search(Y)
            self._far = self.delta + self._margin
            v, s = self._v, self._s
            a, b = self.S[s, 0], self.S[s, 1]
            d, t, u = point_segment_distance(Y[v], Y[a], Y[b])
            dmin = float(d.min(initial=np.inf))
        clear = min(self._far, dmin)
        if clear > self.delta:
            # a rounding slack on the safe side
            half = 0.5 * (clear - self.delta) * (1 - 1e-9) - 1e-12 * float(np.abs(Y).max(initial=0.0)) \
                if np.isfinite(clear) else np.inf
            self._clear = (np.array(Y, dtype=np.float64), half) if half > 0 else None
            return self._none
        self._clear = None
        on = d < self.delta
        v, a, b, d, t, u = v[on], a[on], b[on], d[on], t[on], u[on]
        k = len(v)
        r = self.sw * (1.0 - d / self.delta)
        g = -(self.sw / self.delta)
        # ∂d/∂p = u, ∂d/∂a = −(1 − t) u, ∂d/∂b = −t u (the closest point's own motion is orthogonal to u)
        vals = g * np.concatenate([u, -(1 - t)[:, None] * u, -t[:, None] * u], axis=1)
        cols = np.stack([2 * v, 2 * v + 1, 2 * a, 2 * a + 1, 2 * b, 2 * b + 1], axis=1)
        return r, np.repeat(np.arange(k), 6), cols.ravel(), vals.ravel()

    def energy(self, Y: np.ndarray) -> float:
        r, _ = self.residuals(Y, 2 * self.n)
        return float(r @ r)


class CollapseBarrier:
    """Keeps triangles of a layout from collapsing: ``r = √w · (1 − A / (τ A₀))`` when a triangle's signed
    area ``A`` (oriented like its start area ``A₀``) falls below ``τ A₀``, 0 otherwise.

    Rigid underlay triangles keep their shape in a valid design, so the term is idle there; it matters when
    the closed points slide: three closed points may then drift onto one line, and a degenerate cell costs
    E_shape nothing while the flip guard blocks every step that would pass through it.

    Parameters
    ----------
    Y0 : (n, 2) float64 start layout ; T : (t, 3) int64 triangles ; tau : float ; weight : float — w
    """

    def __init__(self, Y0: np.ndarray, T: np.ndarray, tau: float = 0.25, weight: float = 1.0) -> None:
        self.T = np.asarray(T, dtype=np.int64).reshape(-1, 3)
        A0 = signed_area(np.asarray(Y0, dtype=np.float64), self.T)
        self.sign = np.where(A0 < 0, -1.0, 1.0)
        self.floor = tau * np.abs(A0)
        self.sw = float(np.sqrt(weight))
        e = np.zeros(0, dtype=np.int64)
        self._none = (np.zeros(0), e, e, np.zeros(0))  # no active triangle (the usual case): no triplets

    def residuals(self, Y: np.ndarray, n_unknowns: int) -> tuple[np.ndarray, sp.coo_matrix]:
        """Active residuals (k,) at ``Y`` (n, 2) and their (k, n_unknowns) Jacobian over ``Y.ravel()``."""
        r, rows, cols, vals = self.triplets(Y)
        return r, sp.coo_matrix((vals, (rows, cols)), shape=(len(r), n_unknowns))

    def triplets(self, Y: np.ndarray, areas: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Active residuals (k,) and their Jacobian as COO triplets ``rows, cols, vals`` (6k,) each (no
        duplicate (row, column) pairs), without building a sparse matrix. ``areas``: the triangles' signed
        areas at ``Y`` (:func:`signed_area`), when the caller has them."""
        A = self.sign * (signed_area(Y, self.T) if areas is None else areas)
        on = np.flatnonzero(A < self.floor)
        if len(on) == 0:
            return self._none
        T = self.T[on]
        p0, p1, p2 = Y[T[:, 0]], Y[T[:, 1]], Y[T[:, 2]]
        r = self.sw * (1.0 - A[on] / self.floor[on])
        # ∂A/∂p_k = ½ J (p_{k+1} − p_{k+2})ᵀ rotated: (y_{k+1} − y_{k+2}, x_{k+2} − x_{k+1}) / 2
        grads = [0.5 * np.stack([q1[:, 1] - q2[:, 1], q2[:, 0] - q1[:, 0]], axis=1)
                 for q1, q2 in ((p1, p2), (p2, p0), (p0, p1))]
        g = (-(self.sw * self.sign[on] / self.floor[on]))[:, None] * np.concatenate(grads, axis=1)
        cols = np.stack([2 * T[:, 0], 2 * T[:, 0] + 1, 2 * T[:, 1], 2 * T[:, 1] + 1, 2 * T[:, 2],
                         2 * T[:, 2] + 1], axis=1)
        return r, np.repeat(np.arange(len(on)), 6), cols.ravel(), g.ravel()


def signed_area(Y: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(t,) signed areas of triangles T (t, 3) in a 2D layout Y (n, 2), positive counter-clockwise."""
    a, b, c = Y[T[:, 0]], Y[T[:, 1]], Y[T[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
