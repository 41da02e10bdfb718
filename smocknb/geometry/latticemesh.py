"""The semi-regular mesh ``Y^c``: the integer lattice pulled back through a seamless map (Sec. 5.2.3).

Every lattice point inside a face of the cut surface is found by enumerating the integer points in the
face's parameter triangle; its identity is its *barycentric* position — on a mesh vertex, on a mesh edge
(the fraction along the edge) or inside a face — which every chart agrees on, so points on edges and seams
are found from both sides but kept once. A lattice cell is found by its centre (a point of the surface
inside it) and its corners by walking from the centre's face towards each corner's integer coordinates
across faces; crossing a seam carries the walk into the next chart through the seam's transition, so a
cell is assembled on its own sheet next to a cone and across any number of seams around a node of the
cut. Only complete faces are kept (the crop at open boundaries), and faces that come out inverted or
degenerate are dropped and counted.

N = 4 gives quads (valence 4, 3 or 5 at index ±1/4); N = 3 and 6 give triangles (valence 6; 4 or 8 at
±1/3, 5 or 7 at ±1/6 — the dual of the N = 6 mesh is the hexagonal mesh).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cutgraph import CutGraph
from .meshops import vertex_normals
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
        """(q,) cosine between every face's normal and the surface's smooth normal over it: the mesh's
        area-weighted vertex normals interpolated at the face's corners and summed.

        The normal of the single mesh face under one corner is no reference for a cell of a coarse mesh:
        where a cell spans a crease (a bunny's ear, its cones), a well-formed cell made an obtuse angle with
        the face under its first corner and was dropped as inverted, leaving a hole in ``Y^c`` next to the
        cone; a cell assembled on a wrong sheet still points against the smooth normal."""
        P = self.V[self.F]
        k = self.F.shape[1]
        nrm = np.zeros((len(self.F), 3))
        for i in range(k):
            nrm += np.cross(P[:, i], P[:, (i + 1) % k])
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        mesh_F = np.asarray(mesh_F)
        vn = vertex_normals(np.asarray(mesh_V, dtype=np.float64), mesh_F)
        pn = np.einsum("pk,pkd->pd", self.bary, vn[mesh_F[self.face]])  # smooth normal at every lattice point
        ref = pn[self.F].sum(axis=1)
        ref /= np.maximum(np.linalg.norm(ref, axis=1, keepdims=True), 1e-300)
        return np.einsum("ij,ij->i", nrm, ref)


def _face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _crossings(nf: NField, cg: CutGraph, sm: SeamlessMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The cut surface's charts glued back: for the edge opposite every corner of every face, the face
    across it (−1 on the boundary) and the affine map ``x -> A x + b`` taking this face's lattice coordinates
    to the other's (the identity off the cut, the seam's transition or its inverse on it).

    Returns nbr (m, 3) int64, A (m, 3, 2, 2) float64, b (m, 3, 2) float64.
    """
    F = nf.F
    m = len(F)
    ef, eg, ev = nf.edge_f, nf.edge_g, nf.edge_v
    k = len(ef)
    cf = np.argmax(F[ef] == ev[:, 0:1], axis=1)  # half-edge ev0 -> ev1 starts at corner cf of ef
    cgi = np.argmax(F[eg] == ev[:, 1:2], axis=1)  # and ev1 -> ev0 at corner cgi of eg
    nbr = np.full((m, 3), -1, dtype=np.int64)
    A = np.broadcast_to(np.eye(2), (m, 3, 2, 2)).copy()
    b = np.zeros((m, 3, 2))
    nbr[ef, (cf + 2) % 3] = eg
    nbr[eg, (cgi + 2) % 3] = ef
    # per seam edge: the map from edge_f's chart to edge_g's and back
    Af = np.broadcast_to(np.eye(2), (k, 2, 2)).copy()
    bf = np.zeros((k, 2))
    for c, ch in enumerate(cg.chains):  # loop over seam chains
        R = sm.R[c].astype(np.float64)
        t = sm.t[c]
        e = ch.edges
        # left -> right is R x + t; edge_f is the left face where the chain runs forward
        Ri = np.linalg.inv(R)
        Af[e] = np.where(ch.forward[:, None, None], R, Ri)
        bf[e] = np.where(ch.forward[:, None], t, -(Ri @ t))
    Ag = np.linalg.inv(Af)
    bg = -np.einsum("kij,kj->ki", Ag, bf)
    A[ef, (cf + 2) % 3], b[ef, (cf + 2) % 3] = Af, bf
    A[eg, (cgi + 2) % 3], b[eg, (cgi + 2) % 3] = Ag, bg
    return nbr, A, b


def _bary2(C: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(k, 3) barycentric coordinates of points ``p`` (k, 2) in triangles ``C`` (k, 3, 2)."""
    a, b, c = C[:, 0], C[:, 1], C[:, 2]
    v0, v1, r = b - a, c - a, p - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    den = np.where(np.abs(den) > 1e-14, den, 1e-14)
    u = (r[:, 0] * v1[:, 1] - r[:, 1] * v1[:, 0]) / den
    w = (v0[:, 0] * r[:, 1] - v0[:, 1] * r[:, 0]) / den
    return np.stack([1 - u - w, u, w], axis=1)


def _walk(coords: np.ndarray, nbr: np.ndarray, A: np.ndarray, b: np.ndarray, start: np.ndarray, p: np.ndarray,
          steps: int, eps: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Face holding the point ``p`` (k, 2), walking from face ``start`` (k,) towards it, always across the
    edge whose barycentric coordinate is most negative; crossing a seam carries the point into the next
    chart. Returns (face, −1 where the walk leaves the surface or does not arrive in ``steps``; the point in
    that face's chart)."""
    face = start.copy()
    p = p.copy()
    todo = np.ones(len(face), dtype=bool)
    for _ in range(steps):
        i = np.flatnonzero(todo)
        if len(i) == 0:
            break
        bc = _bary2(coords[face[i]], p[i])
        arrived = bc.min(axis=1) >= -eps
        todo[i[arrived]] = False
        go = i[~arrived]
        j = np.argmin(bc[~arrived], axis=1)
        f = face[go]
        p[go] = np.einsum("kij,kj->ki", A[f, j], p[go]) + b[f, j]
        face[go] = nbr[f, j]
        todo[go[nbr[f, j] < 0]] = False
    face[todo] = -1
    return face, p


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


# why a candidate cell is not in Y^c (:class:`LatticeCells`); KEPT and DUPLICATE are no loss
KEPT, WALK, LOOKUP, DUPLICATE, DEGENERATE, ORIENTATION, LENGTH, MANIFOLD = range(8)
REASONS = ("kept", "walk failure", "corner not a lattice point", "duplicate", "degenerate", "orientation",
           "length", "non-manifold")


@dataclass(frozen=True, eq=False)
class LatticeCells:
    """Every candidate cell of ``Y^c`` and what became of it, before unused points are removed.

    Attributes
    ----------
    V : (p, 3) float64 ; face : (p,) int64 ; bary : (p, 3) float64 — the lattice points on the surface
    singular : (p,) int64 — index numerator of the mesh vertex a point sits on (0 elsewhere)
    corners : (k, 3 or 4) int64 — every candidate's corners, −1 where its walk or the lookup failed
    reason : (k,) int64 — ``KEPT`` or why the candidate was left out (index into ``REASONS``)
    centre : (k, 3) float64 — the point of the surface inside the cell its walks started from
    refilled : int — cells dropped as turned over and taken back because they close a hole exactly
    """

    V: np.ndarray
    face: np.ndarray
    bary: np.ndarray
    singular: np.ndarray
    corners: np.ndarray
    reason: np.ndarray
    centre: np.ndarray
    N: int
    h: float
    refilled: int = 0

    def mesh(self) -> LatticeMesh:
        """``Y^c``: the kept cells on the points they use."""
        Fy = self.corners[self.reason == KEPT]
        used = np.zeros(len(self.V), dtype=bool)
        used[Fy.ravel()] = True
        remap = np.cumsum(used) - 1
        lost = self.reason >= ORIENTATION
        return LatticeMesh(V=self.V[used], F=remap[Fy], face=self.face[used], bary=self.bary[used],
                           singular=self.singular[used], N=self.N, h=self.h, dropped_faces=int(lost.sum()))


def lattice_mesh(nf: NField, cg: CutGraph, sm: SeamlessMap) -> LatticeMesh:
    """Pull the lattice back: one global mesh ``Y^c`` connected across every seam."""
    return lattice_cells(nf, cg, sm).mesh()


def lattice_cells(nf: NField, cg: CutGraph, sm: SeamlessMap) -> LatticeCells:
    """The candidate cells of ``Y^c`` (see :func:`lattice_mesh`) with the reason each one left out was
    dropped."""
    N = sm.N
    F0, V0 = nf.F, nf.V
    m = len(F0)
    pq = sm.pq[sm.corner_vertex]
    nbr, Acr, bcr = _crossings(nf, cg, sm)
    faces, coords = np.arange(m), pq
    face, q, bary, src = _lattice_points(faces, coords)
    key = _canonical_keys(F0, face, bary)
    ukey, first, canon = np.unique(key, axis=0, return_index=True, return_inverse=True)
    canon = canon.ravel()
    Vout = np.einsum("pk,pkd->pd", bary[first], V0[F0[face[first]]])
    face_out, bary_out = face[first], bary[first]
    # (face, integer coordinates in its chart) -> surface point
    base = int(np.abs(q).max(initial=0)) + 4
    span = 2 * base + 1

    def code(row: np.ndarray, qq: np.ndarray) -> np.ndarray:
        return (row * span + (qq[:, 0] + base)) * span + (qq[:, 1] + base)

    pcode = code(src, q)
    o = np.argsort(pcode, kind="stable")
    pcode_s = pcode[o]

    def point_at(row: np.ndarray, qq: np.ndarray) -> np.ndarray:
        """Surface point with integer coordinates ``qq`` found in face ``row``; −1 where none."""
        ok = (row >= 0) & (np.abs(qq) < base - 1).all(axis=1)
        if len(o) == 0:
            return np.full(len(row), -1, dtype=np.int64)
        cc = code(np.maximum(row, 0), np.where(ok[:, None], qq, 0))
        i = np.minimum(np.searchsorted(pcode_s, cc), len(o) - 1)
        return np.where(ok & (pcode_s[i] == cc), canon[o[i]], -1)

    # A cell is identified by its centre, a point of the surface inside it, kept once by its barycentric
    # identity. Its corners are reached by walking from the centre's face towards them across faces, each
    # seam crossed carrying the walk into the next chart through its transition, so near a cone, where the
    # plane is covered on two sheets, every cell gets the corners of its own sheet, and cells around the
    # cut's nodes, where several seams meet, are found like any other.
    if N in (3, 6):
        cell_defs = [(np.array([[0, 0], [1, 0], [0, 1]]), np.array([1.0, 1.0]) / 3.0),
                     (np.array([[0, 0], [1, -1], [1, 0]]), np.array([2.0, -1.0]) / 3.0)]
    else:
        cell_defs = [(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]), np.array([0.5, 0.5]))]
    elen = float(np.linalg.norm(V0[F0[:, 0]] - V0[F0[:, 1]], axis=1).mean())
    # a walk to a corner may go round a vertex, crossing every face of its fan (a UV sphere's pole: 40 thin
    # triangles): a budget of lattice units over mean edges alone left such cells out, and Y^c with a hole
    fan = int(np.bincount(F0.ravel(), minlength=len(V0)).max(initial=0))
    steps = 4 * int(np.ceil(sm.h / max(elen, 1e-300))) + 12 + 2 * fan
    cells, reasons, centres = [], [], []
    k = len(cell_defs[0][0])
    for cell, ctr in cell_defs:
        cfc, cq, cbary, csrc = _lattice_points(faces, coords - ctr)
        if len(cfc) == 0:
            continue
        corners, why = [], np.full(len(cfc), KEPT, dtype=np.int64)
        for d in cell:
            fw, pw = _walk(coords, nbr, Acr, bcr, csrc, (cq + d).astype(np.float64), steps)
            c = point_at(fw, np.rint(pw).astype(np.int64))
            bad = (why == KEPT) & (c < 0)
            why[bad] = np.where(fw < 0, WALK, LOOKUP)[bad]
            corners.append(c)
        # one candidate per centre (found from several charts where it lies on an edge), a complete one first
        ckey = _canonical_keys(F0, cfc, cbary)
        oc = np.lexsort((why != KEPT,) + tuple(ckey.T[::-1]))
        ks = ckey[oc]
        cfirst = np.sort(oc[np.r_[True, (ks[1:] != ks[:-1]).any(axis=1)]])
        cells.append(np.stack(corners, axis=1)[cfirst])
        reasons.append(why[cfirst])
        centres.append(np.einsum("pk,pkd->pd", cbary[cfirst], V0[F0[cfc[cfirst]]]))
    Fy = np.concatenate(cells) if cells else np.zeros((0, k), dtype=np.int64)
    why = np.concatenate(reasons) if reasons else np.zeros(0, dtype=np.int64)
    ctr_p = np.concatenate(centres) if centres else np.zeros((0, 3))
    live = why == KEPT
    # one copy of every cell, orientation from the first
    srt = np.sort(Fy, axis=1)
    li = np.flatnonzero(live)
    _, ufirst = np.unique(srt[li], axis=0, return_index=True)
    dup = np.ones(len(li), dtype=bool)
    dup[ufirst] = False
    why[li[dup]] = DUPLICATE
    why[live & (why == KEPT) & ~(np.diff(srt, axis=1) > 0).all(axis=1)] = DEGENERATE
    li = np.flatnonzero(why == KEPT)
    # drop inverted / degenerate cells and cells stretched over a wrong sheet (counted)
    if len(li):
        probe = LatticeMesh(V=Vout, F=Fy[li], face=face_out, bary=bary_out, singular=np.zeros(len(Vout), np.int64),
                            N=N, h=sm.h, dropped_faces=0)
        cosn = probe.orientation(V0, F0)
        P = Vout[Fy[li]]
        Lmax = np.max([np.linalg.norm(P[:, i] - P[:, (i + 1) % k], axis=1) for i in range(k)], axis=0)
        why[li[~(cosn > 0.0)]] = ORIENTATION
        why[li[(cosn > 0.0) & ~(Lmax < 3.0 * sm.h)]] = LENGTH
    li = np.flatnonzero(why == KEPT)
    keep = _manifold(Fy[li], Vout, np.pi / 2 if k == 4 else np.pi / 3)
    why[li[~keep]] = MANIFOLD
    back = _closing(Fy, why, len(Vout))
    why[back] = KEPT
    sing = np.zeros(len(Vout), dtype=np.int64)
    on_v = ukey[:, 0] == 0
    sing[on_v] = nf.index[ukey[on_v, 1]]
    return LatticeCells(V=Vout, face=face_out, bary=bary_out, singular=sing, corners=Fy, reason=why,
                        centre=ctr_p, N=N, h=sm.h, refilled=len(back))


