"""The closed Tangram ``X^c`` on ``Y^c`` (Sec. 5.2.4, Deliver 1).

Every face of ``Y^c`` becomes an underlay face, every vertex a closed point (a stitching line), and around
every closed point sits the pleat face of its line, a ring of ``2m`` corners alternating between the line's
own corners and corners of neighbouring lines (``m = N`` sectors at a regular point, ``m ≠ N`` at a
singularity — the local rule of Fig. 12). Open vertices are face corners; the corners at one closed point
of two faces next to each other around it are one open vertex when the pattern says so (their references in
the fan chart agree).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import PatternError
from .charts import OFF_RING, FanChart, fan_chart
from .cut import Cone, CutYc
from .fans import Fans
from .reference import PatternReference


@dataclass(frozen=True, eq=False)
class ClosedTangram:
    """``X^c``: the open Tangram's combinatorics on ``Y^c``, closed.

    Attributes
    ----------
    slot_vertex : (q·k,) int64 — open vertex of every face corner (slot ``k·f + i``)
    line : (n_open,) int64 — closed point (``Y^c`` vertex) of every open vertex
    underlay : (q, k) int64 — underlay faces over open vertices (the faces of ``Y^c``)
    pleats : tuple of (2m,) int64 — pleat faces over open vertices, counter-clockwise, from an own corner
    pleat_line : (p,) int64 — the closed point of every pleat face
    pleat_slots : tuple of (2m,) int64 — the slot each pleat corner was read from
    open_lines : (r,) int64 — closed points on the rim of ``Y^c`` whose pleat is incomplete (left out)
    cones : list[Cone]
    """

    slot_vertex: np.ndarray
    line: np.ndarray
    underlay: np.ndarray
    pleats: tuple[np.ndarray, ...]
    pleat_line: np.ndarray
    pleat_slots: tuple[np.ndarray, ...]
    open_lines: np.ndarray
    cones: list[Cone]

    @property
    def n_vertices(self) -> int:
        return len(self.line)

    def stitching_lines(self) -> list[np.ndarray]:
        """Open vertices of every closed point (index = ``Y^c`` vertex)."""
        o = np.argsort(self.line, kind="stable")
        cuts = np.searchsorted(self.line[o], np.arange(int(self.line.max(initial=-1)) + 2))
        return [o[cuts[i]:cuts[i + 1]] for i in range(len(cuts) - 1)]

    def faces(self) -> list[np.ndarray]:
        return [*self.underlay, *self.pleats]

    def sides(self) -> np.ndarray:
        """(s, 2) int64 — every directed face side ``(a, b)`` of the underlay and pleat faces."""
        return polygon_sides(self.faces())

    def euler_characteristic(self) -> int:
        S = self.sides()
        E = np.unique(np.sort(S, axis=1), axis=0)
        return self.n_vertices - len(E) + len(self.underlay) + len(self.pleats)


def polygon_sides(faces: list[np.ndarray]) -> np.ndarray:
    """(s, 2) int64 — directed sides of polygons (consecutive corners, distinct)."""
    if not faces:
        return np.zeros((0, 2), dtype=np.int64)
    a = np.concatenate([np.asarray(f) for f in faces])
    b = np.concatenate([np.roll(np.asarray(f), -1) for f in faces])
    return np.stack([a, b], axis=1).astype(np.int64)


def polygon_euler_characteristic(faces: list[np.ndarray]) -> int:
    """V − E + F of a set of polygons, counting only the vertices they use."""
    S = polygon_sides(faces)
    E = np.unique(np.sort(S, axis=1), axis=0)
    return len(np.unique(S[:, 0])) - len(E) + len(faces)


def closed_fan_charts(cut: CutYc, ref: PatternReference) -> tuple[FanChart, np.ndarray]:
    """Fan charts of every fan of ``Y^c`` from its first face's disk placement, one face past the end."""
    fans = cut.fans
    first = fans.he[fans.ptr[:-1]]
    k = cut.he.k
    length = fans.size + fans.cycle.astype(np.int64)  # a cycle comes back to its first face
    return fan_chart(cut.he, ref, first, length, cut.q[first // k]), length


def closed_tangram(cut: CutYc, ref: PatternReference) -> ClosedTangram:
    """Build ``X^c`` from the cut ``Y^c`` (its disk layout seeds the charts) and the pattern's cell rule."""
    he, fans = cut.he, cut.fans
    k = he.k
    nslot = len(cut.F) * k
    ch, _ = closed_fan_charts(cut, ref)
    # merge the closed point's corners of consecutive faces whose references agree
    rows, cols = [], []
    for i in range(ch.face.shape[1] - 1):
        ok = (ch.face[:, i] >= 0) & (ch.face[:, i + 1] >= 0)
        a = np.flatnonzero(ok)
        ra = ch.refs[a, i, ch.vcorner[a, i]]
        rb = ch.refs[a, i + 1, ch.vcorner[a, i + 1]]
        same = (ra == rb).all(axis=1)
        a = a[same]
        rows.append(ch.face[a, i] * k + ch.vcorner[a, i])
        cols.append(ch.face[a, i + 1] * k + ch.vcorner[a, i + 1])
    r = np.concatenate(rows) if rows else np.zeros(0, np.int64)
    c = np.concatenate(cols) if cols else np.zeros(0, np.int64)
    G = sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(nslot, nslot))
    _, lab = connected_components(G, directed=False)
    _, first, slot_vertex = np.unique(lab, return_index=True, return_inverse=True)
    slot_vertex = slot_vertex.ravel().astype(np.int64)
    line = cut.F.ravel()[first].astype(np.int64)
    pslots, plines = _rings(ch, fans, ref, k)
    pleats = tuple(slot_vertex[x] for x in pslots)
    return ClosedTangram(slot_vertex=slot_vertex, line=line, underlay=slot_vertex.reshape(-1, k),
                         pleats=pleats, pleat_line=plines, pleat_slots=pslots,
                         open_lines=np.unique(fans.vertex[~fans.cycle]), cones=cut.cones)


def _rings(ch: FanChart, fans: Fans, ref: PatternReference, k: int) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Pleat rings of all closed fans at once: (slots of every ring, from a stitched corner), closed points."""
    js = np.flatnonzero(fans.cycle)
    size = fans.size[js]
    wrap = 2 * ref.sectors(size)
    L = ch.face.shape[1]
    inside = np.arange(L)[None, :] < size[:, None]  # the fan's own placements (not the return to the start)
    u = ch.ring[js]  # (r, L, k)
    u0 = ch.ring[js, 0, ch.vcorner[js, 0]]
    on = (u != OFF_RING) & inside[:, :, None]
    um = np.mod(u - u0[:, None, None], wrap[:, None, None])
    slot = ch.face[js][:, :, None] * k + np.arange(k)[None, None, :]
    fan = np.broadcast_to(np.arange(len(js))[:, None, None], u.shape)
    fan, um, slot = fan[on], um[on], slot[on]
    o = np.lexsort((slot, um, fan))
    fan, um, slot = fan[o], um[o], slot[o]
    first = np.r_[True, (fan[1:] != fan[:-1]) | (um[1:] != um[:-1])]
    fan, um, slot = fan[first], um[first], slot[first]
    cnt = np.bincount(fan, minlength=len(js))
    bad = np.flatnonzero(cnt != wrap)
    if len(bad):
        b = int(bad[0])
        raise PatternError(f"the pleat face at closed point {int(fans.vertex[js[b]])} has {int(cnt[b])} corners, not "
                           f"{int(wrap[b])} ({ref.name}).")
    return tuple(np.split(slot, np.cumsum(cnt)[:-1])), fans.vertex[js].astype(np.int64)
