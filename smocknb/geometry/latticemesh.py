"""The semi-regular mesh ``Y^c``: the integer lattice pulled back through a seamless map (Sec. 5.2.3).

Every lattice point inside a face of the cut surface is found by enumerating the integer points in the
face's parameter triangle; its identity is its *barycentric* position — on a mesh vertex, on a mesh edge
(the fraction along the edge) or inside a face — which every chart agrees on, so points on edges and seams
are found from both sides but kept once. Lattice cells are assembled in the cut surface's chart, extended
across every seam by a collar of neighbouring faces mapped through the seam's transition; a corner is
taken from the nearest (in 3D) instance of its integer coordinates. Only complete faces are kept (the
crop at open boundaries), and faces that come out inverted or degenerate are dropped and counted.

N = 4 gives quads (valence 4, 3 or 5 at index ±1/4); N = 3 and 6 give triangles (valence 6; 4 or 8 at
±1/3, 5 or 7 at ±1/6 — the dual of the N = 6 mesh is the hexagonal mesh).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .cutgraph import CutGraph
from .nrosy import NField
from .seamless import SeamlessMap


@dataclass(frozen=True, eq=False)
class LatticeMesh:
    """``Y^c``: vertices on the surface, triangles (N = 3, 6) or quads (N = 1, 2, 4).

    Attributes
    ----------
    V : (p, 3) float64 — points on the surface ; F : (q, 3 or 4) int64
    face : (p,) int64 — mesh face of every vertex ; bary : (p, 3) float64 — its barycentric coordinates
    singular : (p,) int64 — index numerator of the mesh vertex a point sits on (0 elsewhere)
    dropped_faces : int — cells rejected as inverted or degenerate
    """

    V: np.ndarray
    F: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    singular: np.ndarray
    N: int
    h: float
    dropped_faces: int

    def valence(self) -> np.ndarray:
        E = self.edges()
        return np.bincount(E.ravel(), minlength=len(self.V))

    def edges(self) -> np.ndarray:
        k = self.F.shape[1]
        E = np.concatenate([self.F[:, [i, (i + 1) % k]] for i in range(k)])
        return np.unique(np.sort(E, axis=1), axis=0)

    def boundary_vertices(self) -> np.ndarray:
        k = self.F.shape[1]
        E = np.sort(np.concatenate([self.F[:, [i, (i + 1) % k]] for i in range(k)]), axis=1)
        u, c = np.unique(E, axis=0, return_counts=True)
        b = np.zeros(len(self.V), dtype=bool)
        b[u[c == 1].ravel()] = True
        return b

    def report(self, mesh_V: np.ndarray, mesh_F: np.ndarray) -> dict[str, object]:
        """Singular vertices and their valences, edge-length spread, angle deviation, flips, distance."""
        E = self.edges()
        L = np.linalg.norm(self.V[E[:, 0]] - self.V[E[:, 1]], axis=1)
        k = self.F.shape[1]
        target = np.pi / 2 if k == 4 else np.pi / 3
        P = self.V[self.F]
        ang = []
        for i in range(k):
            a = P[:, (i + 1) % k] - P[:, i]
            b = P[:, (i - 1) % k] - P[:, i]
            ang.append(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b)))
        A = np.concatenate(ang)
        val = self.valence()
        bnd = self.boundary_vertices()
        s = np.flatnonzero(self.singular != 0)
        n_mesh = _face_normals(mesh_V, mesh_F)[self.face[self.F[:, 0]]]
        c = P.mean(axis=1)
        dist = np.abs(np.einsum("ij,ij->i", c - mesh_V[mesh_F[self.face[self.F[:, 0]], 0]], n_mesh))
        return {"vertices": len(self.V), "faces": len(self.F),
                "singular_vertices": [{"index": f"{int(self.singular[i])}/{self.N}", "valence": int(val[i])}
                                      for i in s],
                "edge_length_mean": float(L.mean()), "edge_length_spread": float(L.std() / L.mean()),
                "angle_deviation_deg": float(np.degrees(np.abs(A - target).mean())),
                "flipped_faces": int((self.orientation(mesh_V, mesh_F) <= 0).sum()),
                "dropped_faces": self.dropped_faces,
                "boundary_vertices": int(bnd.sum()),
                "irregular_interior": int(((val != (4 if k == 4 else 6)) & ~bnd & (self.singular == 0)).sum()),
                "distance_to_surface_mean": float(dist.mean()), "distance_to_surface_max": float(dist.max())}

    def orientation(self, mesh_V: np.ndarray, mesh_F: np.ndarray) -> np.ndarray:
        """(q,) cosine between every face's normal and the surface normal under it."""
        P = self.V[self.F]
        k = self.F.shape[1]
        nrm = np.zeros((len(self.F), 3))
        for i in range(k):
            nrm += np.cross(P[:, i], P[:, (i + 1) % k])
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        return np.einsum("ij,ij->i", nrm, _face_normals(mesh_V, mesh_F)[self.face[self.F[:, 0]]])


