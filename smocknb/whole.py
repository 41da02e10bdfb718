"""The Tangram of a whole smocking pattern: many line copies of a unit cell, cropped to a domain.

This is the structure the inverse design optimizes and exports. It is built by replicating the unit cell's
Tangram over lattice cells (index arithmetic, no geometry recomputed) and keeping the stitching-line copies
chosen by the caller; edges and faces are kept when all their vertices are. Seams (pairs of fabric edges
sewn together, with the rotation between them) are part of the type; translational patterns have none.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .tangram import Tangram


@dataclass(frozen=True, eq=False)
class PatternTangram:
    """Tangram of a whole pattern over fabric vertices (underlay vertices only).

    Attributes
    ----------
    X_open : (n, 2) float64 — open (fabric) positions, unit-cell units
    vertex_line : (n,) int64 — stitching line of each vertex (index into ``line_copy``)
    line_copy : (L, 3) int64 — (unit line, lattice a, lattice b) of every kept line
    line_ptr, line_idx : CSR of the stitching lines over vertices, in stitching order
    underlay_edges : (e, 2) int64 ; rigid_edges : (r, 2) int64 (underlay edges + triangulation diagonals)
    underlay_triangles : (t, 3) int64
    pleat_ptr, pleat_idx : CSR of pleat-face boundary loops (complete faces only)
    pleat_angles : (a, 3) int64 — consecutive boundary triples (i, j, k) of pleat faces, all kept
    pleat_rest : (a,) float64 — their angles in the unit pattern, ∠(e_ij, e_kj) ∈ [0, 2π)
    vertex_unit, vertex_cell : (n,), (n, 2) int64 — unit-cell grid id and lattice cell of every vertex
    area_ptr, area_idx : CSR of all boundary loops (outer and holes) of complete pleat faces
    seams : (s, 2, 2) int64 — fabric edge (i, j) sewn to (k, l); empty for translational patterns
    seam_rotation : (s,) float64 — rotation angle from the first edge to the second
    """

    X_open: np.ndarray
    vertex_line: np.ndarray
    line_copy: np.ndarray
    line_ptr: np.ndarray
    line_idx: np.ndarray
    underlay_edges: np.ndarray
    rigid_edges: np.ndarray
    underlay_triangles: np.ndarray
    pleat_ptr: np.ndarray
    pleat_idx: np.ndarray
    pleat_angles: np.ndarray
    pleat_rest: np.ndarray
    vertex_unit: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    area_ptr: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    area_idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    vertex_cell: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    seams: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2), dtype=np.int64))
    seam_rotation: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_lines(self) -> int:
        return len(self.line_copy)

    @cached_property
    def lines(self) -> list[np.ndarray]:
        return [self.line_idx[a:b] for a, b in zip(self.line_ptr[:-1], self.line_ptr[1:], strict=True)]

    @cached_property
    def pleat_faces(self) -> list[np.ndarray]:
        return [self.pleat_idx[a:b] for a, b in zip(self.pleat_ptr[:-1], self.pleat_ptr[1:], strict=True)]

    @cached_property
    def line_rigid_edges(self) -> np.ndarray:
        """(r, 2) — rigid edges as pairs of stitching lines (the closed Tangram's edges)."""
        return self.vertex_line[self.rigid_edges]

    @cached_property
    def closed_triangles(self) -> np.ndarray:
        """(t, 3) — underlay triangles over stitching lines (faces of the closed Tangram)."""
        return self.vertex_line[self.underlay_triangles]


def _angles(P: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a = P[tri[:, 0]] - P[tri[:, 1]]
    b = P[tri[:, 2]] - P[tri[:, 1]]
    return np.mod(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1)), 2 * np.pi)


