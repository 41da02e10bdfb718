"""The ``optimize`` stage: the fabric layout ``Y_open`` whose closing reproduces ``Y_closed``
(Sec. 5.3, Eqs. 2, 3, 5).

Residuals are stacked and solved by Gauss–Newton with Levenberg–Marquardt damping and a sparse analytic
Jacobian: ``E_shape`` (Eq. 2) over rigid edges, ``E_pleat`` (Eq. 3) over pleat-face corners with the
pattern's angles as rest values, the difference wrapped to (−π, π] so angles never jump by 2π, and
``E_seam`` (Eq. 4) as a hook for seams (none for translational patterns). The pleat weight decays per
outer iteration (paper: ×0.8, at most 100; the authors' code: ×0.6, at most 70) until E_shape < 1e-4.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import ParameterError
from ..geometry.lsq import NormalEquations, ReusedFactorSolver
from ..geometry.meshops import signed_areas_2d
from ..geometry.threads import serial_blas
from .base import Param, Params, ResultDisplay

SCHEDULES = {"paper": (0.8, 100), "authors": (0.6, 70)}

PARAMS = (
    Param("schedule", "paper", "Pleat-weight schedule: 'paper' (×0.8, ≤100 rounds), 'authors' (×0.6, ≤70) or "
          "'custom' (decay, max_outer below).", "choice", choices=("paper", "authors", "custom")),
    Param("w_shape", 1.0, "Weight w_s of E_shape (Eq. 5).", "float", 1e-6, 1e6),
    Param("w_pleat", 100.0, "Initial weight w_p of E_pleat (Eq. 5).", "float", 0.0, 1e6),
    Param("w_line", 0.0, "Weight keeping the stitching segments at a line point that no rigid edge reaches at "
          "their start length (not in the paper). 0: such points follow their line rigidly instead, which "
          "never competes with E_shape.", "float", 0.0, 1e3),
    Param("decay", 0.8, "Pleat-weight factor per outer iteration (schedule 'custom').", "float", 0.0, 1.0),
    Param("max_outer", 100, "Maximum outer iterations (schedule 'custom').", "int", 1, 10000),
    Param("tolerance", 1e-4, "Stop when E_shape falls below this.", "float", 1e-14, 1.0),
    Param("max_inner", 1, "Gauss–Newton steps per outer iteration (1 reaches the same energies as 8 at a "
          "quarter of the time: python bench/optimize_inner.py).", "int", 1, 200),
)


@dataclass(frozen=True)
class OptimizeSnapshot:
    """One outer iteration of the optimization (immutable; ``Y`` is read-only)."""

    iteration: int
    E_shape: float
    E_pleat: float
    w_pleat: float
    Y: np.ndarray
    elapsed_s: float


@dataclass(frozen=True, eq=False, repr=False)
class OptimizeResult(ResultDisplay):
    """The optimized fabric layout and its history.

    Attributes
    ----------
    Y_open : (n, 2) float64 — fabric positions of the underlay vertices (target-mesh units)
    history : tuple of OptimizeSnapshot (``Y`` kept for the last one only)
    converged : bool — E_shape reached the tolerance
    """

    Y_open: np.ndarray
    history: tuple[OptimizeSnapshot, ...]
    E_shape: float
    E_pleat: float
    converged: bool
    flipped: int
    elapsed_s: float
    params: Params
    stopped: bool = False

    @property
    def iterations(self) -> int:
        return len(self.history)

    def rows(self) -> list[tuple[str, str]]:
        return [("E_shape", f"{self.E_shape:.3g}"), ("E_pleat", f"{self.E_pleat:.3g}"),
                ("converged", str(self.converged)), ("outer iterations", str(self.iterations)),
                ("flipped underlay triangles", str(self.flipped))]


class TangramEnergy:
    """Stacked residuals of Eq. (5) and their sparse Jacobian over ``Y`` (n, 2)."""

    def __init__(self, n: int, edges: np.ndarray, targets: np.ndarray, corners: np.ndarray, rest: np.ndarray,
                 Y0: np.ndarray, line_edges: np.ndarray | None = None, w_line: float = 0.0) -> None:
        self.n = n
        self.n_shape = len(edges)
        if line_edges is not None and len(line_edges) and w_line > 0:
            # stitching segments keep their start length, weakly: a vertex whose line has no rigid edge
            # at it would otherwise float (the closed shape does not depend on it)
            l0 = np.linalg.norm(Y0[line_edges[:, 1]] - Y0[line_edges[:, 0]], axis=1)
            edges = np.concatenate([edges, line_edges])
            targets = np.concatenate([targets, l0])
            self.wrow = np.concatenate([np.ones(self.n_shape), np.full(len(line_edges), np.sqrt(w_line))])
        else:
            self.wrow = np.ones(len(edges))
        self.i, self.j = edges[:, 0], edges[:, 1]
        self.t = targets
        self.c = corners
        self.rest = rest
        self.ne, self.na = len(edges), len(corners)
        # fixed sparsity: rows of the shape and pleat terms
        e = np.arange(self.ne)
        a = np.arange(self.na) + self.ne
        self.rows = np.concatenate([np.repeat(e, 4), np.repeat(a, 6)])
        ci, cj, ck = (corners[:, k] if len(corners) else np.zeros(0, dtype=np.int64) for k in range(3))
        self.cols = np.concatenate([
            np.stack([2 * self.i, 2 * self.i + 1, 2 * self.j, 2 * self.j + 1], axis=1).ravel(),
            np.stack([2 * ci, 2 * ci + 1, 2 * ck, 2 * ck + 1, 2 * cj, 2 * cj + 1], axis=1).ravel(),
        ])
        self.m = self.ne + self.na

    def energies(self, Y: np.ndarray) -> tuple[float, float]:
        m = self.n_shape
        d = Y[self.j[:m]] - Y[self.i[:m]]
        rs = np.linalg.norm(d, axis=1) / self.t[:m] - 1
        dp = self._angle_residual(Y)
        return float(rs @ rs), float(dp @ dp / (2 * np.pi))

    def _angle_residual(self, Y: np.ndarray) -> np.ndarray:
        if self.na == 0:
            return np.zeros(0)
        a = Y[self.c[:, 0]] - Y[self.c[:, 1]]
        b = Y[self.c[:, 2]] - Y[self.c[:, 1]]
        phi = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1))
        return np.mod(phi - self.rest + np.pi, 2 * np.pi) - np.pi

    def residuals(self, Y: np.ndarray, ws: float, wp: float) -> tuple[np.ndarray, sp.csr_matrix]:
        n = self.n
        d = Y[self.j] - Y[self.i]
        L = np.linalg.norm(d, axis=1)
        u = d / np.maximum(L, 1e-300)[:, None]
        sws = np.sqrt(ws) * self.wrow
        r_s = sws * (L / self.t - 1)
        js = (sws / self.t)[:, None] * u
        vals = [np.concatenate([-js, js], axis=1).ravel()]
        r_p = np.zeros(0)
        if self.na:
            swp = np.sqrt(wp / (2 * np.pi))
            a = Y[self.c[:, 0]] - Y[self.c[:, 1]]
            b = Y[self.c[:, 2]] - Y[self.c[:, 1]]
            r_p = swp * self._angle_residual(Y)
            ga = np.stack([a[:, 1], -a[:, 0]], axis=1) / np.sum(a * a, axis=1)[:, None]
            gb = np.stack([-b[:, 1], b[:, 0]], axis=1) / np.sum(b * b, axis=1)[:, None]
            vals.append((swp * np.concatenate([ga, gb, -(ga + gb)], axis=1)).ravel())
        r = np.concatenate([r_s, r_p])
        J = sp.coo_matrix((np.concatenate(vals), (self.rows, self.cols)), shape=(self.m, 2 * n))
        return r, J


def iterate_optimize(inputs: dict[str, Any], params: Params) -> Iterator[OptimizeSnapshot]:
    """Run the optimization, yielding an immutable snapshot after every outer iteration."""
    op = inputs["open"]
    if len(inputs["cut"].seams):
        # E_seam (Eq. 4) is not implemented: a design with seams cannot be optimized yet
        raise ParameterError(f"this design has {len(inputs['cut'].seams)} seams, and optimizing across seams "
                             "(E_seam, Eq. 4) is not implemented yet; use a translational pattern on a disk.")
    decay, max_outer = SCHEDULES.get(params.schedule, (params.decay, params.max_outer))
    Y = np.array(op.X_open, dtype=np.float64)
    n = len(Y)
    pt = inputs["cut"].tangram
    segs = np.concatenate([np.stack([ln[:-1], ln[1:]], axis=1) for ln in pt.lines]) if pt.n_lines else None
    floating = np.bincount(op.rigid_edges.ravel(), minlength=n) == 0
    if segs is not None:
        # only segments at a vertex that no rigid edge reaches: elsewhere the term would compete with E_shape
        segs = segs[floating[segs].any(axis=1)]
    en = TangramEnergy(n, op.rigid_edges, op.targets, op.pleat_angles, op.pleat_rest, Y, segs, params.w_line)
    ws, wp = params.w_shape, params.w_pleat
    t0 = time.perf_counter()
    lam = 1e-6
    free = gauge_free_columns(Y)
    normal = NormalEquations(free, 2 * n)
    solver = ReusedFactorSolver()
    placer = FloatingPlacer(op.X_open, pt.lines, floating)
    for k in range(max_outer):
        with serial_blas():
            r, J = en.residuals(Y, ws, wp)
            cost = float(r @ r)
            for _ in range(params.max_inner):
                H, g = normal.assemble(J, r)
                D = H.diagonal()
                step_ok = False
                for _ in range(20):
                    A = H + sp.diags(lam * (D + 1e-12 * float(D.max(initial=1e-300))))
                    dz = np.zeros(2 * n)
                    dz[free] = -solver.solve(A, g)
                    Y_new = Y + dz.reshape(-1, 2)
                    r_new, J_new = en.residuals(Y_new, ws, wp)
                    c_new = float(r_new @ r_new)
                    if c_new < cost:
                        step_ok = True
                        rel = (cost - c_new) / max(cost, 1e-300)
                        Y, r, J, cost = Y_new, r_new, J_new, c_new
                        lam = max(lam / 3, 1e-12)
                        break
                    lam *= 5
                if not step_ok or rel < 1e-10:
                    break
            E_shape, E_pleat = en.energies(Y)
            Yc = placer(Y)
        yield OptimizeSnapshot(k, E_shape, E_pleat, wp, Yc, time.perf_counter() - t0)
        if E_shape < params.tolerance:
            return
        wp *= decay


class FloatingPlacer:
    """Moves the line points that no energy term reaches rigidly with their line (vectorised over lines).

    For every line with both kinds of points, the best rigid motion (2D Procrustes, closed form: the angle
    of Σ a × b, Σ a · b over the centred fixed points) of its other points from ``X0`` to ``Y`` is applied
    to its floating points; a line with one other point is translated.
    """

    def __init__(self, X0: np.ndarray, lines: list[np.ndarray], floating: np.ndarray) -> None:
        self.X0 = np.asarray(X0, dtype=np.float64)
        sel = [ln for ln in lines if floating[ln].any() and not floating[ln].all()]
        idx = np.concatenate(sel) if sel else np.zeros(0, dtype=np.int64)
        grp = np.repeat(np.arange(len(sel)), [len(ln) for ln in sel])
        f = floating[idx]
        self.fv, self.fg = idx[f], grp[f]
        self.xv, self.xg = idx[~f], grp[~f]
        self.ng = len(sel)
        cnt = np.bincount(self.xg, minlength=self.ng).astype(np.float64)
        self.inv_cnt = 1.0 / np.maximum(cnt, 1.0)

    def __call__(self, Y: np.ndarray) -> np.ndarray:
        """Read-only copy of ``Y`` (n, 2) with the floating points placed."""
        Y = np.array(Y, dtype=np.float64)
        if self.ng:
            A0, B0 = self.X0[self.xv], Y[self.xv]
            ca = np.stack([np.bincount(self.xg, A0[:, c], self.ng) for c in range(2)], 1) * self.inv_cnt[:, None]
            cb = np.stack([np.bincount(self.xg, B0[:, c], self.ng) for c in range(2)], 1) * self.inv_cnt[:, None]
            a, b = A0 - ca[self.xg], B0 - cb[self.xg]
            th = np.arctan2(np.bincount(self.xg, a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], self.ng),
                            np.bincount(self.xg, a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1], self.ng))
            c, s = np.cos(th)[self.fg], np.sin(th)[self.fg]
            p = self.X0[self.fv] - ca[self.fg]
            Y[self.fv] = np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]], 1) + cb[self.fg]
        Y.flags.writeable = False
        return Y


def place_floating(Y: np.ndarray, X0: np.ndarray, lines: list[np.ndarray], floating: np.ndarray) -> np.ndarray:
    """Copy of ``Y`` with the line points that no energy term reaches moved rigidly with their line: the
    best rigid motion of the line's other points from ``X0`` to ``Y`` is applied to them."""
    return FloatingPlacer(X0, lines, floating)(Y)


