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
class HoldTerms:
    """The common length of every twin seam edge pair none of whose four ends is on a rigid edge (a half pleat's
    centre to a pleat side's midpoint on both sides; RESCH-4 seams are made of such pairs only), held at its
    length in ``X^o``: ``r = (e + e′) / (2 l₀) − 1``.

    Eq. 4a asks ``e = e′`` and 4b equal angles on both sides; neither says how long a pair is, and nothing else
    does once the pleat weight has decayed. On the jittered icosphere's RESCH-4 (``bench/sphere_triangulations.py
    --seam-state``) 32 of its 102 pairs then shrank below 5 % of the median rigid edge, where the angles of
    Eq. 4b turn with every step, and one pair stayed 12 % apart. The term moves only along that free direction
    (it leaves ``e / e′`` and the angles alone), so a layout with ``E_seam = 0`` can keep its zero.

    Attributes
    ----------
    pairs : (p, 4) int64 — ``(i, j, k, l)``: edge ``i-j`` sewn to ``k-l``
    rest : (p,) float64 — ``l₀``
    """

    pairs: np.ndarray
    rest: np.ndarray

    @property
    def n_residuals(self) -> int:
        return len(self.pairs)


def hold_terms(X: np.ndarray, rigid_edges: np.ndarray, seam_pairs: np.ndarray) -> HoldTerms:
    """The held lengths (:class:`HoldTerms`) of the twin pairs ``seam_pairs`` (s, 2, 2) whose four ends no rigid
    edge ``rigid_edges`` (e, 2) reaches, at their lengths in the layout ``X`` (n, 2)."""
    X = np.asarray(X, dtype=np.float64)
    E = np.asarray(rigid_edges, dtype=np.int64).reshape(-1, 2)
    rigid = np.bincount(E.ravel(), minlength=len(X)) > 0
    S = np.asarray(seam_pairs, dtype=np.int64).reshape(-1, 4)
    S = S[~rigid[S].any(axis=1)]
    rest = 0.5 * (np.linalg.norm(X[S[:, 1]] - X[S[:, 0]], axis=1) + np.linalg.norm(X[S[:, 3]] - X[S[:, 2]], axis=1))
    ok = rest > 1e-12 * max(float(rest.max(initial=0.0)), 1e-300)
    return HoldTerms(S[ok], rest[ok])


def hold_structure(hold: HoldTerms) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the Jacobian of :func:`hold_values`: one row per pair over its four ends."""
    rows = np.repeat(np.arange(len(hold.pairs)), 8)
    cols = (2 * hold.pairs[:, :, None] + np.arange(2)).reshape(-1)
    return rows.astype(np.int64), cols.astype(np.int64)


def hold_values(Y: np.ndarray, hold: HoldTerms) -> tuple[np.ndarray, np.ndarray]:
    """Residuals ``(e + e′) / (2 l₀) − 1`` and the Jacobian's entries in the order of :func:`hold_structure`."""
    Y = np.asarray(Y, dtype=np.float64).reshape(-1, 2)
    if len(hold.pairs) == 0:
        return np.zeros(0), np.zeros(0)
    i, j, k, l_ = hold.pairs.T
    d1, d2 = Y[j] - Y[i], Y[l_] - Y[k]
    e1 = np.maximum(np.linalg.norm(d1, axis=1), 1e-300)
    e2 = np.maximum(np.linalg.norm(d2, axis=1), 1e-300)
    s = 0.5 / hold.rest
    r = s * (e1 + e2) - 1.0
    u1, u2 = (s / e1)[:, None] * d1, (s / e2)[:, None] * d2
    vals = np.concatenate([-u1, u1, -u2, u2], axis=1).reshape(-1)
    return r, vals
