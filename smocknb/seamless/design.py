"""A seamless design from a surface and a RESCH pattern: ``Y^c``, ``X^c``, ``X^o`` and their fabric Tangram.

The steps the seamless stages run (Sec. 5.2.3–5.3):

- :func:`lattice_spacing` — the lattice unit ``h`` that gives about ``lines`` closed points (one per
  ``Y^c`` vertex; a lattice cell of area ``h² |det B|`` holds one vertex);
- :func:`build_yc` — the N-field (N from the pattern's symmetry), its cut graph, the integer-grid map and
  the semi-regular mesh ``Y^c``, with one optional singularity asked for;
- :func:`fabric_tangram` — the open Tangram ``X^o`` as a :class:`~smocknb.whole.PatternTangram` over all
  fabric vertices (underlay faces triangulated, whole and half pleat faces, stitching lines split per side
  of the cut), its seams as :class:`~smocknb.seams.Seams` and the fabric piece of every vertex.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import MeshError, NothingFitsError
from ..geometry.cones import ConeEdit
from ..geometry.foldrepair import Repair, fold_free_map
from ..geometry.latticeholes import Hole, holes
from ..geometry.latticemesh import LatticeMesh, lattice_mesh
from ..geometry.latticerelax import SQUEEZE, relax_near_cones
from ..geometry.meshops import boundary_edges, turning_angles
from ..geometry.nrosy import NField, direction_constraint, nfield
from ..geometry.seamless import lattice_basis
from ..seams import Seams
from ..whole import PatternTangram
from .foldlines import working_lines
from .opened import OpenTangram


def surface_area(V: np.ndarray, F: np.ndarray) -> float:
    """Total area of a triangle mesh."""
    T = np.asarray(V, dtype=np.float64)[np.asarray(F)]
    return 0.5 * float(np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum())


def lattice_spacing(V: np.ndarray, F: np.ndarray, N: int, lines: int) -> float:
    """The lattice unit ``h`` (mesh units) for about ``lines`` closed points on the surface ``(V, F)``.

    One ``Y^c`` vertex per lattice cell, a cell of area ``h² |det B|`` (B: the lattice basis of N), so
    ``h = sqrt(area / (lines |det B|))``; one lattice unit is one closed-Tangram edge."""
    det = abs(float(np.linalg.det(lattice_basis(N))))
    return float(np.sqrt(surface_area(V, F) / (max(int(lines), 1) * det)))


def singularity_constraint(V: np.ndarray, F: np.ndarray, index: float) -> tuple[np.ndarray, np.ndarray]:
    """Directions on every face turning ``index`` times around the surface point nearest the centroid.

    The point's normal (area-weighted over the faces near it) defines the plane in which the angle around
    it is measured; a soft constraint of :func:`~smocknb.geometry.nrosy.nfield` with these directions asks
    for one singularity of that index there (``index = k/N``)."""
    V = np.asarray(V, dtype=np.float64)
    c = V[F].mean(axis=1)
    p = V[int(np.argmin(np.linalg.norm(V - V.mean(axis=0), axis=1)))]
    n_f = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    near = np.argsort(np.linalg.norm(c - p, axis=1))[: max(6, len(F) // 50)]
    n = n_f[near].sum(axis=0)
    n = n / max(float(np.linalg.norm(n)), 1e-300)
    e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    d = c - p
    phi = index * np.arctan2(d @ e2, d @ e1)
    return np.arange(len(F)), np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2


@dataclass(frozen=True, eq=False)
class YcBuild:
    """``Y^c`` and what it was made from: the field's singularities and the lattice unit."""

    yc: LatticeMesh
    h: float
    singularities: np.ndarray  # (k, 2) int64: mesh vertex, index numerator over N
    N: int
    moved: np.ndarray | None = None  # (j, 3) int64: from vertex, to vertex, index numerator (fold recovery)
    relaxed: int = 0  # Y^c vertices moved along the surface next to squeezed cones (N = 3, 4)
    cones: ConeEdit | None = None  # cones cancelled / spread at the lattice's scale (fold recovery)
    count: dict | None = None  # the line count's correction (:func:`_towards_lines`): asked, first, kept, why


