"""Fan charts: the faces around a closed point laid out on the lattice, and their open references.

A fan chart starts at one face (placed where the disk layout put it) and unfolds the faces around the
closed point counter-clockwise, across cut edges too, optionally one face before the start. In such a
chart every face is a lattice cell, so the periodic pattern gives its open vertices
(:func:`cell_refs`); the pleat ring of the closed point is the pattern's ring at the point's cell, and the
ring position of each face corner, unwrapped around the fan, orders the corners of the pleat face — also
around a singular point, whose fan turns by ``2π m/N`` instead of ``2π``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import PatternError
from .fans import HalfEdges, unfold
from .reference import PatternReference


def cell_refs(ref: PatternReference, q: np.ndarray) -> np.ndarray:
    """(t, k, 3) int64 — open references ``(id, sx, sy)`` of the corners of lattice cells ``q`` (t, k, 2).

    Raises PatternError where a cell matches none of the pattern's underlay faces.
    """
    t, k = q.shape[:2]
    c = q @ ref.to_cell
    out = np.zeros((t, k, 3), dtype=np.int64)
    done = np.zeros(t, dtype=bool)
    for d, r in zip(ref.face_cells, ref.face_refs, strict=True):
        for sigma in range(k):
            ds = np.roll(d, -sigma, axis=0)
            rs = np.roll(r, -sigma, axis=0)
            delta = c[:, 0] - ds[0]
            ok = ~done & (c - ds[None] == delta[:, None, :]).all(axis=(1, 2))
            if ok.any():
                out[ok, :, 0] = rs[:, 0]
                out[ok, :, 1:] = rs[None, :, 1:] + delta[ok][:, None, :]
                done |= ok
    if not done.all():
        raise PatternError(f"{int((~done).sum())} lattice cells match no underlay face of {ref.name!r}.")
    return out


@dataclass(frozen=True, eq=False)
class FanChart:
    """Faces around closed points, unfolded from a start face (one row per chart).

    Attributes
    ----------
    face : (s, L) int64 — face at every placement (−1 past the end of a shorter chart)
    vcorner : (s, L) int64 — the corner of the closed point in that face
    q : (s, L, k, 2) int64 — lattice coordinates of the placement
    refs : (s, L, k, 3) int64 — open references of its corners
    ring : (s, L, k) int64 — position of every corner on the point's pleat ring, unwrapped around the fan
        (consecutive faces continue the count past ``2N``); ``OFF_RING`` for corners off the ring
    cell : (s, 2) int64 — the closed cell of the point in the chart
    """

    face: np.ndarray
    vcorner: np.ndarray
    q: np.ndarray
    refs: np.ndarray
    ring: np.ndarray
    cell: np.ndarray


OFF_RING = np.iinfo(np.int64).min // 4


def fan_chart(he: HalfEdges, ref: PatternReference, start: np.ndarray, length: np.ndarray, seed: np.ndarray,
              back: bool = False) -> FanChart:
    """Unfold ``length`` faces counter-clockwise from the outgoing half-edges ``start`` (and one before).

    Parameters
    ----------
    start : (s,) int64 — outgoing half-edge ``v → a`` of the first face
    length : (s,) int64 — faces to place forward (the start face included); may exceed the fan (wraps)
    seed : (s, k, 2) int64 — lattice placement of the start face
    back : bool — also place the face clockwise before the start (placement 0 then)
    """
    k = he.k
    s = len(start)
    L = int(length.max(initial=0)) + (1 if back else 0)
    face = np.full((s, L), -1, dtype=np.int64)
    vc = np.zeros((s, L), dtype=np.int64)
    Q = np.zeros((s, L, k, 2), dtype=np.int64)
    o = 1 if back else 0
    cur = np.asarray(start, dtype=np.int64).copy()
    face[:, o], vc[:, o] = np.divmod(cur, k)
    Q[:, o] = seed
    alive = length > 0
    for i in range(1, int(length.max(initial=0))):
        alive &= i < length
        inc = he.prev(cur)  # z → v in the current face
        nxt = he.twin[inc]
        alive &= nxt >= 0
        if not alive.any():
            break
        a = np.flatnonzero(alive)
        ia = inc[a] % k
        g, jb = np.divmod(nxt[a], k)
        Q[a, o + i] = unfold(Q[a, o + i - 1], ia, jb)
        face[a, o + i], vc[a, o + i] = g, jb
        cur[a] = nxt[a]
    if back:
        tw = he.twin[start]
        a = np.flatnonzero(tw >= 0)
        _f, ia = np.divmod(start[a], k)
        g, jb = np.divmod(tw[a], k)
        Q[a, 0] = unfold(Q[a, 1], ia, jb)
        face[a, 0] = g
        vc[a, 0] = (jb + 1) % k  # g runs a → v: v follows a
    used = face >= 0
    refs = np.zeros((s, L, k, 3), dtype=np.int64)
    if used.any():
        refs[used] = cell_refs(ref, Q[used])
    cell = Q[np.arange(s), o, vc[:, o]] @ ref.to_cell
    ring = _ring_positions(ref, refs, used, vc, cell, o)
    return FanChart(face=face, vcorner=vc, q=Q, refs=refs, ring=ring, cell=cell)


def _ring_positions(ref: PatternReference, refs: np.ndarray, used: np.ndarray, vc: np.ndarray, cell: np.ndarray,
                    o: int) -> np.ndarray:
    """Unwrapped ring positions of every corner (OFF_RING off the ring)."""
    s, L, _k = refs.shape[:3]
    K = 2 * ref.N
    ring = ref.pleat_refs[None].repeat(s, 0).copy()  # (s, K, 3)
    ring[:, :, 1:] += cell[:, None, :]
    eq = (refs[:, :, :, None, :] == ring[:, None, None, :, :]).all(axis=4)  # (s, L, k, K)
    on = eq.any(axis=3) & used[:, :, None]
    j = np.where(on, np.argmax(eq, axis=3), -1)
    jv = np.take_along_axis(j, vc[:, :, None], axis=2)[:, :, 0]  # ring index of the point's own corner
    if np.any(used & (jv < 0)):
        raise PatternError(f"a face around a closed point does not touch its pleat ring ({ref.name}).")
    half = ref.N

    def near(x: np.ndarray, base: np.ndarray) -> np.ndarray:
        return base + np.mod(x - base + half, K) - half

    uv = np.zeros((s, L), dtype=np.int64)
    uv[:, o] = jv[:, o]
    for i in range(o + 1, L):
        uv[:, i] = np.where(used[:, i], near(jv[:, i], uv[:, i - 1]), uv[:, i - 1])
    if o == 1:
        uv[:, 0] = near(jv[:, 0], uv[:, 1])
    u = near(j, uv[:, :, None])
    return np.where(on, u, OFF_RING)