def gauge_free_columns(Y: np.ndarray) -> np.ndarray:
    """Unknowns left free once the rigid motions are fixed (energies here are invariant under them).

    Vertex ``a`` is pinned, and vertex ``b`` (the farthest from ``a``) may only move along the line
    through ``a`` and ``b`` if that line is axis-aligned; otherwise the coordinate of ``b`` across the
    line that changes the most under rotation is fixed. Removing three columns keeps ``JᵀJ`` sparse.
    """
    n = len(Y)
    a = 0
    b = int(np.argmax(np.linalg.norm(Y - Y[a], axis=1)))
    d = Y[b] - Y[a]
    # a rotation about a moves b along (−d_y, d_x): pin the component with the larger share
    pin_b = 2 * b + (1 if abs(d[0]) >= abs(d[1]) else 0)
    mask = np.ones(2 * n, dtype=bool)
    mask[[2 * a, 2 * a + 1, pin_b]] = False
    return np.flatnonzero(mask)


def optimize_tangram(inputs: dict[str, Any], params: Params) -> OptimizeResult:
    """Blocking twin of :func:`iterate_optimize`; warns when E_shape does not reach the tolerance."""
    progress = inputs.get("progress")
    snaps = []
    for snap in iterate_optimize(inputs, params):
        snaps.append(snap)
        if progress is not None:
            progress("optimize", snap.iteration, snap.E_shape)
    return result_from_snapshots(inputs, params, snaps)