def build_yc(V: np.ndarray, F: np.ndarray, N: int, lines: int, singularity: int = 0, rounds: int = 0,
             align_boundary: bool = False, direction: np.ndarray | None = None) -> YcBuild:
    """The semi-regular mesh ``Y^c`` of the surface ``(V, F)`` for an N-fold pattern.

    ``singularity`` k ≠ 0 asks for one singularity of index k/N at the point nearest the centroid (meant
    for surfaces with a boundary, where none is forced). ``rounds`` of Alg. 1 optimise the field's curl;
    ``align_boundary`` makes one direction follow the boundary, ``direction`` (3,) one follow that world
    direction (:func:`~smocknb.geometry.nrosy.direction_constraint`). ``lines`` is the number of stitching
    lines asked for: one per ``Y^c`` vertex for N = 3, 4, one per ``Y^c`` triangle for N = 6 (RESCH-6, two
    per vertex, so its lattice is built for ``lines / 2`` vertices). Raises :class:`MeshError` when the
    field, its cut or the integer-grid map cannot serve the surface."""
    cons = singularity_constraint(V, F, singularity / N) if singularity else None
    if direction is not None:
        cons = direction_constraint(V, F, direction)
    try:
        nf = nfield(V, F, N, constraints=cons, weight=10.0, iterations=rounds, align_boundary=align_boundary)
    except ValueError as e:
        raise MeshError(f"the {N}-direction field cannot serve this surface: {e}") from None
    _refuse_crowded_cones(nf, N, lines, V, F)  # a MeshError of its own (a ValueError too), not wrapped in the above
    count: dict = {}
    try:
        rep, lm, h, cones = _map_lattice(nf, V, F, N, lines, count=count)
    except ValueError as e:
        raise MeshError(f"the {N}-direction field cannot serve this surface: {e}") from None
    if rep.sm.flipped > 0:
        n_sing = len(np.asarray(rep.nf.singularities).reshape(-1, 2))
        raise MeshError(f"the integer-grid map of the {N}-field folds over after rounding ({rep.sm.flipped} flipped "
                        f"face(s); the field has {n_sing} singularities on this surface) and the rounding cannot "
                        f"be repaired at {lines} lines: {_remedy(nf, V, F, N, lines)}")
    if lm is None or len(lm.F) == 0:
        raise NothingFitsError("no lattice cell fits on the surface; raise field__lines.")
    hs = holes(lm, V, F)
    if hs:
        _refuse_holes(hs, V, F, _remedy(nf, V, F, N, lines))
    nf = rep.nf
    relaxed = 0
    if N in (3, 4):  # cells squeezed next to a cone by the rounding: relaxed along the surface
        lm, relaxed = relax_near_cones(lm, V, F)
    sing = np.asarray(nf.singularities, dtype=np.int64).reshape(-1, 2)
    moved = np.array(rep.moves, dtype=np.int64).reshape(-1, 3)
    return YcBuild(yc=lm, h=h, singularities=sing, N=N, moved=moved, relaxed=relaxed, cones=cones, count=count)


