"""Validity of a flat fabric layout: overlapping underlay faces, crossing stitching lines, flipped faces.

A smocking pattern is drawn on *one* sheet of fabric, so its underlay faces must not cover the same fabric
twice, no stitching line may cross another one or an underlay edge, and no underlay face may be mirrored.
All checks are vectorised: candidate pairs come from KD-trees over face centroids / segment midpoints,
then exact tests run on the arrays of pairs (triangle–triangle clipping, segment orientation tests).

:func:`check_pattern` is an independent checker of a written ``pattern.json`` (and, optionally, the target
mesh): it recomputes E_shape (Eq. 2), the distance of the closed points to the surface, the coverage, and
the three validity counts from the file alone.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .geometry.barrier import drift_bound, median, point_segment_distance, rigidly_onto, row_norms
from .geometry.meshops import signed_areas_2d
from .geometry.ordering import stable_argsort

MAX_POLY = 9  # a triangle clipped by three half-planes has at most 6 corners; slack for ties


signed_areas = signed_areas_2d  # (t,) signed areas of 2D triangles, positive counter-clockwise


def _near_pairs(P: np.ndarray, r: np.ndarray, Q: np.ndarray | None = None, s: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) of discs (centre P_i, radius r_i) and (Q_j, s_j) that may intersect (i < j when Q is
    None). Discs are found with one KD-tree query at the largest radius sum, then filtered exactly."""
    if len(P) == 0 or (Q is not None and len(Q) == 0):
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    tp = cKDTree(P)
    if Q is None:
        R = 2 * float(r.max())
        pairs = tp.query_pairs(R, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        ok = np.linalg.norm(P.take(i, axis=0) - P.take(j, axis=0), axis=1) <= r[i] + r[j]
        return i[ok].astype(np.int64), j[ok].astype(np.int64)
    assert s is not None
    R = float(r.max() + s.max())
    sd = tp.sparse_distance_matrix(cKDTree(Q), R, output_type="ndarray")
    i, j = sd["i"].astype(np.int64), sd["j"].astype(np.int64)
    ok = sd["v"] <= r[i] + s[j]
    return i[ok], j[ok]


def _bounding_discs(Y: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    YS = Y.take(S, axis=0)  # (the rows gathered by ``take``: the same values as ``Y[S]``, several times faster)
    C = YS.mean(axis=1)
    r = np.linalg.norm(YS - C[:, None], axis=2).max(axis=1)
    return C, r * (1 + 1e-9) + 1e-300


def _clip_area(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(k,) — area of A_k ∩ B_k for triangles A, B (k, 3, 2); B counter-clockwise (Sutherland–Hodgman)."""
    k = len(A)
    poly = np.zeros((k, MAX_POLY, 2))
    poly[:, :3] = A
    cnt = np.full(k, 3)
    rows = np.arange(k)
    for e in range(3):
        p0, p1 = B[:, e], B[:, (e + 1) % 3]
        n = np.stack([p0[:, 1] - p1[:, 1], p1[:, 0] - p0[:, 0]], axis=1)  # inward normal (left of p0→p1)
        out = np.zeros((k, 2 * MAX_POLY, 2))
        emit = np.zeros((k, 2 * MAX_POLY), dtype=bool)
        # corners beyond the most any polygon has emit nothing: 3, 4 and 5 passes instead of MAX_POLY each
        for i in range(int(cnt.max(initial=0))):
            valid = i < cnt
            cur = poly[:, i]
            nxt = poly[rows, np.where(cnt > 0, (i + 1) % np.maximum(cnt, 1), 0)]
            dc = np.sum((cur - p0) * n, axis=1)
            dn = np.sum((nxt - p0) * n, axis=1)
            cin, nin = dc >= 0, dn >= 0
            out[:, 2 * i] = cur
            emit[:, 2 * i] = valid & cin
            t = dc / np.where(dc == dn, 1.0, dc - dn)
            out[:, 2 * i + 1] = cur + t[:, None] * (nxt - cur)
            emit[:, 2 * i + 1] = valid & (cin != nin)
        pos = np.cumsum(emit, axis=1) - 1
        cnt = emit.sum(axis=1)
        # keep at most MAX_POLY corners (more only arise from exact ties, of no area)
        keep = emit & (pos < MAX_POLY)
        cnt = np.minimum(cnt, MAX_POLY)
        poly = np.zeros((k, MAX_POLY, 2))
        r_, c_ = np.nonzero(keep)
        poly[r_, pos[r_, c_]] = out[r_, c_]
    # shoelace over the first cnt corners
    idx = np.arange(MAX_POLY)
    succ = np.asarray((idx[None] + 1) * (idx[None] + 1 < cnt[:, None]), dtype=np.intp)  # wraps to corner 0
    x, y = poly[..., 0], poly[..., 1]
    xn = np.take_along_axis(x, succ, axis=1)
    yn = np.take_along_axis(y, succ, axis=1)
    term = np.where(idx[None] < cnt[:, None], x * yn - xn * y, 0.0)
    return 0.5 * np.abs(term.sum(axis=1)) * (cnt >= 3)


def _separated(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(k,) mask: triangles A_k and B_k (k, 3, 2) have disjoint interiors — the projections of the two on the
    normal of one of their six edges do not overlap (they may touch)."""
    out = np.zeros(len(A), dtype=bool)
    for P in (A, B):
        for e in range(3):
            d = P[:, (e + 1) % 3] - P[:, e]
            nx, ny = -d[:, 1], d[:, 0]
            pa = A[:, :, 0] * nx[:, None] + A[:, :, 1] * ny[:, None]
            pb = B[:, :, 0] * nx[:, None] + B[:, :, 1] * ny[:, None]
            out |= (pa.max(axis=1) <= pb.min(axis=1)) | (pb.max(axis=1) <= pa.min(axis=1))
    return out


def overlap_area(Y: np.ndarray, T: np.ndarray) -> float:
    """Fabric area covered by two (or more) underlay triangles: the sum over pairs of their intersection.

    Parameters
    ----------
    Y : (n, 2) float64 ; T : (t, 3) int64
    """
    if len(T) < 2:
        return 0.0
    C, r = _bounding_discs(Y, T)
    i, j = _near_pairs(C, r)
    if len(i) == 0:
        return 0.0
    A, B = Y.take(T[i], axis=0), Y.take(T[j], axis=0)
    # only pairs that no edge direction separates can share area (the separating-axis test, exact for two
    # triangles): in a valid fabric that drops nearly all pairs of neighbours before the clipping
    cut = ~_separated(A, B)
    # neighbours across an edge whose third corners lie on either side of it share no area either (the line of
    # the edge separates them), but the separating-axis test misses them whenever rounding projects the shared
    # corners a hair apart
    cut[cut] = ~_edge_neighbours_apart(Y, T[i[cut]], T[j[cut]])
    A, B, j = A[cut], B[cut], j[cut]
    if len(j) == 0:
        return 0.0
    sa = signed_areas(Y, T[j])
    B = np.where((sa < 0)[:, None, None], B[:, ::-1], B)
    area = _clip_area(A, B)
    tol = 1e-9 * float(np.median(np.abs(signed_areas(Y, T))))
    return float(area[area > tol].sum())


def _edge_neighbours_apart(Y: np.ndarray, Ta: np.ndarray, Tb: np.ndarray) -> np.ndarray:
    """(k,) mask: triangles Ta_k and Tb_k (k, 3) of ``Y`` share exactly two corners, and their third corners lie
    strictly on either side of the line through them."""
    eq = Ta[:, :, None] == Tb[:, None, :]
    in_a, in_b = eq.any(axis=2), eq.any(axis=1)
    two = in_a.sum(axis=1) == 2
    if not two.any():
        return two
    rows = np.flatnonzero(two)
    ia = np.argsort(~in_a[rows], axis=1, kind="stable")  # the two shared corners of Ta first, then its third
    ta = Ta[rows[:, None], ia]
    tb = Tb[rows, np.argmin(in_b[rows], axis=1)]  # Tb's corner not in Ta
    u, v = Y.take(ta[:, 0], axis=0), Y.take(ta[:, 1], axis=0)
    apart = np.zeros(len(Ta), dtype=bool)
    apart[rows] = _orient(u, v, Y.take(ta[:, 2], axis=0)) * _orient(u, v, Y.take(tb, axis=0)) < 0
    return apart


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _crossing(Y: np.ndarray, S1: np.ndarray, S2: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Mask over candidate pairs: segment S1[i] properly crosses S2[j] (no shared endpoint)."""
    a, b, c, d = (S1[i, 0], S1[i, 1], S2[j, 0], S2[j, 1])
    shared = (a == c) | (a == d) | (b == c) | (b == d)
    pa, pb, pc, pd = Y[a], Y[b], Y[c], Y[d]
    o1, o2 = _orient(pa, pb, pc), _orient(pa, pb, pd)
    o3, o4 = _orient(pc, pd, pa), _orient(pc, pd, pb)
    return ~shared & (o1 * o2 < 0) & (o3 * o4 < 0)


def segment_distance(Y: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,) distances between 2D segments ``a`` (k, 2) and ``b`` (k, 2) (vertex ids into ``Y`` (n, 2)); 0
    where they cross."""
    P = [Y[a[:, 0]], Y[a[:, 1]], Y[b[:, 0]], Y[b[:, 1]]]
    d = np.minimum.reduce([point_segment_distance(P[0], P[2], P[3])[0], point_segment_distance(P[1], P[2], P[3])[0],
                           point_segment_distance(P[2], P[0], P[1])[0], point_segment_distance(P[3], P[0], P[1])[0]])
    o1, o2 = _orient(P[0], P[1], P[2]), _orient(P[0], P[1], P[3])
    o3, o4 = _orient(P[2], P[3], P[0]), _orient(P[2], P[3], P[1])
    return np.where((o1 * o2 < 0) & (o3 * o4 < 0), 0.0, d)


def _point_segment_sq(P: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(k,) squared distances of points P to segments AB (all (k, 2))."""
    abx, aby = B[:, 0] - A[:, 0], B[:, 1] - A[:, 1]
    apx, apy = P[:, 0] - A[:, 0], P[:, 1] - A[:, 1]
    t = np.clip((apx * abx + apy * aby) / np.maximum(abx * abx + aby * aby, 1e-300), 0.0, 1.0)
    wx, wy = apx - t * abx, apy - t * aby
    return wx * wx + wy * wy


def _point_segment_sq_xy(px: np.ndarray, py: np.ndarray, ax: np.ndarray, ay: np.ndarray, bx: np.ndarray,
                         by: np.ndarray) -> np.ndarray:
    """:func:`_point_segment_sq` on contiguous coordinate columns (k,) each: the same arithmetic."""
    abx, aby = bx - ax, by - ay
    apx, apy = px - ax, py - ay
    t = np.clip((apx * abx + apy * aby) / np.maximum(abx * abx + aby * aby, 1e-300), 0.0, 1.0)
    wx, wy = apx - t * abx, apy - t * aby
    return wx * wx + wy * wy


def _segments_within(Y: np.ndarray, a: np.ndarray, b: np.ndarray, m: float) -> np.ndarray:
    """(k,) mask: 2D segments ``a`` (k, 2) and ``b`` (k, 2) (vertex ids into ``Y``) are at most ``m`` apart
    (a rounding slack on the safe side: it may keep, never drop, a pair :func:`segment_distance` keeps)."""
    a0, a1, b0, b1 = (np.ascontiguousarray(c) for c in (a[:, 0], a[:, 1], b[:, 0], b[:, 1]))
    return _ends_within(Y, a0, a1, b0, b1, m)


def _ends_within(Y: np.ndarray, a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray, m: float
                 ) -> np.ndarray:
    """:func:`_segments_within` of the segments ``(a0_k, a1_k)`` and ``(b0_k, b1_k)`` given by their end ids
    (k,) each (contiguous)."""
    # per coordinate, gathered with ``take`` into contiguous columns (the strided columns of (k, 2) arrays
    # cost several times as much); the arithmetic is :func:`_point_segment_sq`'s and :func:`_orient`'s
    yx, yy = np.ascontiguousarray(Y[:, 0]), np.ascontiguousarray(Y[:, 1])
    ids = (a0, a1, b0, b1)
    X, Z = [yx.take(k) for k in ids], [yy.take(k) for k in ids]
    d2 = np.minimum(np.minimum(_point_segment_sq_xy(X[0], Z[0], X[2], Z[2], X[3], Z[3]),
                               _point_segment_sq_xy(X[1], Z[1], X[2], Z[2], X[3], Z[3])),
                    np.minimum(_point_segment_sq_xy(X[2], Z[2], X[0], Z[0], X[1], Z[1]),
                               _point_segment_sq_xy(X[3], Z[3], X[0], Z[0], X[1], Z[1])))
    near = d2 <= (m * (1 + 1e-9)) ** 2
    far = np.flatnonzero(~near)  # only those can still be within m by crossing
    qx, qy = [c.take(far) for c in X], [c.take(far) for c in Z]

    def orient(i: int, j: int, k: int) -> np.ndarray:
        return (qx[j] - qx[i]) * (qy[k] - qy[i]) - (qy[j] - qy[i]) * (qx[k] - qx[i])

    o1, o2 = orient(0, 1, 2), orient(0, 1, 3)
    o3, o4 = orient(2, 3, 0), orient(2, 3, 1)
    near[far] = (o1 * o2 < 0) & (o3 * o4 < 0)
    return near


def flat_lines(lines: list[np.ndarray] | list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """(l,) int64 number of points of every stitching line and all lines' points, in order, in one array."""
    counts = np.fromiter((len(ln) for ln in lines), dtype=np.int64, count=len(lines))
    # (axis None: every line raveled, as ``np.asarray(ln, dtype=np.int64).ravel()`` each, without the copies)
    flat = np.concatenate(lines, axis=None, dtype=np.int64, casting="unsafe") if len(lines) else \
        np.zeros(0, dtype=np.int64)
    return counts, flat


def line_segments(lines: list[np.ndarray] | list[list[int]],
                  flat: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(s, 2) segments between consecutive points of every stitching line and (s,) their line ids (``flat``:
    :func:`flat_lines` of ``lines`` when the caller has it)."""
    if len(lines) == 0:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    counts, pts = flat_lines(lines) if flat is None else flat
    owner = np.repeat(np.arange(len(lines)), counts)
    same = owner[1:] == owner[:-1]  # consecutive points of one line
    return np.stack([pts[:-1][same], pts[1:][same]], axis=1), owner[:-1][same]


def _pleat_arcs(pleats: list[Any], vertex_line: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The arcs of pleat-face boundaries between two consecutive corners of one stitching line whose corners in
    between all belong to *other* lines (RESCH-4 at 90°: a square's side through its neighbours' points).

    Returns ``keys`` (a,) int64 (``min·n + max`` of the arc's two end vertices, ``n = len(vertex_line)``),
    ``ptr`` (a + 1,) and ``verts`` — the vertex path of arc k is ``verts[ptr[k]:ptr[k + 1]]``, ends included."""
    empty = np.zeros(0, dtype=np.int64)
    if not pleats:
        return empty, np.zeros(1, dtype=np.int64), empty
    n = len(vertex_line)
    sizes = np.fromiter((len(f) for f in pleats), dtype=np.int64, count=len(pleats))
    flat = np.concatenate([np.asarray(f, dtype=np.int64).ravel() for f in pleats])
    fid = np.repeat(np.arange(len(pleats)), sizes)
    start = np.repeat(np.cumsum(sizes) - sizes, sizes)
    pos = np.arange(len(flat)) - start
    lid = vertex_line[flat]
    # corners of one line on one face in boundary order; the next of the last is the first (cyclic)
    on = np.flatnonzero(lid >= 0)
    o = on[np.lexsort((pos[on], lid[on], fid[on]))]
    grp = np.r_[True, (fid[o][1:] != fid[o][:-1]) | (lid[o][1:] != lid[o][:-1])]
    gstart = np.maximum.accumulate(np.where(grp, np.arange(len(o)), 0))
    last = np.r_[grp[1:], True]
    nxt = np.where(last, o[gstart], np.r_[o[1:], 0])
    steps = (pos[nxt] - pos[o]) % sizes[fid[o]]
    steps = np.where(nxt == o, 0, steps)
    # an arc counts only when every corner in between lies on a stitching line (not a pleat centre, not a
    # midpoint added by a cut)
    between = steps - 1
    cand = np.flatnonzero(between >= 1)
    if len(cand) == 0:
        return empty, np.zeros(1, dtype=np.int64), empty
    rep = np.repeat(cand, between[cand] + 2)
    k = np.arange(len(rep)) - np.repeat(np.cumsum(between[cand] + 2) - (between[cand] + 2), between[cand] + 2)
    i0 = o[rep]
    path = flat[start[i0] + (pos[i0] + k) % sizes[fid[i0]]]
    inner = (k > 0) & (k < np.repeat(between[cand] + 1, between[cand] + 2))
    bad = np.zeros(len(cand), dtype=bool)
    np.logical_or.at(bad, np.searchsorted(np.cumsum(between[cand] + 2), np.flatnonzero(inner), side="right"),
                     vertex_line[path[inner]] < 0)
    keep = ~bad
    a, b = flat[o[cand[keep]]], flat[nxt[cand[keep]]]
    keys = np.minimum(a, b) * n + np.maximum(a, b)
    verts = path[np.repeat(keep, between[cand] + 2)]
    return keys, np.concatenate([[0], np.cumsum(between[cand][keep] + 2)]).astype(np.int64), verts


def side_arcs(ptr: np.ndarray, verts: np.ndarray, X: np.ndarray, on_chord: float) -> np.ndarray:
    """(a,) bool — the arcs of :func:`_pleat_arcs` (``ptr``, ``verts``) whose inner corners all lie within
    ``on_chord`` (over the chord's length) of the chord between their ends in the layout ``X`` (n, 2): the
    pleat's straight side (RESCH-4 at 90°), along which the straight segment runs through other lines' points."""
    lens = np.diff(ptr)
    if len(lens) == 0:
        return np.zeros(0, dtype=bool)
    arc_of = np.repeat(np.arange(len(lens)), lens)
    a, b = X[verts[ptr[:-1]]], X[verts[ptr[1:] - 1]]
    d = b - a
    L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    w = X[verts] - a[arc_of]
    off = np.abs(d[arc_of, 0] * w[:, 1] - d[arc_of, 1] * w[:, 0]) / L2[arc_of]
    far = np.zeros(len(lens), dtype=bool)
    np.logical_or.at(far, arc_of, off > on_chord)
    return ~far


CHORD_OFF = 0.15  # an arc's inner corner farther off the chord (over its length) at rest: the chord is guarded too


def routed_line_segments(lines: list[Any], pleats: list[Any] | None, n: int,
                         straight: tuple[np.ndarray, np.ndarray] | None = None,
                         rest: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(s, 2) stitching-line segments and (s,) their line ids, with a segment between two consecutive points
    of a line routed along the pleat face they share when the boundary between them passes only through
    points of neighbouring lines.

    Meant for rotational (RESCH) patterns, whose every stitching line joins alternate corners of its own pleat
    face: the thread between two of them runs along that face's boundary, through the corners of the
    neighbouring lines in between. At RESCH-4's 90° opening the straight segment lies *on* the square's side
    and passes through those neighbours' points, so every numerical wobble of such a touch would count as a
    crossing; routed, the neighbouring lines meet the thread only at the points they share with it, which is
    no crossing one cannot sew, while a line that really cuts through another line's pleat side still
    crosses it. Segments without such an arc (every segment when ``pleats`` is None) stay straight; the
    translational checks pass None. ``n``: number of fabric vertices. ``straight``: :func:`line_segments` of
    ``lines`` when the caller has them already.

    ``rest`` (n, 2), a layout in which the pleats have their shape (the optimizer's start): a routed segment
    whose arc is not its pleat's straight side there (:func:`side_arcs` beyond :data:`CHORD_OFF`; RESCH-3's and
    RESCH-6's arcs, through a corner well off the chord) keeps its straight chord beside the arc, since the
    drawn line and the thread pulled tight follow the chord (``pattern.json`` writes the points only)."""
    S, sid = line_segments(lines) if straight is None else straight
    if not pleats or len(S) == 0:
        return S, sid
    vl = np.full(n, -1, dtype=np.int64)
    vl[S.ravel()] = np.repeat(sid, 2)
    for k, ln in enumerate(lines):  # single-point lines have no segment but still own their vertex
        if len(ln) == 1:
            vl[np.asarray(ln, dtype=np.int64)] = k
    keys, ptr, verts = _pleat_arcs(pleats, vl)
    if len(keys) == 0:
        return S, sid
    uk, first = np.unique(keys, return_index=True)
    sk = np.minimum(S[:, 0], S[:, 1]) * n + np.maximum(S[:, 0], S[:, 1])
    at = np.clip(np.searchsorted(uk, sk), 0, max(len(uk) - 1, 0))
    hit = uk[at] == sk
    arc = first[at[hit]]
    lens = ptr[arc + 1] - ptr[arc] - 1  # edges on each arc
    idx = np.repeat(ptr[arc], lens) + np.arange(lens.sum()) - np.repeat(np.cumsum(lens) - lens, lens)
    routed = np.stack([verts[idx], verts[idx + 1]], axis=1)
    out, oid = np.concatenate([S[~hit], routed]), np.concatenate([sid[~hit], np.repeat(sid[hit], lens)])
    if rest is None:
        return out, oid
    chord = ~side_arcs(ptr, verts, np.asarray(rest, dtype=np.float64), CHORD_OFF)[arc]
    return np.concatenate([out, S[hit][chord]]), np.concatenate([oid, sid[hit][chord]])


def stitch_crossings(Y: np.ndarray, lines: list[Any], edges: np.ndarray,
                     pleats: list[Any] | None = None) -> tuple[int, int]:
    """Crossings of stitching-line segments with each other (different lines) and with underlay edges.

    With ``pleats`` (the pleat faces, vertex loops) segments are routed as :func:`routed_line_segments` says.

    Returns
    -------
    (line–line crossings, line–underlay-edge crossings)
    """
    S, sid = routed_line_segments(lines, pleats, len(Y))
    if len(S) == 0:
        return 0, 0
    C, r = _bounding_discs(Y, S)
    i, j = _near_pairs(C, r)
    diff = sid[i] != sid[j]
    ll = int(_crossing(Y, S, S, i[diff], j[diff]).sum())
    if len(edges) == 0:
        return ll, 0
    C2, r2 = _bounding_discs(Y, edges)
    i, j = _near_pairs(C, r, C2, r2)
    le = int(_crossing(Y, S, edges, i, j).sum())
    return ll, le


# grid cell of the candidate search, a fraction of the median box side: boxes of side b in cells of side h enter
# (b / h + 1)² cells each and a cell holds ~(b + h)² boxes per unit density, so the pairs formed grow like
# (b + h)⁴ / h², least at h = b
CELL = 1.0


def _owned_pairs(key: np.ndarray, flag: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pairs (p, q), p < q, of positions of a sorted key array (e,) that hold the same key (cell) and of
    which, per axis, one starts in the cell (``flag`` (e,) uint8, bit 0: first column, bit 1: first row: the
    OR of the two flags is 3), ordered by p, then q — the pairs of all entries of a cell, in that order, less
    those that another cell owns, without forming them.

    An entry with both bits pairs with every later entry of its cell, one with bit 0 only with the later ones
    with bit 1, one with bit 1 only with those with bit 0, one with neither with those with both: each entry's
    partners are a run of consecutive elements of one of four sorted lists of positions (all entries, those
    with bit 1, with bit 0, with both bits), from the first after it to the last in its cell."""
    e = len(key)
    empty = np.zeros(0, dtype=np.int64)
    if e < 2:
        return empty, empty
    pos = np.arange(e)
    # (np.concatenate, not np.r_: its index machinery costs more than the arrays' work at these sizes)
    head = np.empty(e, dtype=bool)
    head[0] = True
    np.not_equal(key[1:], key[:-1], out=head[1:])
    start = np.flatnonzero(head)
    bounds = np.concatenate((start, [e]))
    cell_end = np.repeat(bounds[1:], np.diff(bounds))  # one past each entry's cell
    has = [np.ones(e, dtype=bool), (flag & 2) != 0, (flag & 1) != 0, flag == 3]
    # per list, how many of its elements lie before each position 0 … e, the four side by side
    below = np.zeros((4, e + 1), dtype=np.int64)
    for k in range(4):  # four lists
        np.cumsum(has[k], dtype=np.int64, out=below[k, 1:])
    which = np.array([3, 1, 2, 0], dtype=np.int64).take(flag)  # the list of each entry's partners
    flat = below.ravel()
    row = which * (e + 1)
    first = flat.take(row + pos + 1)  # rank in its list of the first partner (the first element after p)
    count = flat.take(row + cell_end) - first
    lists = np.concatenate([np.flatnonzero(h) for h in has])
    offset = np.concatenate(([0], np.cumsum(below[:3, e])))  # where each list begins in ``lists``
    p = np.repeat(pos, count)
    run = np.cumsum(count) - count
    q = lists.take(np.arange(len(p)) + np.repeat(offset.take(which) + first - run, count))
    return p, q


def _grid_entries(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, ...]:
    """The uniform grid of :func:`_grid_box_pairs` over boxes ``[lo_i, hi_i]`` (k, 2), k ≥ 2: its entries
    sorted by cell (a cell's entries in box order) as ``key`` (cell), ``box`` and ``flag`` (bit 0: the entry is
    in its box's first column of cells, bit 1: in its first row)."""
    k = len(lo)
    side = np.maximum(hi - lo, 0.0)
    # per coordinate: numpy's reductions over the short axis of a (k, 2) array are many times slower
    origin = np.array([lo[:, 0].min(), lo[:, 1].min()])
    span = max(float(hi[:, 0].max() - origin[0]), float(hi[:, 1].max() - origin[1]))
    # a cell near the median box side; never more than about 4·k cells over the layout's extent
    h = max(CELL * median(np.maximum(side[:, 0], side[:, 1])), span / (2.0 * np.sqrt(k)), 1e-300)
    while True:  # a few long boxes may not fill more than about 8·k cell entries: coarsen the grid if they do
        c0 = np.floor((lo - origin) / h).astype(np.int64)
        c1 = np.floor((hi - origin) / h).astype(np.int64)
        nx = c1[:, 0] - c0[:, 0] + 1
        ny = c1[:, 1] - c0[:, 1] + 1
        cells = nx * ny
        if int(cells.sum()) <= 8 * k or h >= span:
            break
        h *= 2.0
    box = np.repeat(np.arange(k), cells)
    local = np.arange(len(box)) - np.repeat(np.cumsum(cells) - cells, cells)
    nxb = nx[box]
    col, row = local % nxb, local // nxb
    width = int(c1[:, 0].max()) + 1
    key = (c0[box, 1] + row) * width + c0[box, 0] + col
    # an entry in its box's first column / first row of cells: the cell holding the lower-left corner of two
    # boxes' intersection is the one in which, per axis, one of the two starts (both cover it)
    # both flags in one byte (bit 0: first column, bit 1: first row)
    flag = (col == 0).view(np.uint8) | ((row == 0).view(np.uint8) << 1)
    o = stable_argsort(key)
    return key[o], box[o], flag[o]


def _grid_box_pairs(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j), i < j, of axis-aligned boxes ``[lo_i, hi_i]`` (k, 2) that overlap, each pair once.

    A uniform grid (cell about the median box side) is hashed with numpy: every box is entered in the cells
    it covers, entries are sorted by cell (a 16-bit radix sort), and within each cell only the pairs it owns
    are formed (:func:`_owned_pairs`): a pair belongs to the cell holding the lower-left corner of the two
    boxes' intersection (so no pair is found twice). Ordered by owning cell, then i, then j."""
    if len(lo) < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    key, box, flag = _grid_entries(lo, hi)
    # only the pairs the cell owns (per axis one of the two starts in it), then the exact overlap, per axis;
    # ``take`` with positions, not boolean masks, and contiguous columns: gathers from the strided columns of
    # a (k, 2) array cost about three times as much
    p, q = _owned_pairs(key, flag)
    # the boxes' sides per entry (gathered once over the entries, fewer than the cells' pairs): the pairs'
    # positions index them directly, and only the overlapping pairs' boxes are gathered
    lx, ly, hx, hy = (np.ascontiguousarray(c).take(box) for c in (lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
    overlap = np.flatnonzero((lx.take(p) <= hx.take(q)) & (lx.take(q) <= hx.take(p))
                             & (ly.take(p) <= hy.take(q)) & (ly.take(q) <= hy.take(p)))
    # a < b already: the stable sort keeps a cell's entries in box order, and p < q
    return box.take(p.take(overlap)), box.take(q.take(overlap))


class CrossingGuard:
    """Counts proper crossings among the stitching-line segments and the underlay edges of a moving layout,
    cheaply enough to run on every trial step of an optimization (vectorised, candidate pairs reused).

    Candidate pairs are the segments closer than a margin ``m`` (half the median segment length) at a
    reference layout; they stay complete while no vertex has moved more than ``m / 2`` from it (the distance
    of two segments then changes by at most ``m``), after which they are rebuilt. A rebuild hashes the
    segments' bounding boxes, widened by ``m / 2``, into a uniform grid (numpy only) and measures the
    distance of the pairs whose boxes overlap: every pair closer than ``m`` has overlapping widened boxes,
    so the candidates are exactly the pairs closer than ``m``, and the count equals an all-pairs count.
    Underlay edges crossing each other are counted too: that is how disconnected underlay faces (DIAMOND)
    begin to slide over each other.

    The reference is kept per vertex. When only a few vertices have moved more than ``m / 2`` (an optimizer's
    step often moves one or two seam or cone points far and the rest a little), only those vertices'
    reference positions are renewed and only the pairs of the segments at them are searched again (their
    boxes against all segments' boxes at the reference): every candidate pair is still a pair closer than
    ``m`` at the (per vertex) reference, and every vertex is within ``m / 2`` of it, so the count stays exact.
    More than ``REFRESH`` of the segments at moved vertices: the whole search runs again. Moves are measured
    after the rigid motion that best aligns the layout with the reference (crossings and distances do not
    change under it): a fabric that turns a little as a whole has not moved. Before any of that, a layout
    that has only deformed smoothly keeps its candidates: :func:`~smocknb.geometry.barrier.drift_bound`
    bounds how much closer any pair that is not a candidate can have come from how much the displacements
    differ within nested blocks of grid cells, and while that bound stays positive no such pair can cross
    (the far parts of a large fabric drift apart by more than the margin as the weights change, while nearby
    vertices move together).

    Parameters
    ----------
    Y0 : (n, 2) float64 start layout ; lines : stitching lines (vertex ids) ; edges : (e, 2) int64 underlay edges
    pleats : pleat faces (vertex loops) or None — line segments routed as :func:`routed_line_segments` says
    straight : :func:`line_segments` of ``lines`` when the caller has them (the optimizer's barrier uses them too)
    """

    MARGIN = 0.5  # the margin as a fraction of the median segment length
    REFRESH = 0.05  # largest fraction of segments whose pairs are searched again alone (more: a full rebuild)

    def __init__(self, Y0: np.ndarray, lines: list[Any], edges: np.ndarray, pleats: list[Any] | None = None,
                 straight: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        S, sid = routed_line_segments(lines, pleats, len(Y0), straight, rest=Y0)
        E = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        self.S = np.concatenate([S, E])
        # edges get ids of their own, so that no edge pair is skipped as "the same line"
        self.sid = np.concatenate([sid, -1 - np.arange(len(E))])
        self._s0, self._s1 = np.ascontiguousarray(self.S[:, 0]), np.ascontiguousarray(self.S[:, 1])
        self._ref: np.ndarray | None = None
        self._grids: dict[Any, Any] = {}  # the block test's cells over the reference (emptied when it changes)
        self._safe_grids: dict[Any, Any] = {}  # and over the layout of ``_safe``
        self._i = self._j = np.zeros(0, dtype=np.int64)
        self.margin = 0.0
        self._lmax = 0.0  # the longest segment at the reference
        self._bound = -np.inf  # the block test's bound for the layout last renewed (:meth:`_block_bound`)
        # a layout, its clearance, its longest segment and its segments' lengths
        self._safe: tuple[np.ndarray, float, float, np.ndarray] | None = None
        self._counted_lines = 0  # line crossings of the layout last counted
        self.skipped = 0  # calls of :meth:`grows` answered by the clearance bound alone
        # at most this many crossings of a stitching-line segment (with another line's or an edge) in the layout
        # :meth:`grows` last let pass (−1: none yet): the safe layout's, which no layout answered by the bound
        # exceeds (its crossing pairs can only uncross)
        self.line_crossings = -1
        self._safe_lines = -1
        self.base = self.count(Y0)

    def _rebuild(self, Y: np.ndarray) -> None:
        A, B = Y.take(self._s0, axis=0), Y.take(self._s1, axis=0)
        lengths = row_norms(B - A)
        self.margin = self.MARGIN * median(lengths) if len(lengths) else 0.0
        # widened by m / 2 and a rounding slack, so that no pair whose computed distance is ≤ m is missed
        pad = self._pad(Y)
        # only pairs closer than the margin can meet before the next rebuild (each vertex moves ≤ margin / 2):
        # the segments' distance, not their boxes, keeps the pairs that are tested on every step few
        self._i, self._j = self._close_pairs(Y, *_grid_box_pairs(np.minimum(A, B) - pad, np.maximum(A, B) + pad))
        self._ref = np.array(Y, dtype=np.float64)
        self._grids = {}
        self._lmax = float(lengths.max(initial=0.0))

    def _pad(self, Y: np.ndarray) -> float:
        """Half the margin and a rounding slack: boxes widened by it overlap for every pair closer than m."""
        return 0.5 * self.margin * (1 + 1e-9) + 1e-12 * float(np.abs(Y).max(initial=0.0)) + 1e-300

    def _refresh(self, Y: np.ndarray, moved: np.ndarray) -> None:
        """Renew the reference of the ``moved`` vertices (n,) bool and the candidate pairs of their segments."""
        S = self.S
        touched = moved[S[:, 0]] | moved[S[:, 1]]
        ai = np.flatnonzero(touched)
        if len(ai) > self.REFRESH * len(S) or len(ai) * len(S) > 4_000_000:  # keeps the (k, s) test small
            self._rebuild(Y)
            return
        assert self._ref is not None
        R = self._ref
        R[moved] = Y[moved]
        self._grids = {}
        keep = ~(touched[self._i] | touched[self._j])
        A, B = R[S[:, 0]], R[S[:, 1]]
        pad = self._pad(R)
        lo, hi = np.minimum(A, B) - pad, np.maximum(A, B) + pad
        p, j = np.nonzero((lo[ai, None, 0] <= hi[None, :, 0]) & (lo[None, :, 0] <= hi[ai, None, 0])
                          & (lo[ai, None, 1] <= hi[None, :, 1]) & (lo[None, :, 1] <= hi[ai, None, 1]))
        i = ai[p]
        once = ~touched[j] | (i < j)  # a pair of two touched segments is found from both: keep it once
        i, j = self._close_pairs(R, i[once], j[once])
        self._i = np.concatenate([self._i[keep], i])
        self._j = np.concatenate([self._j[keep], j])
        self._lmax = max(self._lmax, float(row_norms(B[ai] - A[ai]).max(initial=0.0)))

    def _lengths(self, Y: np.ndarray) -> np.ndarray:
        """(s,) lengths of the segments in layout ``Y`` (n, 2)."""
        return row_norms(Y.take(self._s1, axis=0) - Y.take(self._s0, axis=0))

    def _close_pairs(self, Y: np.ndarray, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Of the pairs (i, j), those :meth:`_other_line_pairs` keeps whose segments are at most the margin
        apart in ``Y`` (:func:`_segments_within`), without stacking their segments."""
        i, j, a0, a1, b0, b1 = self._apart(i, j)
        near = np.flatnonzero(_ends_within(Y, a0, a1, b0, b1, self.margin))
        return i.take(near), j.take(near)

    def _apart(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, ...]:
        """Of the pairs (i, j), those of two different lines (or edges) that share no end point, with their
        segments' end ids: ``(i, j, a0, a1, b0, b1)``."""
        sid = self.sid
        keep = np.flatnonzero(sid.take(i) != sid.take(j))
        i, j = i.take(keep), j.take(keep)
        s0, s1 = self._s0, self._s1
        a0, a1, b0, b1 = s0.take(i), s1.take(i), s0.take(j), s1.take(j)
        apart = np.flatnonzero(~((a0 == b0) | (a0 == b1) | (a1 == b0) | (a1 == b1)))
        return tuple(c.take(apart) for c in (i, j, a0, a1, b0, b1))

    def _other_line_pairs(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, ...]:
        """Of the candidate pairs (i, j), those of two different lines (or edges) that share no end point;
        returns them with their segments (m, 2) each."""
        i, j, a0, a1, b0, b1 = self._apart(i, j)
        return i, j, np.stack([a0, a1], axis=1), np.stack([b0, b1], axis=1)

    def _renewed(self, Y: np.ndarray) -> np.ndarray:
        """Renew the candidate pairs for ``Y`` (n, 2); returns ``Y`` in the reference's frame
        (:func:`~smocknb.geometry.barrier.rigidly_onto`). Crossings are tested on ``Y`` itself: the moved copy has
        the same ones, but round-off could make a touching pair of an exactly degenerate layout cross."""
        self._bound = -np.inf
        if self._ref is None:
            self._rebuild(Y)
            return Y
        R = self._ref
        Ya = rigidly_onto(Y, R, 0.5 * self.margin)
        moved = row_norms(Ya - R) > 0.5 * self.margin
        if not moved.any():
            return Ya
        bound = self._block_bound(R, Ya, self._lmax, self.margin, self._grids)
        if bound > 0.0:  # the candidates are complete as they are (no pair that is not one has come close)
            self._bound = bound
            return Ya
        self._refresh(Ya, moved)
        return Ya

    def _block_bound(self, R: np.ndarray, Y: np.ndarray, lmax: float, gap: float,
                     grids: dict[Any, Any] | None = None) -> float:
        """A lower bound of the distance in ``Y`` (n, 2) of any two segments that could begin to cross and were
        at least ``gap`` apart at ``R`` (n, 2), whose longest segment is ``lmax`` (negative: no bound): two
        segments span at most their distance and both lengths along an axis (:func:`drift_bound`). Late in
        an optimization the layout deforms slowly and smoothly: the bound stays positive while the far parts
        of a large fabric drift apart by more than the margin (which the per-vertex test counts as moves)."""
        return drift_bound(R, Y - R, 2.0 * lmax, gap, self.margin, grids=grids)

    def count(self, Y: np.ndarray) -> int:
        """Proper crossings in layout ``Y`` (n, 2)."""
        if len(self.S) < 2:
            return 0
        self._renewed(Y)
        return int(_crossing(Y, self.S, self.S, self._i, self._j).sum())

    def _count_clearance(self, Y: np.ndarray) -> tuple[int, float]:
        """:meth:`count` and :meth:`clearance` of ``Y`` (n, 2) from one renewal of the candidates (the second
        renewal for the same layout that the two calls would make repeats the rigid fit and the block test);
        the clearance is ``nan`` when the count exceeds the start layout's (not measured)."""
        if len(self.S) < 2:
            return 0, float("inf")
        Ya = self._renewed(Y)
        crossing = _crossing(Y, self.S, self.S, self._i, self._j)
        n = int(crossing.sum())
        # of them, the crossings of a line segment (edges have negative ids)
        self._counted_lines = int(np.count_nonzero(crossing & ((self.sid[self._i] >= 0) | (self.sid[self._j] >= 0))))
        return n, (float("nan") if n > self.base else self._clearance(Y, Ya, crossing))

    def clearance(self, Y: np.ndarray) -> float:
        """How far apart, at least, any two segments of ``Y`` (n, 2) are that could begin to cross: the smallest
        distance between two segments of different lines (or edges), sharing no end point, that do not
        properly cross. A layout whose every vertex lies less than half of it from ``Y`` has no crossing that
        ``Y`` has not (each point of a segment moves less than that half, so such a pair stays apart).

        The candidate pairs are measured; every other pair was farther than the margin ``m`` at the per-vertex
        reference and every vertex has moved at most ``drift`` ≤ ``m / 2`` from it, so it is at least
        ``m − 2 · drift`` apart."""
        if len(self.S) < 2:
            return float("inf")
        Ya = self._renewed(Y)  # the candidate pairs, renewed for Y, and Y moved rigidly onto their reference
        return self._clearance(Y, Ya, _crossing(Y, self.S, self.S, self._i, self._j))

    def _clearance(self, Y: np.ndarray, Ya: np.ndarray, crossing: np.ndarray) -> float:
        """:meth:`clearance` after the candidates were renewed for ``Y``: ``Ya`` is ``Y`` in their reference's
        frame (what :meth:`_renewed` returned) and ``crossing`` which candidate pairs cross in ``Y``."""
        assert self._ref is not None
        drift = float(row_norms(Ya - self._ref).max(initial=0.0))
        bound = max(self.margin - 2.0 * drift, self._bound)  # or the block test's (:meth:`_block_bound`)
        i, j = self._i, self._j
        if len(i):
            # :func:`_point_segment_sq`'s arithmetic on contiguous coordinate columns (gathers from the strided
            # columns of (k, 2) arrays cost several times as much on the few candidates)
            yx, yy = np.ascontiguousarray(Y[:, 0]), np.ascontiguousarray(Y[:, 1])
            ids = (self._s0.take(i), self._s1.take(i), self._s0.take(j), self._s1.take(j))
            X, Z = [yx.take(k) for k in ids], [yy.take(k) for k in ids]
            d2 = np.minimum(np.minimum(_point_segment_sq_xy(X[0], Z[0], X[2], Z[2], X[3], Z[3]),
                                       _point_segment_sq_xy(X[1], Z[1], X[2], Z[2], X[3], Z[3])),
                            np.minimum(_point_segment_sq_xy(X[2], Z[2], X[0], Z[0], X[1], Z[1]),
                                       _point_segment_sq_xy(X[3], Z[3], X[0], Z[0], X[1], Z[1])))
            apart = ~crossing
            if apart.any():
                bound = min(bound, float(np.sqrt(d2[apart].min())))
        # a rounding slack on the safe side
        return max(bound * (1 - 1e-9) - 1e-12 * float(np.abs(Y).max(initial=0.0)), 0.0)

    def grows(self, Y: np.ndarray) -> bool:
        """True when ``Y`` has more crossings than the start layout.

        The last layout found to have no more crossings than the start is kept with its :meth:`clearance`
        ``c``; a layout whose every vertex lies less than ``c / 2`` from it cannot have more either and is
        answered without counting (late in an optimization most steps are that small)."""
        if self._safe is not None and self._safe[0].shape == Y.shape:
            Ys, c, lmax, Ls = self._safe
            # first the moves as they are (no rigid fit: most small steps pass already), then aligned
            if 2.0 * float(row_norms(Y - Ys).max(initial=0.0)) < c:
                self.skipped += 1
                self.line_crossings = self._safe_lines
                return False
            # unless a segment's length has changed by c or more: no rigid motion then brings every vertex
            # within c / 2 of Ys (a segment's two ends would have to move apart by less than c), and the block
            # test cannot pass either (its ends lie in one block, whose spread is at least half their relative
            # displacement: its bound is at most c less that); a rounding slack on the side of trying
            L = self._lengths(Y)
            hopeless = float(np.abs(L - Ls).max(initial=0.0)) >= c * (1 + 1e-6) + 1e-12 * lmax
            Ya = None if hopeless else rigidly_onto(Y, Ys, 0.5 * c)
            if Ya is not None and (2.0 * float(row_norms(Ya - Ys).max(initial=0.0)) < c
                                   or self._block_bound(Ys, Ya, lmax, c, self._safe_grids) > 0.0):
                self.skipped += 1
                self.line_crossings = self._safe_lines
                return False
        n, c = self._count_clearance(Y)
        if n > self.base:
            return True
        self.line_crossings = self._counted_lines
        Ys = np.array(Y, dtype=np.float64)
        Ls = self._lengths(Ys)
        self._safe = (Ys, c, float(Ls.max(initial=0.0)), Ls) if c > 0 else None
        self._safe_lines = self._counted_lines
        self._safe_grids = {}
        return False


def flipped_faces(Y: np.ndarray, T: np.ndarray, reference: np.ndarray | None = None) -> int:
    """Underlay triangles whose orientation differs from ``reference`` (n, 2) or, without one, from the
    orientation of the majority."""
    if len(T) == 0:
        return 0
    s = signed_areas(Y, T)
    ref = np.sign(signed_areas(reference, T)) if reference is not None else np.sign(np.sum(np.sign(s)) or 1.0)
    return int(np.sum(s * ref <= 0))


@dataclass(frozen=True)
class Validity:
    """Validity of a fabric layout (areas in the layout's units squared)."""

    overlap_area: float
    overlap_fraction: float
    stitch_crossings: int
    stitch_edge_crossings: int
    flipped: int

    @property
    def valid(self) -> bool:
        return (self.overlap_fraction < 1e-6 and self.stitch_crossings == 0 and self.stitch_edge_crossings == 0
                and self.flipped == 0)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def fabric_validity(Y: np.ndarray, triangles: np.ndarray, lines: list[Any], edges: np.ndarray,
                    reference: np.ndarray | None = None, pleats: list[Any] | None = None,
                    untangled: bool = False) -> Validity:
    """All validity checks of a fabric layout ``Y`` (n, 2) (``pleats``: see :func:`stitch_crossings`).

    ``untangled``: the caller has shown that ``Y`` has no stitching-line crossing and no face flipped against
    ``reference`` (the optimizer's guards accepted it: a :class:`CrossingGuard` over these lines and edges
    whose ``line_crossings`` was 0, which bounds every crossing :func:`stitch_crossings` counts, and the flip
    test); only the overlap is measured then."""
    ov = overlap_area(Y, triangles)
    total = float(np.abs(signed_areas(Y, triangles)).sum()) if len(triangles) else 1.0
    ll, le = (0, 0) if untangled else stitch_crossings(Y, lines, edges, pleats)
    return Validity(overlap_area=ov, overlap_fraction=ov / max(total, 1e-300), stitch_crossings=ll,
                    stitch_edge_crossings=le, flipped=0 if untangled else flipped_faces(Y, triangles, reference))


# ---------------------------------------------------------------------- the independent checker


def _surface_distance(P: np.ndarray, V: np.ndarray, F: np.ndarray) -> np.ndarray:
    import igl

    d2, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(P, dtype=np.float64),
                                               np.ascontiguousarray(V, dtype=np.float64),
                                               np.ascontiguousarray(F, dtype=np.int64))
    return np.sqrt(d2)


def _estimate_scale(C: np.ndarray, V: np.ndarray, F: np.ndarray) -> float:
    """Scale s (mm per mesh unit) such that the closed points C / s lie on the mesh (golden section)."""
    s0 = float(np.ptp(C, axis=0).max() / np.ptp(V, axis=0).max())
    lo, hi = 0.7 * s0, 1.4 * s0
    g = (np.sqrt(5) - 1) / 2

    def f(s: float) -> float:
        return float(np.mean(_surface_distance(C / s, V, F) ** 2))

    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = f(a), f(b)
    for _ in range(40):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = f(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = f(b)
    return 0.5 * (lo + hi)


def _check_seams(fab: dict[str, Any], Y: np.ndarray, T: np.ndarray) -> dict[str, Any]:
    """Seam checks of a pattern with seams (DESIGN §3): the two edges of every seam pair have equal lengths
    (``seam_length_error``: largest relative difference; ``seams_ok`` within 1 %), and no underlay faces
    overlap inside one piece (``piece_overlap_fraction``, pieces from ``fabric.pieces``)."""
    S = np.asarray(fab.get("seams", []), dtype=np.int64).reshape(-1, 2, 2)
    if len(S) == 0:
        return {}
    a = np.linalg.norm(Y[S[:, 0, 1]] - Y[S[:, 0, 0]], axis=1)
    b = np.linalg.norm(Y[S[:, 1, 1]] - Y[S[:, 1, 0]], axis=1)
    err = np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-300)
    pieces = np.asarray(fab.get("pieces", np.zeros(len(Y))), dtype=np.int64)
    ov, total = 0.0, float(np.abs(signed_areas(Y, T)).sum()) if len(T) else 1.0
    for p in np.unique(pieces):  # pieces of fabric: a few
        Tp = T[pieces[T[:, 0]] == p]
        ov += overlap_area(Y, Tp) if len(Tp) else 0.0
    worst = float(err.max())
    return {"seam_pairs": len(S), "seam_length_error": worst, "seams_ok": bool(worst <= 0.01),
            "piece_overlap_fraction": ov / max(total, 1e-300)}


def check_pattern(data: dict[str, Any], V: np.ndarray | None = None, F: np.ndarray | None = None,
                  mm_per_unit: float | None = None) -> dict[str, Any]:
    """Check a ``pattern.json`` (as a dict) on its own, and against the target mesh (V, F) when given.

    Returns a dict with ``E_shape`` (recomputed, Eq. 2), ``max_edge_error`` (largest relative edge-length
    error), ``overlap_area`` / ``overlap_fraction`` (of the fabric's underlay area), ``stitch_crossings``,
    ``stitch_edge_crossings`` (a seamless pattern's — one with ``fabric.pieces`` — line segments routed
    along their pleat faces, :func:`routed_line_segments`), ``flipped`` (minority orientation) and, with a mesh,
    ``seam_length_error`` / ``seams_ok`` / ``piece_overlap_fraction`` for a pattern with seams, and,
    ``surface_distance`` (largest distance of a closed point to the surface over the median closed edge
    length) and ``coverage`` (closed underlay + pleat area over the surface area).
    """
    fab = data["fabric"]
    Y = np.asarray(fab["vertices"], dtype=np.float64).reshape(-1, 2)
    lines = [np.asarray(ln, dtype=np.int64) for ln in fab["stitching_lines"]]
    E = np.asarray(fab["underlay_edges"], dtype=np.int64).reshape(-1, 2)
    T = np.asarray(fab["underlay_faces"], dtype=np.int64).reshape(-1, 3)
    Cl = np.asarray(data["closed"]["vertices"], dtype=np.float64).reshape(-1, 3)
    line_of = np.full(len(Y), -1, dtype=np.int64)
    for k, ln in enumerate(lines):
        line_of[ln] = k
    e = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1)
    t = np.linalg.norm(Cl[line_of[E[:, 1]]] - Cl[line_of[E[:, 0]]], axis=1)
    rel = e / np.maximum(t, 1e-300) - 1
    # a seamless (rotational) pattern's lines join corners of their pleat faces: their segments are routed along
    # those faces (routed_line_segments); a translational pattern's segments stay straight
    pleats = [np.asarray(f, dtype=np.int64) for f in fab.get("pleat_faces", [])] if "pieces" in fab else None
    val = fabric_validity(Y, T, lines, E, pleats=pleats)
    out: dict[str, Any] = {
        "E_shape": float(rel @ rel), "max_edge_error": float(np.abs(rel).max()) if len(rel) else 0.0,
        "stitching_lines": len(lines), "unreferenced_vertices": int(np.sum(line_of < 0)),
        **val.as_dict(),
    }
    out.update(_check_seams(fab, Y, T))
    if V is not None and F is not None:
        V = np.asarray(V, dtype=np.float64)
        F = np.asarray(F, dtype=np.int64)
        s = mm_per_unit if mm_per_unit is not None else _estimate_scale(Cl, V, F)
        dist = _surface_distance(Cl / s, V, F) * s
        out["surface_distance"] = float(dist.max() / max(float(np.median(t)), 1e-300))
        ct = line_of[T]
        a, b, c = Cl[ct[:, 0]], Cl[ct[:, 1]], Cl[ct[:, 2]]
        area = 0.5 * float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum())
        for f in fab["pleat_faces"]:
            P = Cl[line_of[np.asarray(f, dtype=np.int64)]]
            area += 0.5 * float(np.linalg.norm(np.cross(P, np.roll(P, -1, axis=0)).sum(axis=0)))
        tri = V[F]
        surf = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
        out["coverage"] = area / (surf * s * s)
        out["mm_per_unit"] = s
    return out


def check_seamless_pattern(data: dict[str, Any], V: np.ndarray | None = None, F: np.ndarray | None = None,
                           mm_per_unit: float | None = None, tolerance: float = 1e-4) -> dict[str, Any]:
    """Check a seamless (RESCH) ``pattern.json`` on its own: :func:`check_pattern` plus the seams and pieces.

    Beyond :func:`check_pattern`: ``seam_chain_error`` (largest relative length difference of the two sides of
    a seam chain, ``fabric.seam_chains``), ``faces_across_pieces`` (underlay faces whose corners lie in
    different ``fabric.pieces``: must be 0), ``pieces``, ``singularities`` and, with the mesh,
    ``coverage_underlay`` (closed underlay area over the surface: a RESCH pleat closes to a point, so its
    underlay faces are all that covers the surface). ``ok``: E_shape below ``tolerance``, seams (every twin
    edge and every chain) within 1 %, no overlapping underlay faces inside a piece, no face across pieces,
    no stitching line crossing another or an underlay edge (routed), and, with the mesh, closed points on
    the surface (within 1 % of the median closed edge)."""
    out = check_pattern(data, V, F, mm_per_unit)
    fab = data["fabric"]
    if "pieces" not in fab:
        raise ValueError("not a seamless pattern: fabric.pieces is missing")
    Y = np.asarray(fab["vertices"], dtype=np.float64).reshape(-1, 2)
    S = np.asarray(fab.get("seams", []), dtype=np.int64).reshape(-1, 2, 2)
    worst = 0.0
    if len(S):
        a = np.linalg.norm(Y[S[:, 0, 1]] - Y[S[:, 0, 0]], axis=1)
        b = np.linalg.norm(Y[S[:, 1, 1]] - Y[S[:, 1, 0]], axis=1)
        for ch in fab.get("seam_chains", []):  # a handful of chains
            e = np.asarray(ch["edges"], dtype=np.int64)
            if len(e):
                la, lb = float(a[e].sum()), float(b[e].sum())
                worst = max(worst, abs(la - lb) / max(la, lb, 1e-300))
    pieces = np.asarray(fab["pieces"], dtype=np.int64)
    T = np.asarray(fab["underlay_faces"], dtype=np.int64).reshape(-1, 3)
    across = int(np.sum((pieces[T] != pieces[T[:, :1]]).any(axis=1))) if len(T) else 0
    out.update({"seam_chain_error": worst, "faces_across_pieces": across, "pieces": len(np.unique(pieces)),
                "singularities": len(data.get("singularities", []))})
    seams_ok = bool(out.get("seams_ok", True)) and worst <= 0.01
    out["seams_ok"] = seams_ok
    ok = out["E_shape"] < tolerance and seams_ok and across == 0 and out.get("piece_overlap_fraction", 0.0) < 1e-9
    ok = ok and out["stitch_crossings"] == 0 and out["stitch_edge_crossings"] == 0  # a crossing cannot be sewn
    if V is not None and F is not None:
        Cl = np.asarray(data["closed"]["vertices"], dtype=np.float64).reshape(-1, 3)
        line_of = np.full(len(Y), -1, dtype=np.int64)
        for k, ln in enumerate(fab["stitching_lines"]):
            line_of[np.asarray(ln, dtype=np.int64)] = k
        P = Cl[line_of[T]]
        area = 0.5 * float(np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1).sum())
        tri = np.asarray(V, dtype=np.float64)[np.asarray(F, dtype=np.int64)]
        surf = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
        out["coverage_underlay"] = area / (surf * out["mm_per_unit"] ** 2)
        ok = ok and out["surface_distance"] < 0.01
    out["ok"] = bool(ok)
    return out


__all__ = ["CrossingGuard", "Validity", "check_pattern", "check_seamless_pattern", "fabric_validity", "flat_lines",
           "flipped_faces", "line_segments", "overlap_area", "routed_line_segments", "signed_areas", "stitch_crossings"]