def _manifold(Fy: np.ndarray, V: np.ndarray, target: float) -> np.ndarray:
    """(q,) bool — the cells kept when the worst-shaped cells on edges used more than twice (cells assembled
    from a wrong sheet) are dropped."""
    k = Fy.shape[1]
    if len(Fy) == 0:
        return np.ones(0, dtype=bool)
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
    return keep


def _closing(Fy: np.ndarray, why: np.ndarray, n: int, rounds: int = 4) -> np.ndarray:
    """Indices of the cells dropped as turned over that close holes of the kept cells exactly.

    Next to a cone the rounding can squeeze a cell so that the cone lies just beyond the opposite side on the
    surface: the cell is the right one (its corners are reached on its own sheet, and every side of it is a
    rim side of its neighbours, met the other way round), only its chord triangle points against the surface,
    and dropping it leaves a hole with the cone on its rim (an icosphere with RESCH-3 at 200 lines). Such a
    cell is taken back when every one of its sides is the reverse of a rim side of the kept cells or of
    another cell taken back, so the cells stay an oriented manifold; the relaxation next to cones
    (:mod:`~smocknb.geometry.latticerelax`) then moves its corners apart along the surface.
    """
    k = Fy.shape[1]
    kept = Fy[why == KEPT]
    cand = np.flatnonzero(why == ORIENTATION)
    if len(cand) == 0 or len(kept) == 0:
        return np.zeros(0, dtype=np.int64)

    def half(C: np.ndarray) -> np.ndarray:  # (c, k) directed sides a -> b as a n + b
        return np.stack([C[:, i] * n + C[:, (i + 1) % k] for i in range(k)], axis=1)

    def twin(C: np.ndarray) -> np.ndarray:
        return np.stack([C[:, (i + 1) % k] * n + C[:, i] for i in range(k)], axis=1)

    hk = half(kept).ravel()
    rim = np.setdiff1d(hk, twin(kept).ravel())  # kept sides whose reverse no kept cell has
    live = np.ones(len(cand), dtype=bool)
    hc, tc = half(Fy[cand]), twin(Fy[cand])
    for _ in range(rounds * 4):  # prune until every side of the live candidates is matched
        other = hc[live].ravel()
        ok = (np.isin(tc, rim) | np.isin(tc, other)) & ~np.isin(hc, hk)
        new = live & ok.all(axis=1)
        if (new == live).all():
            break
        live = new
    if not live.any():
        return np.zeros(0, dtype=np.int64)
    # oriented manifold: no directed side twice among the kept and the taken back
    allh = np.concatenate([hk, hc[live].ravel()])
    _, cnt = np.unique(allh, return_counts=True)
    if (cnt > 1).any():
        return np.zeros(0, dtype=np.int64)
    return cand[live]
