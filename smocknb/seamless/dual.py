"""RESCH-6 on ``Y^c``: the face-centred cell rule and the closed Tangram ``X^c`` as the dual of ``Y^c``.

RESCH-6 is centred on its underlay hexagons. On the N = 6 lattice mesh ``Y^c`` (a triangle mesh, valence 6,
5 or 7 at its cones) every ``Y^c`` vertex carries one underlay face with one corner per incident triangle
(a hexagon; a pentagon or a heptagon at a cone — the *singular face*), every ``Y^c`` triangle one closed
point, sewn from the three corners that its three vertices' faces have there. So ``X^c`` is the dual of
``Y^c`` and every open vertex is one corner (triangle, vertex) of ``Y^c`` — a *slot* ``3·t + i``, the
half-edge ``F[t, i] → F[t, i+1]``.

:func:`face_reference` closes ``resch.resch_6()`` once and reads

- the underlay hexagon at ``Y^c`` lattice point (0, 0): each corner's open reference ``(id, sx, sy)`` and the
  triangle it closes on, as the two other lattice points ``(d1, d2)`` of that triangle;
- the pleat ring of a line as a rule on half-edges of its triangle: each ring corner is the line's own
  corner ``3t + r``, or a corner of the neighbour across edge ``r`` (``twin(3t + r)``, at that edge's end,
  or ``next(twin(3t + r))``, at its start), checked to be the same rule for both lines of the unit cell.

:func:`dual_tangram` applies the rule to any triangle mesh; :func:`slot_refs` gives the open references of
the corners of triangles laid out on the lattice (the positions of an opened ``X^o``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PatternError
from ..pattern import UnitPattern
from .closed import polygon_euler_characteristic
from .cut import Cone
from .fans import Fans, HalfEdges, half_edges, vertex_fans
from .reference import lattice_basis

OWN, TWIN, NEXT_TWIN = 0, 1, 2  # ring corner kinds: own corner, neighbour's corner at edge end / edge start


@dataclass(frozen=True, eq=False)
class FaceReference:
    """A face-centred rotational pattern (RESCH-6) as a rule on the triangles and vertices of ``Y^c``.

    Attributes
    ----------
    name : str ; N : int — 6 ; k : int — 3 (``Y^c`` is a triangle mesh)
    hex_refs : (6, 3) int64 — open references of the underlay face at lattice point (0, 0), counter-clockwise
    hex_tri : (6, 2, 2) int64 — the triangle each corner closes on: lattice points ``(d1, d2)`` with
        ``(0, d1, d2)`` counter-clockwise
    ring_kind : (6,) int64 — per pleat ring corner (counter-clockwise, from an own corner): OWN, TWIN, NEXT_TWIN
    ring_edge : (6,) int64 — the half-edge offset ``r`` of the corner (``3t + r`` of the line's triangle)
    positions, periods : (n, 2), (2, 2) — the unit cell's open vertex positions and open periods
    positions_closed, periods_closed : the same, closed
    """

    name: str
    N: int
    k: int
    hex_refs: np.ndarray
    hex_tri: np.ndarray
    ring_kind: np.ndarray
    ring_edge: np.ndarray
    positions: np.ndarray
    periods: np.ndarray
    positions_closed: np.ndarray
    periods_closed: np.ndarray

    @property
    def regular_valence(self) -> int:
        return self.N

    @property
    def faces_per_sector(self) -> int:
        return 1

    def lift(self, refs: np.ndarray, closed: bool = False) -> np.ndarray:
        """(m, 2) — open (or closed) positions of references (m, 3) ``(id, sx, sy)``."""
        r = np.asarray(refs, dtype=np.int64).reshape(-1, 3)
        P, T = (self.positions_closed, self.periods_closed) if closed else (self.positions, self.periods)
        return P[r[:, 0]] + r[:, 1:].astype(np.float64) @ T


def _ccw(P: np.ndarray) -> bool:
    return bool(np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1]) > 0)


def face_reference(pattern: UnitPattern) -> FaceReference:
    """Close a face-centred 6-fold pattern once and read its rule on ``Y^c`` (see the module docstring)."""
    from ..stages.closing import close_tangram  # deferred: the closing stage imports the pattern model

    N = int(pattern.symmetry)
    if pattern.family != "rotational" or N != 6:
        raise PatternError(f"pattern {pattern.name!r} (symmetry {N}) is not a face-centred 6-fold pattern; the dual "
                           "rule on Y^c is read from RESCH-6.")
    res = close_tangram(pattern)
    tg = res.tangram
    if not tg.periodic or res.periods_closed is None:
        raise PatternError(f"pattern {pattern.name!r} did not close as a periodic cell.")
    P = np.asarray(tg.periods, dtype=np.float64)
    if abs(np.linalg.norm(P[0]) - np.linalg.norm(P[1])) > 1e-9 or abs(P[0] @ P[1] - 0.5 * P[0] @ P[0]) > 1e-9 or \
            P[0, 0] * P[1, 1] - P[0, 1] * P[1, 0] <= 0:
        raise PatternError(f"the open periods of {pattern.name!r} are not a triangular lattice at 60°.")
    faces = [f for f in tg.underlay_faces if f.closed]
    if len(faces) != 1 or len(faces[0].outer[0]) != N:
        raise PatternError(f"pattern {pattern.name!r} needs one underlay hexagon per period; it has "
                           f"{[len(f.outer[0]) for f in faces]}.")
    ids, sh = (np.asarray(a, dtype=np.int64) for a in faces[0].outer)
    if len(np.unique(ids)) != N or np.any(tg.line_of[ids] < 0):
        raise PatternError(f"the underlay hexagon of {pattern.name!r} does not have six distinct sewn corners.")
    if not _ccw(tg.lift(ids, sh)):
        ids, sh = ids[::-1], sh[::-1]
    lid = tg.line_of[ids]
    w = sh - tg.line_shift[ids]  # corner j lies on line instance (lid[j], w[j] + cell)
    B = lattice_basis(N)
    tri = np.zeros((N, 2, 2), dtype=np.int64)
    for j in range(N):
        cells = [w[j] - w[i] for i in np.flatnonzero(lid == lid[j]) if i != j]
        if len(cells) != 2:
            raise PatternError(f"a line of {pattern.name!r} has {len(cells) + 1} corners on underlay faces, not 3.")
        d1, d2 = cells
        if (d1 @ B)[0] * (d2 @ B)[1] - (d1 @ B)[1] * (d2 @ B)[0] < 0:
            d1, d2 = d2, d1
        tri[j] = d1, d2
    kinds = []
    for pf in (f for f in tg.pleat_faces if f.closed):
        kinds.append(_ring_rule(tg, pf, ids, sh, lid, w, tri, B))
    if len(kinds) != 2 or not all(np.array_equal(kinds[0], k) for k in kinds[1:]):
        raise PatternError(f"the pleat faces of {pattern.name!r} do not follow one rule on Y^c triangles.")
    return FaceReference(name=pattern.name, N=N, k=3, hex_refs=np.c_[ids, sh].astype(np.int64), hex_tri=tri,
                         ring_kind=kinds[0][:, 0].copy(), ring_edge=kinds[0][:, 1].copy(),
                         positions=np.asarray(tg.positions, dtype=np.float64), periods=P,
                         positions_closed=_closed_positions(res, ids, len(tg.positions)),
                         periods_closed=np.asarray(res.periods_closed, dtype=np.float64))


def _closed_positions(res, ids: np.ndarray, n: int) -> np.ndarray:
    """(n, 2) — closed positions of the unit cell's vertices (NaN for those on no underlay face)."""
    out = np.full((n, 2), np.nan)
    out[ids] = np.asarray(res.lift(ids, np.zeros((len(ids), 2), dtype=np.int64)), dtype=np.float64)
    return out


def _ring_rule(tg, pf, ids: np.ndarray, sh: np.ndarray, lid: np.ndarray, w: np.ndarray, tri: np.ndarray,
               B: np.ndarray) -> np.ndarray:
    """(6, 2) — (kind, edge offset) of every corner of one pleat ring, from its first own corner."""
    rid, rsh = (np.asarray(a, dtype=np.int64) for a in pf.outer)
    if not _ccw(tg.lift(rid, rsh)):
        rid, rsh = rid[::-1], rsh[::-1]
    pos = {int(i): j for j, i in enumerate(ids)}
    if any(int(i) not in pos for i in rid):
        raise PatternError("a pleat corner of the RESCH-6 cell is on no underlay face.")
    j = np.array([pos[int(i)] for i in rid])
    cell = rsh - sh[j]  # the hexagon (lattice point) of every ring corner
    inst = np.c_[lid[j], w[j] + cell]
    vals, cnt = np.unique(inst, axis=0, return_counts=True)
    own_key = vals[np.argmax(cnt)]
    own = (inst == own_key).all(axis=1)
    if own.sum() != 3 or not np.all(own[::2] != own[1::2]):
        raise PatternError("a pleat ring of the RESCH-6 cell does not alternate its line's corners with others.")
    s = int(np.flatnonzero(own)[0])
    j, cell, own = np.roll(j, -s), np.roll(cell, -s, axis=0), np.roll(own, -s)
    corners = [tuple(int(x) for x in c) for c in cell]
    T0 = [corners[i] for i in np.flatnonzero(own)]  # the line's triangle, in ring order
    D = np.array(T0) @ B
    if (D[1] - D[0])[0] * (D[2] - D[0])[1] - (D[1] - D[0])[1] * (D[2] - D[0])[0] < 0:
        raise PatternError("the own corners of a RESCH-6 pleat ring do not run counter-clockwise.")
    out = np.zeros((6, 2), dtype=np.int64)
    for p in range(6):
        c = np.array(corners[p])
        Tp = {tuple(int(x) for x in c + d) for d in (np.zeros(2, np.int64), tri[j[p], 0], tri[j[p], 1])}
        r = T0.index(corners[p]) if corners[p] in T0 else -1
        if r < 0:
            raise PatternError("a RESCH-6 pleat ring has a corner off its line's triangle's vertices.")
        if Tp == set(T0):
            out[p] = OWN, r
            continue
        shared = Tp & set(T0)
        e = [i for i in range(3) if {T0[i], T0[(i + 1) % 3]} == shared]
        if len(shared) != 2 or not e:
            raise PatternError("a RESCH-6 pleat ring has a corner on a triangle that is no edge neighbour.")
        out[p] = (TWIN if r == (e[0] + 1) % 3 else NEXT_TWIN), e[0]
    return out


def slot_refs(fref: FaceReference, q: np.ndarray) -> np.ndarray:
    """(t, 3, 3) int64 — open references of the corners of triangles laid out on the lattice.

    Parameters
    ----------
    q : (t, 3, 2) int64 — lattice points of every triangle's corners, counter-clockwise

    Raises PatternError where a corner's triangle is no unit cell of the lattice.
    """
    q = np.asarray(q, dtype=np.int64)
    t = len(q)
    out = np.zeros((t, 3, 3), dtype=np.int64)
    for i in range(3):
        c = q[:, i]
        d = np.stack([q[:, (i + 1) % 3] - c, q[:, (i + 2) % 3] - c], axis=1)  # (t, 2, 2)
        hit = (d[:, None] == fref.hex_tri[None]).all(axis=(2, 3))  # (t, 6)
        if not hit.any(axis=1).all():
            raise PatternError(f"{int((~hit.any(axis=1)).sum())} triangles are no unit cells of the lattice "
                               f"({fref.name}).")
        j = np.argmax(hit, axis=1)
        out[:, i, 0] = fref.hex_refs[j, 0]
        out[:, i, 1:] = fref.hex_refs[j, 1:] + c
    return out


@dataclass(frozen=True, eq=False)
class DualTangram:
    """``X^c`` of RESCH-6 on ``Y^c``: open vertices are the slots ``3t + i`` (corner ``i`` of triangle ``t``).

    Attributes
    ----------
    F : (t, 3) int64 — ``Y^c`` ; he : HalfEdges ; fans : Fans — the closed and rim fans of ``Y^c``
    underlay : tuple of (m,) int64 — underlay faces over slots, counter-clockwise (one per ``Y^c`` vertex with
        at least three corners; a rim vertex's face holds the corners it has)
    underlay_vertex : (u,) int64 — the ``Y^c`` vertex of every underlay face
    underlay_rim : (u,) bool — the face is cut by the rim of ``Y^c`` (fewer corners than the vertex would have)
    pleats : (p, 6) int64 — pleat rings over slots, counter-clockwise, from an own corner
    pleat_line : (p,) int64 — the triangle (closed point) of every pleat ring
    open_lines : (r,) int64 — triangles on the rim of ``Y^c`` whose pleat is incomplete (left out)
    singular_faces : list[Cone] — underlay faces of valence ``m ≠ 6`` (index ``(6 − m)/6``)
    """

    F: np.ndarray
    he: HalfEdges
    fans: Fans
    underlay: tuple[np.ndarray, ...]
    underlay_vertex: np.ndarray
    underlay_rim: np.ndarray
    pleats: np.ndarray
    pleat_line: np.ndarray
    open_lines: np.ndarray
    singular_faces: list[Cone]

    @property
    def n_vertices(self) -> int:
        return 3 * len(self.F)

    @property
    def line(self) -> np.ndarray:
        """(3t,) int64 — the closed point (triangle) of every slot."""
        return np.repeat(np.arange(len(self.F), dtype=np.int64), 3)

    def stitching_lines(self) -> np.ndarray:
        """(t, 3) int64 — the three slots sewn into each closed point."""
        return np.arange(self.n_vertices, dtype=np.int64).reshape(-1, 3)

    def faces(self) -> list[np.ndarray]:
        return [*self.underlay, *self.pleats]

    def euler_characteristic(self) -> int:
        return polygon_euler_characteristic(self.faces())


def pleat_rings(fref: FaceReference, he: HalfEdges, tris: np.ndarray) -> np.ndarray:
    """(p, 6) int64 — the pleat ring of each triangle in ``tris`` over slots (all three edges interior)."""
    h = 3 * np.asarray(tris, dtype=np.int64)[:, None] + fref.ring_edge[None, :]
    tw = he.twin[h]
    return np.where(fref.ring_kind[None] == OWN, h, np.where(fref.ring_kind[None] == TWIN, tw, he.next(tw)))


def dual_tangram(F: np.ndarray, fref: FaceReference) -> DualTangram:
    """Build ``X^c`` of a face-centred pattern on the triangle mesh ``F`` (``Y^c``)."""
    he = half_edges(F)
    F = he.F
    if F.shape[1] != 3:
        raise PatternError(f"pattern {fref.name!r} needs a triangle mesh Y^c; got {F.shape[1]}-gons.")
    fans = vertex_fans(he)
    size = fans.size
    keep = size >= 3
    parts = np.split(fans.he, fans.ptr[1:-1])
    underlay = tuple(p for p, kp in zip(parts, keep, strict=True) if kp)
    inner = (he.twin.reshape(-1, 3) >= 0).all(axis=1)
    tris = np.flatnonzero(inner)
    sing = [Cone(vertex=int(v), m=int(m), N=fref.N) for v, m in
            zip(fans.vertex[fans.cycle & (size != fref.N)], size[fans.cycle & (size != fref.N)], strict=True)]
    return DualTangram(F=F, he=he, fans=fans, underlay=underlay, underlay_vertex=fans.vertex[keep],
                       underlay_rim=~fans.cycle[keep], pleats=pleat_rings(fref, he, tris), pleat_line=tris,
                       open_lines=np.flatnonzero(~inner), singular_faces=sing)
