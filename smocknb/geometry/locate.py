"""Point location in a planar triangulation (a parameterization) with a KD-tree on triangle centroids."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class TriangleLocator:
    """Locate 2D points in a triangulation ``(P, F)``; returns triangle ids and barycentric coordinates.

    Candidates are the ``k`` triangles with nearest centroids, then every point still unlocated is retried
    with a larger ``k``: no O(points × faces) scan.
    """

    def __init__(self, P: np.ndarray, F: np.ndarray) -> None:
        self.P = np.asarray(P, dtype=np.float64)
        self.F = np.asarray(F, dtype=np.int64)
        T = self.P[self.F]
        self.a = T[:, 0]
        self.v0 = T[:, 1] - T[:, 0]
        self.v1 = T[:, 2] - T[:, 0]
        self.den = self.v0[:, 0] * self.v1[:, 1] - self.v0[:, 1] * self.v1[:, 0]
        cen = (T[:, 0] + T[:, 1] + T[:, 2]) / 3.0  # (T.mean(axis=1) to the bit, without its reduction)
        self.tree = cKDTree(cen)
        # the largest centroid-to-corner distance: the square root of the largest square (sqrt is monotone)
        d = T - cen[:, None, :]
        sq = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]
        self.reach = float(np.sqrt(sq.max())) if len(sq) else 0.0

    def locate(self, q: np.ndarray, eps: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
        """(p, 2) points -> (tri (p,) int64 with -1 outside, bary (p, 3) float64)."""
        q = np.asarray(q, dtype=np.float64).reshape(-1, 2)
        tri = np.full(len(q), -1, dtype=np.int64)
        bary = np.zeros((len(q), 3))
        todo = np.arange(len(q))
        nF = len(self.F)
        for k in (8, 32, 128):
            if len(todo) == 0:
                break
            kk = min(k, nF)
            dist, cand = self.tree.query(q[todo], k=kk)
            cand = np.asarray(cand).reshape(len(todo), kk)
            dist = np.asarray(dist).reshape(len(todo), kk)
            found = np.zeros(len(todo), dtype=bool)
            for c in range(kk):
                t = cand[:, c]
                r = q[todo] - self.a[t]
                u = (r[:, 0] * self.v1[t, 1] - r[:, 1] * self.v1[t, 0]) / self.den[t]
                w = (self.v0[t, 0] * r[:, 1] - self.v0[t, 1] * r[:, 0]) / self.den[t]
                inside = (u >= -eps) & (w >= -eps) & (u + w <= 1 + eps) & ~found
                sel = todo[inside]
                tri[sel] = t[inside]
                bary[sel] = np.stack([1 - u[inside] - w[inside], u[inside], w[inside]], axis=1)
                found |= inside
            # points farther than any triangle's reach from all candidates are outside
            far = dist[:, -1] > self.reach
            todo = todo[~found & ~far] if kk < nF else todo[:0]
        return tri, bary
