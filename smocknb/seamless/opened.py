"""The open Tangram ``X^o`` in the plane, with half pleat faces along the seams (Sec. 5.2.4, Fig. 13).

The cut ``Y^c`` is laid out on the lattice as one disk; the pattern's open vertices of its cells are placed
where the periodic pattern has them. A closed point away from the cut keeps its whole pleat face. A closed
point on the cut has one fan per side; each gets a *half pleat face*: the run of its pleat ring that the
side's faces hold, closed through the pleat's centre (a new vertex on the seam) and, where the ring's side
that the cut crosses joins corners of the two sides, through that side's midpoint (a new vertex shared with
the neighbouring closed point's half). Sewing twin seam vertices together rebuilds every pleat face of
``X^c``; at a singularity the halves span ``θ = 2π m/N`` around the centre, leaving a gap of
``2π·index`` (Fig. 13).

Seams are stored as ordered chains ``C`` (left side) and ``C′`` (right side) of fabric edges, twin edge by
twin edge, with the chain's rotation and, at a singular end, the cone vertex and its angle ``θ_j``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import PatternError
from .charts import OFF_RING, cell_refs, fan_chart
from .closed import ClosedTangram, polygon_sides
from .cut import CutYc
from .reference import PatternReference


@dataclass(frozen=True, eq=False)
class HalfPleat:
    """One side's part of a pleat face split by the cut.

    Attributes
    ----------
    line : int — the closed point
    polygon : (p,) int64 — fabric vertices, counter-clockwise, ending with the centre
    corners : (r,) int64 — the ring corners it holds, as ``X^c`` open vertices, in ring order
    start_twin, end_twin : bool — the run starts (ends) at a corner split by the cut (no midpoint added)
    start_he, end_he : int — the cut half-edges at its start (``v → a``) and end (``z → v``)
    """

    line: int
    polygon: np.ndarray
    corners: np.ndarray
    start_twin: bool
    end_twin: bool
    start_he: int
    end_he: int

    @property
    def centre(self) -> int:
        return int(self.polygon[-1])


@dataclass(frozen=True, eq=False)
class SeamPair:
    """A seam: chain ``C`` on the left of the cut and its twin ``C′`` on the right.

    ``C[i]`` is sewn to ``C′[i]`` (first vertex to first vertex). ``rotation`` is the chain's turn in units of
    ``2π/N``; ``cone_start`` / ``cone_end`` name the singular closed point at an end (−1: none) and
    ``theta_start`` / ``theta_end`` its cone angle (Eq. 4c).
    """

    C: np.ndarray  # (L, 2) int64
    C_twin: np.ndarray  # (L, 2) int64
    rotation: int
    yc_vertices: np.ndarray
    cone_start: int = -1
    cone_end: int = -1
    theta_start: float = 0.0
    theta_end: float = 0.0


@dataclass(frozen=True, eq=False)
class OpenTangram:
    """``X^o``: fabric vertices in the plane, underlay faces, whole and half pleat faces, seams.

    Attributes
    ----------
    X : (n, 2) float64 — open positions (pattern units)
    line : (n,) int64 — closed point of every vertex (centres and midpoints: the closed point of their pleat /
        −1 for midpoints)
    to_closed : (n,) int64 — the ``X^c`` vertex of every slot vertex, −1 for the new seam vertices
    kind : (n,) int8 — 0 slot vertex, 1 pleat centre, 2 side midpoint
    sewn : (n,) int64 — identity after sewing the seams (twins share it)
    underlay : (q, k) int64 ; pleats : whole pleat faces ; pleat_line : (p,) ; halves : list[HalfPleat]
    seams : list[SeamPair]
    lost_seam_edges : int — fabric seam edges not made because both ends of their cut edge are rim points
        of ``Y^c`` (no pleat on either side to split: nothing to sew there)
    """

    X: np.ndarray
    line: np.ndarray
    to_closed: np.ndarray
    kind: np.ndarray
    sewn: np.ndarray
    underlay: np.ndarray
    pleats: tuple[np.ndarray, ...]
    pleat_line: np.ndarray
    halves: list[HalfPleat]
    seams: list[SeamPair]
    lost_seam_edges: int = 0
    warnings: tuple[str, ...] = field(default=())

    def faces(self) -> list[np.ndarray]:
        return [*self.underlay, *self.pleats, *(h.polygon for h in self.halves)]

    def euler_characteristic(self) -> int:
        S = polygon_sides(self.faces())
        E = np.unique(np.sort(S, axis=1), axis=0)
        return len(self.X) - len(E) + len(self.underlay) + len(self.pleats) + len(self.halves)

    def centre_angle(self, h: HalfPleat) -> float:
        """Angle (radians) the half pleat sweeps around its centre, counter-clockwise, unwrapped."""
        P = self.X[h.polygon]
        d = P[:-1] - P[-1]
        a, b = d[:-1], d[1:]
        return float(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.einsum("ij,ij->i", a, b)).sum())

    def seam_edges(self) -> np.ndarray:
        """(s, 2, 2) int64 — every twin pair of fabric edges ``[[i, j], [k, l]]`` (pattern.json ``seams``)."""
        if not self.seams:
            return np.zeros((0, 2, 2), dtype=np.int64)
        return np.concatenate([np.stack([s.C, s.C_twin], axis=1) for s in self.seams])


def open_tangram(cut: CutYc, ref: PatternReference, xc: ClosedTangram) -> OpenTangram:
    """Lay ``X^c`` open along the cut of ``Y^c``: ``X^o`` with its half pleat faces and seams."""
    he = cut.he
    k = he.k
    nslot = len(cut.F) * k
    refs = cell_refs(ref, cut.q).reshape(-1, 3)  # (slots, 3) in the disk's chart
    df = cut.disk_fans()
    fan_of = df.fan_of_he()
    nxt_in_fan = np.r_[df.he[1:], -1]
    same_fan = np.r_[fan_of[1:] == fan_of[:-1], False]
    a = df.he[same_fan]
    b = nxt_in_fan[same_fan]
    cyc = np.flatnonzero(df.cycle)  # a closed fan also joins its last face to its first
    a = np.r_[a, df.he[df.ptr[cyc + 1] - 1]]
    b = np.r_[b, df.he[df.ptr[cyc]]]
    ok = (refs[a] == refs[b]).all(axis=1)  # the closed point's corners of consecutive faces (slot = he)
    G = sp.coo_matrix((np.ones(int(ok.sum())), (a[ok], b[ok])), shape=(nslot, nslot))
    _, lab = connected_components(G, directed=False)
    _, first, slot_o = np.unique(lab, return_index=True, return_inverse=True)
    slot_o = slot_o.ravel().astype(np.int64)
    n0 = len(first)
    X = [ref.lift(refs[first])]
    line = [cut.F.ravel()[first]]
    to_closed = [xc.slot_vertex[first]]
    kind = [np.zeros(n0, dtype=np.int8)]
    # whole pleat faces: closed points whose disk fan is their whole (uncut) fan
    full = cut.fans
    uncut = np.zeros(len(he.twin), dtype=bool)  # outgoing half-edges of closed fans the cut leaves whole
    uncut[df.he[np.isin(df.fan_of_he(), np.flatnonzero(df.cycle))]] = True
    lens = np.array([len(r) for r in xc.pleat_slots], dtype=np.int64)
    ring_all = np.concatenate(xc.pleat_slots) if len(lens) else np.zeros(0, dtype=np.int64)
    pid = np.repeat(np.arange(len(lens)), lens)
    own = xc.line[xc.slot_vertex[ring_all]] == xc.pleat_line[pid]  # the ring's own corners are slots at v
    whole = np.bincount(pid[own & ~uncut[ring_all]], minlength=len(lens)) == 0
    keep = whole[pid]
    pleats = tuple(np.split(slot_o[ring_all[keep]], np.cumsum(lens[whole])[:-1])) if whole.any() else ()
    plines = xc.pleat_line[whole]
    # half pleat faces: sub-fans (disk fans that are not cycles) of closed points whose Y^c fan is a cycle
    full_of = np.full(len(he.twin), -1, dtype=np.int64)
    full_of[full.he] = full.fan_of_he()
    sub = np.flatnonzero(~df.cycle)
    sub = sub[full.cycle[full_of[df.he[df.ptr[sub]]]]]
    halves: list[HalfPleat] = []
    next_id = n0
    mids: dict[tuple[int, int, int], int] = {}
    extra_X: list[np.ndarray] = []
    extra_line: list[int] = []
    extra_kind: list[int] = []
    if len(sub):
        start = df.he[df.ptr[sub]]
        size = df.size[sub]
        last = df.he[df.ptr[sub + 1] - 1]
        ch = fan_chart(he, ref, start, size + 1, cut.q[start // k], back=True)
        for r, j in enumerate(sub):
            n = int(size[r])
            u = ch.ring[r, 1:n + 1].ravel()
            slots = (np.repeat(ch.face[r, 1:n + 1], k) * k + np.tile(np.arange(k), n))
            on = u != OFF_RING
            u, slots = u[on], slots[on]
            o = np.lexsort((slots, u))
            u, slots = u[o], slots[o]
            keep = np.r_[True, u[1:] != u[:-1]]
            u, slots = u[keep], slots[keep]
            if len(u) == 0 or np.any(np.diff(u) != 1):
                raise PatternError(f"the pleat ring at closed point {int(df.vertex[j])} is not contiguous on one side "
                                   f"of the cut ({ref.name}).")
            lo, hi = int(u[0]), int(u[-1])
            centre_pos = ref.pleat_centre + ch.cell[r].astype(np.float64) @ ref.periods
            ends: list[int | None] = []
            for side, (pl, want_same, want_next) in enumerate(((0, lo, lo - 1), (n + 1, hi, hi + 1))):
                ru = ch.ring[r, pl]
                if ch.face[r, pl] < 0:
                    raise PatternError("a cut closed point has no face across its cut edge.")
                if np.any(ru == want_same):
                    ends.append(None)  # the run ends at a corner split by the cut: the corner is the seam vertex
                    continue
                hit = np.flatnonzero(ru == want_next)
                if len(hit) == 0:
                    raise PatternError(f"the cut at closed point {int(df.vertex[j])} crosses no side of its pleat "
                                       f"ring ({ref.name}).")
                far_slot = int(ch.face[r, pl]) * k + int(hit[0])
                own_slot = int(slots[0] if side == 0 else slots[-1])
                far_pos = ref.lift(ch.refs[r, pl, hit[0]])[0]
                own_pos = X[0][slot_o[own_slot]]
                ca, cb = int(xc.slot_vertex[far_slot]), int(xc.slot_vertex[own_slot])
                key = (min(ca, cb), max(ca, cb), int(slot_o[own_slot]))
                if key not in mids:
                    mids[key] = next_id
                    next_id += 1
                    extra_X.append(0.5 * (far_pos + own_pos))
                    extra_line.append(-1)
                    extra_kind.append(2)
                ends.append(mids[key])
            body = slot_o[slots].tolist()
            poly = [e for e in ends[:1] if e is not None] + body + [e for e in ends[1:] if e is not None]
            cid = next_id
            next_id += 1
            extra_X.append(centre_pos)
            extra_line.append(int(df.vertex[j]))
            extra_kind.append(1)
            halves.append(HalfPleat(line=int(df.vertex[j]), polygon=np.array(poly + [cid], dtype=np.int64),
                                    corners=xc.slot_vertex[slots], start_twin=ends[0] is None,
                                    end_twin=ends[1] is None, start_he=int(start[r]), end_he=int(he.prev(last[r]))))
    if extra_X:
        X.append(np.array(extra_X))
        line.append(np.array(extra_line, dtype=np.int64))
        to_closed.append(np.full(len(extra_X), -1, dtype=np.int64))
        kind.append(np.array(extra_kind, dtype=np.int8))
    Xa = np.concatenate(X)
    kinds = np.concatenate(kind)
    seams, lost = _seams(cut, halves, xc)
    sewn = _sewn(np.concatenate(to_closed), kinds, np.concatenate(line), mids, xc.n_vertices, len(Xa))
    return OpenTangram(X=Xa, line=np.concatenate(line), to_closed=np.concatenate(to_closed), kind=kinds, sewn=sewn,
                       underlay=slot_o.reshape(-1, k), pleats=pleats, pleat_line=plines.astype(np.int64),
                       halves=halves, seams=seams, lost_seam_edges=lost)


def _sewn(to_closed: np.ndarray, kind: np.ndarray, line: np.ndarray, mids: dict[tuple[int, int, int], int],
          nc: int, n: int) -> np.ndarray:
    """Identity of every fabric vertex once the seams are sewn (twins share one)."""
    sewn = np.where(kind == 0, to_closed, -1).astype(np.int64)
    centre = kind == 1
    sewn[centre] = nc + line[centre]
    base = nc + int(line.max(initial=0)) + 1
    sides: dict[tuple[int, int], int] = {}
    for (a, b, _), vid in mids.items():
        sewn[vid] = sides.setdefault((a, b), base + len(sides))
    return sewn


def _seams(cut: CutYc, halves: list[HalfPleat], xc: ClosedTangram) -> tuple[list[SeamPair], int]:
    """Twin fabric chains along every cut chain of ``Y^c``."""
    he = cut.he
    by_start = {h.start_he: h for h in halves}
    by_end = {h.end_he: h for h in halves}
    cone_theta = {c.vertex: c.theta for c in cut.cones}
    out: list[SeamPair] = []
    lost = 0
    for chn in cut.chains:
        C: list[tuple[int, int]] = []
        Ct: list[tuple[int, int]] = []
        for e, fw in zip(chn.edges, chn.forward, strict=True):
            h0 = int(cut.edge_h[e])
            hL = h0 if fw else int(he.twin[h0])  # a → b along the chain, the left face holds it
            hR = int(he.twin[hL])
            for hh, store in ((hL, C), (hR, Ct)):
                # the half pleat at a starting at this cut edge, the one at b ending at it
                at_a = by_start.get(hh) if hh == hL else by_end.get(hh)
                at_b = by_end.get(hh) if hh == hL else by_start.get(hh)
                xa = _seam_vertex(at_a, start=hh == hL)
                xb = _seam_vertex(at_b, start=hh != hL)
                if xa is not None and xb is not None and xa != xb:
                    raise PatternError("the two closed points of a cut edge disagree on where the seam crosses it.")
                x = xa if xa is not None else xb
                if x is None:
                    lost += 2
                    continue
                if at_a is not None:
                    store.append((at_a.centre, x))
                if at_b is not None:
                    store.append((x, at_b.centre))
        if len(C) != len(Ct):
            raise PatternError("the two sides of a seam have different numbers of fabric edges.")
        va, vb = int(chn.vertices[0]), int(chn.vertices[-1])
        out.append(SeamPair(C=np.array(C, dtype=np.int64).reshape(-1, 2),
                            C_twin=np.array(Ct, dtype=np.int64).reshape(-1, 2), rotation=int(chn.k),
                            yc_vertices=chn.vertices, cone_start=va if va in cone_theta else -1,
                            cone_end=vb if vb in cone_theta else -1, theta_start=cone_theta.get(va, 0.0),
                            theta_end=cone_theta.get(vb, 0.0)))
    return out, lost


def _seam_vertex(h: HalfPleat | None, start: bool) -> int | None:
    """The seam vertex of a half pleat at its start or end (a midpoint or the split corner)."""
    if h is None:
        return None
    return int(h.polygon[0] if start else h.polygon[-2])
