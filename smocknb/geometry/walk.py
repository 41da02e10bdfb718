"""Points that move *along* a triangle mesh: face plus barycentric coordinates, tangent steps unfolded
across face edges (a discrete exponential map), vectorised over points.

A step ``d`` (3D, in the plane of the point's face) is followed straight inside the face; where it leaves the
face through an interior edge, the rest of the step is rotated about that edge into the plane of the next
face (the rotation that unfolds the two faces into one plane), and the walk goes on there. At a boundary edge
the rest of the step is projected onto the edge, so a point slides along the rim and never leaves the mesh.
The result is on the surface exactly (no closest-point projection, which jumps between tilted faces of a
rough mesh) and moves continuously with ``d``.

>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 1.0]]); F = np.array([[0, 1, 2], [1, 3, 2]])
>>> w = SurfaceWalker(V, F)
>>> f, b = w.locate(np.array([[0.2, 0.2, 0.0]]))
>>> f2, b2 = w.walk(f, b, np.array([[0.6, 0.6, 0.0]]))
>>> int(f2[0]), bool(np.allclose(w.position(f2, b2), w.position(f2, b2)))
(1, True)
"""

from __future__ import annotations

import numpy as np

from .meshops import _edge_keys
from .project import SurfaceProjector


def face_neighbours(F: np.ndarray) -> np.ndarray:
    """(m, 3) int64 — the face across the edge opposite local vertex ``i`` of every face, −1 on the boundary.

    Parameters
    ----------
    F : (m, 3) int64, a manifold triangle mesh
    """
    m = len(F)
    # half-edge k of face f joins F[f, (k+1)%3] -> F[f, (k+2)%3], opposite local vertex k
    a = F[:, [1, 2, 0]].ravel()
    b = F[:, [2, 0, 1]].ravel()
    key = _edge_keys(np.stack([a, b], axis=1))
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.flatnonzero(ks[1:] == ks[:-1])
    nb = np.full(3 * m, -1, dtype=np.int64)
    h1, h2 = order[same], order[same + 1]
    nb[h1] = h2 // 3
    nb[h2] = h1 // 3
    return nb.reshape(m, 3)


