"""The ``cut`` stage: the closed planar embedding ``X_closed`` of the whole cropped pattern (Sec. 5.2.4).

For translational patterns on a disk ``Y_closed`` needs no cut: ``X_closed`` is the part of the tiled grid
that was pulled back, and the seams are empty. On cylinders and tori (the field cut the surface open) the
fabric is one piece of the tiling across the seams, with the seams as fabric edge pairs (:mod:`smocknb.seams`).
Cropping keeps whole stitching lines inside the domain, the underlay faces between kept lines, and only
the largest connected piece of the closed Tangram (isolated lines would have nothing to hold them).
Patterns whose pleat faces wrap around the unit cell are refused (no pleat term can hold their pleats
while shaping).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import NothingFitsError, PatternError
from ..whole import PatternTangram, replicate
from .base import Params, ResultDisplay

PARAMS = ()


@dataclass(frozen=True, eq=False, repr=False)
class CutResult(ResultDisplay):
    """The whole pattern's Tangram with its closed planar (``X_closed``) and 3D (``Y_closed``) embeddings.

    Attributes
    ----------
    tangram : PatternTangram
    X_closed : (L, 2) float64 — closed positions of the stitching lines in the parameter plane
    Y_closed : (L, 3) float64 — the same pulled back to the surface
    seams : (s, 2, 2) int64 — fabric edges sewn together (empty for translational patterns)
    seam_rotation : (s,) float64
    coverage : float — fraction of the parameter domain (≈ surface area) covered by the closed Tangram's faces
    dropped_lines : int — lines inside the domain dropped because they were not connected
    dropped_points : int — stitch points at the rim removed because no rigid edge held them
    mesh : Mesh — the target surface (the optimization lets the closed points slide on it)
    """

    tangram: PatternTangram
    X_closed: np.ndarray
    Y_closed: np.ndarray
    seams: np.ndarray
    seam_rotation: np.ndarray
    coverage: float
    dropped_lines: int
    mesh: Any = None
    dropped_points: int = 0
    seam_data: Any = None  # smocknb.seams.Seams when the surface was tiled across seams

    @property
    def n_lines(self) -> int:
        return self.tangram.n_lines

    def rows(self) -> list[tuple[str, str]]:
        pt = self.tangram
        return [("stitching lines", str(pt.n_lines)), ("underlay vertices", str(len(pt.X_open))),
                ("rigid edges", str(len(pt.rigid_edges))), ("underlay triangles", str(len(pt.underlay_triangles))),
                ("pleat faces", str(len(pt.pleat_faces))), ("seams", str(len(self.seams))),
                ("coverage", f"{self.coverage:.3g}"), ("dropped lines", str(self.dropped_lines)),
                ("dropped rim points", str(self.dropped_points))]


def closed_area(pt: PatternTangram, X: np.ndarray) -> float:
    """Signed area of the closed Tangram's faces in the plane (``X`` (L, 2) per line): underlay triangles
    plus complete pleat faces (their outer loops minus holes). Closed faces tile without overlap."""
    T = pt.closed_triangles
    a, b, c = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    area = 0.5 * float(np.sum((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])))
    ptr = np.asarray(pt.area_ptr, dtype=np.int64)
    if len(ptr) > 1 and ptr[-1] > ptr[0]:
        # shoelace over every loop at once: each corner's successor is the next one of its loop, the last wraps
        pos = np.arange(ptr[0], ptr[-1])
        nxt = pos + 1
        ends = ptr[1:][np.diff(ptr) > 0] - 1
        nxt[ends - ptr[0]] = ptr[:-1][np.diff(ptr) > 0]
        P, Q = X[pt.vertex_line[pt.area_idx[pos]]], X[pt.vertex_line[pt.area_idx[nxt]]]
        area += 0.5 * float(np.sum(P[:, 0] * Q[:, 1] - Q[:, 0] * P[:, 1]))
    return area


def _csr_filter(ptr: np.ndarray, idx: np.ndarray, keep_v: np.ndarray, new_id: np.ndarray, whole: bool
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Filter a CSR of vertex lists: ``whole`` drops every list with a removed vertex, else only the removed
    entries (empty lists are dropped). Returns (ptr, idx, kept list mask)."""
    seg = np.repeat(np.arange(len(ptr) - 1), np.diff(ptr))
    ok_e = keep_v[idx]
    if whole:
        bad = np.zeros(len(ptr) - 1, dtype=bool)
        bad[seg[~ok_e]] = True
        ok_e = ~bad[seg]
    cnt = np.bincount(seg[ok_e], minlength=len(ptr) - 1)
    kept = cnt > 0
    return np.concatenate([[0], np.cumsum(cnt[kept])]).astype(np.int64), new_id[idx[ok_e]], kept


