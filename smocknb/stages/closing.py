"""The ``closing`` stage: the closed configuration of the Tangram (Sec. 4.3, Eq. 1; App. B, Remark B.1).

Eq. (1) is solved as the sum of squares it is: underlay (and triangulation) edges keep their open length
(1b), stitching segments shrink to ``η`` times theirs (1c). On a periodic cell the two period vectors are
unknowns, so the closed cell tiles the plane. At ``η = 0`` the stitching residual is the segment vector
itself, which is smooth where the segment vanishes and has the same energy ``|d|²``. The closed
configuration is reached by continuation in ``η`` from the open one (Fig. 6), each step a sparse
Levenberg–Marquardt solve with analytic Jacobian. Where the closed configuration is isolated (no flex of the
closed framework with its lines at their open centroids, checked again on the result) the steps are predicted (secant or
tangent) and corrected with little damping, in fewer iterations to the same closed cell; a Tangram that flexes
closes into one point of a continuum, which one depends on every iterate of the path, so its continuation is
always the plain one.

Lifted references are elements ``g = (0, s)`` of the cell's translation group (``smocknb.symmetry``): the
closing acts on the periodic cell with its period vectors as unknowns, so every lifted edge vector is
``g(x_j) − x_i = x_j + s @ T − x_i`` with the current ``T``. A rotational pattern (RESCH) is closed on its
translational cell too; its rotations are measured on the result (``closed_tiling.measure_symmetry``),
never imposed.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from ..geometry.lsq import (
    DENSE_MAX,
    LMResult,
    _FixedNormal,
    edge_vectors,
    length_jacobian,
    levenberg_marquardt_fixed,
    procrustes_2d,
    vector_jacobian,
)
from ..geometry.mvc import polygon_area
from ..pattern import FinitePattern, UnitPattern
from ..symmetry import SymmetryGroup
from ..tangram import Tangram, build_tangram
from .base import Param, Params, ResultDisplay

PARAMS = (
    Param("eta", 0.0, "Stitching progress η of Eq. (1c): 1 = open pattern, 0 = fully closed.", "float", 0.0, 1.0),
    Param("steps", 10, "Continuation steps in η from the open configuration.", "int", 1, 200),
    Param("max_iterations", 200, "Levenberg–Marquardt iterations for the closed configuration.", "int", 1, 10000),
    Param("path_iterations", 40, "Levenberg–Marquardt iterations per intermediate continuation step (these are "
          "warm starts and animation frames; where one η for all lines is infeasible they stall).", "int", 1, 10000),
    Param("tolerance", 1e-9, "Residual, per unit of the pattern's edge length, below which a closed "
          "configuration exists (Remark B.1).", "float",
          1e-15, 1e-2),
    Param("alpha_rigid", 1.0, "Weight α_r of the rigidity term (1b).", "float", 1e-6, 1e6),
    Param("alpha_stitch", 1.0, "Weight α_s of the stitching term (1c).", "float", 1e-6, 1e6),
)


# (window, relative decrease) below which a Levenberg–Marquardt solve ends as stalled, for intermediate
# continuation steps, the final step and the restarts from other starts
PATH_STALL = (4, 1e-2)
FINAL_STALL = (25, 1e-6)
RESTART_STALL = (10, 1e-4)
# (window, relative decrease) below which the final step and the restarts end when their cost is a thousandfold
# above the tolerance (a positive minimum approached slowly; ending intermediate steps the same way, at 5 %
# over four iterations, made the radial braid's closing faster but led HEART into another of its flexed
# configurations)
FINAL_POSITIVE = (8, 1e-3)
# continuation by prediction and correction (Allgower–Georg) where the closed configuration does not depend on
# the path (_path_free): each step starts from the secant through the last two converged steps, or the first
# from the tangent at the open configuration when that is an isolated solution (the smallest eigenvalue of the
# gauged JᵀJ above ISOLATED_RCOND times its largest), and Levenberg–Marquardt starts at the damping
# FAST_DAMPING (near a solution, a Gauss–Newton step in all but name) instead of 1e-4
ISOLATED_RCOND = 1e-10
FAST_DAMPING = 1e-8
# an intermediate step of that continuation ends once its cost is below (PATH_FTOL · tolerance)² (residuals a
# tenth of the verdict's tolerance: a frame of the path and the start of the next step; the final step converges
# fully, to the same closed configuration)
PATH_FTOL = 0.1
MAX_RESTARTS = 4  # starts tried when continuation does not close the Tangram
# EARLY_RESTART: a unit cell that flexes (dense normal equations, η = 0 asked for) whose first continuation step
# stalls (one η for all lines is infeasible for it: LEAF, HEART, ZIGZAG) is restarted from the open configuration
# at once, the first of the restarts its continuation ends in when it does not close the cell; when that closes
# it, the intermediate steps are solved only when the path is asked for (:class:`_Continuation`). On every
# built-in pattern the closed cells are bit for bit the whole continuation's (its last step stalls too), LEAF's
# closing five times faster. A flexing cell's closed configurations form a continuum, each a closing (every line
# closed, the underlay kept): on random small unit cells whose first step stalls, the whole continuation's last
# step mostly closes the cell itself, sometimes at another point of that continuum (`python
# bench/closing_factor.py --random-cells 3000`: 13 of 900); with the rule the closed cell is the open
# configuration's, whatever the path. False: the whole continuation first (the previous behaviour)
EARLY_RESTART = True
SAME_MINIMUM = 1e-2  # relative difference of cost below which a restart ended in the minimum already found


@dataclass(frozen=True)
class Configuration:
    """A solved configuration of the Tangram at one η."""

    eta: float
    X: np.ndarray  # (n_u, 2) underlay vertex positions
    periods: np.ndarray  # (2, 2)
    stitch_residual: float  # max over segments of | |d| − η l |
    rigid_residual: float  # max over rigid edges of | |d| − l |
    iterations: int


class _System:
    """Residuals and Jacobian of Eq. (1) for one Tangram (uid space).

    The unknowns ``z`` are in units of ``unit``: 1, or for a median rigid-edge length outside [1/16, 16] the
    power of two nearest it, so a pattern drawn in micrometres or in kilometres is solved as the same numbers
    (a power of two scales exactly); ``pack`` / ``unpack`` convert from and to the pattern's own units,
    ``measure`` reports in them.
    """

    def __init__(self, tg: Tangram, alpha_rigid: float = 1.0, alpha_stitch: float = 1.0) -> None:
        self.tg = tg
        self.periodic = tg.periodic
        self.n = len(tg.underlay)
        uid = tg.uid
        (RE, RS), (SE, SS) = tg.rigid_edges, tg.stitch_edges
        self.ri, self.rj, self.rs = uid[RE[:, 0]], uid[RE[:, 1]], RS.astype(np.float64)
        self.si, self.sj, self.ss = uid[SE[:, 0]], uid[SE[:, 1]], SS.astype(np.float64)
        X0, T0 = tg.X_open, tg.periods
        rl = np.linalg.norm(edge_vectors(X0, T0, self.ri, self.rj, self.rs), axis=1)
        typical = float(np.median(rl[rl > 0])) if np.any(rl > 0) else 1.0
        self.unit = 1.0
        if np.isfinite(typical) and typical > 0 and not 2.0**-4 <= typical <= 2.0**4:
            self.unit = float(2.0 ** np.round(np.log2(typical)))
        self.rl = rl / self.unit
        self.sl = np.linalg.norm(edge_vectors(X0, T0, self.si, self.sj, self.ss), axis=1) / self.unit
        self.wr = np.sqrt(alpha_rigid)
        self.ws = np.sqrt(alpha_stitch)
        self.n_z = 2 * self.n + (4 if self.periodic else 0)
        self._structures: dict[bool, tuple[np.ndarray, np.ndarray, np.ndarray | None]] = {}
        # all lifted edges in one pass (rigid, then stitching) for :meth:`_evaluator`; ``_take[key]`` puts the
        # (4 | 8, e) block of their Jacobian values into the order of :meth:`_structure`
        self.ei = np.concatenate([self.ri, self.si])
        self.ej = np.concatenate([self.rj, self.sj])
        self.es = np.concatenate([self.rs, self.ss])
        self._take: dict[bool, tuple[np.ndarray, np.ndarray]] = {}
        self._normals: dict[tuple[bool, int, int], tuple[_FixedNormal, np.ndarray, np.ndarray]] = {}
        # the gauge vertices (a, b) of every solve when set, else chosen from each solve's start (:meth:`solve`)
        self.gauge: tuple[int, int] | None = None

    def pack(self, X: np.ndarray, T: np.ndarray) -> np.ndarray:
        z = np.concatenate([X.ravel(), T.ravel()]) if self.periodic else X.ravel().copy()
        return z / self.unit

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X, T = self._xt(z)
        return X * self.unit, T * self.unit

    def _xt(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions and periods in units of ``unit``."""
        X = z[: 2 * self.n].reshape(-1, 2)
        T = z[2 * self.n :].reshape(2, 2) if self.periodic else self.tg.periods / self.unit
        return X, T

    def residuals(self, z: np.ndarray, eta: float, jac: bool = True, coo: bool = False) -> tuple[np.ndarray, Any]:
        X, T = self._xt(z)
        dr = edge_vectors(X, T, self.ri, self.rj, self.rs)
        ds = edge_vectors(X, T, self.si, self.sj, self.ss)
        r_rig = self.wr * (np.linalg.norm(dr, axis=1) - self.rl)
        nr = len(dr)
        if eta > 0:
            r_st = self.ws * (np.linalg.norm(ds, axis=1) - eta * self.sl)
        else:
            r_st = self.ws * ds.ravel()
        r = np.concatenate([r_rig, r_st])
        if not jac:
            return r, None
        a, b, c = length_jacobian(dr, self.ri, self.rj, self.rs, self.n, self.periodic)
        if eta > 0:
            a2, b2, c2 = length_jacobian(ds, self.si, self.sj, self.ss, self.n, self.periodic, row0=nr)
        else:
            a2, b2, c2 = vector_jacobian(self.si, self.sj, self.ss, self.n, self.periodic, row0=nr)
        J = sp.coo_matrix(
            (np.concatenate([self.wr * c, self.ws * c2]), (np.concatenate([a, a2]), np.concatenate([b, b2]))),
            shape=(len(r), self.n_z),
        )
        return r, (J if coo else J.tocsr())

    def cost(self, z: np.ndarray, eta: float = 0.0) -> float:
        """The Eq. (1) cost ``0.5 |r|²`` at ``z`` (in units of ``unit``)."""
        r, _ = self.residuals(z, eta, jac=False)
        return 0.5 * float(r @ r)

    def measure(self, z: np.ndarray, eta: float) -> tuple[float, float]:
        """(stitching, rigid) residual: max over edges of the length error, in the pattern's units."""
        X, T = self._xt(z)
        dr = edge_vectors(X, T, self.ri, self.rj, self.rs)
        ds = edge_vectors(X, T, self.si, self.sj, self.ss)
        rig = float(np.max(np.abs(np.linalg.norm(dr, axis=1) - self.rl), initial=0.0))
        st = float(np.max(np.abs(np.linalg.norm(ds, axis=1) - eta * self.sl), initial=0.0))
        return st * self.unit, rig * self.unit

    def _structure(self, eta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(rows, cols) of the Jacobian of :meth:`residuals` at ``η`` (fixed for all ``z``) and, at ``η = 0``,
        the stitching block's constant values (the residual is the segment vector itself)."""
        key = eta > 0
        if key not in self._structures:
            d0 = np.ones((len(self.ri), 2))
            a, b, _ = length_jacobian(d0, self.ri, self.rj, self.rs, self.n, self.periodic)
            nr = len(self.ri)
            if key:
                a2, b2, _ = length_jacobian(np.ones((len(self.si), 2)), self.si, self.sj, self.ss, self.n,
                                            self.periodic, row0=nr)
                const = None
            else:
                a2, b2, c2 = vector_jacobian(self.si, self.sj, self.ss, self.n, self.periodic, row0=nr)
                const = self.ws * c2
            self._structures[key] = (np.concatenate([a, a2]), np.concatenate([b, b2]), const)
        return self._structures[key]

    def _taken(self, key: bool) -> tuple[np.ndarray, np.ndarray]:
        """(positions, weights): the Jacobian values of :meth:`_structure` are ``block.ravel()[positions] ·
        weights`` for the (4 | 8, e) block of all lifted edges (rigid, then stitching); at ``η = 0`` only the
        rigid edges' entries (the stitching block is constant)."""
        if key not in self._take:
            k = 8 if self.periodic else 4
            nr, e = len(self.ri), len(self.ei)
            grid = np.arange(k * e).reshape(k, e)
            pos = [grid[:, :nr].ravel()] + ([grid[:, nr:].ravel()] if key else [])
            w = [np.full(k * nr, self.wr)] + ([np.full(k * (e - nr), self.ws)] if key else [])
            self._take[key] = (np.concatenate(pos), np.concatenate(w))
        return self._take[key]

    def _evaluator(self, eta: float, const: np.ndarray | None, gauge: tuple[int, int, float, float, float, float],
                   gvals: np.ndarray) -> Callable[[np.ndarray], tuple[np.ndarray, Callable[[], np.ndarray]]]:
        """``fun(z)`` for :func:`levenberg_marquardt_fixed`: the residuals of Eq. (1), then the three gauge rows
        of :meth:`solve` (``gauge``: vertices ``a``, ``b``, the position ``p`` of ``a``, the direction ``q`` from
        ``a`` to ``b``; ``gvals`` their Jacobian values), and a function of no arguments that returns the
        Jacobian values at :meth:`_structure` and the gauge rows'. The solver calls it for accepted steps only:
        a refused trial step (LEAF refuses more than half of them) costs its residuals alone.

        Rigid and stitching edges in one vectorised pass, written into the returned arrays in place: the
        closing's systems are small (tens of unknowns), so the number of array operations is its cost. Every
        value is computed by the same floating-point operations as :meth:`residuals` (subtraction of the target
        length, then the weight; the Jacobian as :func:`length_jacobian`'s), so the solves are bit for bit those
        of separate rigid and stitching passes."""
        nr, e, n2 = len(self.ri), len(self.ei), 2 * self.n
        ei, ej, es = self.ei, self.ej, self.es
        periodic = self.periodic
        T_fixed = None if periodic else self.tg.periods / self.unit
        k = 8 if periodic else 4
        sT = es.T[:, None, :]
        pos, w = self._taken(eta > 0)
        weighted = not (self.wr == 1.0 and self.ws == 1.0)
        if eta > 0:
            target = np.concatenate([self.rl, eta * self.sl])
            n_r = e
            w_r = np.concatenate([np.full(nr, self.wr), np.full(e - nr, self.ws)])
        else:
            assert const is not None
            target = self.rl
            n_r = nr + 2 * (e - nr)
            w_r = np.concatenate([np.full(nr, self.wr), np.full(n_r - nr, self.ws)])
        n_pos = len(pos)
        n_v = n_pos + (0 if const is None else len(const)) + len(gvals)
        a, b, p0, p1, q0, q1 = gauge
        a0, a1, b0, b1 = 2 * a, 2 * a + 1, 2 * b, 2 * b + 1

        def fun(z: np.ndarray) -> tuple[np.ndarray, Callable[[], np.ndarray]]:
            X = z[:n2].reshape(-1, 2)
            T = z[n2:].reshape(2, 2) if periodic else T_fixed
            d = X[ej] + es @ T - X[ei]
            L = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
            r = np.empty(n_r + 3)
            if eta > 0:
                np.subtract(L, target, out=r[:e])
            else:
                np.subtract(L[:nr], target, out=r[:nr])
                r[nr:n_r] = d[nr:].ravel()
            if weighted:
                r[:n_r] *= w_r
            za0, za1 = float(z[a0]), float(z[a1])
            r[n_r:] = (za0 - p0, za1 - p1, q0 * (float(z[b1]) - za1) - q1 * (float(z[b0]) - za0))

            def jacobian() -> np.ndarray:
                uT = d.T / np.maximum(L, 1e-300)
                blk = np.empty((k, e))  # the values of length_jacobian: u, −u, then s_k u_c for k, c in 0, 1
                blk[0:2] = uT
                np.negative(uT, out=blk[2:4])
                if periodic:
                    np.multiply(sT, uT[None, :, :], out=blk[4:8].reshape(2, 2, e))
                v = np.empty(n_v)
                blk.reshape(-1).take(pos, out=v[:n_pos])
                if weighted:
                    v[:n_pos] *= w
                if const is not None:
                    v[n_pos:n_v - len(gvals)] = const
                v[n_v - len(gvals):] = gvals
                return v

            return r, jacobian

        return fun

    def solve(self, z0: np.ndarray, eta: float, max_iterations: int,
              stall: tuple[int, float] = (25, 1e-6), tolerance: float | None = None,
              positive: tuple[int, float] | None = None) -> tuple[np.ndarray, int]:
        """LM solve with three sparse gauge rows: vertex ``a`` stays put, ``b`` keeps its direction from ``a``.

        ``a`` is the underlay vertex nearest the centroid of ``z0``, ``b`` the one farthest from ``a``. The rows
        vanish at the solution that has ``a`` where it was and ``b`` on the ray from ``a`` it was on, so they
        select a representative of the rigid motions without changing which configurations solve Eq. (1);
        they keep the normal equations non-singular, which otherwise slows Levenberg–Marquardt to a crawl.
        Rows that involve only two vertices keep ``JᵀJ`` as sparse as the Tangram (rows over all vertices made
        it dense, and each factorization cost a dense one). ``stall``: (window, relative decrease) below which
        the solve ends at a positive minimum. ``tolerance`` (per unit length, as the verdict's): a cost so large
        that some residual exceeds it a thousandfold (``0.5 · m · (1e3 · tolerance)²`` for ``m`` residuals) ends
        the solve once it falls by less than ``positive[1]`` (default 0.1 %) over ``positive[0]`` iterations
        (default the stall window): a positive minimum approached slowly.
        """
        res = self.solve_lm(z0, eta, max_iterations, stall, tolerance, positive)
        return res.z, res.iterations

    def solve_lm(self, z0: np.ndarray, eta: float, max_iterations: int,
                 stall: tuple[int, float] = (25, 1e-6), tolerance: float | None = None,
                 positive: tuple[int, float] | None = None, damping: float = 1e-4, ftol: float = 1e-30) -> LMResult:
        """:meth:`solve` with the solver's whole result (its cost, whether it converged and why it ended);
        ``damping``: the initial λ, ``ftol``: the cost at which it has converged."""
        fun, nr, (normal, rows, cols) = self._gauged(z0, eta)
        floor = np.inf if tolerance is None else 0.5 * (nr + 3) * (1e3 * tolerance) ** 2
        pwin, prtol = positive if positive is not None else (stall[0], 1e-3)
        return levenberg_marquardt_fixed(fun, z0, rows, cols, max_iterations=max_iterations,
                                         stall_window=stall[0], stall_rtol=stall[1], positive_floor=floor,
                                         positive_rtol=prtol, positive_window=pwin, normal=normal,
                                         damping=damping, ftol=ftol)

    def _gauged(self, z0: np.ndarray, eta: float) -> tuple[
            Callable[[np.ndarray], tuple[np.ndarray, Callable[[], np.ndarray]]], int,
            tuple[_FixedNormal, np.ndarray, np.ndarray]]:
        """(fun, rows of Eq. 1, (normal equations, rows, cols)) of the system at ``η`` with :meth:`solve`'s gauge
        rows chosen from ``z0``; ``rows``, ``cols``: the structure of the Jacobian values ``fun`` returns."""
        X0, _ = self._xt(z0)
        X0 = X0.copy()
        if self.gauge is None:
            a = int(np.argmin(np.linalg.norm(X0 - X0.mean(axis=0), axis=1)))
            b = int(np.argmax(np.linalg.norm(X0 - X0[a], axis=1)))
        else:
            a, b = self.gauge
        q = X0[b] - X0[a]
        q = q / max(float(np.linalg.norm(q)), 1e-300)
        pa = X0[a].copy()
        rows0, cols0, const = self._structure(eta)
        nr = len(self.ri) + (len(self.si) if eta > 0 else 2 * len(self.si))
        gvals = np.array([1.0, 1.0, -q[1], q[0], q[1], -q[0]])
        fun = self._evaluator(eta, const, (a, b, float(pa[0]), float(pa[1]), float(q[0]), float(q[1])), gvals)
        key = (eta > 0, a, b)  # the structure of the rows: continuation steps share it, analysed once
        if key not in self._normals:
            rows = np.concatenate([rows0, nr + np.array([0, 1, 2, 2, 2, 2])])
            cols = np.concatenate([cols0, [2 * a, 2 * a + 1, 2 * b, 2 * b + 1, 2 * a, 2 * a + 1]])
            self._normals[key] = (_FixedNormal(rows, cols, self.n_z), rows, cols)
        return fun, nr, self._normals[key]

    @staticmethod
    def _isolated(H: np.ndarray) -> bool:
        """Whether the gauged ``JᵀJ`` (dense) is far from singular: its smallest eigenvalue above
        :data:`ISOLATED_RCOND` times its largest, so the configuration is an isolated solution of its η's
        equations (no flex beyond the rigid motions the gauge rows remove) and a unique function of η near it."""
        w = np.linalg.eigvalsh(H)
        return bool(w[0] > ISOLATED_RCOND * w[-1])

    def tangent(self, z: np.ndarray, eta: float) -> np.ndarray | None:
        """``dz/dη`` of the solutions of Eq. (1) at an isolated solution ``z`` at ``η > 0`` (the gauged least-squares
        derivative ``(JᵀJ)⁻¹ Jᵀ ∂r/∂η``, the stitching rows' ``∂r/∂η = −α_s^½ l``), or None when the system is not
        dense or ``z`` is not isolated (:meth:`_isolated`)."""
        fun, _, (normal, _, _) = self._gauged(z, eta)
        if not normal.dense:
            return None
        r, jac = fun(z)
        e = np.zeros(len(r))
        nr = len(self.ri)
        e[nr:nr + len(self.si)] = self.ws * self.sl
        H, g = normal.assemble(jac(), e)
        if not self._isolated(H):
            return None
        try:
            return normal.solve_damped(H, np.zeros(self.n_z), g)
        except np.linalg.LinAlgError:
            return None

    def align(self, z: np.ndarray) -> np.ndarray:
        """Remove the rigid motion: best fit (rotation + translation) to the open configuration."""
        X, T = self.unpack(z)
        R, t = procrustes_2d(X, self.tg.X_open)
        X2 = X @ R.T + t
        T2 = T @ R.T if self.periodic else T
        return self.pack(X2, T2)


def _open_flexes(tg: Tangram) -> int:
    """Infinitesimal flexes of the closed Tangram's framework (as :func:`_flexes`) with every stitching line
    collapsed to the centroid of its points in the open configuration (and the open periods): positions with the
    pattern's own symmetries, where a framework that flexes only at special positions (DOUBLE_HEART, ROTATED_BOX)
    flexes too, and at least as many flexes as at generic positions (−1 when too large to count)."""
    (RE, RS) = tg.rigid_edges
    P = np.zeros((tg.n_lines, 2))
    for k, (ids, sh) in enumerate(tg.lines):
        P[k] = (tg.positions[ids] + np.asarray(sh, dtype=np.float64) @ tg.periods).mean(axis=0)
    li, lj = tg.line_of[RE[:, 0]], tg.line_of[RE[:, 1]]
    rel = (RS - tg.line_shift[RE[:, 1]] + tg.line_shift[RE[:, 0]]).astype(np.float64)
    return _framework_flexes(tg, P[lj] + rel @ tg.periods - P[li])


def _flexes(tg: Tangram, X: np.ndarray, T: np.ndarray, max_columns: int = 4000) -> int:
    """Infinitesimal flexes of the closed Tangram beyond rigid motions (−1 when too large to count).

    Stitching lines are collapsed to one point each; the Jacobian of the rigid-edge lengths over line
    points (and periods) has ``nullity − 3`` extra flexes (2 translations, 1 rotation).
    """
    (RE, RS) = tg.rigid_edges
    uid = tg.uid
    return _framework_flexes(tg, edge_vectors(X, T, uid[RE[:, 0]], uid[RE[:, 1]], RS.astype(np.float64)),
                             max_columns)


def _framework_flexes(tg: Tangram, d: np.ndarray, max_columns: int = 4000) -> int:
    """Flexes beyond rigid motions of the framework of rigid edges between line points with edge vectors
    ``d`` (e, 2): the nullity of its length Jacobian over line points (and periods) minus 3."""
    n_lines = tg.n_lines
    periodic = tg.periodic
    n_cols = 2 * n_lines + (4 if periodic else 0)
    if n_cols > max_columns:
        return -1
    (RE, RS) = tg.rigid_edges
    li, lj = tg.line_of[RE[:, 0]], tg.line_of[RE[:, 1]]
    rel = (RS - tg.line_shift[RE[:, 1]] + tg.line_shift[RE[:, 0]]).astype(np.float64)
    a, b, c = length_jacobian(d, li, lj, rel, n_lines, periodic)
    J = sp.coo_matrix((c, (a, b)), shape=(len(d), n_cols)).toarray()
    if len(J) == 0:
        return n_cols - 3
    s = np.linalg.svd(J, compute_uv=False)
    tol = max(J.shape) * np.finfo(float).eps * max(float(s[0]), 1.0) * 1e3
    rank = int(np.sum(s > tol))
    return max(n_cols - rank - 3, 0)


@dataclass(frozen=True, eq=False, repr=False)
class ClosingResult(ResultDisplay):
    """Open and closed configuration of a Tangram and the well-constrained verdict (Remark B.1)."""

    pattern: UnitPattern | FinitePattern
    tangram: Tangram
    params: Params
    open: Configuration
    closed: Configuration  # at params.eta (η = 0: fully closed)
    fully_closed: Configuration  # at η = 0
    # continuation steps from η = 1 down to 0 (:attr:`path`), or what solves them when first asked for
    path_source: tuple[Configuration, ...] | _Continuation = field(repr=False)
    well_constrained: bool
    flexes: int
    reason: str

    @cached_property
    def path(self) -> tuple[Configuration, ...]:
        """The continuation steps from η = 1 down to 0, the last the fully closed configuration (the one the
        restarts found when the continuation itself did not close the Tangram)."""
        src = self.path_source
        return src if isinstance(src, tuple) else src()

    @property
    def X_open(self) -> np.ndarray:
        return self.open.X

    @property
    def X_closed(self) -> np.ndarray:
        return self.fully_closed.X

    @property
    def periods_open(self) -> np.ndarray | None:
        return self.open.periods if self.tangram.periodic else None

    @property
    def periods_closed(self) -> np.ndarray | None:
        return self.fully_closed.periods if self.tangram.periodic else None

    @property
    def symmetry(self) -> int:
        return int(self.pattern.symmetry)

    @property
    def stitch_residual(self) -> float:
        return self.fully_closed.stitch_residual

    @property
    def rigid_residual(self) -> float:
        return self.fully_closed.rigid_residual

    @cached_property
    def line_points_closed(self) -> np.ndarray:
        """(n_lines, 2) — the point each stitching line is sewn into (mean of its closed points)."""
        tg = self.tangram
        out = np.zeros((tg.n_lines, 2))
        for k, (ids, sh) in enumerate(tg.lines):
            out[k] = self.lift(ids, sh, self.fully_closed).mean(axis=0)
        out.flags.writeable = False  # a closed cell is shared through close_tangram's cache
        return out

    def lift(self, ids: np.ndarray, shifts: np.ndarray, config: Configuration | None = None) -> np.ndarray:
        """Positions of lifted grid vertices (underlay ids) in a configuration (default: fully closed)."""
        c = self.fully_closed if config is None else config
        uid = self.tangram.uid[ids]
        if np.any(uid < 0):
            raise ValueError("only underlay vertices have closed positions")
        shifts = np.asarray(shifts, dtype=np.float64)
        if not self.tangram.periodic:  # a finite pattern: no lattice, every shift is zero
            return c.X[uid] + shifts @ c.periods
        return SymmetryGroup.translational(c.periods).apply(None, shifts, c.X[uid])

    def face_areas(self, config: Configuration | None = None, kind: str = "pleat") -> np.ndarray:
        """Signed areas (all loops: outer minus holes) of the bounded faces of a kind in a configuration."""
        out = []
        for f in self.tangram.faces:
            if f.kind == kind and f.closed:
                out.append(sum(polygon_area(self.lift(*loop, config)) for loop in f.loops))
        return np.asarray(out)

    @cached_property
    def planarity_constraints(self) -> int:
        """Conditions per cell that make closed points coplanar: over the underlay faces with k ≥ 4 distinct
        closed corners, the rigid edges among those corners beyond the 2k − 3 that make a plane polygon rigid
        (up to the 3k − 6 that fix k points in space). A quad braced across both diagonals (BOX, BRICK,
        TWISTED_SQUARE) counts 1: its four closed points must lie in one plane."""
        tg = self.tangram
        if not tg.periodic:
            return 0
        E, S = tg.rigid_edges
        rigid = {(int(a), int(b), int(x), int(y)) for (a, b), (x, y) in zip(E, S, strict=True)}
        out = 0
        for f in tg.faces:
            if f.kind != "underlay" or not f.closed or len(f.loops) != 1:
                continue
            ids, shifts = (np.asarray(x) for x in f.loops[0])
            X = self.lift(ids, shifts)
            k = len(np.unique(np.round(X / max(float(np.abs(X).max()), 1.0), 9), axis=0))
            if k < 4 or k != len(ids):
                continue
            bars = 0
            for i in range(k):
                for j in range(i + 1, k):
                    d = shifts[j] - shifts[i]
                    bars += ((int(ids[i]), int(ids[j]), int(d[0]), int(d[1])) in rigid
                             or (int(ids[j]), int(ids[i]), int(-d[0]), int(-d[1])) in rigid)
            out += max(0, min(bars, 3 * k - 6) - (2 * k - 3))
        return out

    @cached_property
    def planar_quads(self) -> bool:
        """True when the closed Tangram is a mesh of rigid planar faces: its underlay faces tile the closed cell
        (no pleat area left when closed) and some of them must be planar (:attr:`planarity_constraints`), like
        BRICK's. Such a mesh can lie on a curved surface only along its conjugate directions (planar-quad meshes
        follow conjugate nets), so the field stage aligns its tiling to the principal curvature directions
        (``field__align='auto'``)."""
        if not self.tangram.periodic or self.planarity_constraints == 0:
            return False
        pleat = float(np.abs(self.face_areas(kind="pleat")).sum())
        return pleat <= 1e-9 * abs(float(np.linalg.det(self.fully_closed.periods)))

    @cached_property
    def area_ratio(self) -> float:
        """Closed over open fabric area: period parallelograms for a cell; face areas for a finite pattern."""
        if self.tangram.periodic:
            return float(abs(np.linalg.det(self.fully_closed.periods)) / abs(np.linalg.det(self.open.periods)))
        closed = sum(float(self.face_areas(self.fully_closed, k).sum()) for k in ("underlay", "pleat"))
        opened = sum(float(self.face_areas(self.open, k).sum()) for k in ("underlay", "pleat"))
        return closed / opened if opened else float("nan")

    def configuration(self, eta: float) -> Configuration:
        """Solve Eq. (1) at any η ∈ [0, 1], warm-started from the nearest continuation step (Fig. 6)."""
        if not 0.0 <= eta <= 1.0:
            raise ParameterError(f"η must lie in [0, 1]; got {eta!r}.")
        near = min(self.path, key=lambda c: abs(c.eta - eta))
        if near.eta == eta:
            return near
        system = _System(self.tangram, self.params.alpha_rigid, self.params.alpha_stitch)
        z, its = system.solve(system.pack(near.X, near.periods), eta, self.params.max_iterations)
        z = system.align(z)
        st, rig = system.measure(z, eta)
        X, T = system.unpack(z)
        return Configuration(eta, X, T, st, rig, its)

    @cached_property
    def measured_symmetry(self) -> Any:
        """The rotational symmetry of the closed Tangram, measured (a periodic, well-constrained cell only).

        A :class:`smocknb.closed_tiling.SymmetryReport`, or None for a finite pattern or a cell that does not
        close.
        """
        if not self.tangram.periodic or not self.well_constrained:
            return None
        from ..closed_tiling import measure_symmetry

        return measure_symmetry(self)

    def summary(self) -> dict[str, Any]:
        tg = self.tangram
        s = tg.summary()
        T = self.periods_closed
        sym = self.measured_symmetry
        lattice = self.pattern.lattice_kind if isinstance(self.pattern, UnitPattern) else None
        return {
            "name": self.pattern.name,
            "symmetry": self.symmetry,
            "symmetry_order": None if sym is None else sym.order,
            "symmetry_centres": None if sym is None else {k: len(v) for k, v in sym.centres.items() if len(v)},
            "lattice": lattice,
            **s,
            "closed_periods": None if T is None else np.round(T, 12).tolist(),
            "area_ratio": self.area_ratio,
            "stitch_residual": self.stitch_residual,
            "rigid_residual": self.rigid_residual,
            "well_constrained": self.well_constrained,
            "flexes": self.flexes,
            "reason": self.reason,
        }

    def rows(self) -> list[tuple[str, str]]:
        s = self.summary()
        out = []
        for k, v in s.items():
            if isinstance(v, float):
                v = f"{v:.3g}"
            elif isinstance(v, list):
                v = "[" + ", ".join("(" + ", ".join(f"{c:.3g}" for c in row) + ")" for row in v) + "]"
            out.append((k, str(v)))
        return out

    def _html_extra(self) -> str:
        from ..svg import closing_svg

        return closing_svg(self)

    def svg(self, which: str = "closed", **kw: Any) -> str:
        from ..svg import closing_svg

        return closing_svg(self, which=which, **kw)


# Closed cells kept in this process (least recently used dropped first): the closing depends on the pattern
# and the closing's parameters alone, never on the surface, so a design of the same pattern on another mesh,
# with other field parameters or from a fresh Pipeline takes the closed cell already computed
CACHE_SIZE = 32
_CACHE: OrderedDict[str, ClosingResult] = OrderedDict()


def clear_cache() -> None:
    """Forget every closed cell :func:`close_tangram` keeps (the next call of each pattern solves Eq. 1 again)."""
    _CACHE.clear()


def _cache_key(pattern: Any, params: Params) -> str | None:
    """Content key of a closing: the unit pattern's whole JSON (name and description included, so a cached
    result carries a pattern equal to the one asked for), the parameters and the solver's stopping constants;
    None (not cached) for a finite pattern or a built Tangram."""
    if not isinstance(pattern, UnitPattern):
        return None
    tunables = [PATH_STALL, FINAL_STALL, RESTART_STALL, FINAL_POSITIVE, MAX_RESTARTS, SAME_MINIMUM, ISOLATED_RCOND,
                FAST_DAMPING, PATH_FTOL, EARLY_RESTART]
    text = json.dumps([pattern.to_json(), dict(params), tunables], sort_keys=True, default=repr)
    return hashlib.sha1(text.encode()).hexdigest()


def _freeze(value: Any) -> None:
    """Make every array in ``value`` (an array, or tuples and lists of them, nested) read-only."""
    if isinstance(value, np.ndarray):
        value.flags.writeable = False
    elif isinstance(value, (tuple, list)):
        for v in value:
            _freeze(v)


def _read_only(result: ClosingResult, shared: bool) -> ClosingResult:
    """``result`` with the arrays of its configurations made read-only, and when it is ``shared`` through the
    cache those of its Tangram too (faces included; a Tangram built here from the pattern, never a caller's):
    a caller writing into one would change every later design's cell."""
    known = result.path_source if isinstance(result.path_source, tuple) else ()  # (a _Continuation's steps: its own)
    for c in (result.open, result.closed, result.fully_closed, *known):
        c.X.flags.writeable = False
        c.periods.flags.writeable = False
    if not shared:
        return result
    tg = result.tangram
    for value in vars(tg).values():
        _freeze(value)
    for face in tg.faces:
        for value in vars(face).values():
            _freeze(value)
    return result


def close_tangram(
    pattern: UnitPattern | FinitePattern | Tangram, params: Params | dict[str, Any] | None = None,
    cache: bool = True,
) -> ClosingResult:
    """Close the Tangram of a pattern (Eq. 1) and decide whether it is well-constrained (Remark B.1).

    Parameters
    ----------
    pattern : UnitPattern (one periodic cell, periods as unknowns), FinitePattern, or a built Tangram.
    params : closing parameters (see ``PARAMS``).
    cache : bool — for a UnitPattern, return the result of an earlier call with the same pattern content and
        parameters when this process still keeps it (:data:`CACHE_SIZE` results, least recently used
        dropped first; :func:`clear_cache`), and keep this one. Cached or not, the result is the same: the
        closing is deterministic. Its configurations' arrays are read-only.
    """
    if not isinstance(params, Params):
        params = Params("closing", PARAMS, params)
    key = _cache_key(pattern, params) if cache else None
    if key is not None and key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    result = _read_only(_close(pattern, params), shared=key is not None)
    if key is not None:
        _CACHE[key] = result
        while len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return result


def _path_free(tg: Tangram, system: _System, params: Params) -> bool:
    """Whether the fully closed configuration can be sought by a faster continuation than the plain one: the
    closed framework has no flex with its lines at their open centroids (:func:`_open_flexes`; a Tangram that
    flexes closes into a point of a continuum, which one depends on every step of the path, so it follows the
    plain one),
    the normal equations are dense (the small systems where the cost is the number of iterations), and the
    result is the fully closed configuration (``η = 0``; intermediate configurations of lines that bend are
    not isolated either). :func:`_close` still solves again without when a step of the continuation does not
    converge, or the closed configuration flexes after all."""
    if params.eta != 0.0 or system.n_z > DENSE_MAX:
        return False
    return _open_flexes(tg) == 0


def _predict(system: _System, solved: list[tuple[float, np.ndarray]], eta: float, z: np.ndarray) -> np.ndarray:
    """The start of the continuation step to ``η`` from the last solution ``z``: the secant through the last two
    converged steps ``solved`` (η, z), or from the open configuration alone its tangent (:meth:`_System.tangent`),
    when that starts with a lower Eq. (1) cost at ``η`` than ``z`` itself."""
    if len(solved) >= 2:
        (e1, z1), (e2, z2) = solved[-2:]
        zp = z2 + (eta - e2) / (e2 - e1) * (z2 - z1)
    elif len(solved) == 1:
        t = system.tangent(solved[0][1], solved[0][0])
        if t is None:
            return z
        zp = solved[0][1] + (eta - solved[0][0]) * t
    else:
        return z
    return zp if system.cost(zp, eta) < system.cost(z, eta) else z


def _worst(c: Configuration) -> float:
    """The larger of a configuration's stitching and rigid residuals."""
    return max(c.stitch_residual, c.rigid_residual)


def _step(system: _System, params: Params, z0: np.ndarray, eta: float,
          fast: bool) -> tuple[LMResult, np.ndarray, Configuration]:
    """One continuation step to ``η`` from ``z0``: the solver's result, its aligned ``z`` and configuration."""
    # an intermediate η where one η for all lines is infeasible stalls: its step ends once the cost falls
    # by less than 1 % over four iterations (a feasible step falls by orders of magnitude each iteration)
    res = system.solve_lm(z0, eta, params.max_iterations if eta == 0 else params.path_iterations,
                          stall=PATH_STALL if eta > 0 else FINAL_STALL,
                          tolerance=params.tolerance if eta == 0 else None, positive=FINAL_POSITIVE,
                          damping=FAST_DAMPING if fast else 1e-4,
                          ftol=(PATH_FTOL * params.tolerance) ** 2 if fast and eta > 0 else 1e-30)
    z = system.align(res.z)
    st, rig = system.measure(z, eta)
    X, T = system.unpack(z)
    return res, z, Configuration(eta, X.copy(), T.copy(), st, rig, res.iterations)


def _restart(system: _System, start: Configuration, params: Params) -> tuple[Configuration, float]:
    """The fully closed configuration sought from ``start`` (a restart of :func:`_close`) and its Eq. (1) cost."""
    zz, its = system.solve(system.pack(start.X, start.periods), 0.0, max(params.max_iterations, 500),
                           stall=RESTART_STALL, tolerance=params.tolerance, positive=FINAL_POSITIVE)
    zz = system.align(zz)
    st, rig = system.measure(zz, 0.0)
    X, T = system.unpack(zz)
    return Configuration(0.0, X.copy(), T.copy(), st, rig, its), system.cost(zz)


def _restarts_early(tg: Tangram, system: _System, params: Params) -> bool:
    """Whether a plain continuation whose first step stalls may restart from the open configuration at once
    (:data:`EARLY_RESTART`): a unit cell (periodic, dense normal equations) closed fully (``η = 0``); :func:`_close`
    asks it of a Tangram that flexes (not :func:`_path_free`) only, whose continuation is the plain one from the
    start (a path-free cell whose predicted continuation stalls, DIAMOND, closes in the last step of its plain one)."""
    return EARLY_RESTART and tg.periodic and params.eta == 0.0 and system.n_z <= DENSE_MAX


class _Continuation:
    """The path of a closing that :data:`EARLY_RESTART` closed from the open configuration: the plain
    continuation's intermediate steps after the first (``etas``, from its aligned solution ``z``), solved when
    first asked for with a system of their own, bit for bit those of the whole continuation; ``full``: the
    fully closed configuration, the path's last. Plain data, so a closing pickles and copies with it."""

    def __init__(self, tg: Tangram, params: Params, z: np.ndarray, etas: np.ndarray, first: Configuration,
                 full: Configuration) -> None:
        self.tg, self.params, self.z, self.etas, self.first, self.full = tg, params, z, etas, first, full

    def __call__(self) -> tuple[Configuration, ...]:
        tg, params = self.tg, self.params
        system = _System(tg, params.alpha_rigid, params.alpha_stitch)
        z = self.z
        steps = [Configuration(1.0, tg.X_open.copy(), tg.periods.copy(), 0.0, 0.0, 0), self.first]
        for eta in self.etas:
            _, z, cfg = _step(system, params, z, float(eta), fast=False)
            steps.append(cfg)
        steps.append(self.full)
        for c in steps:
            c.X.flags.writeable = False
            c.periods.flags.writeable = False
        return tuple(steps)


def _close(pattern: UnitPattern | FinitePattern | Tangram, params: Params, fast: bool = True,
           system: _System | None = None) -> ClosingResult:
    """:func:`close_tangram` without its cache. ``fast``: continue by prediction (:func:`_predict`) and lightly
    damped corrections where the result does not depend on the path (:func:`_path_free`); a closing so found
    that does not end in an isolated closed configuration of the continuation itself is solved again without
    (``system``: the first attempt's, whose analysed normal equations serve again). A Tangram that flexes
    may instead be restarted from the open configuration after the first step (:data:`EARLY_RESTART`); with
    ``fast`` False neither: the plain continuation whole, then its restarts."""
    tg = pattern if isinstance(pattern, Tangram) else build_tangram(pattern)
    src = tg.source
    if system is None:
        system = _System(tg, params.alpha_rigid, params.alpha_stitch)
    system.gauge = None
    # the continuation that follows the plain path for its own sake (a Tangram that flexes) may restart early
    restart_early = fast and _restarts_early(tg, system, params)
    fast = fast and _path_free(tg, system, params)
    restart_early = restart_early and not fast
    if fast:  # one gauge for the whole path: its normal equations analysed once per form of the residuals
        X0 = tg.X_open
        a = int(np.argmin(np.linalg.norm(X0 - X0.mean(axis=0), axis=1)))
        system.gauge = (a, int(np.argmax(np.linalg.norm(X0 - X0[a], axis=1))))
    z = system.pack(tg.X_open, tg.periods)
    open_cfg = Configuration(1.0, tg.X_open.copy(), tg.periods.copy(), 0.0, 0.0, 0)
    path = [open_cfg]
    etas = np.linspace(1.0, 0.0, params.steps + 1)[1:]
    solved = [(1.0, z)]  # (η, z) of the steps that converged, the open configuration first
    tol = params.tolerance * system.unit  # in the pattern's units (the tolerance is per unit length)
    early: tuple[Configuration, float] | None = None  # the restart from the open configuration, solved first
    lazy: _Continuation | None = None
    for k, eta in enumerate(etas):
        z0 = _predict(system, solved, float(eta), z) if fast else z
        res, z, cfg = _step(system, params, z0, float(eta), fast)
        if fast and not res.converged:  # an infeasible step: the plain path (and its restarts) decide
            return _close(tg, params, fast=False, system=system)
        solved = solved + [(float(eta), z)] if res.converged else []
        path.append(cfg)
        if restart_early and k == 0 and eta > 0 and not res.converged:
            early = _restart(system, open_cfg, params)
            if _worst(early[0]) < tol:  # closed: the rest of the path only when asked for
                lazy = _Continuation(tg, params, z, etas[1:-1], cfg, early[0])
                break
    # Uniform shrinking (one η for all lines) is not always feasible with rigid faces, and continuation
    # can then end in a local minimum; the closed configuration is also sought from other starts.
    full = path[-1] if lazy is None else lazy.full
    if fast and _worst(full) >= tol:  # the restarts' starts are points of the path: the plain one's
        return _close(tg, params, fast=False, system=system)  # (a final step that converged elsewhere)
    if _worst(full) >= tol:
        # other starts: the open configuration, the middle of the path, then the intermediate steps that
        # reached their η (a stalled step is no new start); MAX_RESTARTS in all, ended early when a start
        # ends in the minimum already found: its Eq. (1) cost within SAME_MINIMUM (the largest residual of a
        # minimum approached slowly still moves in its last digits, the cost much less)
        feasible = [c for c in path[1:-1] if _worst(c) < tol]
        starts = list(dict.fromkeys([0, len(path) // 2, *(path.index(c) for c in feasible)]))[:MAX_RESTARTS]
        full_cost = system.cost(system.pack(full.X, full.periods))
        for start in starts:
            found, cost = early if start == 0 and early is not None else _restart(system, path[start], params)
            same = abs(cost - full_cost) <= SAME_MINIMUM * full_cost
            if _worst(found) < _worst(full):
                full_cost = cost
                full = found
                path[-1] = full
            if _worst(full) < tol or same:  # closed, or the same minimum again: other starts find it too
                break
    ok = full.stitch_residual < tol and full.rigid_residual < tol
    if ok:
        reason = "a closed configuration exists: every stitching line closes with rigid underlay faces"
    else:
        reason = (
            f"no closed configuration: closing leaves stitching residual {full.stitch_residual:.3g} and "
            f"rigid residual {full.rigid_residual:.3g} (tolerance {tol:g}); underlay faces would distort"
        )
        crossing = [w for w in tg.warnings if "not planar" in w]
        if crossing:  # the under-constrained widened pattern of Fig. 28 is of this kind
            reason += f" ({crossing[0].split(':')[0]})"
    flexes = _flexes(tg, full.X, full.periods) if ok else -1
    if fast and flexes != 0:  # a closed configuration that flexes: which one is found depends on the path
        return _close(tg, params, fast=False, system=system)
    closed_cfg = full
    if params.eta > 0:
        near = min(path, key=lambda c: abs(c.eta - params.eta))
        if near.eta != params.eta:
            zz, its = system.solve(system.pack(near.X, near.periods), params.eta, params.max_iterations)
            zz = system.align(zz)
            st, rig = system.measure(zz, params.eta)
            X, T = system.unpack(zz)
            closed_cfg = Configuration(params.eta, X, T, st, rig, its)
        else:
            closed_cfg = near
    return ClosingResult(
        pattern=src,
        tangram=tg,
        params=params,
        open=open_cfg,
        closed=closed_cfg,
        fully_closed=full,
        path_source=tuple(path) if lazy is None else lazy,
        well_constrained=bool(ok),
        flexes=int(flexes),
        reason=reason,
    )
