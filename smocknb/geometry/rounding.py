"""Greedy rounding of the integer-grid map's functionals (singularities' coordinates, seam translations).

The functionals ``c = C x`` of the continuous map have the covariance ``S = C Q⁻¹ Cᵀ``; imposing one of them
``c_j = d`` moves every other value by ``K[:, j] (d − c_j) / K[j, j]`` and conditions ``K`` on it (a rank-one
downdate, as in a Cholesky factorization). :class:`Conditioner` keeps the downdates as columns ``L`` and forms
the one column a fix needs, ``K[:, j] = S[:, j] − L Lⱼᵀ``, left-looking: O(J t) per fix with t fixes so far,
instead of downdating the whole J × J matrix (and the J × J multiplier map beside it) at every fix.
"""

from __future__ import annotations

import numpy as np

TINY = 1e-9  # a functional whose conditioned variance is below this share of its own is already determined


class Conditioner:
    """Functional values ``vals`` (J,) and multipliers ``alpha`` (J,) after the fixes made so far.

    Parameters
    ----------
    S : (J, J) float64 — covariance of the functionals (symmetric positive semi-definite)
    v0 : (J,) float64 — their values in the unconstrained continuous map
    """

    def __init__(self, S: np.ndarray, v0: np.ndarray) -> None:
        J = len(v0)
        self.S = S
        self.floor = TINY * np.maximum(np.diag(S), 1e-300)
        self.Lk = np.zeros((J, J))  # column i: the conditioned covariance column of fix i over sqrt(pivot)
        self.Lg = np.zeros((J, J))  # column i: the multiplier column of fix i over sqrt(pivot)
        self.t = 0
        self.dK = np.diag(S).copy()  # the conditioned variances
        self.vals = np.array(v0, dtype=np.float64)
        self.alpha = np.zeros(J)
        self.fixed = np.zeros(J, dtype=bool)

    def copy(self) -> Conditioner:
        c = Conditioner.__new__(Conditioner)
        c.S, c.floor, c.t = self.S, self.floor, self.t
        c.Lk, c.Lg, c.dK = self.Lk.copy(), self.Lg.copy(), self.dK.copy()
        c.vals, c.alpha, c.fixed = self.vals.copy(), self.alpha.copy(), self.fixed.copy()
        return c

    def column(self, j: int) -> np.ndarray:
        """(J,) — column ``j`` of the covariance conditioned on the fixes so far."""
        t = self.t
        return self.S[:, j] - self.Lk[:, :t] @ self.Lk[j, :t]

    def free(self, idx: np.ndarray) -> np.ndarray:
        """The functionals of ``idx`` neither fixed nor determined by the fixes."""
        return idx[~self.fixed[idx] & (self.dK[idx] > self.floor[idx])]

    def fix(self, j: int, d: float, kj: np.ndarray | None = None) -> None:
        """Impose functional ``j`` = ``d`` (``kj``: its :meth:`column`, when at hand); one already determined
        is left alone."""
        kj = self.column(j) if kj is None else kj
        piv = float(kj[j])
        if piv <= self.floor[j]:
            return
        t = self.t
        gj = -(self.Lg[:, :t] @ self.Lk[j, :t])
        gj[j] += 1.0
        step = (d - self.vals[j]) / piv
        self.vals += kj * step
        self.alpha += gj * step
        s = 1.0 / np.sqrt(piv)
        self.Lk[:, t] = kj * s
        self.Lg[:, t] = gj * s
        self.dK -= kj * kj / piv
        self.fixed[j] = True
        self.t = t + 1

    def admissible(self, j: int, kj: np.ndarray, cand_lo: int) -> float:
        """Integer for functional ``j``, nearest first, such that every candidate (index ≥ ``cand_lo``) it then
        determines is an integer too (a singularity fixed by a rotation seam can otherwise land on a
        half-integer); the nearest if none."""
        piv = kj[j]
        v = self.vals[j]
        base = float(np.rint(v))
        cands = sorted({base, float(np.floor(v)), float(np.ceil(v)), base - 1.0, base + 1.0},
                       key=lambda d: abs(d - v))
        after = self.dK - kj**2 / piv
        det = ~self.fixed & (after <= self.floor) & (self.dK > self.floor)
        det[:cand_lo] = False
        det[j] = False
        if not det.any():
            return base
        for d in cands:
            nv = self.vals[det] + kj[det] * ((d - v) / piv)
            if np.all(np.abs(nv - np.rint(nv)) < 1e-6):
                return d
        return base