def drop_vertices(pt: PatternTangram, drop: np.ndarray) -> PatternTangram:
    """The PatternTangram without the fabric vertices ``drop`` (n,) bool: their lines lose them (a line left
    empty goes); edges, triangles, pleat faces and corner triples through them go."""
    keep_v = ~drop
    ue = pt.underlay_edges[keep_v[pt.underlay_edges].all(axis=1)]
    re_ = pt.rigid_edges[keep_v[pt.rigid_edges].all(axis=1)]
    tri = pt.underlay_triangles[keep_v[pt.underlay_triangles].all(axis=1)]
    new_id = np.cumsum(keep_v) - 1
    line_ptr, line_idx, keep_l = _csr_filter(pt.line_ptr, pt.line_idx, keep_v, new_id, whole=False)
    new_line = np.cumsum(keep_l) - 1
    pleat_ptr, pleat_idx, _ = _csr_filter(pt.pleat_ptr, pt.pleat_idx, keep_v, new_id, whole=True)
    area_ptr, area_idx, _ = _csr_filter(pt.area_ptr, pt.area_idx, keep_v, new_id, whole=True)
    ok_a = keep_v[pt.pleat_angles].all(axis=1) if len(pt.pleat_angles) else np.zeros(0, dtype=bool)
    return PatternTangram(
        X_open=pt.X_open[keep_v], vertex_line=new_line[pt.vertex_line[keep_v]], line_copy=pt.line_copy[keep_l],
        line_ptr=line_ptr, line_idx=line_idx, underlay_edges=new_id[ue],
        rigid_edges=new_id[re_], underlay_triangles=new_id[tri],
        pleat_ptr=pleat_ptr, pleat_idx=pleat_idx, pleat_angles=new_id[pt.pleat_angles[ok_a]],
        pleat_rest=pt.pleat_rest[ok_a], vertex_unit=pt.vertex_unit[keep_v], area_ptr=area_ptr, area_idx=area_idx,
        vertex_cell=pt.vertex_cell[keep_v], seams=pt.seams, seam_rotation=pt.seam_rotation,
        vertex_rot=pt.vertex_rot[keep_v] if len(pt.vertex_rot) else pt.vertex_rot, group=pt.group)


def clean_boundary(tg: Any, pt: PatternTangram) -> tuple[PatternTangram, int]:
    """Remove the fabric vertices held by no rigid edge or by a single one where the tiling gives them more:
    cropped at the rim, they would float or be pulled out into long stitches. Repeated until none is left.
    Returns the cleaned Tangram and the number of points removed."""
    (E, _S) = tg.rigid_edges
    full = np.bincount(E.ravel(), minlength=len(tg.positions))
    removed = 0
    for _ in range(50):
        deg = np.bincount(pt.rigid_edges.ravel(), minlength=len(pt.X_open))
        fu = full[pt.vertex_unit]
        drop = ((deg == 0) & (fu > 0)) | ((deg == 1) & (fu >= 2))
        if not drop.any():
            break
        pt = drop_vertices(pt, drop)
        removed += int(drop.sum())
    return pt, removed


def _line_components(pt: PatternTangram) -> tuple[int, np.ndarray]:
    """(count, label per line) of the connected components of the lines joined by rigid edges."""
    E = pt.line_rigid_edges
    n = pt.n_lines
    order = np.argsort(E[:, 0], kind="stable")  # CSR directly: no COO matrix converted on the way
    indptr = np.searchsorted(E[order, 0], np.arange(n + 1))
    G = sp.csr_matrix((np.ones(len(E)), E[order, 1], indptr), shape=(n, n))
    n_comp, lab = connected_components(G, directed=False)
    return int(n_comp), lab


