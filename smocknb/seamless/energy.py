"""The seam energy ``E_seam`` (Eqs. 4a–4c) as a residual block with its analytic Jacobian.

For every seam, chain ``C`` and its twin ``C′`` (:class:`~smocknb.seamless.opened.SeamPair`):

- (4a) every twin edge pair keeps one length: ``r = e/e′ − e′/e``;
- (4b) every two consecutive edges keep the angle between them on both sides:
  ``r = (∠(e_ij, e_kj) − ∠(e′_ij, e′_kj)) / √(2π)``;
- (4c) at a singular end, where ``C`` and ``C′`` meet at the cone's centre ``j``, the angle between the
  first (last) edges of ``C`` and ``C′`` is the cone angle: ``r = (∠(e_ij, e′_kj) − θ_j) / √(2π)``; where
  several seams leave one cone, each side's part of its pleat keeps its own angle (they sum to ``θ_j``).

``E_seam = Σ r²``. Angles are signed (counter-clockwise), differences are wrapped to (−π, π], so a cone
angle above π (``θ = 3π/2`` at index 1/4) or above 2π (index −1/4) is matched modulo 2π.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .opened import OpenTangram

_S = 1.0 / np.sqrt(2.0 * np.pi)


@dataclass(frozen=True, eq=False)
class SeamTerms:
    """Index arrays of the three seam terms over fabric vertices.

    Attributes
    ----------
    lengths : (a, 4) int64 — twin edges ``(i, j)`` and ``(i′, j′)``
    angles : (b, 6) int64 — consecutive edges ``(i, j, k)`` on ``C`` and ``(i′, j′, k′)`` on ``C′``
    cones : (c, 3) int64 — ``(j, i, k)``: a cone's centre ``j`` (one per side of the cut there) and the far ends
        of its two seam edges, oriented so the material turns counter-clockwise from ``i`` to ``k``
    theta : (c,) float64 — the angle of material between them (the cone angle when the cone is cut once)
    """

    lengths: np.ndarray
    angles: np.ndarray
    cones: np.ndarray
    theta: np.ndarray

    @property
    def n_residuals(self) -> int:
        return len(self.lengths) + len(self.angles) + len(self.cones)


def seam_terms(xo: OpenTangram) -> SeamTerms:
    """Collect the terms of Eqs. 4a–4c from the seams of an open Tangram."""
    L, A, Cn, th = [], [], [], []
    for s in xo.seams:
        if len(s.C) == 0:
            continue
        L.append(np.c_[s.C, s.C_twin])
        conn = s.C[:-1, 1] == s.C[1:, 0]
        conn &= s.C_twin[:-1, 1] == s.C_twin[1:, 0]
        i = np.flatnonzero(conn)
        A.append(np.c_[s.C[i, 0], s.C[i, 1], s.C[i + 1, 1], s.C_twin[i, 0], s.C_twin[i, 1], s.C_twin[i + 1, 1]])
    # Eq. 4c at every cone: the material around the centre between the seam edges keeps its angle. With one
    # cut at the cone that is the paper's term (C and C' meet at the centre, θ_j = 2π m/N); a cone cut
    # several times keeps the angle of each side's part, the parts summing to θ_j.
    cones = ({s.cone_start for s in xo.seams} | {s.cone_end for s in xo.seams}) - {-1}
    for h in xo.halves:
        if h.line in cones:
            Cn.append([h.centre, int(h.polygon[0]), int(h.polygon[-2])])
            th.append(xo.centre_angle(h))
    return SeamTerms(lengths=np.concatenate(L).astype(np.int64) if L else np.zeros((0, 4), np.int64),
                     angles=np.concatenate(A).astype(np.int64) if A else np.zeros((0, 6), np.int64),
                     cones=np.array(Cn, dtype=np.int64).reshape(-1, 3), theta=np.array(th, dtype=np.float64))


def _wrap(x: np.ndarray) -> np.ndarray:
    return np.mod(x + np.pi, 2 * np.pi) - np.pi


def _angle(Y: np.ndarray, i: np.ndarray, j: np.ndarray, k: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Signed angle at ``j`` from ``y_i − y_j`` to ``y_k − y_j`` and its gradients wrt y_i, y_j, y_k (m, 2)."""
    u = Y[i] - Y[j]
    w = Y[k] - Y[j]
    a = np.arctan2(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0], np.einsum("ij,ij->i", u, w))
    pu = np.stack([-u[:, 1], u[:, 0]], axis=1) / np.maximum(np.einsum("ij,ij->i", u, u), 1e-300)[:, None]
    pw = np.stack([-w[:, 1], w[:, 0]], axis=1) / np.maximum(np.einsum("ij,ij->i", w, w), 1e-300)[:, None]
    gi, gk = -pu, pw
    return a, gi, -(gi + gk), gk