def result_from_snapshots(inputs: dict[str, Any], params: Params, snaps: list[OptimizeSnapshot],
                          stopped: bool = False) -> OptimizeResult:
    """The OptimizeResult of the snapshots seen so far (``stopped``: the user ended the run early)."""
    if not snaps:
        raise ValueError("optimize was stopped before its first iteration")
    last = snaps[-1]
    hist = [OptimizeSnapshot(s.iteration, s.E_shape, s.E_pleat, s.w_pleat, np.zeros((0, 2)), s.elapsed_s)
            for s in snaps[:-1]] + [last]
    converged = last.E_shape < params.tolerance
    op = inputs["open"]
    T = inputs["cut"].tangram.underlay_triangles
    flipped = int(np.sum(_signed_areas(last.Y, T) * _signed_areas(op.X_open, T) <= 0)) if len(T) else 0
    if not converged:
        how = "was stopped" if stopped else "did not converge"
        warnings.warn(f"optimize {how}: E_shape = {last.E_shape:.3g} after {len(hist)} outer "
                      f"iterations (tolerance {params.tolerance:g}).", RuntimeWarning, stacklevel=3)
    return OptimizeResult(Y_open=last.Y, history=tuple(hist), E_shape=last.E_shape, E_pleat=last.E_pleat,
                          converged=bool(converged), flipped=flipped, elapsed_s=last.elapsed_s,
                          params=params, stopped=stopped)


_signed_areas = signed_areas_2d
