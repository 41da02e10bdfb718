"""RESCH-6 opened: ``X^o`` of the dual ``X^c`` along the cut of ``Y^c`` (Sec. 5.2.4, 5.3.3 for N = 6).

The cut of ``Y^c`` (:func:`smocknb.seamless.cut.cut_yc`, seams turning by multiples of 60°) runs along
``Y^c`` edges. In the open pattern a ``Y^c`` edge ``a → b`` with triangles ``t`` (left) and ``t'`` (right)
is the pleat side from corner ``(t, a)`` to corner ``(t', b)`` that separates the pleat of ``t`` from the
pleat of ``t'``, so cutting along it splits no pleat: every pleat face goes whole with its triangle. At a
``Y^c`` vertex on the cut the underlay face (rigid: never split) goes whole to the side of its largest disk
fan (at a rim: the one with the most pleats), and the cut runs along its sides towards the other side's
pleats. Every face is placed in its own lattice chart anchored to the disk layout (a pleat: its triangle
with the three neighbours unfolded across its edges; an underlay face: the fan of its vertex unfolded from
the anchor), and a fabric vertex is an ``X^c`` vertex (slot) at one open position: the face corners of a
slot that the cut separates get different positions, hence different fabric vertices — the twins that
sewing the seams joins again. Every ``X^c`` side whose two faces hold different copies is a twin pair of seam edges.

At a cone the disk fan of the singular face spans ``2π m/6`` of lattice: the gap between the twin copies
around the face's centre is ``2π·index`` (Fig. 13). The lattice places the corners of a pentagon on five
corners of a hexagon; :func:`open_dual` then puts every singular face's corners on the regular ``m``-gon of
the pattern's side length (best fit to the lattice placement), as its rigid shape in the fabric.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PatternError
from .closed import polygon_euler_characteristic
from .cut import CutYc
from .dual import DualTangram, FaceReference, pleat_rings, slot_refs
from .fans import unfold


@dataclass(frozen=True, eq=False)
class OpenDual:
    """``X^o`` of RESCH-6: fabric vertices in the plane, whole underlay and pleat faces, twin seam edges.

    Attributes
    ----------
    X : (n, 2) float64 — open positions (pattern units), singular faces made regular
    X_lattice : (n, 2) float64 — the positions the lattice layout gives (before the singular faces)
    slot : (n,) int64 — the ``X^c`` vertex (slot ``3t + i``) of every fabric vertex
    line : (n,) int64 — its closed point (``Y^c`` triangle)
    underlay : tuple of (m,) int64 — underlay faces over fabric vertices ; underlay_vertex : (u,) int64
    pleats : (p, 6) int64 — pleat faces over fabric vertices ; pleat_line : (p,) int64
    seam_pairs : (s, 2, 2) int64 — twin fabric edges ``[[i, j], [k, l]]``: i is sewn to k, j to l
    centre : (u, 2) float64 — lattice centre of every underlay face in its chart (the ``Y^c`` vertex)
    anchor : (u,) int64 — the ``Y^c`` triangle whose chart (and fabric piece) every underlay face is placed in
    """

    X: np.ndarray
    X_lattice: np.ndarray
    slot: np.ndarray
    line: np.ndarray
    underlay: tuple[np.ndarray, ...]
    underlay_vertex: np.ndarray
    pleats: np.ndarray
    pleat_line: np.ndarray
    seam_pairs: np.ndarray
    centre: np.ndarray
    anchor: np.ndarray

    def faces(self) -> list[np.ndarray]:
        return [*self.underlay, *self.pleats]

    def euler_characteristic(self) -> int:
        return polygon_euler_characteristic(self.faces())


def _pleat_refs(cut: CutYc, fref: FaceReference, tris: np.ndarray) -> np.ndarray:
    """(p, 6, 3) — open references of every pleat ring's corners in its triangle's chart."""
    he = cut.he
    ring = pleat_rings(fref, he, tris)  # (p, 6) slots
    own_q = cut.q[tris]  # (p, 3, 2)
    out = np.zeros(ring.shape + (3,), dtype=np.int64)
    own = ring // 3 == tris[:, None]
    r_own = slot_refs(fref, own_q)  # (p, 3, 3)
    pi, pj = np.nonzero(own)
    out[pi, pj] = r_own[pi, ring[pi, pj] % 3]
    for r in range(3):  # neighbours across edge r of every triangle, unfolded into its chart
        h = 3 * tris + r
        g, jb = np.divmod(he.twin[h], 3)
        qg = unfold(own_q, np.full(len(tris), r), jb)
        rg = slot_refs(fref, qg)
        for p in range(6):
            sel = ~own[:, p] & (ring[:, p] // 3 == g)
            out[sel, p] = rg[sel, ring[sel, p] % 3]
    return out


def _underlay_refs(cut: CutYc, fref: FaceReference, xc: DualTangram) -> tuple[list[np.ndarray], list[np.ndarray],
                                                                             np.ndarray, np.ndarray]:
    """Every underlay face's slots (a closed fan from its anchor, a rim fan from the rim) with their references,
    the face's lattice centre and its anchor triangle."""
    he = cut.he
    fans = xc.fans
    df = cut.disk_fans()
    # anchor: the start of the vertex's disk fan with the most pleats (triangles with three interior edges),
    # then the largest (a rim vertex: the start of its fan); the face's corners lie on the pleats of its fan's
    # triangles only, so a face anchored in a part of its fan without pleats would be a piece of its own
    best = np.full(int(cut.F.max()) + 1, -1, dtype=np.int64)
    inner = np.asarray((he.twin.reshape(-1, 3) >= 0).all(axis=1), dtype=np.float64)
    n_pleats = np.bincount(df.fan_of_he(), weights=inner[df.he // 3], minlength=len(df))
    order = np.lexsort((-df.size, -n_pleats, df.vertex))
    v_sorted = df.vertex[order]
    first = order[np.r_[True, v_sorted[1:] != v_sorted[:-1]]]
    best[df.vertex[first]] = df.he[df.ptr[first]]
    J = np.flatnonzero(fans.size >= 3)
    size = fans.size[J]
    L = int(size.max(initial=0))
    col = np.arange(L)[None, :]
    alive = col < size[:, None]
    # walk every fan from its anchor (a closed fan rolled to it; a rim fan from the rim, moved onto it below)
    start = np.zeros(len(J), dtype=np.int64)
    cyc = fans.cycle[J]
    fan_of = fans.fan_of_he()
    hit = fans.he == best[fans.vertex[fan_of]]
    anchor_at = np.full(len(fans), -1, dtype=np.int64)  # position of the anchor in every fan
    anchor_at[fan_of[hit]] = (np.arange(len(fans.he)) - fans.ptr[fan_of])[hit]
    a = anchor_at[J]
    start[cyc] = np.maximum(a[cyc], 0)
    H = fans.he[fans.ptr[J][:, None] + (start[:, None] + col) % size[:, None]]
    H = np.where(alive, H, -1)
    q = np.zeros((len(J), L, 3, 2), dtype=np.int64)
    q[:, 0] = cut.q[H[:, 0] // 3]
    for i in range(1, L):
        r = np.flatnonzero(alive[:, i])
        inc = he.prev(H[r, i - 1])  # z → v in the previous face
        g, jb = np.divmod(he.twin[inc], 3)
        if np.any(g != H[r, i] // 3):
            raise PatternError("the fan of a Y^c vertex does not run face to face; rebuild Y^c.")
        q[r, i] = unfold(q[r, i - 1], inc % 3, jb)
    mv = np.flatnonzero(~cyc & (a > 0))  # a rim fan walks from the rim: move it onto its anchor
    if len(mv):
        P = q[mv, a[mv]]
        Q = cut.q[H[mv, a[mv]] // 3]
        D = (P[:, 1:] - P[:, :1]).astype(np.float64)
        M = np.rint(np.linalg.solve(D, (Q[:, 1:] - Q[:, :1]).astype(np.float64))).astype(np.int64)
        t = Q[:, 0] - np.einsum("si,sij->sj", P[:, 0], M)
        q[mv] = np.einsum("slci,sij->slcj", q[mv], M) + t[:, None, None, :]
    refs = np.zeros((len(J), L, 3), dtype=np.int64)
    refs[alive] = slot_refs(fref, q[alive])[np.arange(int(alive.sum())), H[alive] % 3]
    centres = q[np.arange(len(J)), 0, H[:, 0] % 3].astype(np.float64)
    cuts = np.cumsum(size)[:-1]
    anchor = best[fans.vertex[J]] // 3
    return (np.split(H[alive], cuts), np.split(refs[alive], cuts), centres.reshape(-1, 2), anchor)


def open_dual(cut: CutYc, fref: FaceReference, xc: DualTangram, face_piece: np.ndarray | None = None) -> OpenDual:
    """Lay the dual ``X^c`` open along the cut of ``Y^c`` (see the module docstring).

    ``face_piece`` (q,) — the fabric piece of every ``Y^c`` triangle where the cut splits ``Y^c`` into several:
    a face belongs to the piece of its triangle (an underlay face: of its anchor, the triangle whose chart it is
    placed in) and is joined to no other."""
    tris = xc.pleat_line
    p_refs = _pleat_refs(cut, fref, tris)
    u_slots, u_refs, centre_q, anchor = _underlay_refs(cut, fref, xc)
    sizes = [len(s) for s in u_slots]
    slots = np.concatenate([np.concatenate(u_slots) if u_slots else np.zeros(0, np.int64), xc.pleats.ravel()])
    refs = np.concatenate([np.concatenate(u_refs) if u_refs else np.zeros((0, 3), np.int64),
                           p_refs.reshape(-1, 3)])
    fp = np.zeros(len(cut.F), dtype=np.int64) if face_piece is None else np.asarray(face_piece, dtype=np.int64)
    piece = np.concatenate([np.repeat(fp[anchor], sizes).astype(np.int64),
                            np.repeat(fp[tris], 6)])
    key = np.c_[slots, piece, refs]
    uk, inv = np.unique(key, axis=0, return_inverse=True)
    uk = np.delete(uk, 1, axis=1)
    inv = inv.ravel().astype(np.int64)
    n_u = int(sum(sizes))
    underlay = tuple(np.split(inv[:n_u], np.cumsum(sizes)[:-1])) if sizes else ()
    pleats = inv[n_u:].reshape(-1, 6)
    XL = fref.lift(uk[:, 1:])
    slot = uk[:, 0].astype(np.int64)
    verts = np.array([int(xc.fans.vertex[j]) for j in range(len(xc.fans)) if xc.fans.size[j] >= 3], dtype=np.int64)
    centre = fref.lift(np.c_[np.zeros(len(centre_q), np.int64), centre_q.astype(np.int64)])
    centre = centre - fref.positions[0] + _hex_centre(fref)
    X = _regular_singular_faces(XL, underlay, verts, xc, centre, fref)
    return OpenDual(X=X, X_lattice=XL, slot=slot, line=slot // 3, underlay=underlay, underlay_vertex=verts,
                    pleats=pleats, pleat_line=tris.astype(np.int64), seam_pairs=_seam_pairs(underlay, pleats, slot),
                    centre=centre, anchor=anchor.astype(np.int64))


def _hex_centre(fref: FaceReference) -> np.ndarray:
    """(2,) — open centre of the underlay hexagon at lattice point (0, 0)."""
    return fref.lift(fref.hex_refs).mean(axis=0)


def _regular_singular_faces(XL: np.ndarray, underlay: tuple[np.ndarray, ...], verts: np.ndarray, xc: DualTangram,
                            centre: np.ndarray, fref: FaceReference) -> np.ndarray:
    """Positions with every singular face's corners on a regular m-gon of the hexagon's side length."""
    X = XL.copy()
    H = fref.lift(fref.hex_refs)
    side = float(np.linalg.norm(H[1] - H[0]))
    for c in xc.singular_faces:
        hit = np.flatnonzero(verts == c.vertex)
        if len(hit) == 0:
            continue
        f = underlay[int(hit[0])]
        m = len(f)
        R = side / (2.0 * np.sin(np.pi / m))
        P = XL[f]
        o = centre[int(hit[0])]
        # the lattice places the corners 60° apart from the face's centre; the regular m-gon keeps the direction
        # of the middle corner and spreads the others 2π/m apart around it
        ang0 = np.arctan2(*(P[m // 2] - o)[::-1])
        a = ang0 + (np.arange(m) - m // 2) * 2.0 * np.pi / m
        X[f] = o + R * np.c_[np.cos(a), np.sin(a)]
    return X


def _seam_pairs(underlay: tuple[np.ndarray, ...], pleats: np.ndarray, slot: np.ndarray) -> np.ndarray:
    """(s, 2, 2) — every ``X^c`` side whose two faces hold different fabric copies, as twin fabric edges."""
    faces = [*underlay, *pleats]
    a = np.concatenate(faces)
    b = np.concatenate([np.roll(f, -1) for f in faces])
    sa, sb = slot[a], slot[b]
    n = int(slot.max(initial=0)) + 1
    code = sa * n + sb
    rev = sb * n + sa
    o = np.argsort(code, kind="stable")
    cs = code[o]
    pos = np.minimum(np.searchsorted(cs, rev), len(cs) - 1)
    found = cs[pos] == rev
    tw = np.where(found, o[pos], -1)
    i = np.flatnonzero(found & (np.arange(len(a)) < tw))
    j = tw[i]
    # side i runs a → b in its face; its twin j runs b → a: sew a[i]~b[j] and b[i]~a[j]
    differ = (a[i] != b[j]) | (b[i] != a[j])
    i, j = i[differ], j[differ]
    return np.stack([np.c_[a[i], b[i]], np.c_[b[j], a[j]]], axis=1).astype(np.int64)
