"""Seams of a whole pattern: which fabric edges are sewn to which, as chains with their twins and transitions.

A surface that is not a disk is tiled across seams (cylinders, tori: translations only). The fabric is
then one piece of the planar tiling holding every underlay face and every pleat face once, chosen by an
*anchor* rule: a face is kept where the stitching line of its first vertex is the representative copy of
that line (one copy per line, the one located on the cut surface). Faces next to a seam reach over it into
*ghost* copies of lines, so a line near a seam may have fabric vertices on both sides of the piece; they are
the same physical point (``physical_key``) and are sewn by the line itself. The piece's boundary edges that
meet their twin (same two physical points, opposite direction) are the seams: sewing them closes the fabric
into the cylinder or the torus. Shared by the cut, open, optimize and preview stages and by the writers.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .whole import PatternTangram, replicate


@dataclass(frozen=True, eq=False)
class Seams:
    """The seams of a fabric piece.

    Attributes
    ----------
    pairs : (s, 2, 2) int64 — fabric edge ``(i, j)`` is sewn to ``(k, l)``: i to k, j to l
    rotation : (s,) float64 — rotation from the first edge to the second (0 for translations), radians
    chains : list of (c,) int64 — seam pairs in order along every seam chain (side 0 is the first edge of each
        pair, side 1 its twin)
    parts, part_line : the ghost parts of the stitching lines and their lines (:func:`stitch_parts`)
    """

    pairs: np.ndarray
    rotation: np.ndarray
    chains: list[np.ndarray]
    parts: list[np.ndarray] = field(default_factory=list)
    part_line: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def stitch_lines(self, pt: PatternTangram) -> list[np.ndarray]:
        """The stitching lines as the files list them: the lines, then the ghost parts (see
        :func:`stitch_parts`)."""
        return list(pt.lines) + list(self.parts)

    def vertex_mask(self, n: int) -> np.ndarray:
        """(n,) bool — fabric vertices on a seam."""
        m = np.zeros(n, dtype=bool)
        m[self.pairs.ravel()] = True
        return m

    def __len__(self) -> int:
        return len(self.pairs)

    def lengths(self, Y: np.ndarray) -> np.ndarray:
        """(s, 2) — lengths of both edges of every pair for fabric positions ``Y`` (n, 2)."""
        P = self.pairs
        return np.stack([np.linalg.norm(Y[P[:, k, 1]] - Y[P[:, k, 0]], axis=1) for k in (0, 1)], axis=1)

    def chain_lengths(self, Y: np.ndarray) -> np.ndarray:
        """(c, 2) — total length of both sides of every chain."""
        L = self.lengths(Y)
        return np.array([L[c].sum(axis=0) for c in self.chains]).reshape(-1, 2)

    def merge_pairs(self) -> np.ndarray:
        """(q, 2) int64 — fabric vertex pairs that are one point once the seams are sewn."""
        P = self.pairs
        if len(P) == 0:
            return np.zeros((0, 2), dtype=np.int64)
        m = np.concatenate([P[:, :, 0], P[:, :, 1]])
        return np.unique(m, axis=0)

    def as_json(self) -> list[dict[str, Any]]:
        """``seam_chains`` of ``pattern.json``: per chain side the seam-pair indices in order, its twin and
        the rotation of the transition in degrees."""
        out: list[dict[str, Any]] = []
        for c, ch in enumerate(self.chains):
            rot = float(np.rad2deg(self.rotation[ch[0]])) if len(ch) else 0.0
            out.append({"edges": ch.tolist(), "side": 0, "twin": 2 * c + 1, "rotation_deg": rot})
            out.append({"edges": ch.tolist(), "side": 1, "twin": 2 * c, "rotation_deg": -rot})
        return out


def physical_key(pt: PatternTangram, n_grid: int) -> np.ndarray:
    """(n,) int64 — the same for the fabric vertices that are one physical point (line, unit-grid vertex)."""
    return pt.vertex_line.astype(np.int64) * n_grid + pt.vertex_unit.astype(np.int64)


def _ghosts(keep: np.ndarray, g: np.ndarray, reach: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Line copies one seam translation away from a kept copy, in a band of ``reach`` cells around the kept
    cells. Returns (ghost copies (q, 3) as (a, b, l) relative to the kept array, their source (q, 3), pad)."""
    A, B, _ = keep.shape
    pad = int(np.abs(g).max(initial=0)) + reach + 1
    occ = keep.any(axis=2)
    big = np.zeros((A + 2 * pad, B + 2 * pad), dtype=bool)
    big[pad:pad + A, pad:pad + B] = occ
    band = big.copy()
    for da in range(-reach, reach + 1):  # dilation by a small square
        for db in range(-reach, reach + 1):
            band |= np.roll(np.roll(big, da, axis=0), db, axis=1)
    src = np.argwhere(keep)
    ghosts, sources = [], []
    for ga, gb in g:  # a handful of translations
        q = src + np.array([ga, gb, 0])
        ok = band[q[:, 0] + pad, q[:, 1] + pad]
        inside = (q[:, 0] >= 0) & (q[:, 0] < A) & (q[:, 1] >= 0) & (q[:, 1] < B)
        ok &= ~(inside & keep[np.clip(q[:, 0], 0, A - 1), np.clip(q[:, 1], 0, B - 1), q[:, 2]])
        ghosts.append(q[ok])
        sources.append(src[ok])
    if not ghosts:
        return np.zeros((0, 3), np.int64), np.zeros((0, 3), np.int64), pad
    G, S = np.concatenate(ghosts), np.concatenate(sources)
    _, first = np.unique(G, axis=0, return_index=True)
    return G[first], S[first], pad