def seam_structure(terms: SeamTerms) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices (into the flattened fabric positions) of the entries of the Jacobian of
    :func:`seam_values`, in the order of its values. They do not change as the fabric moves, so the
    optimizer builds them once."""
    rows, cols = [], []
    row0 = 0

    def put(idx: np.ndarray) -> None:
        rows.append(np.repeat(row0 + np.arange(len(idx)), 2))
        cols.append((2 * idx[:, None] + np.arange(2)).ravel())

    for block, order in ((terms.lengths, (0, 1, 2, 3)), (terms.angles, (0, 1, 2, 3, 4, 5)), (terms.cones, (1, 0, 2))):
        if len(block):
            for c in order:
                put(block[:, c])
            row0 += len(block)
    if not rows:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(rows).astype(np.int64), np.concatenate(cols).astype(np.int64)


def seam_values(Y: np.ndarray, terms: SeamTerms) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``r`` (terms.n_residuals,) and the Jacobian's entries, in the order of
    :func:`seam_structure` (vectorised over the terms; no sparse matrix is built)."""
    Y = np.asarray(Y, dtype=np.float64).reshape(-1, 2)
    vals: list[np.ndarray] = []
    res: list[np.ndarray] = []
    Lt = terms.lengths
    if len(Lt):
        d1 = Y[Lt[:, 0]] - Y[Lt[:, 1]]
        d2 = Y[Lt[:, 2]] - Y[Lt[:, 3]]
        e1 = np.maximum(np.sqrt(np.einsum("ij,ij->i", d1, d1)), 1e-300)
        e2 = np.maximum(np.sqrt(np.einsum("ij,ij->i", d2, d2)), 1e-300)
        res.append(e1 / e2 - e2 / e1)
        g1 = ((1.0 / e2 + e2 / e1**2) / e1)[:, None] * d1
        g2 = ((-e1 / e2**2 - 1.0 / e1) / e2)[:, None] * d2
        vals += [g1.ravel(), (-g1).ravel(), g2.ravel(), (-g2).ravel()]
    At = terms.angles
    if len(At):
        a1, gi, gj, gk = _angle(Y, At[:, 0], At[:, 1], At[:, 2])
        a2, hi, hj, hk = _angle(Y, At[:, 3], At[:, 4], At[:, 5])
        res.append(_S * _wrap(a1 - a2))
        vals += [(_S * g).ravel() for g in (gi, gj, gk)] + [(-_S * g).ravel() for g in (hi, hj, hk)]
    Ct = terms.cones
    if len(Ct):
        a, gi, gj, gk = _angle(Y, Ct[:, 1], Ct[:, 0], Ct[:, 2])
        res.append(_S * _wrap(a - terms.theta))
        vals += [(_S * g).ravel() for g in (gi, gj, gk)]
    r = np.concatenate(res) if res else np.zeros(0)
    return r, (np.concatenate(vals) if vals else np.zeros(0))