def _face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _ghost_faces(nf: NField, cg: CutGraph, sm: SeamlessMap, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """Collars across the seams: (faces (g,), corner coordinates (g, 3, 2)) in the neighbouring chart."""
    m = len(nf.F)
    keep = ~cg.seam
    A = sp.coo_matrix((np.ones(2 * keep.sum()), (np.concatenate([nf.edge_f[keep], nf.edge_g[keep]]),
                                                 np.concatenate([nf.edge_g[keep], nf.edge_f[keep]]))),
                      shape=(m, m)).tocsr()
    pq = sm.pq[sm.corner_vertex]  # (m, 3, 2)
    gf, gc = [], []
    for c, ch in enumerate(cg.chains):  # loop over seam chains
        R, t = sm.R[c].astype(float), sm.t[c]
        Ri = np.linalg.inv(R)
        lf = np.where(ch.forward, nf.edge_f[ch.edges], nf.edge_g[ch.edges])
        rf = np.where(ch.forward, nf.edge_g[ch.edges], nf.edge_f[ch.edges])
        for seed, fwd in ((rf, False), (lf, True)):
            mask = np.zeros(m, dtype=bool)
            mask[seed] = True
            for _ in range(rings):
                mask |= (A @ mask.astype(float)) > 0
            f = np.flatnonzero(mask)
            P = pq[f]
            # right-side faces seen from the left chart: R⁻¹(x − t); left-side faces from the right: R x + t
            Q = np.einsum("ij,nkj->nki", Ri, P - t) if not fwd else np.einsum("ij,nkj->nki", R, P) + t
            gf.append(f)
            gc.append(Q)
    if not gf:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3, 2))
    return np.concatenate(gf), np.concatenate(gc)


