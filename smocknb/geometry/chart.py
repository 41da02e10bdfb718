"""Points on a disk-shaped mesh parameterized by a planar chart: ``y = f(u)``, piecewise linear.

A Tutte embedding (uniform weights, rim on a circle by arc length) maps the disk one-to-one onto a convex
polygon, so every chart point lies in exactly one chart triangle and ``f(u)`` is on the mesh *exactly* for any
``u`` — no walking across faces, no return to the mesh. ``∂f/∂u`` is constant per triangle (3 × 2).

>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.5], [0, 1, 0], [0.5, 0.5, 0.2]])
>>> F = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
>>> ch = DiskChart.build(V, F)
>>> tri, bary = ch.locate(ch.uv[[4]])
>>> bool(np.allclose(ch.position(tri, bary), V[[4]]))
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .locate import TriangleLocator
from .meshops import boundary_edges


class DiskChart:
    """A one-to-one planar chart ``uv`` (n, 2) of a disk mesh ``(V, F)`` with point location and ``∂f/∂u``.

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64 ; uv : (n, 2) float64, a one-to-one map of the vertices
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, uv: np.ndarray) -> None:
        self.V = np.asarray(V, dtype=np.float64)
        self.F = np.asarray(F, dtype=np.int64)
        self.uv = np.asarray(uv, dtype=np.float64)
        self.loc = TriangleLocator(self.uv, self.F)
        P = self.uv[self.F]
        Q = self.V[self.F]
        M = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]], axis=2)  # (m, 2, 2) columns: chart edges
        E = np.stack([Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0]], axis=2)  # (m, 3, 2) columns: mesh edges
        self.grad = np.einsum("mkq,mqr->mkr", E, np.linalg.inv(M))  # (m, 3, 2): ∂f/∂u per triangle
        be = boundary_edges(self.F)
        self.rim_a, self.rim_b = self.uv[be[:, 0]], self.uv[be[:, 1]]

    @classmethod
    def build(cls, V: np.ndarray, F: np.ndarray) -> DiskChart | None:
        """The Tutte chart of a disk mesh (one boundary loop); None for any other topology."""
        V = np.asarray(V, dtype=np.float64)
        F = np.asarray(F, dtype=np.int64)
        n = len(V)
        be = boundary_edges(F)
        if len(be) < 3:
            return None
        nxt = dict(zip(be[:, 0].tolist(), be[:, 1].tolist(), strict=False))
        loop = [int(be[0, 0])]
        while len(loop) <= len(be):
            v = nxt.get(loop[-1])
            if v is None or v == loop[0]:
                break
            loop.append(v)
        if len(loop) != len(be) or len(set(loop)) != len(loop):
            return None  # several boundary loops (or a non-manifold rim): not a disk
        L = np.asarray(loop, dtype=np.int64)
        seg = np.linalg.norm(V[np.roll(L, -1)] - V[L], axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / max(float(seg.sum()), 1e-300)
        uv = np.zeros((n, 2))
        uv[L] = np.stack([np.cos(2 * np.pi * s), np.sin(2 * np.pi * s)], axis=1)
        E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
        A = sp.coo_matrix((np.ones(2 * len(E)), (np.r_[E[:, 0], E[:, 1]], np.r_[E[:, 1], E[:, 0]])),
                          shape=(n, n)).tocsr()
        Lap = sp.diags(np.asarray(A.sum(axis=1)).ravel()) - A
        inner = np.setdiff1d(np.arange(n), L)
        if len(inner):
            Lii = Lap[inner][:, inner].tocsc()
            rhs = -(Lap[inner][:, L] @ uv[L])
            lu = spla.splu(Lii)
            uv[inner] = lu.solve(rhs)
        return cls(V, F, uv)

    def position(self, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(p, 3) — mesh points of chart triangles ``tri`` (p,) at barycentric coordinates ``bary`` (p, 3)."""
        return np.einsum("pi,pik->pk", bary, self.V[self.F[tri]])

    def chart_point(self, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(p, 2) — the chart positions of mesh points given by triangle and barycentric coordinates."""
        return np.einsum("pi,pik->pk", bary, self.uv[self.F[tri]])

    def clamp(self, u: np.ndarray) -> np.ndarray:
        """(p, 2) — ``u`` with every point outside the chart moved to the nearest point of its rim."""
        u = np.array(u, dtype=np.float64).reshape(-1, 2)
        tri, _ = self.loc.locate(u)
        out = np.flatnonzero(tri < 0)
        if len(out):
            q = u[out][:, None, :]
            d = (self.rim_b - self.rim_a)[None]
            t = np.clip(np.sum((q - self.rim_a[None]) * d, axis=2) / np.maximum(np.sum(d * d, axis=2), 1e-300), 0, 1)
            c = self.rim_a[None] + t[..., None] * d
            j = np.argmin(np.sum((c - q) ** 2, axis=2), axis=1)
            # a hair inside the rim, towards the chart's centre (the chart is convex), so that location finds it
            u[out] = c[np.arange(len(out)), j] * (1 - 1e-9)
        return u

    def locate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Triangles (p,) and barycentric coordinates (p, 3) of chart points ``u`` (p, 2), clamped to the chart."""
        u = self.clamp(u)
        tri, bary = self.loc.locate(u)
        bad = tri < 0
        if bad.any():  # on an edge within round-off of two triangles' tests: accept with a looser tolerance
            t2, b2 = self.loc.locate(u[bad], eps=1e-7)
            tri[bad], bary[bad] = t2, b2
        if (tri < 0).any():
            raise ValueError("chart point location failed")
        bary = np.clip(bary, 0.0, None)
        return tri, bary / bary.sum(axis=1, keepdims=True)
