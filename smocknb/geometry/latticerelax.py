"""Relaxing ``Y^c`` where the rounded integer-grid map squeezes its cells next to a cone.

Rounding the integer-grid map can leave the lattice cells around a cone squeezed: their shortest edge on the
surface a third of the median lattice edge. The open pattern starts every underlay edge at one length and the
optimizer does not collapse underlay cells, so those cells cannot reach their targets and E_shape stalls there
(measured on a wavy torus with RESCH-3 and a lumpy blob with RESCH-4). :func:`relax_near_cones` moves the
``Y^c`` vertices within a few rings of such a cone along the surface (springs towards the median edge length,
each step projected back onto the mesh), keeping the connectivity — and with it the cones' indices, the cut
and the seams' rotations — and refusing any step that turns a cell over. Lattices without a squeezed cell at
a cone are returned unchanged.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from .latticemesh import LatticeMesh
from .project import SurfaceProjector

SQUEEZE = 0.6  # a cone's neighbourhood is relaxed when an edge there is shorter than this share of the median
RINGS = 4  # the vertices moved: within this many rings of a squeezed cone (the cone with them)
ITERATIONS = 40


def _springs(lm: LatticeMesh) -> tuple[np.ndarray, np.ndarray]:
    """Edges (e, 2) and their rest-length factors (e,): cell sides 1, quad diagonals √2 (they keep a quad from
    folding into a dart, which its sides alone allow)."""
    E = lm.edges()
    w = np.ones(len(E))
    if lm.F.shape[1] == 4:
        D = np.unique(np.sort(np.concatenate([lm.F[:, [0, 2]], lm.F[:, [1, 3]]]), axis=1), axis=0)
        E = np.concatenate([E, D])
        w = np.concatenate([w, np.full(len(D), np.sqrt(2.0))])
    return E, w


def _rings(E: np.ndarray, n: int, seeds: np.ndarray, k: int) -> np.ndarray:
    """(n,) bool — the vertices within ``k`` edge rings of ``seeds``."""
    A = sp.coo_matrix((np.ones(2 * len(E)), (E.ravel(), E[:, ::-1].ravel())), shape=(n, n)).tocsr()
    x = np.zeros(n, dtype=bool)
    x[seeds] = True
    for _ in range(k):
        x = x | (A @ x.astype(np.float64) > 0)
    return x


def squeeze_near_cones(lm: LatticeMesh, rings: int = 2) -> float:
    """The shortest cell side (or quad diagonal over √2) within ``rings`` rings of any cone over the median cell
    side (1.0 without cones)."""
    cones = np.flatnonzero(lm.singular != 0)
    if len(cones) == 0 or len(lm.F) == 0:
        return 1.0
    E, w = _springs(lm)
    L = np.linalg.norm(lm.V[E[:, 1]] - lm.V[E[:, 0]], axis=1)
    near = _rings(lm.edges(), len(lm.V), cones, rings)
    m = near[E[:, 0]] & near[E[:, 1]]
    return float((L[m] / w[m]).min() / np.median(L[w == 1.0])) if m.any() else 1.0


def relax_near_cones(lm: LatticeMesh, V: np.ndarray, F: np.ndarray, squeeze: float = SQUEEZE,
                     rings: int = RINGS, iterations: int = ITERATIONS) -> tuple[LatticeMesh, int]:
    """``Y^c`` with the vertices near its squeezed cones moved along the surface ``(V, F)``.

    Parameters
    ----------
    lm : LatticeMesh — ``Y^c`` (vertices on the surface)
    V : (n, 3) float64 ; F : (m, 3) int64 — the surface
    squeeze : a cone is relaxed when a cell side within two rings of it is shorter than this share of the median
    rings : vertices within this many rings of such a cone move, the cone too (rim vertices stay)
    iterations : spring steps (Jacobi, half a step each), each projected back onto the surface; the corners of a
        cell that a step would turn over stay where they are from then on

    Returns
    -------
    lm : LatticeMesh — the relaxed mesh (the same object when no cone is squeezed or when relaxing does not
        lengthen the shortest cell side next to a cone)
    moved : int — the number of vertices that moved
    """
    cones = np.flatnonzero(lm.singular != 0)
    if len(cones) == 0 or len(lm.F) == 0:
        return lm, 0
    Es = lm.edges()
    L = np.linalg.norm(lm.V[Es[:, 1]] - lm.V[Es[:, 0]], axis=1)
    med = float(np.median(L))
    n = len(lm.V)
    near2 = [_rings(Es, n, np.array([c]), 2) for c in cones]  # a few cones
    squeezed = [c for c, m in zip(cones, near2, strict=True)
                if (m[Es[:, 0]] & m[Es[:, 1]] & (L < squeeze * med)).any()]
    if not squeezed:
        return lm, 0
    move = _rings(Es, n, np.array(squeezed), rings) & ~lm.boundary_vertices()
    if not move.any():
        return lm, 0
    E, w = _springs(lm)
    act = move[E[:, 0]] | move[E[:, 1]]
    E, rest = E[act], w[act] * med
    deg = np.bincount(E.ravel(), minlength=n).astype(np.float64)
    proj = SurfaceProjector(V, F)
    V0, F0 = np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64)
    P, face = np.array(lm.V, dtype=np.float64), np.array(lm.face)
    ok0 = replace(lm, V=P, face=face).orientation(V0, F0) > 0
    idx = np.flatnonzero(move)
    for _ in range(iterations):
        d = P[E[:, 1]] - P[E[:, 0]]
        ln = np.maximum(np.linalg.norm(d, axis=1), 1e-300)
        c = ((ln - rest) / ln)[:, None] * d  # pulls the ends together when the spring is long
        disp = np.zeros_like(P)
        np.add.at(disp, E[:, 0], c)
        np.add.at(disp, E[:, 1], -c)
        while len(idx):
            Q, fq = P.copy(), face.copy()
            Q[idx], fq[idx] = proj.project(P[idx] + 0.5 * disp[idx] / np.maximum(deg[idx], 1.0)[:, None])
            bad = ok0 & ~(replace(lm, V=Q, face=fq).orientation(V0, F0) > 0)
            if not bad.any():
                P, face = Q, fq
                break
            move[lm.F[bad].ravel()] = False  # a cell would turn over: its corners stay from here on
            idx = np.flatnonzero(move)
    bary = np.array(lm.bary, dtype=np.float64)
    bary[idx] = proj.barycentric(face[idx], P[idx])
    moved = int((np.linalg.norm(P - lm.V, axis=1) > 1e-12 * med).sum())
    out = replace(lm, V=P, face=face, bary=bary)
    if moved == 0 or squeeze_near_cones(out) <= squeeze_near_cones(lm):  # kept only where it helps
        return lm, 0
    return out, moved
