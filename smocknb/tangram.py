"""The Tangram graph of a smocking pattern (Sec. 4.1–4.2, Def. 4.1–4.2).

The fabric grid is triangulated; underlay edges (grid edges and cell diagonals joining two different
stitching lines at their minimum distance) cut it into *graph faces*. A face is a **pleat face** when it
contains a stitching line (an edge joining two points of one line) or a pleat vertex, and an **underlay
face** otherwise. Underlay faces are triangulated by the grid triangles; their edges that are not underlay
edges are the diagonals added for rigidity (Sec. 4.3).

Periodic unit cells and finite patterns share one representation: every reference to a vertex carries an
integer lattice shift ``s``, and an edge ``(i, j, s)`` is the vector ``x_j + s @ T - x_i`` for the period
vectors ``T`` (rows). For a finite pattern all shifts are zero.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .errors import PatternError
from .geometry.mvc import ear_clip, mean_value_coordinates, polygon_area, polygon_areas
from .pattern import FinitePattern, UnitPattern
from .symmetry import EdgeKeyer, Lattice


@dataclass(frozen=True)
class TangramFace:
    """One graph face. ``loops[k]`` is an ordered boundary loop of lifted vertices (ids, shifts)."""

    kind: str  # "underlay" | "pleat"
    loops: tuple[tuple[np.ndarray, np.ndarray], ...]
    closed: bool  # a disk bounded by underlay edges only (False at the fabric border or when wrapping)
    triangles: np.ndarray  # indices into Tangram.triangles
    wraps: bool = False  # the face wraps around the period (an infinite strip in the tiled pattern)
    lift_shift: tuple[int, int] = (0, 0)  # subtracted from the triangles' lifts to place the face in the base cell

    @property
    def outer(self) -> tuple[np.ndarray, np.ndarray]:
        return self.loops[0]


@dataclass(frozen=True, eq=False)
class Tangram:
    """Tangram graph of a periodic unit cell or of a finite pattern.

    Attributes
    ----------
    positions : (n, 2) float64
        Open (fabric) positions of all grid vertices (base copies).
    periods : (2, 2) float64
        Period vectors as rows (zeros for a finite pattern).
    line_of : (n,) int64
        Stitching line of each grid vertex (-1: pleat vertex).
    line_shift : (n, 2) int64
        Lattice shift at which a vertex occurs in its line's canonical copy.
    lines : tuple of ((k,) int64, (k, 2) int64)
        Stitching lines in stitching order as lifted vertices.
    underlay : (n_u,) int64
        Grid ids of the underlay vertices; ``uid`` maps grid id -> underlay index (-1 for pleat vertices).
    underlay_edges, rigid_edges, stitch_edges : ((e, 2) int64, (e, 2) int64)
        Edges as grid ids and the shift of the second end. ``rigid_edges`` = underlay edges plus the edges
        of the underlay-face triangulation (Eq. 1b); ``stitch_edges`` join consecutive points of a line.
    triangles : ((t, 3) int64, (t, 3, 2) int64)
        Triangulated fabric grid with lifted corners; ``tri_face`` gives each triangle's face.
    underlay_triangles : ((u, 3) int64, (u, 3, 2) int64)
        Triangulation of the underlay faces over underlay vertices (Sec. 4.3: diagonals make them rigid).
    faces : tuple of TangramFace
    """

    source: Any
    periodic: bool
    positions: np.ndarray
    periods: np.ndarray
    line_of: np.ndarray
    line_shift: np.ndarray
    lines: tuple[tuple[np.ndarray, np.ndarray], ...]
    underlay_edges: tuple[np.ndarray, np.ndarray]
    rigid_edges: tuple[np.ndarray, np.ndarray]
    stitch_edges: tuple[np.ndarray, np.ndarray]
    triangles: tuple[np.ndarray, np.ndarray]
    tri_face: np.ndarray
    underlay_triangles: tuple[np.ndarray, np.ndarray]
    faces: tuple[TangramFace, ...]
    warnings: tuple[str, ...] = field(default=())

    # ------------------------------------------------------------------ derived
    @cached_property
    def underlay(self) -> np.ndarray:
        out = np.flatnonzero(self.line_of >= 0)
        out.flags.writeable = False
        return out

    @cached_property
    def uid(self) -> np.ndarray:
        out = np.full(len(self.positions), -1, dtype=np.int64)
        out[self.underlay] = np.arange(len(self.underlay))
        out.flags.writeable = False
        return out

    @property
    def X_open(self) -> np.ndarray:
        """(n_u, 2) float64 — open positions of the underlay vertices."""
        return self.positions[self.underlay]

    @property
    def n_lines(self) -> int:
        return len(self.lines)

    @cached_property
    def underlay_faces(self) -> tuple[TangramFace, ...]:
        return tuple(f for f in self.faces if f.kind == "underlay")

    @cached_property
    def pleat_faces(self) -> tuple[TangramFace, ...]:
        return tuple(f for f in self.faces if f.kind == "pleat")

    @cached_property
    def pleat_vertex_mvc(self) -> dict[int, tuple[int, np.ndarray, np.ndarray]]:
        """Mean value coordinates of every pleat vertex inside a bounded face.

        Maps grid id -> (face index, (k,) weights over ``faces[face].outer``, (2,) lattice shift of the vertex
        in the face's lift), computed in the open configuration so that ``x = Σ w_i x_i`` there (Sec. 6,
        Fig. 20). In a tiled pattern the copy of the vertex in cell ``c`` belongs to the face copy whose loop
        is lifted by ``c − shift``.
        """
        out: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}
        tri, tri_s = self.triangles
        offsets = self._tri_offsets
        for t in range(len(tri)):
            fi = int(self.tri_face[t])
            face = self.faces[fi]
            if not face.closed:
                continue
            for c in range(3):
                v = int(tri[t, c])
                if self.line_of[v] >= 0 or v in out:
                    continue
                sv = tri_s[t, c] + offsets[t] - np.asarray(face.lift_shift)
                p = self.positions[v] + sv @ self.periods
                poly = self.lift(*face.outer)
                out[v] = (fi, mean_value_coordinates(poly, p), sv)
        return out

    @cached_property
    def pleat_face_centers(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Per closed pleat face: (open centre point (2,), MVC weights over its outer loop)."""
        out = {}
        for fi, face in enumerate(self.faces):
            if face.kind == "pleat" and face.closed:
                poly = self.lift(*face.outer)
                c = poly.mean(axis=0)
                out[fi] = (c, mean_value_coordinates(poly, c))
        return out

    _tri_offsets: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64), repr=False)

    # ------------------------------------------------------------------ helpers
    def lift(self, ids: np.ndarray, shifts: np.ndarray, X: np.ndarray | None = None,
             periods: np.ndarray | None = None) -> np.ndarray:
        """Positions of lifted vertices in a configuration ``X`` (grid positions, default open)."""
        X = self.positions if X is None else X
        T = self.periods if periods is None else periods
        return X[ids] + np.asarray(shifts, dtype=np.float64) @ T

    def summary(self) -> dict[str, Any]:
        return {
            "lines": self.n_lines,
            "underlay_vertices": len(self.underlay),
            "underlay_edges": len(self.underlay_edges[0]),
            "rigid_edges": len(self.rigid_edges[0]),
            "underlay_faces": len(self.underlay_faces),
            "pleat_faces": len(self.pleat_faces),
        }

    def __repr__(self) -> str:
        s = self.summary()
        kind = "periodic cell" if self.periodic else "finite pattern"
        return (f"Tangram({kind}: {s['lines']} lines, {s['underlay_vertices']} underlay vertices, "
                f"{s['underlay_edges']} underlay edges, {s['underlay_faces']} underlay faces, "
                f"{s['pleat_faces']} pleat faces)")

    def _repr_svg_(self) -> str:
        from .svg import tangram_svg

        return tangram_svg(self)