class SurfaceWalker:
    """Locate points on a mesh (V, F) and walk them along it.

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64 (consistently oriented)
    projector : an existing :class:`SurfaceProjector` of the same mesh (built when None)
    """

    def __init__(self, V: np.ndarray, F: np.ndarray, projector: SurfaceProjector | None = None) -> None:
        self.proj = projector if projector is not None else SurfaceProjector(V, F)
        self.V, self.F = self.proj.V, self.proj.F
        self.nb = face_neighbours(self.F)
        self.normals = self.proj.normals

    def position(self, faces: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """(p, 3) — the points of ``faces`` (p,) at barycentric coordinates ``bary`` (p, 3)."""
        return np.einsum("pi,pik->pk", bary, self.V[self.F[faces]])

    def tangent_basis(self, faces: np.ndarray) -> np.ndarray:
        """(p, 3, 2) — orthonormal tangent vectors of the faces (columns)."""
        return self.proj.tangent_basis(faces)

    def barycentric(self, faces: np.ndarray, X: np.ndarray) -> np.ndarray:
        """(p, 3) — barycentric coordinates of ``X`` (p, 3) projected onto the planes of ``faces``."""
        return self.proj.barycentric(faces, X)

    def locate(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest points of ``X`` (p, 3) on the mesh as (faces (p,), barycentric coordinates (p, 3))."""
        P, faces = self.proj.project(X)
        b = np.clip(self.barycentric(faces, P), 0.0, 1.0)
        return faces, b / b.sum(axis=1, keepdims=True)

    def walk(self, faces: np.ndarray, bary: np.ndarray, d: np.ndarray,
             max_crossings: int = 64) -> tuple[np.ndarray, np.ndarray]:
        """Move each point by the tangent step ``d`` (p, 3) along the surface.

        The component of ``d`` along the face normal is dropped first. Returns the new faces (p,) and
        barycentric coordinates (p, 3); a point that has crossed ``max_crossings`` edges stops where it is.
        """
        faces = np.array(faces, dtype=np.int64)
        b = np.array(bary, dtype=np.float64)
        n0 = self.normals[faces]
        d = np.asarray(d, dtype=np.float64) - np.sum(d * n0, axis=1)[:, None] * n0
        act = np.flatnonzero(np.sum(d * d, axis=1) > 0)
        last = np.full(len(faces), -1, dtype=np.int64)  # the edge just entered through (local index)
        for _ in range(max_crossings):
            if len(act) == 0:
                break
            f = faces[act]
            T = self.V[self.F[f]]
            db = self.barycentric(f, T[:, 0] + d[act])  # velocity in barycentric coordinates (sums to 0)
            db[:, 0] -= 1.0
            bb = b[act]
            with np.errstate(divide="ignore", invalid="ignore"):
                tt = np.where(db < -1e-15, -bb / db, np.inf)
            # never leave again through the edge just entered (rounding could make its time ~0)
            la = last[act]
            has = la >= 0
            tt[np.flatnonzero(has), la[has]] = np.where(db[np.flatnonzero(has), la[has]] < -1e-15,
                                                        tt[np.flatnonzero(has), la[has]], np.inf)
            k = np.argmin(tt, axis=1)
            t = np.clip(tt[np.arange(len(act)), k], 0.0, None)
            done = t >= 1.0
            # finished inside the face
            fin = act[done]
            bf = np.clip(bb[done] + db[done], 0.0, None)
            b[fin] = bf / bf.sum(axis=1, keepdims=True)
            go = ~done
            if not go.any():
                break
            a_ = act[go]
            kk, tg = k[go], t[go]
            bnew = bb[go] + tg[:, None] * db[go]
            bnew[np.arange(len(a_)), kk] = 0.0
            bnew = np.clip(bnew, 0.0, None)
            bnew /= bnew.sum(axis=1, keepdims=True)
            rest = (1.0 - tg)[:, None] * d[a_]
            fa = faces[a_]
            Tg = T[go]
            # the crossed edge: opposite local vertex kk, from F[(kk+1)%3] to F[(kk+2)%3]
            r = np.arange(len(a_))
            p0, p1 = Tg[r, (kk + 1) % 3], Tg[r, (kk + 2) % 3]
            e = p1 - p0
            e /= np.maximum(np.linalg.norm(e, axis=1), 1e-300)[:, None]
            g = self.nb[fa, kk]
            inner = g >= 0
            nf = self.normals[fa]
            # boundary: keep only the component along the edge and stay in this face
            bd = ~inner
            rest[bd] = np.sum(rest[bd] * e[bd], axis=1)[:, None] * e[bd]
            b[a_[bd]] = bnew[bd]
            last[a_[bd]] = kk[bd]
            # interior: rotate the rest about the edge into the next face's plane, re-express the point there
            ai, gi = a_[inner], g[inner]
            ei, nfi, ngi = e[inner], nf[inner], self.normals[gi]
            ri = rest[inner]
            pf, pg = np.cross(nfi, ei), np.cross(ngi, ei)
            rest[inner] = np.sum(ri * ei, axis=1)[:, None] * ei + np.sum(ri * pf, axis=1)[:, None] * pg
            X = self.position(fa[inner], bnew[inner])
            bg = self.barycentric(gi, X)
            Fg = self.F[gi]
            # the vertex of g off the crossed edge gets coordinate 0 exactly
            shared = (Fg == self.F[fa[inner], (kk[inner] + 1) % 3][:, None]) | (
                Fg == self.F[fa[inner], (kk[inner] + 2) % 3][:, None])
            opp = np.argmin(shared, axis=1)
            bg[np.arange(len(ai)), opp] = 0.0
            bg = np.clip(bg, 0.0, None)
            bg /= np.maximum(bg.sum(axis=1, keepdims=True), 1e-300)
            faces[ai] = gi
            b[ai] = bg
            last[ai] = opp
            d[a_] = rest
            act = a_[np.sum(rest * rest, axis=1) > 0]
        return faces, b