def seam_residuals(Y: np.ndarray, terms: SeamTerms) -> tuple[np.ndarray, sp.csr_matrix]:
    """Residuals ``r`` (E_seam = Σ r²) and their Jacobian wrt the flattened fabric positions.

    Parameters
    ----------
    Y : (n, 2) float64 — fabric positions
    terms : SeamTerms

    Returns
    -------
    r : (terms.n_residuals,) float64 ; J : (terms.n_residuals, 2n) csr_matrix
    """
    n = len(np.asarray(Y).reshape(-1, 2))
    r, vals = seam_values(Y, terms)
    rows, cols = seam_structure(terms)
    J = sp.coo_matrix((vals, (rows, cols)), shape=(terms.n_residuals, 2 * n))
    return r, J.tocsr()


def seam_energy(Y: np.ndarray, terms: SeamTerms) -> float:
    """``E_seam`` (Eq. 4)."""
    r, _ = seam_values(Y, terms)
    return float(r @ r)


@dataclass(frozen=True, eq=False)
class SeatTerms:
    """Seats of the seam points that nothing else holds: the ends of every twin edge pair none of whose four
    ends is on a rigid edge (a half pleat's centre to a pleat side's midpoint, on both sides; RESCH-4 seams are
    made of such pairs only). Eq. 4 is scale-free (length ratios, angles), so such a chain and its twin can
    shrink, grow or fold together at no cost once the pleat weight has decayed; on the jittered icosphere's
    RESCH-4 (``bench/sphere_triangulations.py --seam-state``) 32 of its 102 pairs shrank below 5 % of the median
    rigid edge, where the angles of Eq. 4b turn with every step, and the seams stayed 12 % apart. A seat holds
    the point ``v`` where ``X^o`` has it in the similarity frame of two rigid corners ``a``, ``b`` of its pleat
    faces: ``y_v = y_a + α (y_b − y_a) + β J (y_b − y_a)`` (``J``: the quarter turn), as a soft term.

    Attributes
    ----------
    index : (p, 3) int64 — ``(v, a, b)``
    coords : (p, 2) float64 — ``(α, β)``
    scale : float — the length the residuals are divided by (a median rigid edge)
    """

    index: np.ndarray
    coords: np.ndarray
    scale: float

    @property
    def n_residuals(self) -> int:
        return 2 * len(self.index)


