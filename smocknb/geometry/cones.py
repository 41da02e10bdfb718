"""Cones at the lattice's scale: cancel close ± pairs, spread close cones of one sign (Sec. 5.2.3, App. C.3).

The smoothest N-field of a bumpy or coarsely meshed surface follows its curvature at the scale of the
mesh: a neck or an ear of a scanned bunny gathers several cones of one sign within one lattice unit, and
noise adds ``+1/N, −1/N`` pairs a few edges apart. The integer-grid map must put every cone on a lattice
point; two cones closer than one lattice unit cannot both get one without squeezing the triangles between
them, and the rounded map folds there. At the lattice's scale such a cluster only has its net index:

- a pair of opposite indices closer than ``cancel`` lattice units is removed (the index is moved along the
  shortest edge path from one cone onto the other, where the two cancel);
- cones of one sign closer than ``spread`` lattice units are moved apart, one edge at a time, to the
  neighbour farthest from the other cones.

Moving an index only changes the matching (the period jump) across the edges it crosses, so the total
index (Poincaré–Hopf) is kept exactly. The roots are then re-solved as the smoothest unit field for the
new matching (:func:`resmooth`: inverse iteration on the connection Laplacian twisted by the matching), so
the field the map integrates turns around the cones where they now are.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from ..errors import ParameterError
from .lsq import spd_factor
from .nrosy import NField, _connection, vertex_indices


@dataclass(frozen=True)
class ConeEdit:
    """What :func:`simplify_cones` did.

    Attributes
    ----------
    cancelled : int — ± pairs removed
    spread : int — single-edge moves of a cone away from its neighbours
    before, after : int — cones before and after
    closest_before, closest_after : float — smallest distance between two cones of one sign, in lattice
        units (inf with fewer than two)
    """

    cancelled: int
    spread: int
    before: int
    after: int
    closest_before: float
    closest_after: float


def _edge_graph(nf: NField) -> sp.csr_matrix:
    ev = nf.edge_v
    w = np.linalg.norm(nf.V[ev[:, 1]] - nf.V[ev[:, 0]], axis=1)
    n = len(nf.V)
    return sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([ev[:, 0], ev[:, 1]]),
                                                   np.concatenate([ev[:, 1], ev[:, 0]]))), shape=(n, n)).tocsr()


def _edge_lookup(nf: NField) -> dict[tuple[int, int], int]:
    ev = nf.edge_v
    return {(int(a), int(b)): e for e, (a, b) in enumerate(ev)}


def transfer(nf: NField, path: list[int], lookup: dict[tuple[int, int], int]) -> NField | None:
    """The field with the index numerator at ``path[0]`` carried along the vertex path onto ``path[-1]``.

    Every edge crossed changes its matching by the index numerator ``s``; the vertices in between keep
    their index, the last gets ``s`` added (a cone of index ``−s`` there cancels). Returns None when a step
    is no interior edge or the indices recomputed from the new matching are not the ones intended."""
    s = int(nf.index[path[0]])
    if s == 0 or len(path) < 2:
        return None
    match = nf.matching.copy()
    ev = nf.edge_v
    for v, w in zip(path[:-1], path[1:], strict=True):
        e = lookup.get((v, w), lookup.get((w, v)))
        if e is None:
            return None
        match[e] = (match[e] + (s if ev[e, 0] == v else -s)) % nf.N
    rho = _connection(nf.frames, nf.edge_f, nf.edge_g, ev, nf.V)
    index = vertex_indices(nf.V, nf.F, nf.X, nf.edge_f, nf.edge_g, ev, rho, match, nf.N)
    want = nf.index.copy()
    want[path[0]] -= s
    want[path[-1]] += s
    if not np.array_equal(index, want):
        return None
    return replace(nf, matching=match, index=index)


def resmooth(nf: NField, iterations: int = 30) -> NField | None:
    """The smoothest unit field for ``nf``'s matching (held fixed), from ``nf.X``.

    Minimises ``Σ_e w_e |X_f ρ_e ω^{−k_e} − X_g|²`` (``ω = e^{2πi/N}``, the matching ``k_e`` as the
    field's jumps) by inverse iteration with one factorization, then unit norm per face. Returns None when
    the indices of the result under the same matching differ from ``nf.index`` (a residual rotation past
    ``π/N`` somewhere)."""
    fr, ef, eg, ev, N = nf.frames, nf.edge_f, nf.edge_g, nf.edge_v, nf.N
    rho = _connection(fr, ef, eg, ev, nf.V)
    A = fr.area
    w = np.sqrt((A[ef] + A[eg]) / 3.0)
    k = len(ef)
    m = len(A)
    tw = rho * np.exp(-2j * np.pi * nf.matching / N)
    rows = np.concatenate([np.arange(k), np.arange(k)])
    D = sp.coo_matrix((np.concatenate([w * tw, -w.astype(np.complex128)]), (rows, np.concatenate([ef, eg]))),
                      shape=(k, m)).tocsr()
    S = (D.conj().T @ D).tocsc()
    shift = 1e-8 * float(S.diagonal().real.mean())
    lu = spd_factor((S + sp.diags(shift * A)).tocsc())
    x = nf.X.astype(np.complex128)
    for _ in range(iterations):
        x = lu.solve(np.ascontiguousarray(A * x))
        x /= np.sqrt(float(np.real(np.vdot(x, A * x))))
    X = x / np.maximum(np.abs(x), 1e-300)
    X = np.where(np.abs(x) > 1e-300, X, nf.X)
    index = vertex_indices(nf.V, nf.F, X, ef, eg, ev, rho, nf.matching, N)
    if not np.array_equal(index, nf.index):
        return None
    return replace(nf, X=X, coeff=X**N)


def _closest_same_sign(nf: NField) -> float:
    s = np.flatnonzero(nf.index)
    if len(s) < 2:
        return float("inf")
    P = nf.V[s]
    D = np.linalg.norm(P[:, None] - P[None], axis=2)
    same = np.sign(nf.index[s])[:, None] == np.sign(nf.index[s])[None, :]
    D[~same] = np.inf
    np.fill_diagonal(D, np.inf)
    return float(D.min())


def simplify_cones(nf: NField, h: float, cancel: float = 1.0, spread: float = 1.0,
                   max_moves: int | None = None) -> tuple[NField, ConeEdit]:
    """``nf`` with its cones cancelled and spread at the lattice unit ``h`` (see the module's docstring).

    Parameters
    ----------
    nf : NField ; h : float — the lattice unit (3D length)
    cancel : float — ± pairs closer than ``cancel · h`` along the mesh's edges are removed, closest first
    spread : float — cones of one sign closer than ``spread · h`` (in space) are moved apart
    max_moves : int or None — single-edge moves spent on spreading (default: 4 per cone)

    Raises
    ------
    ParameterError — ``h`` not a positive length, ``cancel`` or ``spread`` negative or not finite,
        ``max_moves`` negative

    Returns
    -------
    (NField, ConeEdit) — the field (``nf`` itself when nothing was changed or the re-solved field does not
    keep the indices) and what was done
    """
    if not (np.isfinite(h) and h > 0):
        raise ParameterError(f"the lattice unit must be a positive length, got {h!r}; take it from lattice_unit().")
    if not (np.isfinite(cancel) and np.isfinite(spread) and cancel >= 0 and spread >= 0):
        raise ParameterError(f"cancel={cancel!r} and spread={spread!r} are distances in lattice units and must be "
                             "finite and >= 0 (0 switches that step off); e.g. cancel=1.0, spread=1.0.")
    if max_moves is not None and max_moves < 0:
        raise ParameterError(f"max_moves={max_moves!r} must be >= 0 or None (4 moves per cone).")
    before = int(np.count_nonzero(nf.index))
    closest0 = _closest_same_sign(nf) / h
    lookup = _edge_lookup(nf)
    G = _edge_graph(nf)
    cur = nf
    cancelled = 0
    # 1. cancel ± pairs, closest first
    while True:
        sing = np.flatnonzero(cur.index)
        pos, neg = sing[cur.index[sing] > 0], sing[cur.index[sing] < 0]
        if not len(pos) or not len(neg):
            break
        dist, pred = dijkstra(G, indices=pos, return_predecessors=True, limit=cancel * h)
        d = dist[:, neg]
        i, j = np.unravel_index(int(np.argmin(d)), d.shape)
        if not np.isfinite(d[i, j]):
            break
        a, b = int(pos[i]), int(neg[j])
        if abs(int(cur.index[a])) != abs(int(cur.index[b])):
            break
        path = [b]
        while path[-1] != a:
            path.append(int(pred[i, path[-1]]))
        nxt = transfer(cur, path[::-1], lookup)
        if nxt is None:
            break
        cur, cancelled = nxt, cancelled + 1
    # 2. spread cones of one sign, the closest pair first, one edge at a time
    moves = 0
    budget = 4 * int(np.count_nonzero(cur.index)) if max_moves is None else int(max_moves)
    nbrs = G.tolil().rows
    tried: set[tuple[int, int]] = set()
    while moves < budget:
        sing = np.flatnonzero(cur.index)
        if len(sing) < 2:
            break
        P = cur.V[sing]
        D = np.linalg.norm(P[:, None] - P[None], axis=2)
        np.fill_diagonal(D, np.inf)
        same = np.sign(cur.index[sing])[:, None] == np.sign(cur.index[sing])[None, :]
        Ds = np.where(same, D, np.inf)
        order = np.argsort(Ds, axis=None)
        moved = False
        for flat in order[: 2 * len(sing)]:
            i, j = np.unravel_index(int(flat), Ds.shape)
            if Ds[i, j] >= spread * h:
                break
            for a in (int(sing[i]), int(sing[j])):  # either cone of the pair may move
                if (a, moves) in tried:
                    continue
                others = np.delete(sing, np.flatnonzero(sing == a))
                cand = [int(w) for w in nbrs[a] if cur.index[w] == 0]
                if not cand:
                    continue
                gap = np.linalg.norm(cur.V[cand][:, None] - cur.V[others][None], axis=2).min(axis=1)
                here = float(np.linalg.norm(cur.V[others] - cur.V[a], axis=1).min())
                best = int(np.argmax(gap))
                if gap[best] <= here:
                    tried.add((a, moves))
                    continue
                nxt = transfer(cur, [a, cand[best]], lookup)
                if nxt is None:
                    tried.add((a, moves))
                    continue
                cur, moves, moved = nxt, moves + 1, True
                break
            if moved:
                break
        if not moved:
            break
    if cur is nf:
        return nf, ConeEdit(0, 0, before, before, closest0, closest0)
    smooth = resmooth(cur)
    if smooth is None:
        return nf, ConeEdit(0, 0, before, before, closest0, closest0)
    after = int(np.count_nonzero(smooth.index))
    return smooth, ConeEdit(cancelled, moves, before, after, closest0, _closest_same_sign(smooth) / h)