def _refuse_crowded_cones(nf: NField, N: int, lines: int, V: np.ndarray | None = None,
                          F: np.ndarray | None = None) -> None:
    """Refuse a field with more cones than the lattice has points (each cone sits on its own ``Y^c`` vertex): a
    surface rough at the scale of its triangles gives its N-field a cone at a large share of its vertices, and
    the integer-grid map's rounding, which fixes the cones' coordinates one at a time, then runs for minutes
    (seen before this refusal: 645 cones of a 2,562-vertex sphere with 4 % radial noise, RESCH-3 at 300 lines,
    no map after 4 CPU min; `tests/test_seamless_rough.py` builds such spheres)
    for a lattice that cannot hold them."""
    n_cones = int(np.count_nonzero(nf.index))
    points = max(lines // 2, 1) if N == 6 else lines  # RESCH-6: one line per triangle, two per vertex
    if n_cones > points:
        # the cones the topology asks for: indices ±1/N summing to χ (a sphere's N-field has at least N·χ);
        # far more than that is roughness at the scale of the triangles
        need = N * abs(_euler(V, F)) if V is not None and F is not None else 0
        rough = n_cones > 4 * max(need, N)
        raise MeshError(f"the {N}-direction field has {n_cones} singularities on this surface, more than the "
                        f"about {points} lattice points of {lines} lines can hold: raise --lines (field__lines) "
                        f"well above {n_cones * (2 if N == 6 else 1)}"
                        + (" or, since the surface is rough at the scale of its triangles (which gives such a "
                           "field), smooth it or remesh it coarser." if rough else "."))


def _euler(V: np.ndarray, F: np.ndarray) -> int:
    """χ = V − E + F of the triangle mesh (V (n, 3), F (f, 3))."""
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    return int(len(V) - len(np.unique(e, axis=0)) + len(F))


LINES_TOL = 0.03  # a Y^c whose line count is off the lines asked by more is rebuilt (twice at most)
CORRECT_LINES = True  # False: RESCH-3/4 keep the lattice unit of the area estimate (the rule before)


def line_count(lm: LatticeMesh, N: int) -> int:
    """Stitching lines of ``Y^c``: one per vertex (N = 3, 4), one per triangle (N = 6, RESCH-6)."""
    return len(lm.F) if N == 6 else len(lm.V)


def _map_lattice(nf: NField, V: np.ndarray, F: np.ndarray, N: int, lines: int, max_moves: int = 3,
                 count: dict | None = None) -> tuple[Repair, LatticeMesh | None, float, ConeEdit | None]:
    """The repaired integer-grid map of ``nf`` for ``lines`` stitching lines and its ``Y^c`` (None when the map
    still folds), with the lattice unit and the cone edit; ``max_moves`` singularity moves at most (0: the
    cheap recovery only, cones brought to the lattice's scale). ``count`` (a dict) receives what
    :func:`_towards_lines` did."""
    h = lattice_spacing(V, F, N, max(lines // 2, 1) if N == 6 else lines)
    ff = fold_free_map(nf, h, max_moves=max_moves)  # rounding that folds: cones at the lattice's scale, moved
    rep, cones = ff.repair, ff.edit
    if rep.sm.flipped > 0:
        return rep, None, h, cones
    lm = lattice_mesh(rep.nf, rep.cg, rep.sm)
    if N == 6 or CORRECT_LINES:  # the lattice unit corrected towards the lines asked
        rep, lm, h, cones = _towards_lines(nf, rep, lm, h, lines, cones, max_moves=max_moves, N=N, count=count,
                                           V=V, F=F)
    return rep, lm, h, cones


def _works(nf: NField, V: np.ndarray, F: np.ndarray, N: int, lines: int) -> bool:
    """True when ``Y^c`` of ``nf`` at ``lines`` neither folds nor leaves a hole, by the cheap recovery alone
    (what passes it passes :func:`build_yc`, whose recovery starts the same way)."""
    try:
        rep, lm, _, _ = _map_lattice(nf, V, F, N, lines, max_moves=0)
    except ValueError:
        return False
    return rep.sm.flipped == 0 and lm is not None and len(lm.F) > 0 and not holes(lm, V, F)


def _remedy(nf: NField, V: np.ndarray, F: np.ndarray, N: int, lines: int) -> str:
    """The end of a refusal: a line count measured to work (:func:`~smocknb.seamless.foldlines.working_lines`),
    or, when none of the counts tried does, that it needs another surface or pattern."""
    found, tried = working_lines(lines, lambda c: _works(nf, V, F, N, c))
    if found is not None:
        return (f"raise --lines to {found} (field__lines={found}): at {found} lines the map does not fold and the "
                "lattice has no holes; or smooth the surface, or use a pattern of another symmetry.")
    return (f"no --lines up to {tried[-1] if tried else lines} gives a map that does not fold and a lattice without "
            f"holes either (tried {', '.join(map(str, tried))}): smooth the surface, make its triangulation more "
            "even, or use a pattern of another symmetry.")


def _refuse_holes(hs: list[Hole], V: np.ndarray, F: np.ndarray, remedy: str) -> None:
    """Refuse a lattice with holes (:func:`~smocknb.geometry.latticeholes.holes`: any rim on a closed surface,
    a rim loop away from the boundary on one with a boundary): its pattern would leave gaps in the sewn surface.

    Seen on a UV sphere (the cells next to a cone at a pole, where a fan of thin triangles meets, are not
    assembled, so the cone has valence 2); ``bench/lattice_holes.py`` prints the holes and their causes."""
    nv = sum(len(h.vertices) for h in hs)
    cones = sum(h.cones for h in hs)
    where = "closed surface" if len(boundary_edges(F)) == 0 else "surface away from its boundary"
    raise MeshError(f"the lattice Y^c does not close on this {where}: {len(hs)} hole(s), {nv} of its vertices "
                    f"border them ({cones} of them singular), so the pattern would leave gaps (a fan of thin "
                    f"triangles around one vertex, as at a UV sphere's poles, leaves such holes); {remedy}")


SQUEEZE_KEPT = 0.8  # a rebuilt Y^c squeezing its cells at a cone below this share of the first's is not kept


def _cone_squeeze(lm: LatticeMesh, V: np.ndarray, F: np.ndarray) -> float:
    """Shortest side of a ``Y^c`` cell at a cone (an edge between the cone and its ring, or in the ring) over the
    median side, after the relaxation
    :func:`build_yc` applies (:func:`~smocknb.geometry.latticerelax.relax_near_cones`); 1 without cones.

    Seen on ``icosphere.obj`` of ``../shared/meshes`` with one +1/3 singularity asked for (RESCH-3, 300 lines,
    ``bench/seamless_lines.py --cases icosphere_obj_sing``): the lattice unit corrected from 237 towards 300
    lines left the cells at that cone at 18 % of the median side (the relaxation did not lengthen them), where
    the first unit's relaxed to 42 %; that rebuilt design did not reach E_shape's tolerance."""
    from ..geometry.latticerelax import _rings

    cones = np.flatnonzero(lm.singular != 0)
    if len(cones) == 0 or len(lm.F) == 0:
        return 1.0
    lm, _ = relax_near_cones(lm, V, F)
    E = lm.edges()
    L = np.linalg.norm(lm.V[E[:, 1]] - lm.V[E[:, 0]], axis=1)
    near = _rings(E, len(lm.V), cones, 1)
    m = near[E[:, 0]] & near[E[:, 1]]
    return float(L[m].min() / np.median(L)) if m.any() else 1.0


def _towards_lines(nf: NField, rep: Repair, lm: LatticeMesh, h: float, lines: int, cones: ConeEdit | None,
                   rounds: int = 2, max_moves: int = 3, N: int = 6, count: dict | None = None,
                   V: np.ndarray | None = None, F: np.ndarray | None = None
                   ) -> tuple[Repair, LatticeMesh, float, ConeEdit | None]:
    """The map, ``Y^c`` and lattice unit of ``nf`` whose line count (:func:`line_count`) is nearest ``lines``:
    the first, or one rebuilt at ``h·sqrt(t / lines)`` (``t`` lines at ``h``; the surface's distortion, its cones
    and a rim take lattice cells the area estimate counted), at most ``rounds`` times while the count is off by
    more than ``LINES_TOL``. A rebuilt map that folds, or whose lattice has holes or (N = 3, 4) squeezes the cells
    at a cone (:func:`_cone_squeeze` below ``SQUEEZE`` and ``SQUEEZE_KEPT`` of the first's; with the surface ``V``,
    ``F``), is not kept. ``count`` (a dict) receives ``asked``, ``first`` (the count at the area estimate's unit),
    ``kept``, ``rebuilds`` and, when a rebuild was not kept, ``why``."""
    best = (rep, lm, h, cones)
    first = line_count(lm, N)
    why = ""
    tried = 0
    for _ in range(rounds):
        t = line_count(lm, N)
        if rep.sm.flipped > 0 or t == 0 or abs(t - lines) <= LINES_TOL * lines:
            break
        h = h * float(np.sqrt(t / lines))
        tried += 1
        ff = fold_free_map(nf, h, max_moves=max_moves)
        rep = ff.repair
        if rep.sm.flipped > 0:
            why = f"the map at the corrected lattice unit folds ({rep.sm.flipped} flipped face(s))"
            break
        lm = lattice_mesh(rep.nf, rep.cg, rep.sm)
        if V is not None and F is not None and (len(lm.F) == 0 or holes(lm, V, F)):
            why = "the lattice at the corrected unit has holes"
            break
        if V is not None and F is not None and N in (3, 4):
            s0, s1 = _cone_squeeze(best[1], V, F), _cone_squeeze(lm, V, F)
            if s1 < SQUEEZE and s1 < SQUEEZE_KEPT * s0:  # cells crushed at a cone: E_shape cannot close there
                why = (f"the lattice at the corrected unit squeezes the cells at a cone (shortest side {s1:.0%} of "
                       f"the median after relaxing, {s0:.0%} at the first unit)")
                break
        if abs(line_count(lm, N) - lines) < abs(line_count(best[1], N) - lines):
            best = (rep, lm, h, ff.edit)
    if count is not None:
        count.update(asked=int(lines), first=int(first), kept=int(line_count(best[1], N)), rebuilds=tried,
                     tolerance=LINES_TOL)
        if why:
            count["why"] = why
    return best


def open_points(V: np.ndarray, where: str) -> np.ndarray:
    """(k, 3) — the surface points an opening is centred on: the highest (largest z), the lowest, or both."""
    V = np.asarray(V, dtype=np.float64)
    top, bottom = V[int(np.argmax(V[:, 2]))], V[int(np.argmin(V[:, 2]))]
    return {"top": top[None], "bottom": bottom[None], "both": np.stack([top, bottom])}[where]


def open_near(yc: LatticeMesh, centres: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``Y^c`` cells nearest to ``centres`` (k, 3) that make up ``fraction`` of its area (``field__open_fraction``).

    Cells go in order of the distance of their centroid to the nearest centre until their area reaches the
    fraction. Returns the (f,) bool mask of those cells, the (k,) radii of the openings (the largest distance
    of a removed cell to its centre) and the (k,) share of the area each opening removes."""
    from .openings import _cell_areas

    area, c = _cell_areas(yc)
    d_all = np.linalg.norm(c[:, None, :] - centres[None, :, :], axis=2)
    d, near = d_all.min(axis=1), d_all.argmin(axis=1)
    o = np.argsort(d, kind="stable")
    drop_n = int(np.searchsorted(np.cumsum(area[o]), fraction * area.sum())) + 1 if fraction > 0 else 0
    drop = np.zeros(len(area), dtype=bool)
    drop[o[:drop_n]] = True
    radii = np.array([float(d[drop & (near == k)].max(initial=0.0)) for k in range(len(centres))])
    shares = np.array([float(area[drop & (near == k)].sum()) for k in range(len(centres))]) / float(area.sum())
    return drop, radii, shares


def leave_open(yc: LatticeMesh, centres: np.ndarray, fraction: float) -> tuple[LatticeMesh, np.ndarray]:
    """``Y^c`` without the cells of :func:`open_near` (and the vertices no cell uses), and the (k,) radii of
    the openings. Raises :class:`MeshError` when nothing is left."""
    from .openings import remove_cells

    drop, radii, _ = open_near(yc, centres, fraction)
    return remove_cells(yc, drop), radii


@dataclass(frozen=True, eq=False)
class FabricTangram:
    """The open Tangram ``X^o`` as the optimizer and the files see it.

    Attributes
    ----------
    tangram : PatternTangram — over all fabric vertices of ``X^o`` (``X_open`` in pattern units)
    closed_point : (L,) int64 — the ``Y^c`` vertex of every stitching line
    seams : Seams — twin fabric edges, chains, rotations (radians), the other sides' parts of split lines
    piece : (n,) int64 — fabric piece of every vertex
    quads : bool — ``Y^c`` had quads (each split along one diagonal into two underlay triangles)
    """

    tangram: PatternTangram
    closed_point: np.ndarray
    seams: Seams
    piece: np.ndarray
    quads: bool


def _components(n: int, edges: np.ndarray) -> np.ndarray:
    if len(edges) == 0:
        return np.arange(n)
    G = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return connected_components(G, directed=False)[1]


def _face_links(faces: list[np.ndarray]) -> np.ndarray:
    """(e, 2) — consecutive corners of every face (fabric vertices sharing a face are linked)."""
    if not faces:
        return np.zeros((0, 2), dtype=np.int64)
    a = np.concatenate(faces)
    b = np.concatenate([np.roll(f, -1) for f in faces])
    return np.stack([a, b], axis=1).astype(np.int64)


def fabric_tangram(xo: OpenTangram, N: int) -> FabricTangram:
    """``X^o`` as a PatternTangram: lines, rigid edges, underlay triangles, pleat faces, seams, pieces."""
    X = np.asarray(xo.X, dtype=np.float64)
    n = len(X)
    U = np.asarray(xo.underlay, dtype=np.int64)
    k = U.shape[1]
    if k == 4:
        tri = np.concatenate([U[:, [0, 1, 2]], U[:, [0, 2, 3]]])
    else:
        tri = U[:, :3]
    sides = np.concatenate([U[:, [i, (i + 1) % k]] for i in range(k)])
    under_e = np.unique(np.sort(sides, axis=1), axis=0)
    rigid = np.unique(np.sort(np.concatenate([sides, tri[:, [0, 2]]]), axis=1), axis=0)
    polys = [np.asarray(p, dtype=np.int64) for p in xo.pleats] + [np.asarray(h.polygon, dtype=np.int64)
                                                                   for h in xo.halves]
    piece = _components(n, _face_links([*U, *polys]))
    # stitching lines: slot vertices of one closed point, split into the parts that share a face (one per side
    # of the cut); the largest part is the line, the others its parts on the far side of a seam
    slot = np.flatnonzero(xo.kind == 0)
    cp = xo.line[slot]
    # two slot vertices of one closed point are one stitch group when a face holds both
    part = _components(n, _pairs_in_faces([*U, *polys], xo.line, xo.kind))
    groups: dict[int, list[np.ndarray]] = {}
    o = np.lexsort((part[slot], cp))
    s_sorted = slot[o]
    key = np.stack([cp[o], part[s_sorted]], axis=1)
    brk = np.r_[0, np.flatnonzero(np.any(key[1:] != key[:-1], axis=1)) + 1, len(key)]
    for a, b in zip(brk[:-1], brk[1:], strict=True):  # one group per closed point and side
        groups.setdefault(int(key[a, 0]), []).append(s_sorted[a:b])
    closed_point = np.array(sorted(groups), dtype=np.int64)
    line_of_cp = {int(c): i for i, c in enumerate(closed_point)}
    vertex_line = np.full(n, -1, dtype=np.int64)
    lines, parts, part_line = [], [], []
    ring_next = _ring_neighbours(xo, polys)
    for c in closed_point:
        gs = sorted(groups[int(c)], key=len, reverse=True)
        li = line_of_cp[int(c)]
        for j, g in enumerate(gs):
            by_ring = _along_rings(g, ring_next)
            g = _ordered(X, g) if by_ring is None else by_ring
            vertex_line[g] = li
            if j == 0:
                lines.append(g)
            else:
                parts.append(g)
                part_line.append(li)
    line_ptr = np.concatenate([[0], np.cumsum([len(g) for g in lines])]).astype(np.int64)
    line_idx = np.concatenate(lines).astype(np.int64)
    trip = [np.stack([np.roll(p, 1), p, np.roll(p, -1)], axis=1) for p in polys]
    pleat_angles = np.concatenate(trip).astype(np.int64) if trip else np.zeros((0, 3), dtype=np.int64)
    rest = turning_angles(X, pleat_angles) if len(pleat_angles) else np.zeros(0)
    pleat_ptr = np.concatenate([[0], np.cumsum([len(p) for p in polys])]).astype(np.int64)
    pleat_idx = np.concatenate(polys).astype(np.int64) if polys else np.zeros(0, dtype=np.int64)
    pairs = xo.seam_edges()
    rot = np.concatenate([np.full(len(s.C), 2 * np.pi * s.rotation / N) for s in xo.seams]) if xo.seams else \
        np.zeros(0)
    cnt = np.cumsum([0] + [len(s.C) for s in xo.seams])
    chains = [np.arange(a, b, dtype=np.int64) for a, b in zip(cnt[:-1], cnt[1:], strict=True) if b > a]
    seams = Seams(pairs=pairs, rotation=rot, chains=chains, parts=parts,
                  part_line=np.asarray(part_line, dtype=np.int64))
    L = len(closed_point)
    pt = PatternTangram(
        X_open=X, vertex_line=vertex_line,
        line_copy=np.stack([np.zeros(L, np.int64), closed_point, np.zeros(L, np.int64)], axis=1),
        line_ptr=line_ptr, line_idx=line_idx, underlay_edges=under_e, rigid_edges=rigid, underlay_triangles=tri,
        pleat_ptr=pleat_ptr, pleat_idx=pleat_idx, pleat_angles=pleat_angles, pleat_rest=rest,
        vertex_unit=np.zeros(n, dtype=np.int64), area_ptr=pleat_ptr, area_idx=pleat_idx,
        vertex_cell=np.zeros((n, 2), dtype=np.int64), seams=pairs, seam_rotation=rot,
        vertex_rot=np.zeros(n, dtype=np.int64))
    return FabricTangram(tangram=pt, closed_point=closed_point, seams=seams, piece=piece, quads=k == 4)


def _pairs_in_faces(faces: list[np.ndarray], line: np.ndarray, kind: np.ndarray) -> np.ndarray:
    """(e, 2) — slot vertices of one closed point that lie on one face (every such pair, chained per face)."""
    if not faces:
        return np.zeros((0, 2), dtype=np.int64)
    sizes = np.array([len(f) for f in faces])
    flat = np.concatenate(faces).astype(np.int64)
    fid = np.repeat(np.arange(len(faces)), sizes)
    ok = kind[flat] == 0
    flat, fid = flat[ok], fid[ok]
    o = np.lexsort((line[flat], fid))
    flat, fid = flat[o], fid[o]
    same = (fid[1:] == fid[:-1]) & (line[flat[1:]] == line[flat[:-1]])
    out = np.stack([flat[:-1][same], flat[1:][same]], axis=1)
    return out.astype(np.int64).reshape(-1, 2)


def _ring_neighbours(xo: OpenTangram, polys: list[np.ndarray]) -> dict[int, set[int]]:
    """Slot vertices of one closed point that follow each other along a pleat face's ring with only other
    lines' slot vertices between them (no pleat centre, no cut's midpoint): the stitching thread runs between
    them along the pleat's side (what :func:`smocknb.validity.routed_line_segments` routes). Whole pleat
    rings close, a half pleat's ring runs from one seam end to the other."""
    nb: dict[int, set[int]] = {}
    n_whole = len(xo.pleats)
    for f, poly in enumerate(polys):  # a few hundred small faces
        ring = poly if f < n_whole else poly[:-1]
        slot = xo.kind[ring] == 0
        m = len(ring)
        for a in np.flatnonzero(slot):
            for step in range(1, m if f < n_whole else m - a):
                b = (a + step) % m
                if not slot[b]:
                    break
                if xo.line[ring[b]] == xo.line[ring[a]]:
                    u, w = int(ring[a]), int(ring[b])
                    if u != w:
                        nb.setdefault(u, set()).add(w)
                        nb.setdefault(w, set()).add(u)
                    break
    return nb


def _along_rings(g: np.ndarray, nb: dict[int, set[int]]) -> np.ndarray | None:
    """The points of one stitch group (more than two) in the order the pleat rings join them (a path or a
    cycle through all of them, :func:`_ring_neighbours`), or None when the rings do not join them so.

    The angular order about the group's mean can join two points that the rings do not: a group split over
    the two halves of its pleat next to a cone (the jittered icosphere with RESCH-3) then ran one straight
    segment across the underlay edges at a third point of the same line, two crossings no step could undo."""
    g = np.asarray(g, dtype=np.int64)
    if len(g) <= 2:
        return None
    gs = {int(v) for v in g}
    adj = {v: sorted(nb.get(v, set()) & gs) for v in gs}
    if any(len(a) == 0 or len(a) > 2 for a in adj.values()):
        return None
    ends = [v for v, a in adj.items() if len(a) == 1]
    if len(ends) not in (0, 2):
        return None
    order = [min(ends) if ends else min(gs)]
    while len(order) < len(gs):
        nxt = [w for w in adj[order[-1]] if w not in order]
        if not nxt:
            return None
        order.append(nxt[0])
    return np.array(order, dtype=np.int64)


def _ordered(X: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The points of one stitch group in the order they are stitched in: angular about their mean, or, for
    three distinct points on one line (a group split next to a cone), along it: the middle point sits at the
    mean, where the angle means nothing, and a segment from one end to the other would run through it — a
    false crossing with every underlay edge leaving it, which made the crossing guard refuse every step of
    the lumpy blob at 283 lines. Larger groups on a line (measured: one at a negative cone of the wavy torus)
    keep the angular order: along the line that torus stalled at E_shape 15."""
    g = np.asarray(g, dtype=np.int64)
    if len(g) <= 2:
        return g
    d = X[g] - X[g].mean(axis=0)
    s = np.linalg.svd(d, compute_uv=False)
    gap = float(np.min(np.linalg.norm(d[:, None] - d[None], axis=2)[np.triu_indices(len(g), 1)]))
    if len(g) == 3 and s[1] <= 1e-6 * max(float(s[0]), 1e-300) and gap > 1e-6 * float(s[0]):
        _, _, vt = np.linalg.svd(d, full_matrices=False)
        return g[np.argsort(d @ vt[0], kind="stable")]
    return g[np.argsort(np.arctan2(d[:, 1], d[:, 0]), kind="stable")]


def gauge_free_columns_per_piece(Y: np.ndarray, piece: np.ndarray) -> np.ndarray:
    """Unknowns left free once the rigid motion of every fabric piece is fixed.

    In each piece vertex ``a`` (its first) is pinned and the coordinate of its farthest vertex ``b`` that a
    rotation about ``a`` moves most is fixed: three columns per piece, so ``JᵀJ`` stays sparse and regular."""
    n = len(Y)
    mask = np.ones(2 * n, dtype=bool)
    for p in np.unique(piece):  # a handful of pieces
        idx = np.flatnonzero(piece == p)
        a = int(idx[0])
        if len(idx) == 1:
            mask[[2 * a, 2 * a + 1]] = False
            continue
        b = int(idx[np.argmax(np.linalg.norm(Y[idx] - Y[a], axis=1))])
        d = Y[b] - Y[a]
        mask[[2 * a, 2 * a + 1, 2 * b + (1 if abs(d[0]) >= abs(d[1]) else 0)]] = False
    return np.flatnonzero(mask)
