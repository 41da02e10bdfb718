"""Seamless integer-grid integration of a combed N-field (Sec. 5.2.3, App. C.3).

The N functions of an N-field are reduced to two unknowns per cut-mesh vertex: lattice coordinates
``(p, q)`` with ``(u, v) = B (p, q)``, ``B`` the square lattice for N = 1, 2, 4 and the triangular one for
N = 3, 6 (so ``u, v, −u, −v`` for N = 4, ``p, q, −p−q`` for N = 3 and the six combinations for N = 6 are
all integer combinations of ``p, q``). Across seam chain ``c`` the two sides are related by
``right = R_c · left + t_c`` with ``R_c`` the integer matrix of the rotation by ``2π k_c / N``.

Copies of a vertex on the cut are eliminated along a spanning tree of their constraint graph: every copy
is ``R_r p_root + T t`` with the translations ``t`` as unknowns. The remaining cycle of constraints at each
cut node is its *closure constraint*. The Poisson energy ``Σ A_f |J_f − target_f|²`` is factorized once;
closure constraints, then the rounding of the singularities' coordinates and of the seam translations to
integers (greedy, nearest first, each fixing conditions all the rest exactly — a Schur-complement update
of the one factorization) follow. Every parameter triangle's orientation is checked after rounding; when
rounding added folds, other roundings of the values near them are tried — a fold is never silent, it is
counted in the result.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import MeshError, ParameterError
from ..limits import check_lines
from .arap import laplacian_factor
from .cutgraph import CutGraph, chain_pairs
from .field import face_frames
from .meshops import triangle_areas
from .nrosy import NField
from .rounding import Conditioner

TRI = np.array([[1.0, 0.5], [0.0, np.sqrt(3.0) / 2.0]])


def lattice_basis(N: int) -> np.ndarray:
    """(2, 2) columns: the lattice's basis vectors in the parameter plane."""
    return TRI.copy() if N in (3, 6) else np.eye(2)


