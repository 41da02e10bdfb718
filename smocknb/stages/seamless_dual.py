"""The ``cut`` stage for RESCH-6: ``Y^c`` cut with 60° seams, the dual ``X^c``, ``X^o`` and its fabric Tangram.

:func:`seamless_cut_dual` is what :func:`~smocknb.stages.seamless_cut.seamless_cut` runs for a face-centred
pattern. ``X^o`` (:mod:`smocknb.seamless.resch6`) is handed on in the form of the vertex-centred open Tangram
(:class:`~smocknb.seamless.opened.OpenTangram`), so that the fabric Tangram, the seam energy, the open and the
optimize stages are the ones RESCH-3/4 use: its underlay polygons (hexagons; pentagons and heptagons at the
cones; the corners a rim vertex has) triangulated from their first corner, every pleat face whole (no half
pleats: the cut runs along pleat sides), the twin seam edges grouped into one seam per connected run with the
rotation between its two sides (a multiple of 60°). A cone of negative index (a heptagon) gets a lattice ray
more, as for RESCH-3/4, and the fabric pieces it splits off are laid side by side. Where the opening still lies
on itself (two underlay faces of one piece overlapping in the plane), the piece is cut once more between the
two faces' anchor triangles (:func:`~smocknb.seamless.pieces.split_overlaps` on the ``Y^c`` triangles that
place the two faces), and reopened until no piece holds an overlapping pair: the new cut runs along ``Y^c``
edges, i.e. along pleat sides, so it splits no face, and an underlay face on it goes whole to the side of its
anchor with its other corners as twin copies, as on the first cut. The closed point of a ``Y^c`` triangle is
its centroid moved to the closest point of the surface.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..geometry.project import SurfaceProjector
from ..seamless import SeamlessTangram
from ..seamless.cut import CutYc, cut_yc
from ..seamless.design import fabric_tangram, surface_area
from ..seamless.dual import DualTangram, FaceReference, dual_tangram, face_reference
from ..seamless.energy import seam_terms
from ..seamless.opened import OpenTangram, SeamPair
from ..seamless.overlap import overlapping_faces
from ..seamless.pieces import pieces as face_pieces
from ..seamless.pieces import split_negative_cones, split_overlaps, spread_labelled
from ..seamless.resch6 import OpenDual, open_dual


def as_open_tangram(od: OpenDual, N: int = 6, start: np.ndarray | None = None) -> OpenTangram:
    """``X^o`` of RESCH-6 in the vertex-centred form: underlay triangles, whole pleats, seams per run.

    Every underlay polygon is triangulated as a fan from its corner ``start`` (u,) int64 (default: its first
    corner; :func:`fan_starts` picks one from the closed points)."""
    faces = od.underlay if start is None else tuple(np.roll(f, -int(s)) for f, s in zip(od.underlay, start,
                                                                                          strict=True))
    tri = np.concatenate([np.stack([np.full(len(f) - 2, f[0]), f[1:-1], f[2:]], axis=1) for f in faces]) \
        if faces else np.zeros((0, 3), dtype=np.int64)
    n = len(od.X)
    return OpenTangram(X=od.X, line=od.line, to_closed=od.slot, kind=np.zeros(n, dtype=np.int8), sewn=od.slot,
                       underlay=tri.astype(np.int64), pleats=tuple(od.pleats), pleat_line=od.pleat_line,
                       halves=[], seams=_seam_runs(od, N))


def fan_starts(od: OpenDual, closed: np.ndarray) -> np.ndarray:
    """(u,) int64 — the corner every underlay polygon of ``od`` is triangulated from (a fan).

    The rigid edges of a polygon are its fan's sides, with the chords between its corners' closed points
    ``closed`` (q, 3) (one per ``Y^c`` triangle) as targets; laid flat, the fan keeps every triangle's angles,
    so its apex takes the sum of the triangles' angles there and each other corner those of its one or two
    triangles. On a saddle the corners' angles in space add up to less than the flat polygon's
    ``(m − 2)π`` and the fan's apex takes much of the rest: on the Stanford bunny's RESCH-6 at 988 asked lines
    (976 lines) a heptagon of a −1/6 cone next to a +1/6 cone (its closed points up to 0.47 median target edges
    off their plane) laid from its first corner had 202° there (122° in space), and the optimizer, turning that
    corner reflex, pushed the heptagon's side across the pleat side leaving it (every later trial step
    refused, E_shape 7.3). The first corner is kept unless its fan has a reflex corner (π or more); then the
    corner whose fan has the smallest largest angle (``bench/resch6_bunny.py --fans`` prints the polygons
    whose first corner's fan has a reflex corner)."""
    start = np.zeros(len(od.underlay), dtype=np.int64)
    sizes = np.array([len(f) for f in od.underlay], dtype=np.int64)
    C = np.asarray(closed, dtype=np.float64)
    for m in np.unique(sizes[sizes >= 4]):  # a few polygon sizes
        idx = np.flatnonzero(sizes == m)
        P = C[od.slot[np.stack([od.underlay[i] for i in idx])] // 3]  # (g, m, 3)
        worst = np.stack([_fan_max_angle(np.roll(P, -a, axis=1)) for a in range(m)], axis=1)  # (g, m)
        bad = ~(worst[:, 0] < np.pi)
        start[idx[bad]] = np.argmin(np.where(np.isfinite(worst[bad]), worst[bad], np.inf), axis=1)
    return start


def _fan_max_angle(P: np.ndarray) -> np.ndarray:
    """(g,) — the largest corner angle of the polygons ``P`` (g, m, 3) laid flat as fans from their first corner
    (NaN where a fan triangle is degenerate)."""
    g, m, _ = P.shape

    def angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:  # at a, in triangle (a, b, c)
        u, w = b - a, c - a
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.einsum("gi,gi->g", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        return np.arccos(np.clip(cos, -1.0, 1.0))

    corner = np.zeros((g, m))
    for j in range(1, m - 1):  # fan triangle (0, j, j + 1)
        a, b, c = P[:, 0], P[:, j], P[:, j + 1]
        corner[:, 0] += angle(a, b, c)
        corner[:, j] += angle(b, c, a)
        corner[:, j + 1] += angle(c, a, b)
    return corner.max(axis=1)


def _seam_runs(od: OpenDual, N: int) -> list[SeamPair]:
    """Twin seam edges grouped into runs (connected on the first side) with their rotation."""
    S = od.seam_pairs
    if len(S) == 0:
        return []
    X = od.X_lattice
    a = X[S[:, 0, 1]] - X[S[:, 0, 0]]
    b = X[S[:, 1, 1]] - X[S[:, 1, 0]]
    ang = np.arctan2(b[:, 0] * a[:, 1] - b[:, 1] * a[:, 0], np.einsum("ij,ij->i", a, b))
    rot = np.mod(np.rint(ang / (2 * np.pi / N)).astype(np.int64), N)
    n = len(X)
    e = S[:, 0]
    G = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n))
    _, lab = connected_components(G, directed=False)
    key = lab[e[:, 0]] * N + rot
    out = []
    for k in np.unique(key):
        sel = np.flatnonzero(key == k)
        out.append(SeamPair(C=S[sel, 0].copy(), C_twin=S[sel, 1].copy(), rotation=int(rot[sel[0]]),
                            yc_vertices=np.zeros(0, dtype=np.int64)))
    return out


# whether the underlay polygons are triangulated from the corner :func:`fan_starts` picks (False: from their
# first corner, the rule before; bench/resch6_bunny.py --first-corner-fans)
FAN_STARTS = True

MAX_DUAL_SPLITS = 8  # reopenings after split_overlaps (an underlay face may change sides with its anchor)


def overlapping_anchors(od: OpenDual, face_piece: np.ndarray) -> np.ndarray:
    """(p, 2) int64 — anchor triangles of ``Y^c`` of the pairs of underlay faces of one piece that overlap.

    Parameters
    ----------
    od : OpenDual — ``X^o`` of RESCH-6 before its pieces are laid apart
    face_piece : (q,) int64 — fabric piece of every ``Y^c`` triangle

    An underlay face is placed in the chart of its anchor triangle (``od.anchor``) and goes whole to that
    triangle's piece, so separating the two anchors separates the two faces. Pairs of faces whose
    anchors coincide (two neighbours of one triangle) cannot be separated by a cut and are left out.
    """
    if not od.underlay:
        return np.zeros((0, 2), dtype=np.int64)
    sizes = np.array([len(f) for f in od.underlay], dtype=np.int64)
    tri = as_open_tangram(od).underlay  # (Σ(m − 2), 3) fan triangles, face by face
    tri_face = np.repeat(np.arange(len(sizes)), sizes - 2)
    pairs = tri_face[overlapping_faces(od.X, tri)]
    A = od.anchor[pairs]
    fp = np.asarray(face_piece, dtype=np.int64)
    keep = (pairs[:, 0] != pairs[:, 1]) & (A[:, 0] != A[:, 1]) & (fp[A[:, 0]] == fp[A[:, 1]])
    return np.unique(np.sort(A[keep], axis=1), axis=0).reshape(-1, 2)


def open_in_pieces(cut: CutYc, fref: FaceReference, xc: DualTangram, rounds: int = MAX_DUAL_SPLITS
                   ) -> tuple[CutYc, np.ndarray, OpenDual]:
    """The cut, its face pieces (q,) and ``X^o``, split until no piece lies on itself (or ``rounds`` ran out).

    Each round opens the cut, finds the overlapping underlay faces inside a piece (:func:`overlapping_anchors`)
    and cuts between their anchor triangles (:func:`~smocknb.seamless.pieces.split_overlaps`). The new cut
    edges join triangles laid out in one chart: rotation-0 seams, written and sewn like every other. An
    overlap that remains after the last round is measured and refused by the open stage.
    """
    fp = face_pieces(cut)
    od = open_dual(cut, fref, xc, fp)
    for _ in range(rounds):
        pairs = overlapping_anchors(od, fp)
        if len(pairs) == 0:
            break
        nxt = split_overlaps(cut, pairs)
        if nxt is cut:
            break
        cut = nxt
        fp = face_pieces(cut)
        od = open_dual(cut, fref, xc, fp)
    return cut, fp, od


def seamless_cut_dual(field_res: Any, closing: Any) -> Any:
    """The cut stage's result for a face-centred pattern (RESCH-6) on the N = 6 ``Y^c`` of ``field_res``."""
    from .seamless_cut import SeamlessCutResult, _largest_edge_component, held_pairs

    fref = face_reference(closing.pattern)
    yc = field_res.yc
    F = _largest_edge_component(np.asarray(yc.F, dtype=np.int64))
    cut = cut_yc(F, cast(Any, fref))  # duck-typed: N, k, name, regular_valence, faces_per_sector
    if any(c.m > c.N for c in cut.cones):  # a heptagon: a lattice ray more, so that no piece lies on itself
        cut = split_negative_cones(cut)
    xc = dual_tangram(F, fref)
    cut, fp, od = open_in_pieces(cut, fref, xc)
    V = np.asarray(yc.V, dtype=np.float64)
    proj = SurfaceProjector(field_res.mesh.V, field_res.mesh.F)
    closed, _ = proj.project(V[F].mean(axis=1))  # the closed point of every Y^c triangle
    closed = np.asarray(closed, dtype=np.float64)
    xo = as_open_tangram(od, start=fan_starts(od, closed) if FAN_STARTS else None)
    fab = fabric_tangram(xo, fref.N)
    if fab.piece.max(initial=0) > 0:  # pieces side by side
        xo = replace(xo, X=spread_labelled(xo.X, fab.piece, gap=2.0))
        fab = fabric_tangram(xo, fref.N)
    pt = fab.tangram
    Y_closed = closed[fab.closed_point]
    X_closed = np.stack([np.bincount(pt.vertex_line[pt.line_idx], pt.X_open[pt.line_idx, c], pt.n_lines)
                         for c in range(2)], axis=1) / np.bincount(pt.vertex_line[pt.line_idx],
                                                                  minlength=pt.n_lines)[:, None]
    # the closed Tangram's area: its underlay faces (the dual of Y^c) on the closed points, not Y^c's own area,
    # which reaches past the outermost closed points to the rim of an open surface
    cover = surface_area(Y_closed, pt.closed_triangles) / \
        surface_area(field_res.mesh.V, field_res.mesh.F)
    for arr in (X_closed, Y_closed):
        arr.flags.writeable = False
    design = SeamlessTangram(reference=cast(Any, fref), cut=cut, closed=cast(Any, xc), open=xo)
    return SeamlessCutResult(
        tangram=pt, X_closed=X_closed, Y_closed=Y_closed, seams=fab.seams.pairs, seam_rotation=fab.seams.rotation,
        coverage=float(cover), dropped_lines=0, mesh=field_res.mesh, dropped_points=0, seam_data=fab.seams,
        design=design, fabric=fab, terms=seam_terms(xo), face_piece=fp,
        loose_cells=len(yc.F) - len(F), hold=held_pairs(fab))


def add_singular_faces(data: dict[str, Any], cut: Any, Z: np.ndarray, scale: float, offset: np.ndarray
                       ) -> np.ndarray:
    """Write the singular faces of a RESCH-6 design into ``pattern.json``'s dict; the rim flag of every line.

    ``closed.singular_faces`` (DESIGN.md §3): per singular face the stitching lines of its corners
    (counter-clockwise) and its index ``[p, q]``; ``singularities`` adds the face's closed centre in mm and its
    cone angle ``θ = 2π m/6``. ``closed.singularities`` (closed points) stays empty.

    Returns
    -------
    (L,) bool — the stitching lines whose ``Y^c`` triangle touches the rim of ``Y^c``
    """
    fab = cut.fabric
    xc = cut.design.closed
    line_of_tri = np.full(len(xc.F), -1, dtype=np.int64)
    line_of_tri[fab.closed_point] = np.arange(len(fab.closed_point))
    faces, sing = [], []
    for c in xc.singular_faces:
        k = np.flatnonzero(xc.underlay_vertex == c.vertex)
        if len(k) == 0:
            continue
        lines = line_of_tri[xc.underlay[int(k[0])] // 3]
        lines = lines[lines >= 0]
        p, q = c.index
        faces.append({"lines": lines.tolist(), "index": [int(p), int(q)]})
        centre = np.asarray(Z)[lines].mean(axis=0) * scale + offset
        sing.append({"stitching_lines": lines.tolist(), "position": np.round(centre, 6).tolist(), "index": f"{p}/{q}",
                     "cone_angle_deg": round(float(np.rad2deg(c.theta)), 6)})
    data["closed"]["singular_faces"] = faces
    data["singularities"] = sing
    rim_v = np.zeros(int(xc.F.max()) + 1, dtype=bool)
    rim_v[xc.he.origin[xc.he.twin < 0]] = True
    return np.asarray(rim_v[xc.F[fab.closed_point]].any(axis=1))
