"""Crossings of a seamless design's stitching lines read as ``pattern.json`` writes them: straight segments.

The optimizer's guard and :func:`smocknb.validity.stitch_crossings` route a RESCH thread between two
consecutive points of its line along the pleat face they share (:func:`~smocknb.validity.routed_line_segments`).
The drawings (SVG, PDF, DXF) and anyone who reads ``fabric.stitching_lines`` see the straight segment between
the two points instead, and so does the sewing: the thread, pulled tight to gather the points, runs along that
chord over the fabric, so a chord that leaves its pleat face and passes over an underlay edge or another line's
segment pulls across fabric it should not gather. A seamless design is valid only when both readings are free
of crossings.

Where the straight segment itself is the pleat's side, the two readings agree at rest: RESCH-4 at its 90°
opening joins two corners of its square pleat by a side that passes through a neighbouring line's corner (the
side's midpoint, a straight corner of the pleat polygon). The thread there follows the side, through that
corner, which the optimizer moves a few per cent off the chord (the pleat's angles are soft), so such a segment
is read along its arc (:func:`written_segments`: arcs whose inner corners lie near the chord in the rest layout
``X^o``); every other segment stays the straight chord. A crossing counts only when it cuts both segments at
least :data:`TOUCH` of their lengths away from their ends (the rule of ``bench/seamless_check.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..validity import CHORD_OFF, _bounding_discs, _near_pairs, _pleat_arcs, line_segments, side_arcs

TOUCH = 0.02  # a crossing within this fraction of a segment's length from one of its ends is a touch
ON_CHORD = CHORD_OFF  # an arc's inner corners this close to the chord (over its length) at rest: the arc is the side


def written_segments(lines: list[Any], pleats: list[Any] | None = None, rest: np.ndarray | None = None,
                     on_chord: float = ON_CHORD) -> tuple[np.ndarray, np.ndarray]:
    """(s, 2) segments of the stitching lines as the file draws them and (s,) their line ids: the straight
    segment between consecutive points, or, where that segment is a side of the pleat face the two points
    share (the face's boundary between them runs through other lines' corners only, all within
    :data:`ON_CHORD` (``on_chord``, over the chord's length) of the chord in the rest layout ``rest`` (n, 2)),
    the side's edges (the optimizer's guard reads them so too: :func:`smocknb.validity.routed_line_segments`
    with its start layout). A RESCH-3 hexagon's middle corner sits 0.29 of the chord off it, RESCH-4's 0; a
    reader without the rest layout can pass the written one (``bench/seamless_lines.py``)."""
    S, sid = line_segments(lines)
    if not pleats or rest is None or len(S) == 0:
        return S, sid
    X = np.asarray(rest, dtype=np.float64)
    n = len(X)
    vl = np.full(n, -1, dtype=np.int64)
    for k, ln in enumerate(lines):  # a few hundred lines
        vl[np.asarray(ln, dtype=np.int64)] = k
    keys, ptr, verts = _pleat_arcs(pleats, vl)
    if len(keys) == 0:
        return S, sid
    lens = np.diff(ptr)
    side = side_arcs(ptr, verts, X, on_chord)
    if not side.any():
        return S, sid
    uk, first = np.unique(keys[side], return_index=True)
    first = np.flatnonzero(side)[first]
    sk = np.minimum(S[:, 0], S[:, 1]) * n + np.maximum(S[:, 0], S[:, 1])
    at = np.clip(np.searchsorted(uk, sk), 0, len(uk) - 1)
    hit = uk[at] == sk
    arc = first[at[hit]]
    m = lens[arc] - 1  # edges on each arc
    idx = np.repeat(ptr[arc], m) + np.arange(m.sum()) - np.repeat(np.cumsum(m) - m, m)
    edges = np.stack([verts[idx], verts[idx + 1]], axis=1)
    return np.concatenate([S[~hit], edges]), np.concatenate([sid[~hit], np.repeat(sid[hit], m)])


def _cut_apart(Y: np.ndarray, S1: np.ndarray, S2: np.ndarray, i: np.ndarray, j: np.ndarray,
               margin: float) -> np.ndarray:
    """Mask over candidate pairs: segment S1[i] and S2[j] (vertex ids into Y) cross at a point at least
    ``margin`` of either's length away from its ends (no shared endpoint)."""
    a, b, c, d = S1[i, 0], S1[i, 1], S2[j, 0], S2[j, 1]
    shared = (a == c) | (a == d) | (b == c) | (b == d)
    P, Q, R, T = Y[a], Y[b], Y[c], Y[d]
    d1, d2, w = Q - P, T - R, R - P
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    ok = np.abs(den) > 1e-12 * np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
    den = np.where(ok, den, 1.0)
    t = (w[:, 0] * d2[:, 1] - w[:, 1] * d2[:, 0]) / den
    u = (w[:, 0] * d1[:, 1] - w[:, 1] * d1[:, 0]) / den
    return ~shared & ok & (t > margin) & (t < 1 - margin) & (u > margin) & (u < 1 - margin)


def straight_crossings(Y: np.ndarray, lines: list[Any], edges: np.ndarray, pleats: list[Any] | None = None,
                       rest: np.ndarray | None = None, margin: float = TOUCH, on_chord: float = ON_CHORD
                       ) -> tuple[int, int]:
    """Crossings of the stitching lines ``lines`` as written (:func:`written_segments`; without ``pleats`` and
    ``rest`` every segment straight) at the fabric positions ``Y`` (n, 2): (segments of two different lines,
    a segment and an underlay edge of ``edges`` (e, 2)); touches within ``margin`` of a segment's ends do not
    count (see the module)."""
    Y = np.asarray(Y, dtype=np.float64)
    S, sid = written_segments(lines, pleats, rest, on_chord)
    if len(S) == 0:
        return 0, 0
    C, r = _bounding_discs(Y, S)
    i, j = _near_pairs(C, r)
    diff = sid[i] != sid[j]
    ll = int(_cut_apart(Y, S, S, i[diff], j[diff], margin).sum())
    E = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if len(E) == 0:
        return ll, 0
    C2, r2 = _bounding_discs(Y, E)
    i, j = _near_pairs(C, r, C2, r2)
    return ll, int(_cut_apart(Y, S, E, i, j, margin).sum())