def seat_terms(X: np.ndarray, rigid_edges: np.ndarray, pleat_ptr: np.ndarray, pleat_idx: np.ndarray,
               seam_pairs: np.ndarray) -> SeatTerms:
    """The seats (:class:`SeatTerms`) of the ends of the twin seam edge pairs ``seam_pairs`` (s, 2, 2) that no
    rigid edge reaches, in the layout ``X`` (n, 2) with pleat faces ``pleat_idx[pleat_ptr[f]:pleat_ptr[f + 1]]``.

    ``a`` is the rigid corner of the vertex's pleat faces nearest to it, ``b`` the one of them farthest from
    ``a``; a vertex whose pleats hold fewer than two rigid corners gets no seat."""
    X = np.asarray(X, dtype=np.float64)
    n = len(X)
    E = np.asarray(rigid_edges, dtype=np.int64).reshape(-1, 2)
    rigid = np.bincount(E.ravel(), minlength=n) > 0
    # twin pairs with no end on a rigid edge: Eq. 4 is scale-free there and nothing else holds their lengths
    S = np.asarray(seam_pairs, dtype=np.int64).reshape(-1, 4)
    free = np.zeros(n, dtype=bool)
    free[S[~rigid[S].any(axis=1)].ravel()] = True
    scale = float(np.median(np.linalg.norm(X[E[:, 1]] - X[E[:, 0]], axis=1))) if len(E) else 1.0
    if not free.any() or len(pleat_idx) == 0:
        return SeatTerms(np.zeros((0, 3), np.int64), np.zeros((0, 2)), scale)
    face = np.repeat(np.arange(len(pleat_ptr) - 1), np.diff(pleat_ptr))
    idx = np.asarray(pleat_idx, dtype=np.int64)
    # (vertex, corner) pairs sharing a pleat face: floating seam vertices against rigid corners
    fv, fc = face[free[idx]], idx[free[idx]]
    rv, rc = face[rigid[idx]], idx[rigid[idx]]
    o = np.argsort(rv, kind="stable")
    rv, rc = rv[o], rc[o]
    lo, hi = np.searchsorted(rv, fv, "left"), np.searchsorted(rv, fv, "right")
    cnt = hi - lo
    v = np.repeat(fc, cnt)
    c = rc[np.repeat(lo, cnt) + np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)]
    pairs = np.unique(np.stack([v, c], axis=1), axis=0)
    if len(pairs) == 0:
        return SeatTerms(np.zeros((0, 3), np.int64), np.zeros((0, 2)), scale)
    out_i, out_c = [], []
    brk = np.r_[0, np.flatnonzero(pairs[1:, 0] != pairs[:-1, 0]) + 1, len(pairs)]
    for s, t in zip(brk[:-1], brk[1:], strict=True):  # one short list of corners per floating vertex
        vv, cs = int(pairs[s, 0]), pairs[s:t, 1]
        if len(cs) < 2:
            continue
        a = int(cs[np.argmin(np.linalg.norm(X[cs] - X[vv], axis=1))])
        b = int(cs[np.argmax(np.linalg.norm(X[cs] - X[a], axis=1))])
        d = X[b] - X[a]
        dd = float(d @ d)
        if dd <= 1e-24 * max(scale, 1e-300) ** 2:
            continue
        w = X[vv] - X[a]
        out_i.append((vv, a, b))
        out_c.append((float(w @ d) / dd, float(d[0] * w[1] - d[1] * w[0]) / dd))
    return SeatTerms(np.array(out_i, dtype=np.int64).reshape(-1, 3), np.array(out_c, dtype=np.float64).reshape(-1, 2),
                     scale)


def seat_structure(seat: SeatTerms) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the (constant) Jacobian of :func:`seat_values`: two rows per seat, each over
    the two coordinates of ``v``, ``a`` and ``b``."""
    p = len(seat.index)
    rows = np.repeat(np.arange(2 * p), 6)
    vab = np.repeat(seat.index, 2, axis=0)  # (2p, 3)
    cols = (2 * vab[:, :, None] + np.arange(2)).reshape(-1)
    return rows.astype(np.int64), cols.astype(np.int64)


def seat_values(Y: np.ndarray, seat: SeatTerms) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``(y_v − y_a − α d − β J d) / scale`` with ``d = y_b − y_a`` (2p,) and the Jacobian's entries
    in the order of :func:`seat_structure` (linear in ``Y``: the entries do not depend on it)."""
    Y = np.asarray(Y, dtype=np.float64).reshape(-1, 2)
    if len(seat.index) == 0:
        return np.zeros(0), np.zeros(0)
    v, a, b = seat.index.T
    al, be = seat.coords[:, 0], seat.coords[:, 1]
    d = Y[b] - Y[a]
    Jd = np.stack([-d[:, 1], d[:, 0]], axis=1)
    r = (Y[v] - Y[a] - al[:, None] * d - be[:, None] * Jd) / seat.scale
    one, zero = np.ones_like(al), np.zeros_like(al)
    # d r_x / d (v_x, v_y, a_x, a_y, b_x, b_y) and d r_y / d (...): r = v − (1 − α) a − α b + β J a − β J b
    gx = np.stack([one, zero, -(1 - al), -be, -al, be], axis=1)
    gy = np.stack([zero, one, be, -(1 - al), -be, -al], axis=1)
    vals = np.stack([gx, gy], axis=1).reshape(-1) / seat.scale
    return r.reshape(-1), vals
