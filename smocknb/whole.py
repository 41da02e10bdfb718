"""The Tangram of a whole smocking pattern: many line copies of a unit cell, cropped to a domain.

This is the structure the inverse design optimizes and exports. It is built by replicating the unit cell's
Tangram over lattice cells (index arithmetic, no geometry recomputed) and keeping the stitching-line copies
chosen by the caller; edges and faces are kept when all their vertices are. Seams (pairs of fabric edges
sewn together, with the rotation between them) are part of the type; translational patterns have none.

Every copy of a unit-cell vertex is a lifted reference: the vertex and a symmetry element ``g = (k, s)``
(:mod:`smocknb.symmetry`). Replication composes the cell's element with the references inside the cell and
places points by ``g(x)``; a translational pattern has ``k = 0`` everywhere (``g(x) = x + s @ T``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .geometry.meshops import turning_angles
from .symmetry import SymmetryGroup, row_ids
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
    vertex_unit : (n,) int64 — unit-cell grid id of every vertex
    vertex_cell, vertex_rot : (n, 2), (n,) int64 — the symmetry element (k, s) placing the unit-cell vertex:
        lattice shift s and rotation k (all zero for a translational pattern)
    group : SymmetryGroup of the elements (None: translational, k = 0)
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
    vertex_rot: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    group: SymmetryGroup | None = None

    def place(self, X_cell: np.ndarray, periods: np.ndarray) -> np.ndarray:
        """(n, 2) — every vertex placed by its element: ``g(x)`` for its unit-cell position ``x``.

        ``X_cell`` (n, 2) holds the unit-cell positions of ``vertex_unit`` in some configuration (open, half
        closed) and ``periods`` that configuration's period vectors."""
        k = self.vertex_rot if len(self.vertex_rot) else None
        group = self.group if self.group is not None else SymmetryGroup.translational(periods)
        return group.apply(k, self.vertex_cell, X_cell, periods=periods)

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


_angles = turning_angles


