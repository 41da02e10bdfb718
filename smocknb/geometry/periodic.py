"""Translational integration with period jumps on cylinders, tori and other non-disk surfaces (App. C, Alg. 2).

A translational pattern needs no singularity, but a surface with several boundary loops or with handles
carries curl-free fields that are not gradients (the field going round the waist of a skirt). The surface
is cut into a disk (the complement of a dual spanning tree, pruned of dangling edges, so the cut joins all
boundary loops and cuts every handle); the functions ``u, v`` live on the cut mesh and jump across every
seam chain ``c`` by a constant translation ``t_c`` (left -> right). The translations are unknowns of the
Poisson solve, linked by the closure constraints at the nodes of the cut graph; this is the curl-free
projection of Alg. 2 on such surfaces. At the end every translation is rounded to a lattice vector of the
pattern's periodic cell (greedy, nearest first, re-solving after each), so the tiling matches across the
seams exactly. A chain may be fixed at translation 0 first (``zero``): the field stage does so for a chain round
a hole whose rounded translation would not wrap the surface (a disk with holes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .cutgraph import chain_pairs, cut_mesh_corners, dual_tree, prune, seam_chains
from .field import FaceFrames, face_frames
from .lsq import spd_factor
from .meshops import boundary_edges, central_face, interior_edges
from .seamless import _eliminate, signed_area


@dataclass(frozen=True, eq=False)
class PeriodicCut:
    """A cut of a mesh into a disk for translational integration.

    Attributes
    ----------
    corner_vertex : (m, 3) int64 — cut-mesh vertex of every face corner
    cut_to_vertex : (nc,) int64 — mesh vertex of every cut-mesh vertex
    pairs : (P, 3) int64 — (left copy, right copy, chain) of every seam vertex pair
    chain_vertices : list of (L+1,) int64 — mesh vertices along every seam chain
    coeff : (nc, C) float64 — every copy is its root copy plus ``coeff @ t`` (t: chain translations)
    basis : (C, r) float64 — translations allowed by the closure constraints: ``t = basis @ s``
    """

    corner_vertex: np.ndarray
    cut_to_vertex: np.ndarray
    pairs: np.ndarray
    chain_vertices: list[np.ndarray]
    coeff: np.ndarray
    basis: np.ndarray

    @property
    def n_chains(self) -> int:
        return len(self.chain_vertices)


def periodic_cut(V: np.ndarray, F: np.ndarray) -> PeriodicCut:
    """Cut ``(V, F)`` into a disk through all boundary loops and handles (no singularity to pass through)."""
    F = np.asarray(F, dtype=np.int64)
    n, m = len(V), len(F)
    ef, eg, ev, _ = interior_edges(F)
    tree, _order, _pe = dual_tree(ef, eg, m, central_face(V, F))
    bedges = boundary_edges(F)
    on_bnd = np.zeros(n, dtype=bool)
    on_bnd[bedges.ravel()] = True
    seam = prune(n, ev, ~tree, bedges, np.zeros(n, dtype=bool))
    chains = seam_chains(n, ev, seam, np.zeros(len(ev), dtype=np.int64), on_bnd, 1)
    corner_vertex, cut_to_vertex = cut_mesh_corners(F, ef, eg, ev, seam)
    nc, C = len(cut_to_vertex), len(chains)
    pairs = chain_pairs(F, ef, eg, corner_vertex, chains)
    root_copy = np.full(n, nc, dtype=np.int64)
    np.minimum.at(root_copy, cut_to_vertex, np.arange(nc))
    root_of = root_copy[cut_to_vertex]
    _r, T, is_tree = _eliminate(nc, root_of, pairs, np.zeros(C, dtype=np.int64), 1, C)
    coeff = T[:, 0, 0::2] if C else np.zeros((nc, 0))
    if C:
        nt = pairs[~is_tree]
        closure = coeff[nt[:, 1]] - coeff[nt[:, 0]] - np.eye(C)[nt[:, 2]]
        if len(closure) and np.abs(closure).max() > 1e-9:
            _u, s, vt = np.linalg.svd(closure)
            rank = int((s > 1e-9 * s.max()).sum())
            basis = vt[rank:].T
        else:
            basis = np.eye(C)
    else:
        basis = np.zeros((0, 0))
    return PeriodicCut(corner_vertex=corner_vertex, cut_to_vertex=cut_to_vertex, pairs=pairs,
                       chain_vertices=[ch.vertices for ch in chains], coeff=coeff, basis=basis)


class PeriodicPoisson:
    """Least-squares integration ``min Σ A_f |∇u − X_f|²`` on the cut mesh with free seam translations.

    Unknowns: one value per mesh vertex (its root copy; one pinned) and the ``r`` free translation
    parameters ``s`` (``t = basis @ s``). Factorized once; :meth:`solve` takes extra equality constraints on
    the chain translations (the rounding) through a Schur complement of the same factorization.
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, cut: PeriodicCut) -> None:
        self.cut = cut
        self.frames: FaceFrames = face_frames(np.asarray(V)[cut.cut_to_vertex], cut.corner_vertex)
        fr = self.frames
        n, nc = len(V), len(cut.cut_to_vertex)
        self.n, self.nc = n, nc
        Tb = cut.coeff @ cut.basis if cut.n_chains else np.zeros((nc, 0))
        self.r = Tb.shape[1]
        S = sp.coo_matrix((np.ones(nc), (np.arange(nc), cut.cut_to_vertex)), shape=(nc, n))
        self.P = sp.hstack([S, sp.csr_matrix(Tb)]).tocsr()  # (nc, n + r)
        W = sp.diags(np.concatenate([fr.area, fr.area]))
        A = (fr.G @ self.P).tocsr()
        self.AtW = (A.T @ W).tocsr()
        Q = (self.AtW @ A).tocsc()
        self.free = np.arange(1, n + self.r)  # vertex 0 pinned (gauge)
        Qf = Q[self.free][:, self.free]
        d = Qf.diagonal()
        Qf = Qf + sp.diags(np.where(d == 0, max(float(d.mean()), 1e-300), 0.0))
        self.lu = spd_factor(Qf.tocsc())

    def _x(self, X: np.ndarray) -> np.ndarray:
        rhs = self.AtW @ np.concatenate([X.real, X.imag], axis=0)
        out = np.zeros((self.n + self.r, X.shape[1]))
        out[self.free] = self.lu.solve(np.ascontiguousarray(rhs[self.free]))
        return out

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """(m, c) complex target gradients -> (nc, c) values on the cut mesh (translations free)."""
        X = np.asarray(X)
        single = X.ndim == 1
        Xs = X[:, None] if single else X
        vals = self.P @ self._x(Xs)
        return vals[:, 0] if single else vals

    def translations(self, x: np.ndarray) -> np.ndarray:
        """(C, c) chain translations of a solution ``x`` (n + r, c)."""
        return self.cut.basis @ x[self.n:]

    def solve(self, X: np.ndarray, rows: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Solution ``x`` (n + r, c) with chain translations ``basis[rows] @ s = values`` (len(rows), c)."""
        x0 = self._x(X)
        if len(rows) == 0:
            return x0
        Afull = np.zeros((len(rows), self.n + self.r))
        Afull[:, self.n:] = self.cut.basis[rows]
        A = Afull[:, self.free]
        Z = self.lu.solve(np.ascontiguousarray(A.T))
        Z = Z.reshape(len(self.free), -1)
        S = A @ Z
        lam = np.linalg.lstsq(S, values - A @ x0[self.free], rcond=1e-10)[0]
        x = x0.copy()
        x[self.free] += Z @ lam
        return x


@dataclass(frozen=True, eq=False)
class PeriodicMap:
    """A translational parameterization of a cut surface whose seam jumps are lattice vectors.

    Attributes
    ----------
    uv : (nc, 2) float64 — parameter coordinates of every cut-mesh vertex
    faces : (m, 3) int64 — the cut mesh (``corner_vertex``)
    cut_to_vertex : (nc,) int64
    lattice : (2, 2) float64 — rows: the period vectors in the parameter plane
    translations : (C, 2) int64 — every chain's jump in lattice coordinates (``t_c = k_c @ lattice``)
    continuous : (C, 2) float64 — the same before rounding
    seam_residual : float — max |uv(right) − uv(left) − t_c| over all seam vertex pairs
    flipped : int — parameter triangles with non-positive orientation
    """

    uv: np.ndarray
    faces: np.ndarray
    cut_to_vertex: np.ndarray
    lattice: np.ndarray
    translations: np.ndarray
    continuous: np.ndarray
    seam_residual: float
    flipped: int


def round_translations(pp: PeriodicPoisson, X: np.ndarray, lattice: np.ndarray,
                       zero: tuple[int, ...] | list[int] = ()) -> PeriodicMap:
    """Integrate the target gradients ``X`` (m, 2) complex (of u and v) with every seam translation rounded
    to the lattice spanned by the rows of ``lattice`` (greedy, nearest first, re-solving after each).

    ``zero``: chains whose translation is fixed at 0 before the others are rounded (a chain round a hole whose
    rounded translation would not wrap the surface, see
    :func:`~smocknb.stages.periodic_field.periodic_tiling`)."""
    cut = pp.cut
    C = cut.n_chains
    Minv = np.linalg.inv(lattice)
    x = pp._x(X)
    cont = pp.translations(x) @ Minv if C else np.zeros((0, 2))  # (C, 2) lattice coordinates
    cont = cont.reshape(C, 2)
    piv: list[int] = []  # chains fixed so far, with independent translation rows
    pvals: list[np.ndarray] = []
    decided: set[int] = set()
    for c in sorted({int(c) for c in zero}):
        decided.add(c)
        if piv and _in_span(cut.basis[piv], cut.basis[c]):
            continue
        piv.append(c)
        pvals.append(np.zeros(2))
    if piv:
        x = pp.solve(X, np.asarray(piv), np.asarray(pvals))
    cur = (pp.translations(x) @ Minv).reshape(C, 2) if C else cont.copy()
    while len(decided) < C:  # one chain per step (a handful)
        todo = [c for c in range(C) if c not in decided]
        dist = [float(np.abs(cur[c] - np.rint(cur[c])).max()) for c in todo]
        c = todo[int(np.argmin(dist))]
        decided.add(c)
        if piv and _in_span(cut.basis[piv], cut.basis[c]):
            continue  # determined by the chains fixed already (closure)
        piv.append(c)
        pvals.append(np.rint(cur[c]) @ lattice)
        x = pp.solve(X, np.asarray(piv), np.asarray(pvals))
        cur = (pp.translations(x) @ Minv).reshape(C, 2)
    uv = pp.P @ x
    t = pp.translations(x).reshape(C, 2) if C else np.zeros((0, 2))
    pairs = cut.pairs
    res = uv[pairs[:, 1]] - uv[pairs[:, 0]] - t[pairs[:, 2]] if len(pairs) else np.zeros((0, 2))
    kk = np.rint(t @ Minv).astype(np.int64) if C else np.zeros((0, 2), dtype=np.int64)
    res_int = float(np.abs(t @ Minv - kk).max(initial=0.0))
    flipped = int((signed_area(uv, cut.corner_vertex) <= 0).sum())
    return PeriodicMap(uv=uv, faces=cut.corner_vertex, cut_to_vertex=cut.cut_to_vertex, lattice=np.asarray(lattice),
                       translations=kk, continuous=cont,
                       seam_residual=max(float(np.abs(res).max(initial=0.0)), res_int), flipped=flipped)


def _in_span(A: np.ndarray, b: np.ndarray) -> bool:
    coef = np.linalg.lstsq(A.T, b, rcond=None)[0]
    return bool(np.abs(A.T @ coef - b).max() < 1e-9)

