"""Closest points on a triangle mesh, vectorised (for points that move a little at a time).

Candidate faces of each query point are its ``k`` nearest face centroids (one KD-tree, built once); the exact
closest point on every candidate triangle is computed on arrays and the nearest one kept.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def closest_on_triangles(P: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> np.ndarray:
    """(k, 3) — closest point to P_i on triangle (A_i, B_i, C_i); all inputs (k, 3)."""
    ab, ac = B - A, C - A
    n = np.cross(ab, ac)
    nn = np.maximum(np.sum(n * n, axis=1), 1e-300)
    Q = P - (np.sum((P - A) * n, axis=1) / nn)[:, None] * n  # projection onto the plane
    # barycentric coordinates of Q
    w1 = np.sum(np.cross(Q - A, ac) * n, axis=1) / nn
    w2 = np.sum(np.cross(ab, Q - A) * n, axis=1) / nn
    inside = (w1 >= 0) & (w2 >= 0) & (w1 + w2 <= 1)
    out = Q.copy()
    if not inside.all():
        o = ~inside
        best = np.full(int(o.sum()), np.inf)
        bp = np.zeros((int(o.sum()), 3))
        for U, W in ((A[o], B[o]), (B[o], C[o]), (C[o], A[o])):
            d = W - U
            t = np.clip(np.sum((P[o] - U) * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-300), 0, 1)
            X = U + t[:, None] * d
            dist = np.sum((P[o] - X) ** 2, axis=1)
            better = dist < best
            best[better] = dist[better]
            bp[better] = X[better]
        out[o] = bp
    return out


class SurfaceProjector:
    """Projects points onto a triangle mesh (V, F) and gives the tangent plane there.

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64
    k : candidate faces per query (nearest centroids)
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, k: int = 12) -> None:
        self.V = np.asarray(V, dtype=np.float64)
        self.F = np.asarray(F, dtype=np.int64)
        T = self.V[self.F]
        self.tree = cKDTree(T.mean(axis=1))
        self.k = int(min(k, len(self.F)))
        nrm = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
        self.normals = nrm / np.maximum(np.linalg.norm(nrm, axis=1), 1e-300)[:, None]

    def project(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest points (p, 3) on the mesh and their faces (p,)."""
        P = np.asarray(P, dtype=np.float64)
        _, cand = self.tree.query(P, k=self.k)
        cand = cand.reshape(len(P), self.k)
        T = self.V[self.F[cand.ravel()]]
        Pr = np.repeat(P, self.k, axis=0)
        X = closest_on_triangles(Pr, T[:, 0], T[:, 1], T[:, 2]).reshape(len(P), self.k, 3)
        d = np.sum((X - P[:, None]) ** 2, axis=2)
        j = np.argmin(d, axis=1)
        r = np.arange(len(P))
        return X[r, j], cand[r, j]

    def barycentric(self, faces: np.ndarray, X: np.ndarray) -> np.ndarray:
        """(p, 3) — barycentric coordinates of ``X`` (p, 3) projected onto the planes of ``faces`` (p,)."""
        T = self.V[self.F[faces]]
        ab, ac = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
        n = np.cross(ab, ac)
        nn = np.maximum(np.sum(n * n, axis=1), 1e-300)
        q = X - T[:, 0]
        w1 = np.sum(np.cross(q, ac) * n, axis=1) / nn
        w2 = np.sum(np.cross(ab, q) * n, axis=1) / nn
        return np.stack([1 - w1 - w2, w1, w2], axis=1)

    def tangent_basis(self, faces: np.ndarray) -> np.ndarray:
        """(p, 3, 2) — orthonormal tangent vectors of the given faces (columns)."""
        n = self.normals[faces]
        a = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
        e1 = a - np.sum(a * n, axis=1)[:, None] * n
        e1 /= np.linalg.norm(e1, axis=1)[:, None]
        e2 = np.cross(n, e1)
        return np.stack([e1, e2], axis=2)