def seamed_tangram(tg: Any, keep: np.ndarray, lattice_lo: np.ndarray, g: np.ndarray) -> PatternTangram:
    """The fabric piece of a pattern tiled across seams.

    Parameters
    ----------
    tg : Tangram of the periodic unit cell
    keep : (A, B, n_lines) bool — the representative copy of every line (one per class), at ``lattice_lo``
    g : (t, 2) int64 — the lattice translations that identify line copies across the seams

    Returns the PatternTangram whose lines are the representatives (in lattice order, as
    :func:`~smocknb.whole.replicate` numbers them) and whose vertices are those of the kept faces and lines;
    ``seams`` are left empty (see :func:`find_seams`).
    """
    A, B, NL = keep.shape
    reach = int(np.abs(tg.line_shift).max(initial=0)) + 2
    G, S, pad = _ghosts(keep, g, reach)
    K = np.zeros((A + 2 * pad, B + 2 * pad, NL), dtype=bool)
    K[pad:pad + A, pad:pad + B] = keep
    K[G[:, 0] + pad, G[:, 1] + pad, G[:, 2]] = True
    lo = np.asarray(lattice_lo, dtype=np.int64) - pad
    pt = replicate(tg, K, lo)
    # ext line -> representative line
    lc = pt.line_copy  # (l, a, b) absolute
    rel = np.stack([lc[:, 1] - lattice_lo[0], lc[:, 2] - lattice_lo[1], lc[:, 0]], axis=1)
    inside = (rel[:, 0] >= 0) & (rel[:, 0] < A) & (rel[:, 1] >= 0) & (rel[:, 1] < B)
    is_rep = np.zeros(len(lc), dtype=bool)
    is_rep[inside] = keep[rel[inside, 0], rel[inside, 1], rel[inside, 2]]
    rep_ids = np.flatnonzero(is_rep)
    rep_num = np.full(len(lc), -1, dtype=np.int64)
    rep_num[rep_ids] = np.arange(len(rep_ids))
    # lookup of representatives by relative copy, for the ghosts' sources
    lut = np.full((A, B, NL), -1, dtype=np.int64)
    lut[rel[rep_ids, 0], rel[rep_ids, 1], rel[rep_ids, 2]] = np.arange(len(rep_ids))
    gl = np.full((A + 2 * pad, B + 2 * pad, NL), -1, dtype=np.int64)
    gl[G[:, 0] + pad, G[:, 1] + pad, G[:, 2]] = lut[S[:, 0], S[:, 1], S[:, 2]]
    ghost = ~is_rep
    rep_num[ghost] = gl[rel[ghost, 0] + pad, rel[ghost, 1] + pad, rel[ghost, 2]]
    cls = rep_num[pt.vertex_line]
    in_rep = is_rep[pt.vertex_line]
    # anchor rule: a face is kept where the line of its first vertex is a representative
    tri = pt.underlay_triangles[in_rep[pt.underlay_triangles[:, 0]]] if len(pt.underlay_triangles) else \
        pt.underlay_triangles
    loops = pt.pleat_faces
    keep_loop = np.array([in_rep[lp[0]] for lp in loops], dtype=bool)
    area_loops = [pt.area_idx[a:b] for a, b in zip(pt.area_ptr[:-1], pt.area_ptr[1:], strict=True)]
    keep_area = [lp for lp in area_loops if in_rep[lp[0]]]
    n = len(pt.X_open)

    def edge_key(E: np.ndarray) -> np.ndarray:
        E = np.sort(E, axis=1)
        return E[:, 0] * n + E[:, 1]

    tri_e_all = edge_key(pt.underlay_triangles[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2))
    tri_e_kept = edge_key(tri[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2))

    kept_loops = [lp for lp, k in zip(loops, keep_loop, strict=True) if k]
    in_face = np.zeros(n, dtype=bool)
    for arr in (tri.ravel(), *kept_loops):
        in_face[arr] = True
    pkey = cls * len(tg.positions) + pt.vertex_unit

    def keep_edges(E: np.ndarray) -> np.ndarray:
        """Edges of kept triangles; an edge of no triangle (an edge between two lines) where the faces
        around both its ends are kept, else (at a rim) its anchored copy."""
        k = edge_key(E)
        on_kept = np.isin(k, tri_e_kept)
        free = ~np.isin(k, tri_e_all)
        near = free & in_face[E].all(axis=1)
        ck = np.sort(pkey[E], axis=1)
        ck = ck[:, 0] * (int(pkey.max()) + 1) + ck[:, 1]
        served = np.isin(ck, ck[near])
        return E[on_kept | near | (free & ~served & in_rep[E[:, 0]])]

    ue, re_ = keep_edges(pt.underlay_edges), keep_edges(pt.rigid_edges)
    trip = [np.stack([np.roll(lp, 1), lp, np.roll(lp, -1)], axis=1) for lp in kept_loops]
    tkey = (np.concatenate(trip) if trip else np.zeros((0, 3), np.int64)) @ np.array([n * n, n, 1])
    pa = pt.pleat_angles
    ok_a = np.isin(pa @ np.array([n * n, n, 1]), tkey) if len(pa) else np.zeros(0, dtype=bool)
    used = np.zeros(n, dtype=bool)
    for arr in (tri.ravel(), ue.ravel(), re_.ravel(), *kept_loops):
        used[arr] = True
    # a representative's point that no kept face or edge uses stays only if no other copy of it does (its
    # faces lie across a seam, on its ghost copies)
    uk, inv = np.unique(pkey, return_inverse=True)
    has_other = np.bincount(inv, weights=used, minlength=len(uk)) > 0
    covered = has_other[inv]
    used |= in_rep & ~covered
    # lines: per line the copy with the most points in the piece (its representative on ties), in stitching
    # order; the points of its other copies belong to the line (vertex_line) and are listed by
    # :func:`stitch_parts`
    seg = np.repeat(np.arange(len(lc)), np.diff(pt.line_ptr))
    ok = used[pt.line_idx]
    cnt_copy = np.bincount(seg[ok], minlength=len(lc)) + 0.5 * is_rep
    best = np.full(len(rep_ids), -1.0)
    np.maximum.at(best, rep_num, cnt_copy)
    cand = np.flatnonzero(cnt_copy >= best[rep_num])
    _, first = np.unique(rep_num[cand], return_index=True)
    chosen = np.zeros(len(lc), dtype=bool)
    chosen[cand[first]] = True
    mine = chosen[seg] & ok
    ordr = np.argsort(rep_num[seg[mine]], kind="stable")
    idx = pt.line_idx[mine][ordr]
    cnt = np.bincount(rep_num[seg[mine]], minlength=len(rep_ids))
    line_ptr = np.concatenate([[0], np.cumsum(cnt)]).astype(np.int64)

    def csr(lps: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        ptr = np.concatenate([[0], np.cumsum([len(x) for x in lps])]).astype(np.int64)
        return ptr, (np.concatenate(lps).astype(np.int64) if lps else np.zeros(0, dtype=np.int64))

    pleat_ptr, pleat_idx = csr(kept_loops)
    area_ptr, area_idx = csr(keep_area)
    piece = PatternTangram(
        X_open=pt.X_open, vertex_line=cls, line_copy=lc[rep_ids], line_ptr=line_ptr, line_idx=idx,
        underlay_edges=ue, rigid_edges=re_, underlay_triangles=tri, pleat_ptr=pleat_ptr, pleat_idx=pleat_idx,
        pleat_angles=pa[ok_a], pleat_rest=pt.pleat_rest[ok_a], vertex_unit=pt.vertex_unit, area_ptr=area_ptr,
        area_idx=area_idx, vertex_cell=pt.vertex_cell)
    return drop_seamed(piece, ~used)


def drop_seamed(pt: PatternTangram, drop: np.ndarray) -> PatternTangram:
    """:func:`~smocknb.stages.cut.drop_vertices` for a piece across seams: a line whose listed points all go
    goes with all its copies (its ghost parts would otherwise lose their line)."""
    from .stages.cut import drop_vertices

    drop = np.asarray(drop, dtype=bool).copy()
    left = np.bincount(pt.vertex_line[pt.line_idx][~drop[pt.line_idx]], minlength=pt.n_lines)
    drop |= left[pt.vertex_line] == 0
    return drop_vertices(pt, drop)


def clean_seamed(tg: Any, pt: PatternTangram) -> tuple[PatternTangram, int]:
    """:func:`~smocknb.stages.cut.clean_boundary` counting the rigid edges of a physical point over all its
    copies (a point on a seam has part of its edges on each side)."""
    (E, _S) = tg.rigid_edges
    full = np.bincount(E.ravel(), minlength=len(tg.positions))
    n_grid = len(tg.positions)
    removed = 0
    for _ in range(50):
        key = physical_key(pt, n_grid)
        uk, inv = np.unique(key, return_inverse=True)
        PE = np.sort(inv[pt.rigid_edges], axis=1)
        PE = np.unique(PE, axis=0) if len(PE) else PE.reshape(0, 2)
        deg = np.bincount(PE.ravel(), minlength=len(uk))[inv]
        fu = full[pt.vertex_unit]
        drop = ((deg == 0) & (fu > 0)) | ((deg == 1) & (fu >= 2))
        if not drop.any():
            break
        pt = drop_seamed(pt, drop)
        removed += len(np.unique(key[drop]))
    return pt, removed


def find_seams(pt: PatternTangram, n_grid: int) -> Seams:
    """The seams of a fabric piece: boundary edges of its faces that meet their twin."""
    n = len(pt.X_open)
    X = pt.X_open
    half = []
    T = pt.underlay_triangles
    if len(T):
        a, b, c = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
        neg = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]) < 0
        T = np.where(neg[:, None], T[:, ::-1], T)
        half.append(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2))
    for lp in pt.pleat_faces:  # pleat faces: a few per line
        P = X[lp]
        area = np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
        lp = lp if area > 0 else lp[::-1]
        half.append(np.stack([lp, np.roll(lp, -1)], axis=1))
    if not half:
        return Seams(np.zeros((0, 2, 2), np.int64), np.zeros(0), [])
    H = np.concatenate(half)
    H = H[H[:, 0] != H[:, 1]]
    und = np.sort(H, axis=1) @ np.array([n, 1])
    _, inv, cnt = np.unique(und, return_inverse=True, return_counts=True)
    Bd = H[cnt[inv] == 1]
    key = physical_key(pt, n_grid)
    kk = np.stack([key[Bd[:, 0]], key[Bd[:, 1]]], axis=1)
    lookup = {(int(p), int(q)): i for i, (p, q) in enumerate(kk)}
    pairs = []
    for i, (p, q) in enumerate(kk):  # boundary edges of the piece (its rim and its seams)
        j = lookup.get((int(q), int(p)))
        if j is None or j <= i:
            continue
        (a, b), (c, d) = Bd[i], Bd[j]
        pairs.append([[a, b], [d, c]])  # a to d (same point), b to c
    P = np.asarray(pairs, dtype=np.int64).reshape(-1, 2, 2)
    P, chains = _chains(P)
    return Seams(P, np.zeros(len(P)), chains)