def _lattice_points(faces: np.ndarray, C: np.ndarray, eps: float = 1e-9):
    """Integer points in the triangles ``C`` (t, 3, 2): (triangle row, integer coords, barycentric)."""
    lo = np.floor(C.min(axis=1) - eps).astype(np.int64)
    hi = np.floor(C.max(axis=1) + eps).astype(np.int64)
    nx, ny = hi[:, 0] - lo[:, 0] + 1, hi[:, 1] - lo[:, 1] + 1
    cnt = nx * ny
    row = np.repeat(np.arange(len(C)), cnt)
    off = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    q = lo[row] + np.stack([off % nx[row], off // nx[row]], axis=1)
    a, b, c = C[row, 0], C[row, 1], C[row, 2]
    v0, v1, r = b - a, c - a, q - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    ok = np.abs(den) > 1e-14
    den = np.where(ok, den, 1.0)
    u = (r[:, 0] * v1[:, 1] - r[:, 1] * v1[:, 0]) / den
    w = (v0[:, 0] * r[:, 1] - v0[:, 1] * r[:, 0]) / den
    bary = np.stack([1 - u - w, u, w], axis=1)
    inside = ok & (bary >= -eps).all(axis=1)
    bary = np.clip(bary[inside], 0.0, 1.0)
    bary[np.abs(bary) < eps] = 0.0
    bary /= bary.sum(axis=1, keepdims=True)
    return faces[row[inside]], q[inside], bary, row[inside]


def _canonical_keys(F: np.ndarray, face: np.ndarray, bary: np.ndarray, eps: float = 1e-7) -> np.ndarray:
    """(p, 4) int64 identity of a point on the surface: vertex, edge fraction or face position."""
    nz = bary > eps
    k = nz.sum(axis=1)
    key = np.zeros((len(face), 4), dtype=np.int64)
    verts = F[face]
    # on a vertex
    iv = k == 1
    key[iv, 0] = 0
    key[iv, 1] = verts[iv][np.arange(iv.sum()), np.argmax(bary[iv], axis=1)]
    # on an edge: (lower vertex, higher vertex, fraction from the lower one)
    ie = np.flatnonzero(k == 2)
    if len(ie):
        z = np.argmin(bary[ie], axis=1)  # the zero coordinate
        i1, i2 = (z + 1) % 3, (z + 2) % 3
        a, b = verts[ie, i1], verts[ie, i2]
        ba, bb = bary[ie, i1], bary[ie, i2]
        swap = a > b
        lo_v, hi_v = np.where(swap, b, a), np.where(swap, a, b)
        frac = np.where(swap, ba, bb)  # weight of the higher vertex
        key[ie, 0] = 1
        key[ie, 1] = lo_v
        key[ie, 2] = hi_v
        key[ie, 3] = np.rint(frac / eps).astype(np.int64)
    iff = k == 3
    key[iff, 0] = 2
    key[iff, 1] = face[iff]
    key[iff, 2] = np.rint(bary[iff, 1] / eps).astype(np.int64)
    key[iff, 3] = np.rint(bary[iff, 2] / eps).astype(np.int64)
    return key


def lattice_mesh(nf: NField, cg: CutGraph, sm: SeamlessMap) -> LatticeMesh:
    """Pull the lattice back: one global mesh ``Y^c`` connected across every seam."""
    N = sm.N
    F0, V0 = nf.F, nf.V
    m = len(F0)
    pq = sm.pq[sm.corner_vertex]
    elen = float(np.linalg.norm(V0[F0[:, 0]] - V0[F0[:, 1]], axis=1).mean())
    rings = int(np.ceil(2.0 * sm.h / max(elen, 1e-300))) + 1
    gf, gcoords = _ghost_faces(nf, cg, sm, rings)
    faces = np.concatenate([np.arange(m), gf])
    coords = np.concatenate([pq, gcoords])
    face, q, bary, src = _lattice_points(faces, coords)
    # affine map parameter -> 3D of every source triangle (the chart a point was found in)
    X3 = V0[F0[faces]]
    D2 = np.stack([coords[:, 1] - coords[:, 0], coords[:, 2] - coords[:, 0]], axis=2)  # (t, 2, 2) columns
    D3 = np.stack([X3[:, 1] - X3[:, 0], X3[:, 2] - X3[:, 0]], axis=2)  # (t, 3, 2)
    det = D2[:, 0, 0] * D2[:, 1, 1] - D2[:, 0, 1] * D2[:, 1, 0]
    det = np.where(np.abs(det) > 1e-14, det, 1e-14)
    D2i = np.stack([np.stack([D2[:, 1, 1], -D2[:, 0, 1]], 1),
                    np.stack([-D2[:, 1, 0], D2[:, 0, 0]], 1)], 1) / det[:, None, None]
    Maff = np.einsum("tij,tjk->tik", D3, D2i)  # (t, 3, 2)
    key = _canonical_keys(F0, face, bary)
    ukey, first, canon = np.unique(key, axis=0, return_index=True, return_inverse=True)
    canon = canon.ravel()
    pos_all = np.einsum("pk,pkd->pd", bary, V0[F0[face]])
    Vout = pos_all[first]
    face_out, bary_out = face[first], bary[first]
    # instances: every (integer coords, canonical point) pair, with its 3D position
    _, ifirst = np.unique(np.c_[q, canon], axis=0, return_index=True)
    iq, ic, isrc = q[ifirst], canon[ifirst], src[ifirst]
    ipos = Vout[ic]
    # hash integer coordinates
    base = int(np.abs(iq).max(initial=0)) + 4
    code = (iq[:, 0] + base) * (2 * base + 1) + (iq[:, 1] + base)
    o = np.argsort(code, kind="stable")
    code_s = code[o]

    def lookup(qq: np.ndarray, anchor_pos: np.ndarray) -> np.ndarray:
        """Nearest (3D) instance with integer coords ``qq`` (r, 2); −1 where none is near enough."""
        cq = (qq[:, 0] + base) * (2 * base + 1) + (qq[:, 1] + base)
        inr = (np.abs(qq) < base - 1).all(axis=1)
        lo = np.searchsorted(code_s, cq, side="left")
        hi = np.searchsorted(code_s, cq, side="right")
        lo[~inr] = hi[~inr] = 0
        best = np.full(len(qq), -1, dtype=np.int64)
        bestd = np.full(len(qq), np.inf)
        for j in range(int((hi - lo).max(initial=0))):  # multiplicity of a coordinate (a few sheets)
            has = lo + j < hi
            cand = o[np.minimum(lo + j, len(o) - 1)]
            d = np.linalg.norm(ipos[cand] - anchor_pos, axis=1)
            better = has & (d < bestd)
            best[better] = cand[better]
            bestd[better] = d[better]
        best[bestd > 0.75 * sm.h] = -1
        return best

    if N in (3, 6):
        cells = [np.array([[0, 0], [1, 0], [0, 1]]), np.array([[0, 0], [1, -1], [1, 0]])]
    else:
        cells = [np.array([[0, 0], [1, 0], [1, 1], [0, 1]])]
    # every cell is looked for from each of its corners as anchor: near a cone only some charts hold it all
    cells = [c - c[j] for c in cells for j in range(len(c))]
    out = []
    for cell in cells:
        # every corner is taken where the anchor's chart expects it (the right sheet near a cone point)
        corners = [lookup(iq + d, ipos + np.einsum("tij,j->ti", Maff[isrc], d.astype(float))) for d in cell]
        ok = np.all([c >= 0 for c in corners], axis=0)
        out.append(np.stack([ic[c[ok]] for c in corners], axis=1))
    Fy = np.concatenate(out) if out else np.zeros((0, 3), dtype=np.int64)
    # one copy of every cell (found from several charts), orientation from the first
    srt = np.sort(Fy, axis=1)
    _, ufirst = np.unique(srt, axis=0, return_index=True)
    Fy = Fy[np.sort(ufirst)]
    srt = np.sort(Fy, axis=1)
    Fy = Fy[(np.diff(srt, axis=1) > 0).all(axis=1)]  # a cell whose corners coincide is degenerate
    # drop inverted / degenerate cells (counted)
    lm = LatticeMesh(V=Vout, F=Fy, face=face_out, bary=bary_out, singular=np.zeros(len(Vout), np.int64), N=N,
                     h=sm.h, dropped_faces=0)
    cosn = lm.orientation(V0, F0) if len(Fy) else np.zeros(0)
    P = Vout[Fy]
    k = Fy.shape[1]
    Lmax = np.max([np.linalg.norm(P[:, i] - P[:, (i + 1) % k], axis=1) for i in range(k)], axis=0) if len(Fy) else 0
    good = (cosn > 0.0) & (Lmax < 3.0 * sm.h)
    n_bad = int((~good).sum())
    Fy = _manifold(Fy[good], Vout, np.pi / 2 if Fy.shape[1] == 4 else np.pi / 3)
    n_bad += int(good.sum()) - len(Fy)
    used = np.zeros(len(Vout), dtype=bool)
    used[Fy.ravel()] = True
    remap = np.cumsum(used) - 1
    sing = np.zeros(len(Vout), dtype=np.int64)
    on_v = ukey[:, 0] == 0
    sing[on_v] = nf.index[ukey[on_v, 1]]
    return LatticeMesh(V=Vout[used], F=remap[Fy], face=face_out[used], bary=bary_out[used], singular=sing[used],
                       N=N, h=sm.h, dropped_faces=n_bad)


def _manifold(Fy: np.ndarray, V: np.ndarray, target: float) -> np.ndarray:
    """Drop the worst-shaped cells on edges used more than twice (cells assembled from a wrong sheet)."""
    k = Fy.shape[1]
    if len(Fy) == 0:
        return Fy
    P = V[Fy]
    dev = np.zeros(len(Fy))
    for i in range(k):
        a = P[:, (i + 1) % k] - P[:, i]
        b = P[:, (i - 1) % k] - P[:, i]
        ang = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
        dev = np.maximum(dev, np.abs(ang - target))
    keep = np.ones(len(Fy), dtype=bool)
    for _ in range(8):  # a few rounds: each drops the worst cell of every over-used edge
        idx = np.flatnonzero(keep)
        E = np.sort(np.concatenate([Fy[idx][:, [i, (i + 1) % k]] for i in range(k)]), axis=1)
        owner = np.tile(idx, k)
        _, inv, cnt = np.unique(E, axis=0, return_inverse=True, return_counts=True)
        inv = inv.ravel()
        over = cnt[inv] > 2
        if not over.any():
            break
        e, o = inv[over], owner[over]
        order = np.lexsort((-dev[o], e))  # per over-used edge, worst cell first
        e, o = e[order], o[order]
        first = np.r_[True, e[1:] != e[:-1]]
        keep[o[first]] = False
    return Fy[keep]
