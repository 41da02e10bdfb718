"""Where the open Tangram overlaps itself in the plane (Fig. 14): pairs of underlay faces that overlap.

The laid-out disk is not an embedding in general: around a cone of negative index its faces turn by more
than 2π, and far apart parts of the disk may land on each other. Such a pattern cannot be cut from one
piece of fabric. :func:`overlapping_faces` finds the pairs of convex faces whose interiors overlap
(candidates from a uniform grid on their bounding boxes, then the separating-axis test, all vectorised);
faces that only touch along an edge or at a corner do not count.
"""

from __future__ import annotations

import numpy as np


def _candidates(lo: np.ndarray, hi: np.ndarray, cell: float) -> np.ndarray:
    """(c, 2) int64 — pairs ``i < j`` of boxes sharing a grid cell."""
    a = np.floor(lo / cell).astype(np.int64)
    b = np.floor(hi / cell).astype(np.int64)
    nx, ny = b[:, 0] - a[:, 0] + 1, b[:, 1] - a[:, 1] + 1
    cnt = nx * ny
    face = np.repeat(np.arange(len(lo)), cnt)
    off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    cx = a[face, 0] + off % nx[face]
    cy = a[face, 1] + off // nx[face]
    key = (cx - cx.min(initial=0)) * (int(cy.max(initial=0) - cy.min(initial=0)) + 1) + (cy - cy.min(initial=0))
    o = np.lexsort((face, key))
    key, face = key[o], face[o]
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    size = np.diff(np.r_[start, len(key)])
    pairs = []
    for m in np.unique(size[size > 1]):  # groups of equal size at once (a few distinct sizes)
        s = start[size == m]
        G = face[s[:, None] + np.arange(m)[None, :]]
        iu, ju = np.triu_indices(int(m), 1)
        pairs.append(np.stack([G[:, iu].ravel(), G[:, ju].ravel()], axis=1))
    if not pairs:
        return np.zeros((0, 2), dtype=np.int64)
    P = np.concatenate(pairs)
    P = np.sort(P, axis=1)
    return np.unique(P[P[:, 0] != P[:, 1]], axis=0)


def overlapping_faces(X: np.ndarray, faces: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """(p, 2) int64 — pairs of convex faces whose interiors overlap by more than ``tol`` (relative).

    Parameters
    ----------
    X : (n, 2) float64 — vertex positions
    faces : (q, k) int64 — convex polygons, counter-clockwise
    tol : float — overlap depth below ``tol`` × the mean edge length counts as touching
    """
    P = np.asarray(X, dtype=np.float64)[np.asarray(faces, dtype=np.int64)]  # (q, k, 2)
    q = P.shape[0]
    if q < 2:
        return np.zeros((0, 2), dtype=np.int64)
    E = np.roll(P, -1, axis=1) - P
    scale = float(np.linalg.norm(E, axis=2).mean())
    lo, hi = P.min(axis=1), P.max(axis=1)
    cand = _candidates(lo, hi, max(float((hi - lo).max()), 1e-300))
    if len(cand) == 0:
        return cand
    A, B = P[cand[:, 0]], P[cand[:, 1]]  # (c, k, 2)
    axes = np.concatenate([E[cand[:, 0]], E[cand[:, 1]]], axis=1)  # (c, 2k, 2)
    nrm = np.stack([-axes[..., 1], axes[..., 0]], axis=2)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=2, keepdims=True), 1e-300)
    pa = np.einsum("cad,ckd->cak", nrm, A)  # (c, 2k, k)
    pb = np.einsum("cad,ckd->cak", nrm, B)
    depth = np.minimum(pa.max(axis=2), pb.max(axis=2)) - np.maximum(pa.min(axis=2), pb.min(axis=2))
    over = (depth > tol * scale).all(axis=1)
    return cand[over]