# ---------------------------------------------------------------------- construction


UNDERLAY_RULES = ("nearest", "all")


def build_tangram(pattern: UnitPattern | FinitePattern, underlay_rule: str = "nearest") -> Tangram:
    """Tangram graph of a unit pattern (one periodic cell) or of a finite pattern.

    ``underlay_rule`` says which candidate edges (grid edges and cell diagonals) joining two different
    stitching lines are underlay edges (Def. 4.1): ``"nearest"`` (the default) keeps, for each pair of lines,
    only those at the pair's minimum distance; ``"all"`` keeps every one, as Def. 4.1 reads literally. The
    two are compared over the pattern library by ``bench/underlay_rules.py`` (README).
    """
    if underlay_rule not in UNDERLAY_RULES:
        raise PatternError(f"underlay_rule must be one of {', '.join(UNDERLAY_RULES)}; got {underlay_rule!r}.")
    if isinstance(pattern, UnitPattern):
        return _build(pattern, *_periodic_grid(pattern), rule=underlay_rule)
    if isinstance(pattern, FinitePattern):
        return _build(pattern, *_finite_grid(pattern), rule=underlay_rule)
    raise PatternError(f"expected a UnitPattern or FinitePattern; got {type(pattern).__name__}.")


def _periodic_grid(p: UnitPattern):
    X, Y = p.grid
    mx, my = np.meshgrid(np.arange(X), np.arange(Y))
    gx, gy = mx.ravel(), my.ravel()
    positions = p.grid_positions(gx, gy)
    periods = p.periods

    def vid(x, y):
        x = np.asarray(x)
        y = np.asarray(y)
        return (y % Y) * X + (x % X), np.stack([x // X, y // Y], axis=-1)

    corners = [(gx, gy), (gx + 1, gy), (gx + 1, gy + 1), (gx, gy + 1)]
    q_ids, q_sh = zip(*(vid(cx, cy) for cx, cy in corners), strict=True)
    quads = np.stack(q_ids, axis=1)
    quad_shifts = np.stack(q_sh, axis=1)
    lens = [len(line) for line in p.lines]
    pts = np.concatenate([np.asarray(line).reshape(-1, 2) for line in p.lines]) if lens else np.zeros((0, 2), int)
    l_ids, l_sh = vid(pts[:, 0], pts[:, 1])  # every line point at once, then split by line
    cut = np.cumsum(lens)[:-1]
    lines = (list(zip(np.split(l_ids.astype(np.int64), cut), np.split(l_sh.astype(np.int64), cut), strict=True))
             if lens else [])
    if p.lattice == "triangular":
        # each rhombic cell is two unit triangles (bl, br, tl) and (br, tr, tl); candidates are their sides
        split = [[0, 1, 3], [1, 2, 3]]
        tris = np.concatenate([quads[:, s] for s in split])
        tri_shifts = np.concatenate([quad_shifts[:, s] for s in split])
        cand = [(0, 1), (1, 2), (2, 0)]
        ci = np.concatenate([tris[:, a] for a, _ in cand])
        cj = np.concatenate([tris[:, b] for _, b in cand])
        cs = np.concatenate([tri_shifts[:, b] - tri_shifts[:, a] for a, b in cand])
        empty = np.zeros((0, 4), dtype=np.int64)
        return (True, positions, periods, empty, np.zeros((0, 4, 2), dtype=np.int64), tris, tri_shifts, lines,
                (ci, cj, cs))
    # candidate edges: sides and both diagonals of every cell
    cand = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3)]
    ci = np.concatenate([quads[:, a] for a, _ in cand])
    cj = np.concatenate([quads[:, b] for _, b in cand])
    cs = np.concatenate([quad_shifts[:, b] - quad_shifts[:, a] for a, b in cand])
    return (True, positions, periods, quads, quad_shifts, np.zeros((0, 3), dtype=np.int64),
            np.zeros((0, 3, 2), dtype=np.int64), lines, (ci, cj, cs))


