"""E_seam (Eq. 4a, 4b): the two sides of every seam keep equal edge lengths and equal turning angles.

Residuals, stacked under those of Eq. (5) with the same unknown layout (``Y.ravel()`` first):

- (4a) per seam pair ``(i, j) ~ (k, l)``: ``√w_c (e/e′ − e′/e)`` with ``e = |y_j − y_i|``, ``e′ = |y_l − y_k|``;
- (4b) per two consecutive pairs of a chain, ``(i, j), (j, k)`` on one side and ``(i′, j′), (j′, k′)`` on the
  other: ``√(w_c / 2π) (∠(e_ji, e_jk) − ∠(e_j′i′, e_j′k′))`` (wrapped to (−π, π]).

For translational seams (no rotation) both hold exactly in the regular tiling, so the term only pulls the
optimised sides back together; Eq. (4c) (the cone angle at a singularity) has no place here. Analytic
Jacobian (tested against finite differences).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.sparse as sp

W_SEAM = 0.1  # w_c of Sec. 5.3.3


class SeamEnergy:
    """Residuals and Jacobian of E_seam over fabric positions ``Y`` (n, 2) within ``n_unknowns`` columns."""

    def __init__(self, pairs: np.ndarray, chains: list[np.ndarray], n_unknowns: int, weight: float = W_SEAM,
                 hold: np.ndarray | None = None, hold_rest: np.ndarray | None = None) -> None:
        self.P = np.asarray(pairs, dtype=np.int64).reshape(-1, 2, 2)
        self.H = np.zeros((0, 2), dtype=np.int64) if hold is None else np.asarray(hold, dtype=np.int64)
        self.h0 = np.zeros(0) if hold_rest is None else np.asarray(hold_rest, dtype=np.float64)
        trip0, trip1 = [], []
        for ch in chains:  # chains: a handful
            if len(ch) < 2:
                continue
            a, b = self.P[ch[:-1]], self.P[ch[1:]]
            trip0.append(np.stack([a[:, 0, 0], a[:, 0, 1], b[:, 0, 1]], axis=1))
            trip1.append(np.stack([a[:, 1, 0], a[:, 1, 1], b[:, 1, 1]], axis=1))
        self.t0 = np.concatenate(trip0) if trip0 else np.zeros((0, 3), dtype=np.int64)
        self.t1 = np.concatenate(trip1) if trip1 else np.zeros((0, 3), dtype=np.int64)
        self.n_unknowns = n_unknowns
        self.w = float(weight)
        s, q = len(self.P), len(self.t0)
        self.m = s + q
        i, j = self.P[:, 0, 0], self.P[:, 0, 1]
        k, l_ = self.P[:, 1, 0], self.P[:, 1, 1]
        cols_a = np.stack([2 * i, 2 * i + 1, 2 * j, 2 * j + 1, 2 * k, 2 * k + 1, 2 * l_, 2 * l_ + 1], axis=1)
        cols_b = np.concatenate([np.stack([2 * t[:, 0], 2 * t[:, 0] + 1, 2 * t[:, 2], 2 * t[:, 2] + 1,
                                           2 * t[:, 1], 2 * t[:, 1] + 1], axis=1) for t in (self.t0, self.t1)],
                                axis=1) if q else np.zeros((0, 12), dtype=np.int64)
        nh = len(self.H)
        cols_h = np.stack([2 * self.H[:, 0], 2 * self.H[:, 0] + 1, 2 * self.H[:, 1], 2 * self.H[:, 1] + 1], axis=1)
        self.rows = np.concatenate([np.repeat(np.arange(s), 8), s + np.repeat(np.arange(q), 12),
                                    s + q + np.repeat(np.arange(nh), 4)])
        self.cols = np.concatenate([cols_a.ravel(), cols_b.ravel(), cols_h.ravel()])
        self.m += nh

    @staticmethod
    def _angle(Y: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = Y[t[:, 0]] - Y[t[:, 1]]
        b = Y[t[:, 2]] - Y[t[:, 1]]
        ang = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1))
        ga = np.stack([a[:, 1], -a[:, 0]], axis=1) / np.sum(a * a, axis=1)[:, None]
        gb = np.stack([-b[:, 1], b[:, 0]], axis=1) / np.sum(b * b, axis=1)[:, None]
        return ang, ga, gb

    def residuals(self, Y: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
        """(m,) residuals and (m, n_unknowns) Jacobian."""
        P = self.P
        sw = np.sqrt(self.w)
        d0 = Y[P[:, 0, 1]] - Y[P[:, 0, 0]]
        d1 = Y[P[:, 1, 1]] - Y[P[:, 1, 0]]
        e = np.maximum(np.linalg.norm(d0, axis=1), 1e-300)
        f = np.maximum(np.linalg.norm(d1, axis=1), 1e-300)
        r_a = sw * (e / f - f / e)
        de = sw * (1 / f + f / e ** 2)
        df = -sw * (e / f ** 2 + 1 / e)
        u0, u1 = d0 / e[:, None], d1 / f[:, None]
        va = np.concatenate([-de[:, None] * u0, de[:, None] * u0, -df[:, None] * u1, df[:, None] * u1], axis=1)
        parts, vals = [r_a], [va.ravel()]
        if len(self.t0):
            swb = np.sqrt(self.w / (2 * np.pi))
            a0, ga0, gb0 = self._angle(Y, self.t0)
            a1, ga1, gb1 = self._angle(Y, self.t1)
            dif = np.angle(np.exp(1j * (a0 - a1)))
            parts.append(swb * dif)
            vals.append((swb * np.concatenate([ga0, gb0, -(ga0 + gb0), -ga1, -gb1, ga1 + gb1], axis=1)).ravel())
        if len(self.H):  # seam points that no rigid edge reaches keep their distances along their line
            d = Y[self.H[:, 1]] - Y[self.H[:, 0]]
            ln = np.maximum(np.linalg.norm(d, axis=1), 1e-300)
            parts.append(ln / self.h0 - 1)
            g = d / (ln * self.h0)[:, None]
            vals.append(np.concatenate([-g, g], axis=1).ravel())
        J = sp.coo_matrix((np.concatenate(vals), (self.rows, self.cols)), shape=(self.m, self.n_unknowns)).tocsr()
        return np.concatenate(parts), J

    def energy(self, Y: np.ndarray) -> float:
        r, _ = self.residuals(Y)
        return float(r @ r) / self.w if self.w > 0 else 0.0

    def stack(self, Y: np.ndarray, r: np.ndarray, J: Any) -> tuple[np.ndarray, sp.spmatrix]:
        """``(r, J)`` of the other terms with this term's rows appended."""
        rs, Js = self.residuals(Y)
        return np.concatenate([r, rs]), sp.vstack([sp.csr_matrix(J), Js]).tocoo()