def cut_closed(inputs: dict[str, Any], params: Params) -> CutResult:
    field = inputs["field"]
    closing = inputs["closing"]
    if getattr(field, "seamless", False):  # a RESCH pattern on Y^c
        from .seamless_cut import seamless_cut

        return seamless_cut(field, closing)
    tg = closing.tangram
    wraps = [f for f in tg.pleat_faces if f.wraps]
    if wraps:
        raise PatternError(
            f"pattern '{closing.pattern.name}' has {len(wraps)} pleat face(s) that wrap around the unit cell, so "
            "its pleat shape cannot be kept while shaping a surface (there is no E_pleat term for them); use it "
            "for flat smocking (smocknb preview-pattern) or choose a pattern such as arrow, leaf or braid.")
    if getattr(field, "uv_faces", None) is not None:
        return _cut_seamed(field, closing)
    keep = field.keep.copy()
    pt = replicate(tg, keep, field.lattice_lo)
    if pt.n_lines == 0:
        raise NothingFitsError("no stitching line fits on the surface; raise field__lines.")
    n_comp, lab = _line_components(pt)
    dropped = 0
    if n_comp > 1:
        big = int(np.argmax(np.bincount(lab)))
        drop = pt.line_copy[lab != big]
        dropped = len(drop)
        keep[drop[:, 1] - field.lattice_lo[0], drop[:, 2] - field.lattice_lo[1], drop[:, 0]] = False
        pt = replicate(tg, keep, field.lattice_lo)
    pt, removed = clean_boundary(tg, pt)
    if removed or n_comp > 1:  # else the Tangram is the one found connected above
        n_comp, lab = _line_components(pt)
    if n_comp > 1:  # cleaning cut a pendant line off
        big = int(np.argmax(np.bincount(lab)))
        dropped += int(np.sum(lab != big))
        pt = drop_vertices(pt, lab[pt.vertex_line] != big)
    idx = (pt.line_copy[:, 1] - field.lattice_lo[0], pt.line_copy[:, 2] - field.lattice_lo[1], pt.line_copy[:, 0])
    X_closed = field.line_uv[idx]
    Y_closed = field.line_xyz[idx]
    P = field.uv[field.mesh.F]
    uv_area = 0.5 * float(np.abs((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
                                 - (P[:, 2, 0] - P[:, 0, 0]) * (P[:, 1, 1] - P[:, 0, 1])).sum())
    coverage = closed_area(pt, X_closed) / uv_area
    for a in (X_closed, Y_closed):
        a.flags.writeable = False
    return CutResult(tangram=pt, X_closed=X_closed, Y_closed=Y_closed, seams=pt.seams, seam_rotation=pt.seam_rotation,
                     coverage=float(coverage), dropped_lines=dropped, mesh=field.mesh,
                     dropped_points=removed)


def _cut_seamed(field: Any, closing: Any) -> CutResult:
    """The seam branch: one fabric piece of the tiling across the seams of a cylinder or torus."""
    from ..seams import (
        clean_seamed,
        closed_area_surface,
        drop_seamed,
        find_seams,
        seamed_tangram,
        stitch_parts,
        unjoined_copies,
        vertex_closed_uv,
        with_seams,
    )

    tg = closing.tangram
    pt = seamed_tangram(tg, field.keep, field.lattice_lo, field.seam_translations)
    if pt.n_lines == 0:
        raise NothingFitsError("no stitching line fits on the surface; raise field__lines.")
    dropped = 0
    removed = 0
    for _ in range(3):  # components, then the rim (cleaning can cut a pendant line off)
        E = pt.line_rigid_edges
        G = sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(pt.n_lines, pt.n_lines))
        n_comp, lab = connected_components(G, directed=False)
        if n_comp > 1:
            big = int(np.argmax(np.bincount(lab)))
            dropped += int(np.sum(lab != big))
            pt = drop_seamed(pt, lab[pt.vertex_line] != big)
        pt, r = clean_seamed(tg, pt)
        removed += r
        if r == 0:
            break
    seams = find_seams(pt, len(tg.positions))
    for _ in range(5):  # copies cut off at the rim where a seam meets a boundary go, with their faces
        off = unjoined_copies(pt, seams, len(tg.positions))
        if not off.any():
            break
        removed += int(off.sum())
        pt, r = clean_seamed(tg, drop_seamed(pt, off))
        removed += r
        seams = find_seams(pt, len(tg.positions))
    pt = with_seams(pt, seams)
    parts, part_line = stitch_parts(pt, tg)
    seams = replace(seams, parts=parts, part_line=part_line)
    lo = field.lattice_lo
    idx = (pt.line_copy[:, 1] - lo[0], pt.line_copy[:, 2] - lo[1], pt.line_copy[:, 0])
    X_closed = field.line_uv[idx]
    Y_closed = field.line_xyz[idx]
    lattice = field.scale * np.asarray(closing.periods_closed, dtype=np.float64)
    Xv = vertex_closed_uv(pt, X_closed, lattice, tg.line_shift)
    # coverage on the surface (planar areas of faces across a seam depend on the chart they are counted in)
    M = field.mesh
    tri = np.asarray(M.V, dtype=np.float64)[np.asarray(M.F)]
    surface = 0.5 * float(np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum())
    coverage = closed_area_surface(pt, Y_closed, Xv) / surface
    for a in (X_closed, Y_closed):
        a.flags.writeable = False
    return CutResult(tangram=pt, X_closed=X_closed, Y_closed=Y_closed, seams=seams.pairs, seam_rotation=seams.rotation,
                     coverage=float(coverage), dropped_lines=dropped, mesh=field.mesh, dropped_points=removed,
                     seam_data=seams)