def _finite_grid(p: FinitePattern):
    quads = np.array([f for f in p.faces if len(f) == 4], dtype=np.int64).reshape(-1, 4)
    tris = np.array([f for f in p.faces if len(f) == 3], dtype=np.int64).reshape(-1, 3)
    lines = [(line.astype(np.int64), np.zeros((len(line), 2), dtype=np.int64)) for line in p.lines]
    E = p.candidate_edges()
    zeros = np.zeros((len(E), 2), dtype=np.int64)
    # orient faces counter-clockwise
    def ccw(F):
        if len(F) == 0:
            return F
        area = polygon_areas(p.vertices[F])
        F = F.copy()
        F[area < 0] = F[area < 0, ::-1]
        return F
    quads, tris = ccw(quads), ccw(tris)
    return (False, p.vertices, np.zeros((2, 2)), quads, np.zeros((*quads.shape, 2), dtype=np.int64),
            tris, np.zeros((*tris.shape, 2), dtype=np.int64), lines, (E[:, 0], E[:, 1], zeros))


class _TranslationKeyer(EdgeKeyer):
    """The keys of :class:`EdgeKeyer` for edges without rotations, in a few array operations.

    ``(i, j, s) ~ (j, i, −s)``: the canonical end is the one with the smaller ``(a, b)`` and, for a loop
    ``(i, i, s)``, the lexicographically larger translation (as :func:`smocknb.symmetry.canonical_edges`).
    """

    def __call__(self, i: np.ndarray, j: np.ndarray, s: np.ndarray, k: np.ndarray | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        if k is not None or self.N != 1:
            return super().__call__(i, j, s, k)
        i = np.asarray(i, dtype=np.int64).ravel()
        j = np.asarray(j, dtype=np.int64).ravel()
        s = np.asarray(s, dtype=np.int64).reshape(-1, 2)
        s0, s1 = s[:, 0], s[:, 1]
        flip = (j < i) | ((j == i) & ((s0 < 0) | ((s0 == 0) & (s1 < 0))))
        a, b = np.where(flip, j, i), np.where(flip, i, j)
        t0, t1 = np.where(flip, -s0, s0), np.where(flip, -s1, s1)
        if len(a):
            big = int(max(np.abs(t0).max(), np.abs(t1).max()))
            if big > self.bound:
                raise PatternError(f"an edge spans {big} periods, more than the {self.bound} this Tangram was "
                                   "keyed for.")
        return ((a * self.n + b) * self.base + t0 + self.bound) * self.base + t1 + self.bound, flip


@dataclass(frozen=True, eq=False)
class _Grid:
    """The triangulated fabric grid every construction step reads (base copies, lifted references)."""

    periodic: bool
    positions: np.ndarray  # (n, 2)
    periods: np.ndarray  # (2, 2)
    line_of: np.ndarray  # (n,) stitching line of each grid vertex, -1 for pleat vertices
    line_shift: np.ndarray  # (n, 2) lattice shift of each vertex in its line's canonical copy
    keys: EdgeKeyer  # keys of lifted edges (i, j, s)

    def same_line(self, i: np.ndarray, j: np.ndarray, s: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For lifted edges: (joins two points of one line copy, line of i, line of j, relative line shift)."""
        li, lj = self.line_of[i], self.line_of[j]
        rel = s - self.line_shift[j] + self.line_shift[i]
        same = (li == lj) & (li >= 0) & np.all(rel == 0, axis=1)
        return same, li, lj, rel

    def lengths(self, i: np.ndarray, j: np.ndarray, s: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self.positions[j] + s @ self.periods - self.positions[i], axis=1)


@dataclass(frozen=True, eq=False)
class _Candidates:
    """Deduplicated candidate edges (sorted by key) and which are underlay edges or stitching-line edges."""

    key: np.ndarray
    i: np.ndarray
    j: np.ndarray
    s: np.ndarray
    is_under: np.ndarray
    is_stitch: np.ndarray

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Index of each key among the candidates (-1 where absent)."""
        pos = np.minimum(np.searchsorted(self.key, keys), len(self.key) - 1)
        return np.where(self.key[pos] == keys, pos, -1)


@dataclass(frozen=True, eq=False)
class _HalfEdges:
    """Half-edges of the triangulated grid: half-edge ``3t + c`` runs from corner c of triangle t to c + 1."""

    start: np.ndarray
    end: np.ndarray
    shift: np.ndarray  # (h, 2) lattice shift of the end relative to the start
    key: np.ndarray
    twin: np.ndarray  # -1 at the fabric border
    separates: np.ndarray  # an underlay edge that bounds graph faces
    stitch: np.ndarray  # joins two points of one line copy


def _build(source, periodic, positions, periods, quads, quad_shifts, tris, tri_shifts, lines, cand, *,
           rule: str = "nearest") -> Tangram:
    """Build the Tangram graph step by step, in the order of Sec. 4.1–4.3 of the paper."""
    grid = _index_lines(periodic, positions, periods, lines, cand, quad_shifts, tri_shifts)
    C = _underlay_candidates(grid, *cand, rule=rule, quads=quads, quad_shifts=quad_shifts)  # Def. 4.1
    T, TS, crossing_d1, crossing_tris = _triangulate_cells(grid, C, quads, quad_shifts, tris, tri_shifts)
    H = _half_edges(grid, C, T, TS, crossing_d1)
    n_comp, comp, parent = _graph_faces(H, len(T), periodic)
    offsets, wraps = _consistent_lifts(periodic, len(T), n_comp, comp, H.twin, H.separates, TS, parent)
    warnings: list[str] = []
    has_stitch, has_pleat_v, on_border = _classify_faces(grid, H, T, TS, comp, n_comp, lines, warnings)  # Def. 4.2
    loops_of = _boundary_loops(H, TS, offsets, comp, n_comp)
    faces, comp_to_face = _faces(grid, loops_of, comp, wraps, has_stitch, on_border)
    tri_face = comp_to_face[comp]
    _check_crossing_diagonals(grid, faces, tri_face, T, crossing_tris, warnings)
    U, US = _underlay_triangulation(faces, comp_to_face, has_pleat_v, T, TS, grid.line_of, positions, periods,
                                    periodic)  # Sec. 4.3
    underlay_edges, rigid_edges, stitch_edges = _edge_sets(grid, C, U, US, lines)

    def ro(a):
        a = np.ascontiguousarray(a)
        a.flags.writeable = False
        return a

    return Tangram(
        source=source,
        periodic=periodic,
        positions=ro(positions),
        periods=ro(periods),
        line_of=ro(grid.line_of),
        line_shift=ro(grid.line_shift),
        lines=tuple((ro(i), ro(s)) for i, s in lines),
        underlay_edges=(ro(underlay_edges[0]), ro(underlay_edges[1])),
        rigid_edges=(ro(rigid_edges[0]), ro(rigid_edges[1])),
        stitch_edges=(ro(stitch_edges[0]), ro(stitch_edges[1])),
        triangles=(ro(T), ro(TS)),
        tri_face=ro(tri_face),
        underlay_triangles=(ro(U), ro(US)),
        faces=tuple(faces),
        warnings=tuple(warnings),
        _tri_offsets=ro(offsets),
    )


def _index_lines(periodic: bool, positions: np.ndarray, periods: np.ndarray, lines, cand, quad_shifts: np.ndarray,
                 tri_shifts: np.ndarray) -> _Grid:
    """Step 0: the line of every grid vertex and the edge keyer, sized by the largest shift in use."""
    n = len(positions)
    line_sh = [np.abs(sh).max(initial=0) for _, sh in lines]
    bound = 2 * int(max(np.abs(cand[2]).max(initial=0), np.abs(quad_shifts).max(initial=0),
                        np.abs(tri_shifts).max(initial=0), *line_sh, 0)) + 2
    line_of = np.full(n, -1, dtype=np.int64)
    line_shift = np.zeros((n, 2), dtype=np.int64)
    for k, (ids, sh) in enumerate(lines):
        line_of[ids] = k
        line_shift[ids] = sh
    return _Grid(periodic, positions, periods, line_of, line_shift, _TranslationKeyer(n, bound))


def _underlay_candidates(grid: _Grid, ci: np.ndarray, cj: np.ndarray, cs: np.ndarray, *,
                         rule: str = "nearest", quads: np.ndarray | None = None,
                         quad_shifts: np.ndarray | None = None) -> _Candidates:
    """Step 1 (Def. 4.1): underlay edges are the candidate edges (grid edges and cell diagonals) that join two
    different stitching-line copies at their minimum distance (``rule="all"``: every one that joins two).

    A cell diagonal that crosses a stitching-line edge (the cell's other diagonal joins two points of one line
    copy) is no candidate: the underlay edges must cut the flat fabric into faces with every stitching line
    inside a pleat face (Def. 4.2), and such a diagonal would split the cell into two rigid underlay triangles
    whose free corners the stitch must bring together, which only a flipped triangle can do.
    """
    ckey, _ = grid.keys(ci, cj, cs)
    ckey, first = np.unique(ckey, return_index=True)
    ci, cj, cs = ci[first], cj[first], cs[first]
    clen = grid.lengths(ci, cj, cs)
    same, li, lj, rel = grid.same_line(ci, cj, cs)
    between = (li >= 0) & (lj >= 0) & ~same
    if quads is not None and len(quads) and quad_shifts is not None:
        between &= ~_crosses_stitch(grid, ckey, same, quads, quad_shifts)
    pair_keys = _TranslationKeyer(max(int(grid.line_of.max(initial=-1)) + 1, 1), grid.keys.bound)
    pkey, _ = pair_keys(np.where(between, li, 0), np.where(between, lj, 0), np.where(between[:, None], rel, 0))
    is_under = np.zeros(len(ci), dtype=bool)
    if rule == "all":
        is_under[between] = True
    elif between.any():
        pk = pkey[between]
        uk, inv = np.unique(pk, return_inverse=True)
        dmin = np.full(len(uk), np.inf)
        np.minimum.at(dmin, inv, clen[between])
        scale = max(float(np.max(clen)), 1.0)
        is_under[between] = clen[between] <= dmin[inv] + 1e-9 * scale
    return _Candidates(ckey, ci, cj, cs, is_under, same)


def _crosses_stitch(grid: _Grid, ckey: np.ndarray, same: np.ndarray, quads: np.ndarray,
                    quad_shifts: np.ndarray) -> np.ndarray:
    """For the candidates (sorted keys ``ckey``): the cell diagonals whose cell's other diagonal is a candidate
    joining two points of one line copy (``same``)."""
    out = np.zeros(len(ckey), dtype=bool)
    s = quad_shifts

    def find(keys: np.ndarray) -> np.ndarray:
        pos = np.minimum(np.searchsorted(ckey, keys), len(ckey) - 1)
        return np.where(ckey[pos] == keys, pos, -1)

    d1 = find(grid.keys(quads[:, 0], quads[:, 2], s[:, 2] - s[:, 0])[0])
    d2 = find(grid.keys(quads[:, 1], quads[:, 3], s[:, 3] - s[:, 1])[0])
    st1 = (d1 >= 0) & same[np.maximum(d1, 0)]
    st2 = (d2 >= 0) & same[np.maximum(d2, 0)]
    out[d2[st1 & (d2 >= 0)]] = True
    out[d1[st2 & (d1 >= 0)]] = True
    return out


def _triangulate_cells(grid: _Grid, C: _Candidates, quads: np.ndarray, quad_shifts: np.ndarray, tris: np.ndarray,
                       tri_shifts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Step 2: split every grid cell into two triangles along its underlay (else stitching) diagonal.

    Returns triangles (t, 3), their lifts (t, 3, 2), the candidates that are the first diagonal of a cell
    whose two diagonals are both underlay edges (such a cell is a rigid quad of four lines: it is split along
    one diagonal, which then does not separate faces) and those cells' triangle indices.
    """
    tri_list, tri_sh_list = [], []
    crossing_d1 = np.empty(0, dtype=np.int64)
    crossing_tris = np.empty(0, dtype=np.int64)
    if len(quads):
        s = quad_shifts
        d1 = C.lookup(grid.keys(quads[:, 0], quads[:, 2], s[:, 2] - s[:, 0])[0])
        d2 = C.lookup(grid.keys(quads[:, 1], quads[:, 3], s[:, 3] - s[:, 1])[0])
        u1 = (d1 >= 0) & C.is_under[np.maximum(d1, 0)]
        u2 = (d2 >= 0) & C.is_under[np.maximum(d2, 0)]
        st2 = (d2 >= 0) & C.is_stitch[np.maximum(d2, 0)]
        crossing = u1 & u2
        crossing_d1 = d1[crossing]
        crossing_tris = np.flatnonzero(crossing)
        use1 = u1 | (~u2 & (st2 | (d1 >= 0)))
        a = np.where(use1[:, None], quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
        b = np.where(use1[:, None], quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
        sa = np.where(use1[:, None, None], s[:, [0, 1, 2]], s[:, [0, 1, 3]])
        sb = np.where(use1[:, None, None], s[:, [0, 2, 3]], s[:, [1, 2, 3]])
        tri_list += [a, b]
        tri_sh_list += [sa, sb]
    if len(tris):
        tri_list.append(np.asarray(tris))
        tri_sh_list.append(np.asarray(tri_shifts, dtype=np.int64).reshape(-1, 3, 2))
    T = np.concatenate(tri_list).astype(np.int64)
    TS = np.concatenate(tri_sh_list).astype(np.int64)
    return T, TS, crossing_d1, crossing_tris


def _half_edges(grid: _Grid, C: _Candidates, T: np.ndarray, TS: np.ndarray, crossing_d1: np.ndarray) -> _HalfEdges:
    """Step 3: half-edges of the triangles, their twins, and which of them are face-separating underlay edges."""
    h_from = T.ravel()
    h_to = T[:, [1, 2, 0]].ravel()
    h_shift = (TS[:, [1, 2, 0]] - TS).reshape(-1, 2)
    h_key, _ = grid.keys(h_from, h_to, h_shift)
    uk, inv, counts = np.unique(h_key, return_inverse=True, return_counts=True)
    if counts.max() > 2:
        e = int(np.flatnonzero(counts > 2)[0])
        a = int(h_from[np.flatnonzero(inv == e)[0]])
        raise PatternError(f"the fabric grid is non-manifold at vertex {a}: an edge is shared by more than two faces.")
    order = np.argsort(inv, kind="stable")
    twin = np.full(len(h_key), -1, dtype=np.int64)
    starts = np.searchsorted(inv[order], np.arange(len(uk)))
    paired = counts == 2
    h1 = order[starts[paired]]
    h2 = order[starts[paired] + 1]
    twin[h1] = h2
    twin[h2] = h1
    pos = C.lookup(h_key)
    h_under = (pos >= 0) & C.is_under[np.maximum(pos, 0)]
    h_sep = h_under & ~np.isin(pos, crossing_d1)
    same_h, *_ = grid.same_line(h_from, h_to, h_shift)
    return _HalfEdges(h_from, h_to, h_shift, h_key, twin, h_sep, same_h)


def _graph_faces(H: _HalfEdges, nt: int, periodic: bool = False) -> tuple[int, np.ndarray, np.ndarray | None]:
    """Step 4: graph faces are the triangles connected across interior edges that are not underlay edges.

    Returns the number of faces, the face of every triangle (numbered in the order of their first triangles)
    and, for a periodic cell, every triangle's parent in a breadth-first tree of its face from the face's
    first triangle (the first triangle is its own parent); None for a finite pattern."""
    joins = (H.twin >= 0) & ~H.separates
    hs = np.flatnonzero(joins)
    if not periodic:
        A = sp.coo_matrix((np.ones(len(hs)), (hs // 3, H.twin[hs] // 3)), shape=(nt, nt))
        n_comp, comp = connected_components(A, directed=False)
        return int(n_comp), comp, None
    # joins come in twin pairs, so the graph is symmetric; half-edges are numbered by triangle: CSR directly
    indptr = np.concatenate([[0], np.cumsum(np.bincount(hs // 3, minlength=nt))])
    G = sp.csr_matrix((np.ones(len(hs)), H.twin[hs] // 3, indptr), shape=(nt, nt))
    comp = np.full(nt, -1, dtype=np.int32)
    parent = np.arange(nt, dtype=np.int64)
    n_comp, r = 0, 0
    while r < nt:  # one breadth-first search per face, from its first triangle
        order, pred = breadth_first_order(G, r, directed=True, return_predecessors=True)
        comp[order] = n_comp
        parent[order[1:]] = pred[order[1:]]
        n_comp += 1
        while r < nt and comp[r] >= 0:
            r += 1
    return n_comp, comp, parent


def _classify_faces(grid: _Grid, H: _HalfEdges, T: np.ndarray, TS: np.ndarray, comp: np.ndarray, n_comp: int,
                    lines, warnings: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 5 (Def. 4.2): a face is a pleat face when it holds a stitching-line edge (a grid edge, or a longer
    segment located by sample points) or a pleat vertex. Returns (has stitch, has pleat vertex, on border);
    a segment stitched across a notch of a finite fabric's outline adds to ``warnings``."""
    positions, periods = grid.positions, grid.periods
    h_comp = comp[np.arange(len(H.key)) // 3]
    has_stitch = np.zeros(n_comp, dtype=bool)
    np.logical_or.at(has_stitch, h_comp, H.stitch)
    seg_i = np.concatenate([ids[:-1] for ids, _ in lines])
    seg_j = np.concatenate([ids[1:] for ids, _ in lines])
    seg_s = np.concatenate([sh[1:] - sh[:-1] for _, sh in lines])
    seg_key, _ = grid.keys(seg_i, seg_j, seg_s)
    long = ~np.isin(seg_key, H.key)
    if long.any():
        a = positions[seg_i[long]]
        b = positions[seg_j[long]] + seg_s[long] @ periods
        samples = np.concatenate([a + (b - a) * t for t in (0.25, 0.5, 0.75)])
        hits = _locate_all(samples, positions, periods, T, TS, grid.periodic)
        found = (hits >= 0).any(axis=1)
        if not found.all():
            # A finite fabric with a notch in its outline (a letter's inner corner) may be stitched across
            # the notch: the thread spans the gap and the segment lies in no face there. Only the faces the
            # segment does cross hold the stitch; the gap closes with the line (Eq. 1c needs no face).
            if grid.periodic:  # pragma: no cover - a periodic grid covers the plane
                raise PatternError("a stitching segment leaves the fabric grid; check the pattern's lines.")
            out = np.flatnonzero(long)[np.unique(np.flatnonzero(~found) % int(long.sum()))]
            a0 = positions[seg_i[out[0]]]
            warnings.append(f"{len(out)} stitching segment(s) cross outside the fabric (a notch of its outline), "
                            f"the first from ({a0[0]:g}, {a0[1]:g}); the thread spans the gap")
        # a sample on an edge or corner between different faces (a segment running along the faces' border)
        # marks none of them
        hits = hits[found]
        hc = np.where(hits >= 0, comp[np.maximum(hits, 0)], -1)
        first = hc[np.arange(len(hc)), np.argmax(hits >= 0, axis=1)]
        one_face = np.all((hc < 0) | (hc == first[:, None]), axis=1)
        has_stitch[first[one_face]] = True
    has_pleat_v = np.zeros(n_comp, dtype=bool)
    np.logical_or.at(has_pleat_v, np.repeat(comp, 3), grid.line_of[T.ravel()] < 0)
    on_border = np.zeros(n_comp, dtype=bool)
    np.logical_or.at(on_border, h_comp, H.twin < 0)
    return has_stitch, has_pleat_v, on_border


def _boundary_loops(H: _HalfEdges, TS: np.ndarray, offsets: np.ndarray, comp: np.ndarray, n_comp: int
                    ) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Step 6: the boundary loops of every face, as lifted vertices, walking from boundary half-edge to the next
    one around its end vertex. Ids along a loop are lifted by walking it, so a face that wraps the period gets
    an open strip."""
    is_b = H.separates | (H.twin < 0)
    bh = np.flatnonzero(is_b)
    nh = len(H.key)
    tri_next = (np.arange(nh) // 3) * 3 + (np.arange(nh) + 1) % 3
    g = tri_next[bh]
    for _ in range(64):
        m = ~is_b[g]
        if not m.any():
            break
        g[m] = tri_next[H.twin[g[m]]]
    else:  # pragma: no cover - a fan of > 64 triangles around one vertex
        raise PatternError("a grid vertex has more than 64 triangles around it; the fabric grid is malformed.")
    nxt = np.full(nh, -1, dtype=np.int64)
    nxt[bh] = g
    loops_of: list[list[tuple[np.ndarray, np.ndarray]]] = [[] for _ in range(n_comp)]
    visited = np.zeros(nh, dtype=bool)
    lifted_from = TS.reshape(-1, 2) + np.repeat(offsets, 3, axis=0)
    for h0 in bh:
        if visited[h0]:
            continue
        ids, shs = [], []
        h = int(h0)
        cur = lifted_from[h].copy()
        while not visited[h]:
            visited[h] = True
            ids.append(int(H.start[h]))
            shs.append(cur.copy())
            cur = cur + H.shift[h]
            h = int(nxt[h])
        loops_of[int(comp[h0 // 3])].append((np.array(ids, dtype=np.int64), np.array(shs, dtype=np.int64)))
    return loops_of


def _faces(grid: _Grid, loops_of, comp: np.ndarray, wraps: np.ndarray, has_stitch: np.ndarray,
           on_border: np.ndarray) -> tuple[list[TangramFace], np.ndarray]:
    """Step 7: one TangramFace per component, lifted so that its open centroid lies in the base cell, with its
    outer loop first. Returns the faces and the face index of every component."""
    positions, periods = grid.positions, grid.periods
    faces: list[TangramFace] = []
    comp_to_face = np.full(len(loops_of), -1, dtype=np.int64)
    order_t = np.argsort(comp, kind="stable")
    tris_of = np.split(order_t, np.cumsum(np.bincount(comp, minlength=len(loops_of)))[:-1])
    kk_of = np.zeros((len(loops_of), 2), dtype=np.int64)
    lifted = [c for c, loops in enumerate(loops_of) if loops and grid.periodic and not wraps[c]]
    if lifted:  # the cell of every face's open centroid, all at once
        means = np.array([(positions[loops_of[c][0][0]] + loops_of[c][0][1] @ periods).mean(axis=0)
                          for c in lifted])
        kk_of[lifted] = np.floor(np.linalg.solve(periods.T, means.T).T + 1e-9).astype(np.int64)
    for c, loops in enumerate(loops_of):
        if not loops:
            continue  # a component with no boundary: the whole torus
        kk = kk_of[c]
        if grid.periodic and not wraps[c]:
            loops = [(i, sh - kk) for i, sh in loops]
        if len(loops) > 1:  # the outer loop first: the largest area
            areas = [polygon_area(positions[i] + s @ periods) for i, s in loops]
            loops = [loops[k] for k in np.argsort(areas)[::-1]]
        kind = "pleat" if has_stitch[c] else "underlay"
        comp_to_face[c] = len(faces)
        faces.append(TangramFace(kind=kind, loops=tuple(loops), closed=not (on_border[c] or wraps[c]),
                                 triangles=tris_of[c], wraps=bool(wraps[c]),
                                 lift_shift=(int(kk[0]), int(kk[1]))))
    if (comp_to_face < 0).any():
        raise PatternError("the stitching lines do not cut the fabric into faces (no underlay edges); "
                           "the pattern has no Tangram.")
    return faces, comp_to_face


def _check_crossing_diagonals(grid: _Grid, faces: list[TangramFace], tri_face: np.ndarray, T: np.ndarray,
                              crossing_tris: np.ndarray, warnings: list[str]) -> None:
    """A cell whose two underlay diagonals cross inside a pleat face makes the Tangram non-planar there: both
    diagonals stay rigid and ``warnings`` says so (the closing decides whether such a pattern closes)."""
    bad = [t for t in crossing_tris if faces[tri_face[t]].kind != "underlay"]
    if bad:
        # Both diagonals join their lines at the minimum distance (Def. 4.1), so both are underlay edges and
        # both stay rigid; they cross inside a pleat face, so the Tangram is not a planar graph there. Eq. (1)
        # needs no planarity: closing decides whether the pattern closes (Remark B.1; the widened pattern of
        # Fig. 28 is of this kind).
        P = grid.positions[T[bad[0], 0]]
        warnings.append(f"both diagonals of {len(bad)} grid cell(s) are underlay edges crossing inside a pleat "
                        f"face, the first at ({P[0]:g}, {P[1]:g}): the Tangram is not planar there")


def _edge_sets(grid: _Grid, C: _Candidates, U: np.ndarray, US: np.ndarray, lines
               ) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Step 8: underlay edges, rigid edges (underlay edges plus the underlay faces' triangulation, Eq. 1b) and
    stitching edges (consecutive points of a line), as (ids (e, 2), shift of the second end (e, 2))."""
    ue = np.flatnonzero(C.is_under)
    underlay_edges = (np.stack([C.i[ue], C.j[ue]], axis=1), C.s[ue])
    ri = np.concatenate([C.i[ue], U.ravel()])
    rj = np.concatenate([C.j[ue], U[:, [1, 2, 0]].ravel()])
    rs = np.concatenate([C.s[ue], (US[:, [1, 2, 0]] - US).reshape(-1, 2)])
    _rkey, rfirst = np.unique(grid.keys(ri, rj, rs)[0], return_index=True)
    rigid_edges = (np.stack([ri[rfirst], rj[rfirst]], axis=1), rs[rfirst])
    si = np.concatenate([ids[:-1] for ids, _ in lines])
    sj = np.concatenate([ids[1:] for ids, _ in lines])
    ss = np.concatenate([sh[1:] - sh[:-1] for _, sh in lines])
    stitch_edges = (np.stack([si, sj], axis=1), ss)
    if len(ue) == 0:
        raise PatternError("no underlay edges: no two stitching lines are neighbours on the grid; "
                           "the pattern has no Tangram.")
    return underlay_edges, rigid_edges, stitch_edges


def _consistent_lifts(periodic: bool, nt: int, n_comp: int, comp: np.ndarray, twin: np.ndarray,
                      h_sep: np.ndarray, TS: np.ndarray, parent: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Lattice offset of every triangle so that the triangles of one graph face fit together (Sec. 4.2).

    Each face is walked across its non-separating edges from its first triangle (offset zero); a face reached
    with two different offsets wraps around the period. Returns ``offsets`` (t, 2) and ``wraps`` (components,).
    The offsets are propagated along a breadth-first tree of every face (``parent``, from
    :func:`_graph_faces`; built here when None) all at once by pointer doubling; a face that does not fit
    together wraps, and is walked again alone in the order of :func:`_walk_lifts`, whose offsets it keeps.
    """
    offsets = np.zeros((nt, 2), dtype=np.int64)
    wraps = np.zeros(n_comp, dtype=bool)
    if not periodic or nt == 0:
        return offsets, wraps
    h = np.flatnonzero((twin >= 0) & ~h_sep)
    ta, k = np.divmod(h, 3)
    tb, m = np.divmod(twin[h], 3)
    delta = TS[ta, k] - TS[tb, (m + 1) % 3]  # offsets[tb] = offsets[ta] + delta
    root = np.full(n_comp, nt, dtype=np.int64)
    np.minimum.at(root, comp, np.arange(nt))
    if parent is None:
        # a virtual vertex nt joined to every face's first triangle: one breadth-first tree of all faces
        rows = np.concatenate([ta, np.full(n_comp, nt, dtype=np.int64)])
        cols = np.concatenate([tb, root])
        G = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(nt + 1, nt + 1))
        _order, pred = breadth_first_order(G, nt, directed=True, return_predecessors=True)
        parent = np.where(pred[:nt] == nt, np.arange(nt), pred[:nt]).astype(np.int64)
    parent = np.asarray(parent, dtype=np.int64).copy()
    d = np.zeros((nt, 2), dtype=np.int64)
    child = np.flatnonzero(parent != np.arange(nt))
    ekey = ta * (nt + 1) + tb
    eo = np.argsort(ekey, kind="stable")
    pos = eo[np.searchsorted(ekey[eo], parent[child] * (nt + 1) + child)]
    d[child] = delta[pos]
    while True:  # pointer doubling: d becomes the offset relative to the face's first triangle
        grand = parent[parent]
        if np.array_equal(grand, parent):
            break
        d += d[parent]
        parent = grand
    offsets = d
    bad = np.any(offsets[tb] != offsets[ta] + delta, axis=1)
    if bad.any():
        wraps[np.unique(comp[ta[bad]])] = True
        for c in np.flatnonzero(wraps):
            _walk_lifts(int(root[c]), offsets, twin, h_sep, TS)
    return offsets, wraps


def _walk_lifts(t0: int, offsets: np.ndarray, twin: np.ndarray, h_sep: np.ndarray, TS: np.ndarray) -> None:
    """The offsets of one face that wraps the period, walked from its first triangle ``t0`` across its
    non-separating edges (depth first, a triangle's offset set when it is first reached)."""
    offsets[t0] = 0
    seen = {t0}
    stack = [t0]
    while stack:
        t = stack.pop()
        for k in range(3):
            h = 3 * t + k
            g = twin[h]
            if g < 0 or h_sep[h]:
                continue
            t2, m = divmod(int(g), 3)
            if t2 not in seen:
                seen.add(t2)
                offsets[t2] = offsets[t] + TS[t, k] - TS[t2, (m + 1) % 3]
                stack.append(t2)


def _underlay_triangulation(faces: list[TangramFace], comp_to_face: np.ndarray, has_pleat_v: np.ndarray,
                            T: np.ndarray, TS: np.ndarray, line_of: np.ndarray, positions: np.ndarray,
                            periods: np.ndarray, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """Triangles over underlay vertices that make every underlay face rigid (the diagonals of Sec. 4.3)."""
    ut_ids, ut_sh = [], []
    for fi, face in enumerate(faces):
        if face.kind != "underlay":
            continue
        if not has_pleat_v[np.flatnonzero(comp_to_face == fi)[0]]:
            ut_ids.append(T[face.triangles])
            ut_sh.append(TS[face.triangles])
            continue
        if len(face.loops) != 1 or face.wraps:
            raise PatternError("an underlay face with pleat vertices has holes or wraps the period; "
                               "this pattern is not supported yet.")
        o_ids, o_sh = face.outer
        # at the fabric border the loop may pass through pleat vertices: the rigid face spans its lines only
        on_line = line_of[o_ids] >= 0
        o_ids, o_sh = o_ids[on_line], o_sh[on_line]
        if len(o_ids) < 3:
            continue
        tri_idx = ear_clip(positions[o_ids] + o_sh @ periods)
        ut_ids.append(o_ids[tri_idx])
        ut_sh.append(o_sh[tri_idx])
    U = np.concatenate(ut_ids) if ut_ids else np.zeros((0, 3), dtype=np.int64)
    US = np.concatenate(ut_sh) if ut_sh else np.zeros((0, 3, 2), dtype=np.int64)
    if periodic and len(U):
        C = (positions[U] + US @ periods).mean(axis=1)
        k = np.floor(np.linalg.solve(periods.T, C.T).T + 1e-9).astype(np.int64)
        US = US - k[:, None, :]
    return U, US


BRUTE_LOCATE_PAIRS = 1 << 14  # up to this many (point, triangle) pairs are tested without buckets


def _locate_all(points: np.ndarray, positions: np.ndarray, periods: np.ndarray, T: np.ndarray, TS: np.ndarray,
                periodic: bool, k: int = 12) -> np.ndarray:
    """(m, k) — the grid triangles containing each point (-1 elsewhere), nearest centroid first.

    A point inside a triangle is found once; a point on an edge or a corner is found in every triangle around
    it (up to ``k``). Points are reduced into the cell first. Triangles are binned by their bounding boxes
    into square buckets of about one triangle's size, so each point is tested against the few triangles of its
    bucket (no spatial-tree import: the pattern command does not pay for ``scipy.spatial``).
    """
    P = positions[T] + TS.astype(np.float64) @ periods  # (t, 3, 2)
    q = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if periodic:
        q, _ = Lattice(periods).reduce(q, eps=0.0)
    out = np.full((len(q), k), -1, dtype=np.int64)
    if len(q) == 0 or len(T) == 0:
        return out
    if len(q) * len(T) <= BRUTE_LOCATE_PAIRS:  # a small cell: every point against every triangle
        pt = np.repeat(np.arange(len(q)), len(T))
        t = np.tile(np.arange(len(T)), len(q))
        return _inside_ranked(P, q, pt, t, out, k)
    lo, hi = P.min(axis=1), P.max(axis=1)
    ext = float(np.max(hi.max(axis=0) - lo.min(axis=0)))
    pad = 1e-9 * max(ext, 1e-300)
    h = max(float(np.median((hi - lo).max(axis=1))), ext * 1e-6, 1e-300)
    origin = lo.min(axis=0) - pad
    while True:  # buckets of a triangle's size; coarser if a few long triangles would cover too many
        i0 = np.floor((lo - pad - origin) / h).astype(np.int64)
        i1 = np.floor((hi + pad - origin) / h).astype(np.int64)
        nb = i1 - i0 + 1
        count = nb[:, 0] * nb[:, 1]
        if int(count.sum()) <= 16 * len(T) + 64:
            break
        h *= 2.0
    ny = int(i1[:, 1].max()) + 1
    tri = np.repeat(np.arange(len(T)), count)
    local = np.arange(len(tri)) - np.repeat(np.cumsum(count) - count, count)
    bx = i0[tri, 0] + local // nb[tri, 1]
    by = i0[tri, 1] + local % nb[tri, 1]
    bkey = bx * ny + by
    order = np.argsort(bkey, kind="stable")
    bkey, tri = bkey[order], tri[order]
    qi = np.floor((q - origin) / h).astype(np.int64)
    ok = (qi[:, 0] >= 0) & (qi[:, 1] >= 0) & (qi[:, 1] < ny) & np.isfinite(q).all(axis=1)
    qkey = np.where(ok, qi[:, 0] * ny + qi[:, 1], -1)
    first = np.searchsorted(bkey, qkey, side="left")
    n_c = np.where(ok, np.searchsorted(bkey, qkey, side="right") - first, 0)
    pt = np.repeat(np.arange(len(q)), n_c)
    t = tri[np.repeat(first, n_c) + np.arange(len(pt)) - np.repeat(np.cumsum(n_c) - n_c, n_c)]
    return _inside_ranked(P, q, pt, t, out, k)


def _inside_ranked(P: np.ndarray, q: np.ndarray, pt: np.ndarray, t: np.ndarray, out: np.ndarray, k: int
                   ) -> np.ndarray:
    """Fill ``out`` (m, k) with the candidate triangles ``t`` that contain their points ``pt`` (within a
    relative 1e-9 in barycentric coordinates), nearest centroid first (candidates of one point in ascending
    triangle order break ties)."""
    a, b, d = P[t, 0], P[t, 1], P[t, 2]
    v0, v1, v2 = b - a, d - a, q[pt] - a
    den = v0[:, 0] * v1[:, 1] - v0[:, 1] * v1[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (v2[:, 0] * v1[:, 1] - v2[:, 1] * v1[:, 0]) / den
        w = (v0[:, 0] * v2[:, 1] - v0[:, 1] * v2[:, 0]) / den
    inside = (u >= -1e-9) & (w >= -1e-9) & (u + w <= 1 + 1e-9)
    pt, t = pt[inside], t[inside]
    dist = np.linalg.norm(P[t].mean(axis=1) - q[pt], axis=1)
    o = np.lexsort((dist, pt))
    pt, t = pt[o], t[o]
    starts = np.searchsorted(pt, pt, side="left")
    rank = np.arange(len(pt)) - starts
    keep = rank < k
    out[pt[keep], rank[keep]] = t[keep]
    return out