def lattice_rotations(N: int) -> np.ndarray:
    """(N, 2, 2) int64: rotation by 2πk/N in lattice coordinates."""
    B = lattice_basis(N)
    Bi = np.linalg.inv(B)
    out = []
    for k in range(N):
        a = 2 * np.pi * k / N
        Rk = Bi @ np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ B
        out.append(np.rint(Rk))
    return np.asarray(out, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class SeamlessMap:
    """An integer-grid map of a cut surface.

    Attributes
    ----------
    N : int ; B : (2, 2) lattice basis ; h : float — 3D length of one lattice unit
    pq : (nc, 2) float64 — lattice coordinates of every cut-mesh vertex
    corner_vertex : (m, 3) int64 ; cut_to_vertex : (nc,) int64 — the cut mesh
    R : (C, 2, 2) int64 ; t : (C, 2) float64 — transition of every seam chain (left -> right), integers
        after rounding
    pairs : (P, 3) int64 — (left copy, right copy, chain) of every seam vertex pair
    flipped : int — parameter triangles with non-positive orientation after rounding
    flipped_continuous : int — the same before rounding
    seam_residual, closure_residual, integer_residual : float — max violations (≈ 0)
    """

    N: int
    B: np.ndarray
    h: float
    pq: np.ndarray
    corner_vertex: np.ndarray
    cut_to_vertex: np.ndarray
    R: np.ndarray
    t: np.ndarray
    pairs: np.ndarray
    singular_copies: np.ndarray
    flipped: int
    flipped_continuous: int
    seam_residual: float
    closure_residual: float
    integer_residual: float
    trials: int
    info: dict = field(default_factory=dict)

    @property
    def uv(self) -> np.ndarray:
        """(nc, 2) cartesian parameter coordinates (lattice units)."""
        return self.pq @ self.B.T

    def face_orientation(self) -> np.ndarray:
        """(m,) twice the signed parameter area of every face (cartesian)."""
        return signed_area(self.uv, self.corner_vertex)


def signed_area(uv: np.ndarray, F: np.ndarray) -> np.ndarray:
    a, b, c = uv[F[:, 0]], uv[F[:, 1]], uv[F[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])


def _seam_pairs(nf: NField, cg: CutGraph) -> np.ndarray:
    """(P, 3) unique (left copy, right copy, chain) over every vertex of every chain."""
    return chain_pairs(nf.F, nf.edge_f, nf.edge_g, cg.corner_vertex, cg.chains)


def _eliminate(nc: int, root_of: np.ndarray, pairs: np.ndarray, k: np.ndarray, N: int, C: int):
    """Spanning-tree elimination of the copies. Returns (r (nc,), T (nc, 2, 2C) over seam copies via
    index map, tree mask over pairs)."""
    Rk = lattice_rotations(N)
    r = np.zeros(nc, dtype=np.int64)
    T = np.zeros((nc, 2, 2 * C))
    is_tree = np.zeros(len(pairs), dtype=bool)
    if len(pairs) == 0:
        return r, T, is_tree
    a, b, ch = pairs[:, 0], pairs[:, 1], pairs[:, 2]
    known = root_of == np.arange(nc)  # root copies are known (identity transform)
    pending = np.ones(len(pairs), dtype=bool)
    Ec = np.zeros((C, 2, 2 * C))
    Ec[np.arange(C), 0, 2 * np.arange(C)] = 1.0
    Ec[np.arange(C), 1, 2 * np.arange(C) + 1] = 1.0
    while True:  # loop over tree levels (a few per vertex)
        newly = False
        for src, dst, sgn in ((a, b, 1), (b, a, -1)):
            idx = np.flatnonzero(pending & known[src] & ~known[dst])
            if len(idx) == 0:
                continue
            _, first = np.unique(dst[idx], return_index=True)  # one tree edge per new copy
            idx = idx[first]
            s, d, c = src[idx], dst[idx], ch[idx]
            kk = k[c] % N
            if sgn == 1:  # d = R_k s + t
                r[d] = (kk + r[s]) % N
                T[d] = np.einsum("nij,njk->nik", Rk[kk], T[s]) + Ec[c]
            else:  # d = R_{-k} (s - t)
                Rm = Rk[(-kk) % N]
                r[d] = (r[s] - kk) % N
                T[d] = np.einsum("nij,njk->nik", Rm, T[s] - Ec[c])
            known[d] = True
            is_tree[idx] = True
            pending[idx] = False
            newly = True
        if not newly:
            break
    return r, T, is_tree


def seamless_map(nf: NField, cg: CutGraph, h: float, max_trials: int = 12) -> SeamlessMap:
    """Integer-grid map with lattice unit ``h`` (3D length) of the combed field ``cg.X``."""
    N = nf.N
    F = cg.corner_vertex
    V = nf.V
    nc = cg.n_cut_vertices
    n = len(V)
    C = len(cg.chains)
    B = lattice_basis(N)
    Bi = np.linalg.inv(B)
    Rk = lattice_rotations(N)
    k = np.array([ch.k for ch in cg.chains], dtype=np.int64)
    # root copy of every vertex: its lowest-numbered copy
    root_copy = np.full(n, nc, dtype=np.int64)
    np.minimum.at(root_copy, cg.cut_to_vertex, np.arange(nc))
    root_of = root_copy[cg.cut_to_vertex]
    pairs = _seam_pairs(nf, cg)
    r, T, is_tree = _eliminate(nc, root_of, pairs, k, N, C)
    nv = 2 * n + 2 * C
    # P: cut-vertex coordinate (2 nc) -> unknowns x = [p_root (2n), t (2C)]
    Rr = Rk[r]  # (nc, 2, 2)
    v = cg.cut_to_vertex
    rows = np.repeat(2 * np.arange(nc)[:, None] + np.arange(2)[None, :], 2, axis=1).reshape(nc, 2, 2)
    cols = np.broadcast_to((2 * v)[:, None, None] + np.arange(2)[None, None, :], (nc, 2, 2))
    tr = np.nonzero(np.abs(T) > 0)
    P = sp.coo_matrix((np.concatenate([Rr.ravel().astype(float), T[tr]]),
                       (np.concatenate([rows.ravel(), 2 * tr[0] + tr[1]]),
                        np.concatenate([cols.ravel(), 2 * n + tr[2]]))), shape=(2 * nc, nv)).tocsr()
    Pp, Pq = P[0::2], P[1::2]
    fr = face_frames(V[cg.cut_to_vertex], F)
    X = cg.X / h
    gu = np.concatenate([X.real, X.imag])
    gv = np.concatenate([-X.imag, X.real])
    g = [Bi[0, 0] * gu + Bi[0, 1] * gv, Bi[1, 0] * gu + Bi[1, 1] * gv]
    W = sp.diags(np.concatenate([fr.area, fr.area]))
    L = (fr.G.T @ W @ fr.G).tocsr()
    M = B.T @ B
    Ps = [Pp, Pq]
    Q = sp.csr_matrix((nv, nv))
    b = np.zeros(nv)
    for i in range(2):
        for j in range(2):
            if M[i, j] == 0:
                continue
            Q = Q + M[i, j] * (Ps[i].T @ L @ Ps[j])
            b = b + M[i, j] * (Ps[i].T @ (fr.G.T @ (W @ g[j])))
    sing_v = np.flatnonzero(nf.index != 0)
    gauge = int(sing_v[0]) if len(sing_v) else int(v[0])
    free = np.ones(nv, dtype=bool)
    free[[2 * gauge, 2 * gauge + 1]] = False
    # vertices that no face uses keep their (zero) coordinates; the translations get a tiny ridge so that
    # a translation fixed only by closure constraints stays solvable
    diag = Q.diagonal()
    scale = float(diag[: 2 * n].mean())
    ridge = np.zeros(nv)
    ridge[2 * n:] = 1e-6 * scale
    ridge[: 2 * n][diag[: 2 * n] == 0] = scale
    Qf = (Q + sp.diags(ridge))[free][:, free].tocsr()
    lu = laplacian_factor(Qf)
    y0 = lu.solve(b[free])
    # constraint rows: closure (non-tree pairs), then the rounding candidates
    Ccl = sp.csr_matrix((0, nv))
    if len(pairs):
        nt = np.flatnonzero(~is_tree)
        a, bb, ch = pairs[nt, 0], pairs[nt, 1], pairs[nt, 2]
        Rkc = Rk[k[ch] % N]
        Ec = np.zeros((len(nt), 2, 2 * C))
        Ec[np.arange(len(nt)), 0, 2 * ch] = 1.0
        Ec[np.arange(len(nt)), 1, 2 * ch + 1] = 1.0
        Aroot = Rk[r[bb]] - np.einsum("nij,njk->nik", Rkc, Rk[r[a]])  # (nt, 2, 2) on p_root of the vertex
        At = T[bb] - np.einsum("nij,njk->nik", Rkc, T[a]) - Ec
        vv = cg.cut_to_vertex[a]
        # rows 2i + c (pair i, coordinate c): c-th row of Aroot on (p, q) of vertex vv, of At on t
        row = np.arange(2 * len(nt)).reshape(len(nt), 2)
        r_root = np.broadcast_to(row[:, :, None], (len(nt), 2, 2))
        c_root = np.broadcast_to((2 * vv)[:, None, None] + np.arange(2)[None, None, :], (len(nt), 2, 2))
        r_t = np.broadcast_to(row[:, :, None], (len(nt), 2, 2 * C))
        c_t = np.broadcast_to(2 * n + np.arange(2 * C)[None, None, :], (len(nt), 2, 2 * C))
        Ccl = sp.coo_matrix((np.concatenate([Aroot.ravel().astype(float), At.ravel()]),
                             (np.concatenate([r_root.ravel(), r_t.ravel()]),
                              np.concatenate([c_root.ravel(), c_t.ravel()]))), shape=(2 * len(nt), nv)).tocsr()
        Ccl.eliminate_zeros()
        Ccl = Ccl[np.asarray(abs(Ccl).max(axis=1).todense()).ravel() > 1e-9]
    sv = sing_v[sing_v != gauge]
    cand = np.concatenate([np.stack([2 * sv, 2 * sv + 1], 1).ravel(), 2 * n + np.arange(2 * C)]).astype(np.int64)
    Ccand = sp.csr_matrix((np.ones(len(cand)), (np.arange(len(cand)), cand)), shape=(len(cand), nv))
    Call = sp.vstack([Ccl, Ccand]).tocsc()[:, np.flatnonzero(free)]
    # every functional (closure row, rounding candidate) reads only the singularities' coordinates and the
    # translations: the solves need one right-hand side per such unknown, and S = C Q⁻¹ Cᵀ is formed from
    # the small block of Q⁻¹ they give
    nfree = int(free.sum())
    cols = np.flatnonzero(Call.getnnz(axis=0) > 0)
    Cs = Call[:, cols].toarray()
    E = np.zeros((nfree, len(cols)))
    E[cols, np.arange(len(cols))] = 1.0
    Ws = lu.solve(E).reshape(nfree, len(cols)) if len(cols) else np.zeros((nfree, 0))
    S = Cs @ Ws[cols] @ Cs.T
    S = 0.5 * (S + S.T)
    v0 = Cs @ y0[cols]
    ncl = Ccl.shape[0]
    n_sing_c = 2 * len(sv)

    base = Conditioner(S, v0)
    for j in range(ncl):  # closure constraints: the same for every rounding
        base.fix(j, 0.0)

    def run(override: dict[int, float]) -> tuple[np.ndarray, np.ndarray, float]:
        """Greedy rounding, nearest first (singularities, then seam translations); returns
        (alpha, functional values, max closure residual)."""
        st = base.copy()
        for j, d in override.items():
            st.fix(j, d)
        for lo, hi in ((ncl, ncl + n_sing_c), (ncl + n_sing_c, len(v0))):
            idx0 = np.arange(lo, hi)
            while True:
                idx = st.free(idx0)
                if len(idx) == 0:
                    break
                dist = np.abs(st.vals[idx] - np.rint(st.vals[idx]))
                j = int(idx[np.argmin(dist)])
                kj = st.column(j)
                st.fix(j, st.admissible(j, kj, cand_lo=ncl), kj)
        return st.alpha, st.vals, float(np.abs(st.vals[:ncl]).max(initial=0.0))

    def assemble(alpha: np.ndarray) -> np.ndarray:
        x = np.zeros(nv)
        x[free] = y0 + Ws @ (Cs.T @ alpha)
        return x

    def flips(x: np.ndarray) -> np.ndarray:
        pq = (P @ x).reshape(nc, 2)
        return signed_area(pq @ B.T, F) <= 0

    # polish: with the rounded integers fixed exactly, the minimizer over the rest is y0 plus the columns of
    # Q⁻¹ of the fixed unknowns (their multipliers from one small dense solve) — no second factorization
    cand_f = np.searchsorted(np.flatnonzero(free), cand)  # candidates in free numbering (all are free)
    ci = np.searchsorted(cols, cand_f)
    Wcc = Ws[cols[ci]][:, ci] if len(ci) else np.zeros((0, 0))

    def polish(alpha: np.ndarray) -> np.ndarray:
        x = assemble(alpha)
        if len(ci):
            target = np.rint(x[cand])
            lam = np.linalg.solve(Wcc, target - y0[cols[ci]])
            x[free] = y0 + Ws[:, ci] @ lam
            x[cand] = target
        x[~free] = 0.0
        return x

    # continuous solution with closure constraints only
    a_cont = run_closure_only(S, v0, ncl)
    v_cont = v0 + S @ a_cont
    fl_cont = int(flips(assemble(a_cont)).sum())
    alpha, vals, clos = run({})
    x = polish(alpha)
    bad = flips(x)
    trials = 1
    if bad.sum() > fl_cont and len(cand):
        best = (int(bad.sum()), x)
        # other roundings of the values near the folds: singularities touching a flipped face, then seams
        near_v = set(np.unique(cg.cut_to_vertex[F[bad].ravel()]).tolist())
        order = [j for j in range(ncl, ncl + n_sing_c) if int(sv[(j - ncl) // 2]) in near_v]
        order += list(range(ncl + n_sing_c, len(v0)))
        for j in order:
            if trials >= max_trials or best[0] <= fl_cont:
                break
            for d in (np.floor(v_cont[j]), np.ceil(v_cont[j])):
                if d == np.rint(vals[j]):
                    continue
                trials += 1
                a2, _v2, _c2 = run({j: float(d)})
                x2 = polish(a2)
                nb = int(flips(x2).sum())
                if nb < best[0]:
                    best = (nb, x2)
        x = best[1]
    if ncl:
        clos = float(np.abs(Ccl @ x).max())
    bad = flips(x)
    pq = (P @ x).reshape(nc, 2)
    tt = x[2 * n:].reshape(C, 2)
    Rc = Rk[k % N] if C else np.zeros((0, 2, 2), dtype=np.int64)
    if len(pairs):
        res = pq[pairs[:, 1]] - np.einsum("nij,nj->ni", Rc[pairs[:, 2]], pq[pairs[:, 0]]) - tt[pairs[:, 2]]
        seam_res = float(np.abs(res).max())
    else:
        seam_res = 0.0
    ints = np.concatenate([tt.ravel(), pq[np.isin(cg.cut_to_vertex, sing_v)].ravel()])
    int_res = float(np.abs(ints - np.rint(ints)).max(initial=0.0))
    sing_copies = np.flatnonzero(np.isin(cg.cut_to_vertex, sing_v))
    return SeamlessMap(N=N, B=B, h=h, pq=pq, corner_vertex=F, cut_to_vertex=cg.cut_to_vertex, R=Rc, t=tt,
                       pairs=pairs, singular_copies=sing_copies, flipped=int(bad.sum()),
                       flipped_continuous=fl_cont, seam_residual=seam_res, closure_residual=clos,
                       integer_residual=int_res, trials=trials,
                       info={"closure_constraints": ncl, "candidates": len(cand), "chains": C})


def lattice_unit(V: np.ndarray, F: np.ndarray, N: int, lines: float) -> float:
    """3D length of one lattice unit for about ``lines`` lattice points on the surface ``(V, F)``.

    A rotational pattern on ``Y^c`` has one closed-Tangram edge per lattice unit and one stitching line per
    closed point (lattice point), so ``lines`` points of area ``h² |det B|`` each cover the surface:
    ``h = sqrt(area / (lines |det B|))``.

    Parameters
    ----------
    V : (n, 3) ; F : (m, 3) — the surface
    N : int — symmetry (square lattice for 1, 2, 4; triangular for 3, 6)
    lines : float — how many stitching lines (lattice points) are wanted, ≥ 1
    """
    if not np.isfinite(lines) or lines < 1:
        raise ParameterError(f"lines must be a number of stitching lines of at least 1, got {lines!r}; "
                             "ask for e.g. --lines 300.")
    check_lines(lines)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    area = float(triangle_areas(V, F).sum())
    if not area > 0:
        raise MeshError("the surface has zero area, so no lattice unit fits on it; check the mesh's scale.")
    return float(np.sqrt(area / (lines * abs(np.linalg.det(lattice_basis(N))))))


def lattice_points_estimate(sm: SeamlessMap) -> float:
    """How many lattice points the map's parameter domain holds (its area over a lattice cell's)."""
    return float(np.abs(sm.face_orientation()).sum() / 2.0 / abs(np.linalg.det(sm.B)))


def seamless_map_for_lines(nf: NField, cg: CutGraph, lines: float, tol: float = 0.05,
                           max_trials: int = 12, corrections: int = 3) -> SeamlessMap:
    """:func:`seamless_map` at the lattice unit that gives about ``lines`` lattice points (stitching lines of
    a rotational pattern, one closed-Tangram edge per unit).

    The unit starts from the surface area (:func:`lattice_unit`); the integration stretches the field where
    it must close across seams and around cones, so the points are counted in the parameter domain and,
    when they are more than ``tol`` off, the unit is corrected (the continuous map scales exactly as
    ``1/h``, so one correction suffices up to the rounding; at most ``corrections``).
    """
    h = lattice_unit(nf.V, nf.F, nf.N, lines)
    sm = seamless_map(nf, cg, h, max_trials=max_trials)
    for _ in range(corrections):
        got = lattice_points_estimate(sm)
        if not got > 0 or abs(got / lines - 1.0) <= tol:
            break
        h *= float(np.sqrt(got / lines))
        sm = seamless_map(nf, cg, h, max_trials=max_trials)
    return sm


def run_closure_only(S: np.ndarray, v0: np.ndarray, ncl: int) -> np.ndarray:
    """Multipliers of the continuous solution with only the closure constraints (rank-revealing)."""
    J = len(v0)
    alpha = np.zeros(J)
    if ncl == 0:
        return alpha
    Sc = S[:ncl, :ncl]
    lam, U = np.linalg.eigh(Sc)
    keep = lam > 1e-10 * max(float(lam.max(initial=0.0)), 1e-300)
    mu = U[:, keep] @ ((U[:, keep].T @ (-v0[:ncl])) / lam[keep])
    alpha[:ncl] = mu
    return alpha