def seam_energy_for(cut: Any, n_unknowns: int, op: Any = None) -> SeamEnergy | None:
    """The E_seam term of a cut result with seams (None without). Rotational seams (a nonzero rotation) are
    refused: Eq. (4c) and rotated transitions belong to the seamless pipeline.

    With the open result ``op``, the seam points that no rigid edge reaches (elsewhere they follow their line
    rigidly, after each round) keep their open distances to the other points of their line (weight 1): on a
    seam they must stay where the twin side expects them."""
    data = getattr(cut, "seam_data", None)
    if data is None or len(data) == 0:
        return None
    if np.any(np.abs(data.rotation) > 1e-12):
        from ..errors import ParameterError

        raise ParameterError("this design has seams with rotations (singularities), which optimize does not handle; "
                             "translational patterns on cylinders and tori have translations only.")
    hold, rest = None, None
    if op is not None:
        X = np.asarray(op.X_open)
        n = len(X)
        floating = (np.bincount(np.asarray(op.rigid_edges).ravel(), minlength=n) == 0) & data.vertex_mask(n)
        segs = []
        for ln in data.stitch_lines(cut.tangram):  # lines: a few hundred
            f = ln[floating[ln]]
            if len(f) and len(ln) > 1:
                others = ln[~floating[ln]]
                anchors = others if len(others) else ln[:1]
                segs.append(np.stack(np.meshgrid(f, anchors, indexing="ij"), axis=-1).reshape(-1, 2))
        if segs:
            hold = np.concatenate(segs)
            hold = hold[hold[:, 0] != hold[:, 1]]
            rest = np.linalg.norm(X[hold[:, 1]] - X[hold[:, 0]], axis=1)
            ok = rest > 1e-12
            hold, rest = hold[ok], rest[ok]
    return SeamEnergy(data.pairs, data.chains, n_unknowns, hold=hold, hold_rest=rest)


def seam_vertices(cut: Any, n: int) -> np.ndarray:
    """(n,) bool — fabric vertices on a seam of the cut result (none without seams)."""
    data = getattr(cut, "seam_data", None)
    return np.zeros(n, dtype=bool) if data is None else data.vertex_mask(n)


def stitch_lines(cut: Any) -> list[np.ndarray]:
    """The stitching lines as the files list them (with the ghost parts of a design tiled across seams)."""
    data = getattr(cut, "seam_data", None)
    return list(cut.tangram.lines) if data is None else data.stitch_lines(cut.tangram)