def replicate(tg: Tangram, keep_line: np.ndarray, lattice_lo: np.ndarray) -> PatternTangram:
    """Replicate a unit cell's Tangram over a lattice and keep the given line copies.

    Parameters
    ----------
    tg : Tangram of a periodic unit cell
    keep_line : (A, B, n_lines) bool — whether line copy (ℓ, a, b) is kept, for lattice
        ``a = lattice_lo[0] + i``, ``b = lattice_lo[1] + j``
    """
    if not tg.periodic:
        raise ValueError("replicate needs the Tangram of a periodic unit cell")
    A, B, NL = keep_line.shape
    lo = np.asarray(lattice_lo, dtype=np.int64)
    n_grid = len(tg.positions)
    U = tg.underlay
    # cells that can hold a vertex of a kept line: cell c = line lattice + σ_v
    sig = tg.line_shift[U]
    smin, smax = sig.min(axis=0), sig.max(axis=0)
    clo = lo + smin
    CA, CB = A + smax[0] - smin[0], B + smax[1] - smin[1]
    ca, cb = np.meshgrid(np.arange(CA), np.arange(CB), indexing="ij")
    cells = np.stack([ca.ravel(), cb.ravel()], axis=1) + clo  # (C, 2) absolute cell coordinates
    C = len(cells)
    # vertex (v, c) belongs to line copy (ℓ_v, c − σ_v)
    lv = tg.line_of[U]
    la = cells[:, None, 0] - sig[None, :, 0] - lo[0]
    lb = cells[:, None, 1] - sig[None, :, 1] - lo[1]
    inside = (la >= 0) & (la < A) & (lb >= 0) & (lb < B)
    kept = np.zeros((C, len(U)), dtype=bool)
    kept[inside] = keep_line[la[inside], lb[inside], np.broadcast_to(lv, (C, len(U)))[inside]]
    gid = np.full((CA, CB, n_grid), -1, dtype=np.int64)
    ci, vi = np.nonzero(kept)
    cell_ix = cells[ci] - clo
    gid[cell_ix[:, 0], cell_ix[:, 1], U[vi]] = np.arange(len(ci))
    len(ci)
    X_open = tg.positions[U[vi]] + cells[ci] @ tg.periods
    # kept lines, numbered in lattice order
    li, lj, lk = np.nonzero(keep_line)
    line_copy = np.stack([lk, li + lo[0], lj + lo[1]], axis=1)
    lid = np.full((A, B, NL), -1, dtype=np.int64)
    lid[li, lj, lk] = np.arange(len(li))
    vertex_line = lid[la[ci, vi], lb[ci, vi], lv[vi]]

    def lookup(ids: np.ndarray, cellabs: np.ndarray) -> np.ndarray:
        rel = cellabs - clo
        ok = (rel[..., 0] >= 0) & (rel[..., 0] < CA) & (rel[..., 1] >= 0) & (rel[..., 1] < CB)
        out = np.full(ids.shape, -1, dtype=np.int64)
        out[ok] = gid[rel[..., 0][ok], rel[..., 1][ok], ids[ok]]
        return out

    def rep_edges(E: np.ndarray, S: np.ndarray) -> np.ndarray:
        a = lookup(np.broadcast_to(E[None, :, 0], (C, len(E))), np.broadcast_to(cells[:, None], (C, len(E), 2)))
        b = lookup(np.broadcast_to(E[None, :, 1], (C, len(E))), cells[:, None] + S[None])
        ok = (a >= 0) & (b >= 0)
        return np.stack([a[ok], b[ok]], axis=1)

    underlay_edges = rep_edges(*tg.underlay_edges)
    rigid_edges = rep_edges(*tg.rigid_edges)
    T, TS = tg.underlay_triangles
    tri = lookup(np.broadcast_to(T[None], (C, *T.shape)), cells[:, None, None] + TS[None])
    underlay_triangles = tri[(tri >= 0).all(axis=2)]
    # lines in stitching order
    line_parts = []
    for k, (ids, sh) in enumerate(tg.lines):
        m = lk == k
        base = line_copy[m, 1:]  # lattice of each kept copy
        g = lookup(np.broadcast_to(ids[None], (len(base), len(ids))), base[:, None] + sh[None])
        line_parts.append((np.flatnonzero(m), g))
    order = np.empty(len(line_copy), dtype=object)
    for rows, g in line_parts:
        for r, row in zip(rows, g, strict=True):
            order[r] = row
    lens = np.array([len(o) for o in order], dtype=np.int64)
    line_ptr = np.concatenate([[0], np.cumsum(lens)])
    line_idx = np.concatenate(list(order)) if len(order) else np.zeros(0, dtype=np.int64)
    # pleat faces (outer loops) and their angle triples
    p_loops, p_triples, p_rest, p_area_loops = [], [], [], []
    for f in tg.pleat_faces:
        if f.wraps:
            continue
        for loop_k, (ids, sh) in enumerate(f.loops):
            P = tg.positions[ids] + sh @ tg.periods
            k = len(ids)
            trip = np.stack([np.roll(np.arange(k), 1), np.arange(k), np.roll(np.arange(k), -1)], axis=1)
            rest = _angles(P, trip)
            g = lookup(np.broadcast_to(ids[None], (C, k)), cells[:, None] + sh[None])
            if f.closed:
                full = (g >= 0).all(axis=1)
                if loop_k == 0:
                    p_loops += list(g[full])
                p_area_loops += list(g[full])
            gt = g[:, trip]  # (C, k, 3)
            ok = (gt >= 0).all(axis=2)
            p_triples.append(gt[ok])
            p_rest.append(np.broadcast_to(rest, ok.shape)[ok])
    pleat_ptr = np.concatenate([[0], np.cumsum([len(x) for x in p_loops])]).astype(np.int64)
    pleat_idx = np.concatenate(p_loops).astype(np.int64) if p_loops else np.zeros(0, dtype=np.int64)
    pleat_angles = np.concatenate(p_triples).astype(np.int64) if p_triples else np.zeros((0, 3), dtype=np.int64)
    pleat_rest = np.concatenate(p_rest) if p_rest else np.zeros(0)
    area_ptr = np.concatenate([[0], np.cumsum([len(x) for x in p_area_loops])]).astype(np.int64)
    area_idx = np.concatenate(p_area_loops).astype(np.int64) if p_area_loops else np.zeros(0, dtype=np.int64)
    return PatternTangram(
        X_open=X_open, vertex_line=vertex_line, line_copy=line_copy, line_ptr=line_ptr, line_idx=line_idx,
        underlay_edges=underlay_edges, rigid_edges=rigid_edges, underlay_triangles=underlay_triangles,
        pleat_ptr=pleat_ptr, pleat_idx=pleat_idx, pleat_angles=pleat_angles, pleat_rest=pleat_rest,
        vertex_unit=U[vi], vertex_cell=cells[ci], area_ptr=area_ptr, area_idx=area_idx,
    )
