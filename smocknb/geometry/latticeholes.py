"""Holes in the semi-regular mesh ``Y^c``: rim loops that are not the image of the surface's boundary.

On a closed surface every rim edge of ``Y^c`` borders a hole; on a surface with a boundary, ``Y^c`` is cropped
to the complete cells inside it, so its rim runs along the surface's boundary loops, at most about a cell
from them, and a rim component whose vertices all lie farther than ``FAR`` lattice units from the boundary is
a hole inside the surface. A pattern on a ``Y^c`` with such a hole would leave a gap in the sewn surface.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .latticemesh import DUPLICATE, KEPT, REASONS, LatticeCells, LatticeMesh
from .meshops import boundary_edges

# a rim component of Y^c farther than this (lattice units) from the surface's boundary everywhere is a hole: a
# cropped rim's vertices are corners of complete cells inside the surface, within about one cell of it
FAR = 1.5


@dataclass(frozen=True, eq=False)
class Hole:
    """One hole of ``Y^c``: its rim vertices (indices into ``Y^c``), cones among them, rim edges (e, 2)."""

    vertices: np.ndarray
    edges: np.ndarray
    cones: int


def rim_edges(F: np.ndarray) -> np.ndarray:
    """(e, 2) int64 — the sides of the cells ``F`` (q, 3 or 4) that no other cell shares, sorted per row."""
    k = F.shape[1]
    E = np.sort(np.concatenate([F[:, [i, (i + 1) % k]] for i in range(k)]), axis=1)
    u, c = np.unique(E, axis=0, return_counts=True)
    return u[c == 1]


def boundary_distance(P: np.ndarray, V: np.ndarray, F: np.ndarray, spacing: float) -> np.ndarray:
    """(p,) distance of the points ``P`` (p, 3) to the boundary of the surface ``(V, F)`` (inf when it has
    none), the boundary edges sampled at ``spacing`` (the error is at most half of it)."""
    B = boundary_edges(F)
    if len(B) == 0:
        return np.full(len(P), np.inf)
    a, b = V[B[:, 0]], V[B[:, 1]]
    n = np.maximum(np.ceil(np.linalg.norm(b - a, axis=1) / max(spacing, 1e-300)).astype(np.int64), 1)
    row = np.repeat(np.arange(len(B)), n + 1)
    t = (np.arange(int((n + 1).sum())) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)) / np.repeat(n, n + 1)
    S = a[row] + t[:, None] * (b - a)[row]
    return cKDTree(S).query(P)[0]


def holes(lm: LatticeMesh, V: np.ndarray, F: np.ndarray, far: float = FAR) -> list[Hole]:
    """The holes of ``Y^c`` ``lm`` on the surface ``(V, F)``: every rim component on a closed surface, on one
    with a boundary the rim components whose vertices all lie farther than ``far`` lattice units from it."""
    if len(lm.F) == 0:
        return []
    R = rim_edges(lm.F)
    if len(R) == 0:
        return []
    n = len(lm.V)
    A = sp.coo_matrix((np.ones(len(R)), (R[:, 0], R[:, 1])), shape=(n, n))
    _, lab = connected_components(A, directed=False)
    comp = lab[R[:, 0]]
    on = np.unique(R.ravel())
    d = boundary_distance(lm.V[on], np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64), 0.25 * lm.h)
    dmin = np.full(n, np.inf)
    dmin[on] = d
    out = []
    for c in np.unique(comp):  # a few rim components
        e = R[comp == c]
        v = np.unique(e.ravel())
        if dmin[v].min() > far * lm.h:
            out.append(Hole(vertices=v, edges=e, cones=int(np.count_nonzero(lm.singular[v]))))
    return out


def hole_causes(lc: LatticeCells, V: np.ndarray, F: np.ndarray, far: float = FAR) -> list[dict[str, object]]:
    """Per hole of ``lc.mesh()``: its rim vertices, cones among them, and for every rim edge the reasons of the
    candidate cells left out that hold both its ends (``"none"`` when no candidate does: no cell was proposed
    there, or its walks failed before reaching the edge's ends)."""
    kept = np.flatnonzero(lc.reason == KEPT)
    used = np.zeros(len(lc.V), dtype=bool)
    used[lc.corners[kept].ravel()] = True
    old = np.flatnonzero(used)  # Y^c vertex -> lattice point
    lost = np.flatnonzero((lc.reason != KEPT) & (lc.reason != DUPLICATE))
    C = lc.corners[lost]
    out = []
    for hole in holes(lc.mesh(), V, F, far):  # a few holes
        why: dict[str, int] = {}
        for a, b in old[hole.edges]:  # a few dozen rim edges
            hit = lost[((C == a).any(axis=1) & (C == b).any(axis=1))]
            names = sorted({REASONS[r] for r in lc.reason[hit]}) or ["none"]
            key = " + ".join(names)
            why[key] = why.get(key, 0) + 1
        out.append({"vertices": len(hole.vertices), "cones": hole.cones, "edges": len(hole.edges), "causes": why})
    return out