def _swap(p: np.ndarray) -> np.ndarray:
    """The same seam pair written from its other side: ``[[a, b], [d, c]]`` -> ``[[c, d], [b, a]]``."""
    return np.array([[p[1, 1], p[1, 0]], [p[0, 1], p[0, 0]]], dtype=p.dtype)


def _chains(P: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Order seam pairs into chains: consecutive pairs share the end of side 0 and the end of side 1.

    A pair may be found from either side of its seam (which edge is side 0 follows the order in which the
    boundary edges were met), so each pair is tried in both forms and written in the form that continues
    its chain: one seam is one chain even where the piece's boundary turns a corner. Returns the pairs in
    those forms and the chains."""
    if len(P) == 0:
        return P, []
    forms = np.stack([P, np.stack([_swap(p) for p in P]) if len(P) else P])  # (2, s, 2, 2)
    start: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for f in range(2):
        for k in range(len(P)):  # seam pairs (a few hundred at most)
            start.setdefault((int(forms[f, k, 0, 0]), int(forms[f, k, 1, 0])), []).append((k, f))
    seen = np.zeros(len(P), dtype=bool)

    def walk(k: int, f: int) -> list[tuple[int, int]]:
        out = []
        cur: tuple[int, int] | None = (k, f)
        while cur is not None:
            seen[cur[0]] = True
            out.append(cur)
            q = forms[cur[1], cur[0]]
            nxt = [c for c in start.get((int(q[0, 1]), int(q[1, 1])), []) if not seen[c[0]]]
            cur = nxt[0] if nxt else None
        return out

    orders = []
    for k0 in range(len(P)):
        if seen[k0]:
            continue
        fwd = walk(k0, 0)
        seen[k0] = False  # the backward walk starts from the same pair, written from the other side
        back = walk(k0, 1)[1:]
        orders.append([(k, 1 - f) for k, f in reversed(back)] + fwd)
    orders = _splice_loops(orders, forms)
    Q = P.copy()
    chains = []
    for order in orders:
        for k, f in order:
            Q[k] = forms[f, k]
        chains.append(np.asarray([k for k, _ in order], dtype=np.int64))
    return Q, chains


def _splice_loops(orders: list[list[tuple[int, int]]], forms: np.ndarray) -> list[list[tuple[int, int]]]:
    """Insert every closed chain into the chain that passes its node (Hierholzer's splice).

    Where the piece's boundary passes a seam vertex twice — a pleat face or a small hole touching the seam
    there — the walk of :func:`_chains` can go straight on and leave the loop round it as a chain of its
    own. A loop starts and ends at one node (the same vertex on both sides), so it fits into any chain at a
    joint with that node: the chain goes round the loop and on, one seam curve in one chain. ``orders``
    hold (pair, form) per chain; a loop is tried in both directions (reversed: the other form, reversed)."""

    def start(o: list[tuple[int, int]]) -> tuple[int, int]:
        q = forms[o[0][1], o[0][0]]
        return int(q[0, 0]), int(q[1, 0])

    def end(o: list[tuple[int, int]]) -> tuple[int, int]:
        q = forms[o[-1][1], o[-1][0]]
        return int(q[0, 1]), int(q[1, 1])

    def rev(o: list[tuple[int, int]]) -> list[tuple[int, int]]:
        return [(k, 1 - f) for k, f in reversed(o)]

    out = [o for o in orders if o]
    changed = True
    while changed:  # a handful of chains
        changed = False
        for b, loop in enumerate(out):
            if start(loop) != end(loop):
                continue
            for cand in (loop, rev(loop)):
                x = start(cand)
                for a, host in enumerate(out):
                    if a == b:
                        continue
                    joints = [start(host)] + [end(host[:i + 1]) for i in range(len(host))]
                    if x in joints:
                        i = joints.index(x)
                        out[a] = host[:i] + cand + host[i:]
                        del out[b]
                        changed = True
                        break
                if changed:
                    break
            if changed:
                break
    return out


def with_seams(pt: PatternTangram, seams: Seams) -> PatternTangram:
    return replace(pt, seams=seams.pairs, seam_rotation=seams.rotation)


def vertex_closed_uv(pt: PatternTangram, X_line: np.ndarray, lattice: np.ndarray, line_shift: np.ndarray) -> np.ndarray:
    """(n, 2) — closed parameter position of every fabric vertex: its line's, moved by the seam translation
    between the line's representative and the copy the vertex belongs to. ``lattice`` rows: scaled periods."""
    own = pt.vertex_cell - line_shift[pt.vertex_unit]
    rep = pt.line_copy[pt.vertex_line, 1:]
    return X_line[pt.vertex_line] + (own - rep) @ lattice


def closed_area_surface(pt: PatternTangram, Y_line: np.ndarray, Xv: np.ndarray) -> float:
    """Area of the closed Tangram's faces on the surface: underlay triangles and complete pleat faces with their
    closed points ``Y_line`` (L, 3) per line, as the independent check measures it from ``pattern.json``.

    In the plane a face straddling a seam has corners in two charts, so its planar area depends on which copy
    is counted; on the surface every copy of a line is one point. A loop counts positive or negative (a hole)
    by its orientation in the closed parameter plane ``Xv`` (n, 2) per fabric vertex.
    """
    T = pt.underlay_triangles
    P = Y_line[pt.vertex_line[T]]
    area = 0.5 * float(np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum())
    for s, e in zip(pt.area_ptr[:-1], pt.area_ptr[1:], strict=True):  # complete pleat faces: a few hundred
        idx = pt.area_idx[s:e]
        Q = Y_line[pt.vertex_line[idx]]
        q = Xv[idx]
        sign = 1.0 if np.sum(q[:, 0] * np.roll(q[:, 1], -1) - np.roll(q[:, 0], -1) * q[:, 1]) >= 0 else -1.0
        area += sign * 0.5 * float(np.linalg.norm(np.cross(Q, np.roll(Q, -1, axis=0)).sum(axis=0)))
    return area


def stitch_parts(pt: PatternTangram, tg: Any) -> tuple[list[np.ndarray], np.ndarray]:
    """The ghost parts of the stitching lines: vertices of a line's copy on the far side of a seam, one part
    per (line, copy), in stitching order. Returns (parts, their lines (p,) int64). Every part is the same
    physical stitch as its line (the seams bring its points onto the line's), so the files list it as a line
    of its own with its line's closed point: no stitch spans the fabric across a seam."""
    listed = np.zeros(len(pt.X_open), dtype=bool)
    listed[pt.line_idx] = True
    g = np.flatnonzero(~listed)
    if len(g) == 0:
        return [], np.zeros(0, dtype=np.int64)
    own = pt.vertex_cell[g] - tg.line_shift[pt.vertex_unit[g]]
    pos = np.zeros(len(tg.positions), dtype=np.int64)
    for ids, _sh in tg.lines:  # unit lines: a few
        pos[ids] = np.arange(len(ids))
    key = np.stack([pt.vertex_line[g], own[:, 0], own[:, 1]], axis=1)
    uk, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    order = np.lexsort((pos[pt.vertex_unit[g]], inv))
    gs, inv_s = g[order], inv[order]
    cuts = np.flatnonzero(np.diff(inv_s)) + 1
    return list(np.split(gs, cuts)), uk[:, 0].astype(np.int64)


def unjoined_copies(pt: PatternTangram, seams: Seams, n_grid: int) -> np.ndarray:
    """(n,) bool — fabric vertices that the seams do not bring onto the listed copy of their point (copies
    that touch the rest of their point only through faces cropped at the rim)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(pt.X_open)
    M = seams.merge_pairs()
    G = coo_matrix((np.ones(len(M)), (M[:, 0], M[:, 1])), shape=(n, n)) if len(M) else coo_matrix((n, n))
    _, comp = connected_components(G, directed=False)
    key = physical_key(pt, n_grid)
    listed = np.zeros(n, dtype=bool)
    listed[pt.line_idx] = True
    uk, inv = np.unique(key, return_inverse=True)
    home = np.full(len(uk), -1, dtype=np.int64)
    home[inv[listed]] = comp[listed]
    # points with no listed copy: the component of their first copy
    first = np.full(len(uk), -1, dtype=np.int64)
    first[inv[::-1]] = comp[::-1]
    home = np.where(home >= 0, home, first)
    return comp != home[inv]