def _lookup(gid: np.ndarray, lo: np.ndarray, ids: np.ndarray, cellabs: np.ndarray) -> np.ndarray:
    """Global ids of unit-grid vertices ``ids`` in absolute lattice cells ``cellabs`` (−1 where absent).

    ``gid`` (CA, CB, n_grid) holds the global id of every (cell − lo, unit vertex)."""
    rel = cellabs - lo
    CA, CB, n = gid.shape
    r0, r1 = rel[..., 0], rel[..., 1]
    ok = (r0 >= 0) & (r0 < CA) & (r1 >= 0) & (r1 < CB)
    if gid.size == 0:
        return np.full(ids.shape, -1, dtype=np.int64)
    flat = np.where(ok, (r0 * CB + r1) * n + ids, 0)  # one gather from the flat table
    return np.where(ok, gid.reshape(-1)[flat], -1).astype(np.int64, copy=False)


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
    group = SymmetryGroup.translational(tg.periods)
    # cells that can hold a vertex of a kept line: cell c = line lattice + σ_v
    sig = tg.line_shift[U]
    smin, smax = sig.min(axis=0), sig.max(axis=0)
    clo = lo + smin
    CA, CB = A + smax[0] - smin[0], B + smax[1] - smin[1]
    ca, cb = np.meshgrid(np.arange(CA), np.arange(CB), indexing="ij")
    cells = np.stack([ca.ravel(), cb.ravel()], axis=1) + clo  # (C, 2) absolute cell coordinates
    C = len(cells)

    def carry(S: np.ndarray) -> np.ndarray:
        """(C, ..., 2) — references lifted by ``S`` (..., 2) inside the cell, carried to every cell."""
        _, out = group.compose_grid(None, cells, None, S.reshape(-1, 2))
        return out.reshape(C, *S.shape)

    # vertex (v, c) belongs to line copy (ℓ_v, c ∘ σ_v⁻¹)
    lv = tg.line_of[U]
    _, sig_inv = group.inverse(np.zeros(len(U), dtype=np.int64), sig)
    line_cell = carry(sig_inv) - lo
    la, lb = line_cell[..., 0], line_cell[..., 1]
    inside = (la >= 0) & (la < A) & (lb >= 0) & (lb < B)
    kept = np.zeros((C, len(U)), dtype=bool)
    kept[inside] = keep_line[la[inside], lb[inside], np.broadcast_to(lv, (C, len(U)))[inside]]
    gid = np.full((CA, CB, n_grid), -1, dtype=np.int64)
    ci, vi = np.nonzero(kept)
    cell_ix = cells[ci] - clo
    gid[cell_ix[:, 0], cell_ix[:, 1], U[vi]] = np.arange(len(ci))
    X_open = group.apply(None, cells[ci], tg.positions[U[vi]])
    # kept lines, numbered in lattice order
    li, lj, lk = np.nonzero(keep_line)
    line_copy = np.stack([lk, li + lo[0], lj + lo[1]], axis=1)
    lid = np.full((A, B, NL), -1, dtype=np.int64)
    lid[li, lj, lk] = np.arange(len(li))
    vertex_line = lid[la[ci, vi], lb[ci, vi], lv[vi]]

    def lookup(ids: np.ndarray, cellabs: np.ndarray) -> np.ndarray:
        return _lookup(gid, clo, ids, cellabs)

    def rep_edges(E: np.ndarray, S: np.ndarray) -> np.ndarray:
        a = lookup(np.broadcast_to(E[None, :, 0], (C, len(E))), np.broadcast_to(cells[:, None], (C, len(E), 2)))
        b = lookup(np.broadcast_to(E[None, :, 1], (C, len(E))), carry(S))
        ok = (a >= 0) & (b >= 0)
        return np.stack([a[ok], b[ok]], axis=1)

    underlay_edges = rep_edges(*tg.underlay_edges)
    rigid_edges = rep_edges(*tg.rigid_edges)
    T, TS = tg.underlay_triangles
    tri = lookup(np.broadcast_to(T[None], (C, *T.shape)), carry(TS))
    underlay_triangles = tri[(tri >= 0).all(axis=2)]
    # lines in stitching order (CSR, filled one unit line at a time)
    unit_len = np.array([len(ids) for ids, _ in tg.lines], dtype=np.int64)
    line_ptr = np.concatenate([[0], np.cumsum(unit_len[lk])]).astype(np.int64)
    # every point of every kept copy at once: copy r holds the points unit_ptr[lk[r]] + 0 .. unit_len[lk[r]] − 1
    unit_ids = np.concatenate([ids for ids, _ in tg.lines]).astype(np.int64)
    unit_sh = np.concatenate([sh for _, sh in tg.lines]).astype(np.int64).reshape(-1, 2)
    unit_ptr = np.concatenate([[0], np.cumsum(unit_len)[:-1]]).astype(np.int64)
    row = np.repeat(np.arange(len(lk)), unit_len[lk])
    point = unit_ptr[lk[row]] + np.arange(len(row)) - line_ptr[row]
    _, at = group.compose_grid(None, line_copy[row, 1:], None, unit_sh[point][:, None, :])
    line_idx = lookup(unit_ids[point], at[:, 0])
    # pleat faces (outer loops) and their angle triples: every loop's points carried to every cell at once
    loops = [(f, loop_k, ids, sh) for f in tg.pleat_faces if not f.wraps for loop_k, (ids, sh) in enumerate(f.loops)]
    p_loops, p_triples, p_rest, p_area_loops = [], [], [], []
    if loops:
        all_ids = np.concatenate([ids for *_, ids, _ in loops]).astype(np.int64)
        all_sh = np.concatenate([sh for *_, sh in loops]).astype(np.int64).reshape(-1, 2)
        g_all = lookup(np.broadcast_to(all_ids[None], (C, len(all_ids))), carry(all_sh))
        start = 0
        for f, loop_k, ids, sh in loops:
            P = tg.positions[ids] + sh @ tg.periods
            k = len(ids)
            trip = np.stack([np.roll(np.arange(k), 1), np.arange(k), np.roll(np.arange(k), -1)], axis=1)
            rest = _angles(P, trip)
            g = g_all[:, start : start + k]
            start += k
            if f.closed:
                full = g[(g >= 0).all(axis=1)]
                if loop_k == 0:
                    p_loops.append(full)
                p_area_loops.append(full)
            gt = g[:, trip]  # (C, k, 3)
            ok = (gt >= 0).all(axis=2)
            p_triples.append(gt[ok])
            p_rest.append(np.broadcast_to(rest, ok.shape)[ok])

    def csr(rows: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Loops given as (copies, k) blocks, in order: (pointers, indices)."""
        lens = (np.concatenate([np.full(len(r), r.shape[1], dtype=np.int64) for r in rows]) if rows
                else np.zeros(0, dtype=np.int64))
        ptr = np.concatenate([[0], np.cumsum(lens)]).astype(np.int64)
        idx = np.concatenate([r.ravel() for r in rows]).astype(np.int64) if rows else np.zeros(0, dtype=np.int64)
        return ptr, idx

    pleat_ptr, pleat_idx = csr(p_loops)
    pleat_angles = np.concatenate(p_triples).astype(np.int64) if p_triples else np.zeros((0, 3), dtype=np.int64)
    pleat_rest = np.concatenate(p_rest) if p_rest else np.zeros(0)
    area_ptr, area_idx = csr(p_area_loops)
    return PatternTangram(
        X_open=X_open, vertex_line=vertex_line, line_copy=line_copy, line_ptr=line_ptr, line_idx=line_idx,
        underlay_edges=underlay_edges, rigid_edges=rigid_edges, underlay_triangles=underlay_triangles,
        pleat_ptr=pleat_ptr, pleat_idx=pleat_idx, pleat_angles=pleat_angles, pleat_rest=pleat_rest,
        vertex_unit=U[vi], vertex_cell=cells[ci], area_ptr=area_ptr, area_idx=area_idx,
        vertex_rot=np.zeros(len(ci), dtype=np.int64), group=group,
    )


@dataclass(frozen=True, eq=False)
class FabricGrid:
    """The fabric grid of a whole pattern: underlay vertices (the PatternTangram's, first) plus the pleat
    vertices of complete faces, with the grid triangles between them.

    Attributes
    ----------
    n_underlay : int — vertices ``0 .. n_underlay−1`` are the PatternTangram's underlay vertices
    mvc_ptr, mvc_idx, mvc_w : CSR — each pleat vertex as mean value coordinates over underlay vertices
    triangles : (t, 3) int64 — grid triangles, counter-clockwise in the open fabric
    tri_pleat : (t,) int64 — pleat-face copy of each triangle (−1 for underlay faces)
    """

    n_underlay: int
    n: int
    mvc_ptr: np.ndarray
    mvc_idx: np.ndarray
    mvc_w: np.ndarray
    triangles: np.ndarray
    tri_pleat: np.ndarray

    def positions(self, Y_underlay: np.ndarray) -> np.ndarray:
        """(n, d) — all grid vertices from the underlay positions (pleat vertices by their MVC)."""
        Y = np.asarray(Y_underlay)
        out = np.zeros((self.n, Y.shape[1]))
        out[: self.n_underlay] = Y
        seg = np.repeat(np.arange(self.n - self.n_underlay), np.diff(self.mvc_ptr))
        acc = np.zeros((self.n - self.n_underlay, Y.shape[1]))
        np.add.at(acc, seg, self.mvc_w[:, None] * Y[self.mvc_idx])
        out[self.n_underlay :] = acc
        return out


def fabric_grid(tg: Tangram, pt: PatternTangram) -> FabricGrid:
    """Replicate the unit cell's grid triangles over the cells of a PatternTangram."""
    n_grid = len(tg.positions)
    group = pt.group if pt.group is not None else SymmetryGroup.translational(tg.periods)
    cells_used = pt.vertex_cell
    lo = cells_used.min(axis=0) - 2
    hi = cells_used.max(axis=0) + 2
    CA, CB = hi - lo + 1
    gid = np.full((CA, CB, n_grid), -1, dtype=np.int64)
    gid[pt.vertex_cell[:, 0] - lo[0], pt.vertex_cell[:, 1] - lo[1], pt.vertex_unit] = np.arange(len(pt.X_open))

    def lookup(ids: np.ndarray, cellabs: np.ndarray) -> np.ndarray:
        return _lookup(gid, lo, ids, cellabs)

    ca, cb = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    cells = np.stack([ca.ravel(), cb.ravel()], axis=1)

    def carry(at: np.ndarray, S: np.ndarray) -> np.ndarray:
        """(len(at), ..., 2) — references lifted by ``S`` (..., 2) inside the cell, carried to the cells ``at``."""
        _, out = group.compose_grid(None, at, None, S.reshape(-1, 2))
        return out.reshape(len(at), *S.shape)

    n = len(pt.X_open)
    lens, idx, wts = [], [], []
    for v, (fi, w, sv) in sorted(tg.pleat_vertex_mvc.items()):
        ids, sh = tg.faces[fi].outer
        _, sv_inv = group.inverse(np.zeros(1, dtype=np.int64), sv[None])
        g = lookup(np.broadcast_to(ids[None], (len(cells), len(ids))), carry(carry(cells, sv_inv)[:, 0], sh))
        ok = np.flatnonzero((g >= 0).all(axis=1))
        rel = cells[ok] - lo
        gid[rel[:, 0], rel[:, 1], v] = n + np.arange(len(ok))
        n += len(ok)
        idx.append(g[ok].ravel())
        wts.append(np.tile(w, len(ok)))
        lens.append(np.full(len(ok), len(ids), dtype=np.int64))
    T, TS = tg.triangles
    tri = lookup(np.broadcast_to(T[None], (len(cells), *T.shape)), carry(cells, TS))
    keep = (tri >= 0).all(axis=2)
    faces = np.broadcast_to(tg.tri_face[None], keep.shape)[keep]
    kind_pleat = np.array([f.kind == "pleat" for f in tg.faces])
    cell_of = np.broadcast_to(np.arange(len(cells))[:, None], keep.shape)[keep]
    # a pleat-face copy is identified by (face, cell of the triangle − its lift): use the triangle's own cell
    # shifted by the face's normalisation so that all triangles of one copy agree
    offs = tg._tri_offsets[np.broadcast_to(np.arange(len(T))[None], keep.shape)[keep]]
    lift = np.array([f.lift_shift for f in tg.faces])[faces]
    _, lift_inv = group.inverse(np.zeros(len(lift), dtype=np.int64), lift)
    anchor = cells[cell_of] + offs + lift_inv
    # one id per (pleat face, anchor) in lexicographic order; underlay triangles get -1
    is_p = kind_pleat[faces]
    rows = np.where(is_p[:, None], np.stack([faces, anchor[:, 0], anchor[:, 1]], axis=1), -1)
    (rank,) = row_ids(rows)
    tri_pleat = np.where(is_p, rank - (1 if (~is_p).any() else 0), -1)
    return FabricGrid(
        n_underlay=len(pt.X_open), n=n,
        mvc_ptr=np.concatenate([[0], np.cumsum(np.concatenate(lens))]).astype(np.int64) if lens
        else np.zeros(1, dtype=np.int64),
        mvc_idx=np.concatenate(idx) if idx else np.zeros(0, dtype=np.int64),
        mvc_w=np.concatenate(wts) if wts else np.zeros(0),
        triangles=tri[keep], tri_pleat=tri_pleat.astype(np.int64),
    )
