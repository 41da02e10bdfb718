"""Several fabric pieces where the opening overlaps itself around a negative cone (Fig. 14).

Around a cone of negative index the material turns by ``θ = 2π m/N > 2π`` and the laid-out disk lies on
itself. :func:`split_negative_cones` cuts ``Y^c`` once more at every such cone whose fan still has a part
spanning ``2π`` or more between its cut edges (cut once: the whole fan; cut twice, e.g. 1 and 6 of a heptagon's
7 triangles: a part of exactly ``2π``, whose two cut sides lie on one ray when laid flat and touch along it): a
straight lattice ray that leaves the cone half-way round that part and runs on (the opposite edge at every
regular point) until it meets the rim or another cut. Each part of the fan then spans less than ``2π`` and the
disk falls into pieces.
The new seams join faces laid out in one chart (rotation 0, translation 0), so :func:`.opened.open_tangram`
opens the result unchanged; :func:`pieces` numbers the fabric pieces and :func:`spread_pieces` lays them
side by side.

Where an opening still lies on itself after that (the wavy torus at 700 lines: one whole underlay face laid
on another far away in the disk), :func:`split_overlaps` cuts the piece that holds both faces once more: the
faces of the piece are shared out between the two overlapping ones (the nearer in the layout along the
piece's uncut edges) and the edges between the two shares are cut. Each share is connected, so the piece
falls into exactly two, with the overlapping faces in different ones; this repeats until no piece holds an
overlapping pair. Like the rays these cuts join faces laid out in one chart and become ordinary seams.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from ..geometry.cutgraph import seam_chains
from .cut import CutYc
from .opened import OpenTangram
from .reference import lattice_basis

# whether a fan that the cut already enters more than once is cut again where one part still spans 2π (False:
# the earlier rule, kept for bench/resch6_bunny.py --once-cut-split, which shows the fans that rule left)
RECUT_WIDE_FANS = True


def split_negative_cones(cut: CutYc, max_steps: int | None = None) -> CutYc:
    """``cut`` with one more cut (a lattice ray) from every cone of negative index whose fan has a part of
    ``2π`` or more between the cut edges there (the fan's regular number of faces or more)."""
    he = cut.he
    n = int(cut.F.max()) + 1
    on_cut = np.zeros(n, dtype=bool)
    on_cut[cut.edges[cut.seam].ravel()] = True
    on_cut[he.origin[he.twin < 0]] = True
    edge_of_he = _edge_of_he(cut)
    seam = cut.seam.copy()
    regular = _regular_valence(cut)
    steps = max_steps if max_steps is not None else len(cut.F)
    for c in cut.cones:
        if c.m <= c.N:
            continue
        ring = cone_fan(cut, c.vertex)
        cut_at = np.flatnonzero(seam[edge_of_he[ring]])
        start, size = _widest_part(cut_at, len(ring))
        if size < regular or (len(cut_at) > 1 and not RECUT_WIDE_FANS):
            continue  # every part of the fan spans less than 2π: no piece lies on itself here
        if size == len(ring):  # cut once: the ray half-way round
            lattice_ray(cut, int(ring[(start + size // 2) % len(ring)]), seam, on_cut, steps)
            continue
        # cut more than once: of the rays that leave every part below 2π, the longest (ties: the nearest the
        # middle), so that the cut does not end at once in a neighbouring cut and shave off a sliver of a piece
        best: tuple[int, int, np.ndarray, np.ndarray] | None = None
        for s in range(1, size):
            if max(s, size - s) >= regular:
                continue
            trial_seam, trial_on = seam.copy(), on_cut.copy()
            lattice_ray(cut, int(ring[(start + s) % len(ring)]), trial_seam, trial_on, steps)
            key = (int(trial_seam.sum() - seam.sum()), -abs(2 * s - size))
            if best is None or key > best[:2]:
                best = (key[0], key[1], trial_seam, trial_on)
        if best is not None:
            seam, on_cut = best[2], best[3]
    if np.array_equal(seam, cut.seam):
        return cut
    return _with_seam(cut, seam)


def lattice_ray(cut: CutYc, h: int, seam: np.ndarray, on_cut: np.ndarray, max_steps: int) -> None:
    """Cut ``Y^c`` along the straight lattice ray that starts with half-edge ``h``: mark its edges in ``seam``
    (e,) bool and its vertices in ``on_cut`` (n,) bool, in place. At every regular vertex the ray goes on by the
    opposite edge; it ends at the rim, at a vertex already on the cut, at a singular vertex or after
    ``max_steps`` edges."""
    he, fans = cut.he, cut.fans
    regular = _regular_valence(cut)
    edge_of_he = _edge_of_he(cut)
    closed_fan = np.full(len(on_cut), -1, dtype=np.int64)  # the fan of every interior vertex
    cyc = np.flatnonzero(fans.cycle)
    closed_fan[fans.vertex[cyc]] = cyc
    for _ in range(max_steps):
        e = edge_of_he[h]
        if e < 0 or seam[e]:
            break
        seam[e] = True
        v = int(he.target[h])
        j = int(closed_fan[v])
        if on_cut[v] or j < 0 or fans.size[j] != regular:
            break
        on_cut[v] = True
        out = fans.he[fans.ptr[j]:fans.ptr[j + 1]]
        back = int(np.flatnonzero(out == he.twin[h])[0])  # the edge we came in by, as an outgoing one
        h = int(out[(back + regular // 2) % regular])


def cone_fan(cut: CutYc, vertex: int) -> np.ndarray:
    """The outgoing half-edges (counter-clockwise) of the closed fan around the interior vertex ``vertex``."""
    fans = cut.fans
    j = int(np.flatnonzero(fans.cycle & (fans.vertex == vertex))[0])
    return fans.he[fans.ptr[j]:fans.ptr[j + 1]]


def wide_negative_fans(cut: CutYc) -> int:
    """Cones of negative index whose fan keeps a part of 2π or more between two cut edges (laid flat, that
    part's two cut sides lie on one ray): what :func:`split_negative_cones` leaves none of."""
    e = _edge_of_he(cut)
    rings = [cone_fan(cut, c.vertex) for c in cut.cones if c.m > c.N]
    return sum(_widest_part(np.flatnonzero(cut.seam[e[r]]), len(r))[1] >= _regular_valence(cut) for r in rings)


def _regular_valence(cut: CutYc) -> int:
    """Faces around a regular lattice vertex of ``cut``'s ``Y^c`` (6 for N = 6 and for N = 3 on triangles)."""
    return cut.N * (2 if cut.he.k == 3 and cut.N == 3 else 1)


def _edge_of_he(cut: CutYc) -> np.ndarray:
    """(h,) int64 — the interior edge of every half-edge of ``Y^c`` (−1 on the rim)."""
    e = np.full(len(cut.he.twin), -1, dtype=np.int64)
    e[cut.edge_h] = np.arange(len(cut.edge_h))
    e[cut.he.twin[cut.edge_h]] = np.arange(len(cut.edge_h))
    return e


def _widest_part(cut_at: np.ndarray, m: int) -> tuple[int, int]:
    """The widest part of a fan of ``m`` faces cut at the outgoing half-edges ``cut_at`` (sorted positions in
    the fan): its first position and its number of faces (``(0, m)`` when the fan is not cut)."""
    if len(cut_at) == 0:
        return 0, m
    sizes = np.diff(np.r_[cut_at, cut_at[0] + m])
    j = int(np.argmax(sizes))
    return int(cut_at[j]), int(sizes[j])


def _with_seam(cut: CutYc, seam: np.ndarray) -> CutYc:
    """``cut`` with the cut edges ``seam`` (e,) bool (the added ones in the disk's chart) and its chains."""
    he = cut.he
    n = int(cut.F.max()) + 1
    sing = np.zeros(n, dtype=bool)
    sing[[cc.vertex for cc in cut.cones]] = True
    bnd = np.zeros(n, dtype=bool)
    bnd[he.origin[he.twin < 0]] = True
    chains = seam_chains(n, cut.edges, seam, cut.rotation, sing | bnd, cut.N)
    return replace(cut, seam=seam, chains=chains)


MAX_SPLIT_ROUNDS = 16  # rounds of split_overlaps (each splits every piece that holds an overlapping pair)


def split_overlaps(cut: CutYc, pairs: np.ndarray, max_rounds: int = MAX_SPLIT_ROUNDS) -> CutYc:
    """``cut`` with more cuts until no fabric piece holds both faces of an overlapping pair.

    Parameters
    ----------
    cut : CutYc — the cut ``Y^c`` (its layout ``q`` is the one the pairs were measured in)
    pairs : (p, 2) int64 — faces of ``Y^c`` (= underlay faces of ``X^o``) whose open layouts overlap
    max_rounds : int — at most this many rounds; a pair still in one piece after them stays (the open
        stage then refuses the layout with its measured overlap)

    In every round each piece that holds an overlapping pair is split in two along the edges between the
    faces nearer (Dijkstra over the piece's uncut edges, weighted by the distance of the face centroids in
    the layout) to one face of its first such pair and those nearer to the other. Cuts run along edges of
    ``Y^c`` only; underlay faces are never split.
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return cut
    q = len(cut.F)
    cen = cut.q.mean(axis=1) @ lattice_basis(cut.N).astype(np.float64)  # (q, 2) centroids in the layout
    f, g = cut.edge_f, cut.edge_g
    w = np.maximum(np.linalg.norm(cen[f] - cen[g], axis=1), 1e-9)
    seam = cut.seam.copy()
    for _ in range(max_rounds):
        lab = _face_pieces(q, f, g, seam)
        bad = pairs[lab[pairs[:, 0]] == lab[pairs[:, 1]]]
        if len(bad) == 0:
            break
        _, first = np.unique(lab[bad[:, 0]], return_index=True)  # one pair per piece
        src = bad[first].ravel()
        keep = ~seam
        G = coo_matrix((w[keep], (f[keep], g[keep])), shape=(q, q)).tocsr()
        _, _, near = dijkstra(G, directed=False, indices=src, min_only=True, return_predecessors=True)
        split = keep & (near[f] >= 0) & (near[g] >= 0) & (near[f] != near[g])
        if not split.any():
            break
        seam |= split
    if np.array_equal(seam, cut.seam):
        return cut
    return _with_seam(cut, seam)


def _face_pieces(q: int, f: np.ndarray, g: np.ndarray, seam: np.ndarray) -> np.ndarray:
    keep = ~seam
    _, lab = connected_components(coo_matrix((np.ones(int(keep.sum())), (f[keep], g[keep])), shape=(q, q)),
                                  directed=False)
    return lab.astype(np.int64)


def pieces(cut: CutYc) -> np.ndarray:
    """(q,) int64 — fabric piece of every face (faces joined across uncut interior edges)."""
    return _face_pieces(len(cut.F), cut.edge_f, cut.edge_g, cut.seam)


def vertex_pieces(xo: OpenTangram, face_piece: np.ndarray) -> np.ndarray:
    """(n,) int64 — fabric piece of every vertex of ``X^o``, from the pieces of the underlay faces (q,).

    A corner of an underlay face takes its face's piece; a seam vertex (pleat centre, side midpoint) the
    piece of the slot corners of its half pleat face.
    """
    lab = np.full(len(xo.X), -1, dtype=np.int64)
    lab[xo.underlay.ravel()] = np.repeat(np.asarray(face_piece, dtype=np.int64), xo.underlay.shape[1])
    for h in xo.halves:
        poly = h.polygon
        known = lab[poly] >= 0
        lab[poly[~known]] = lab[poly[known]][0]
    return lab


def spread_pieces(xo: OpenTangram, face_piece: np.ndarray, gap: float = 1.0) -> np.ndarray:
    """(n, 2) — ``X^o`` with its pieces translated apart along x (each piece rigid; seams keep their lengths)."""
    return spread_labelled(xo.X, vertex_pieces(xo, face_piece), gap)


# free room between two pieces, as a share of the sum of their extents (the larger side of each bounding box):
# on the bunny's 600-line RESCH-6 a quarter still let two pieces meet (E_shape stalled at 9.5e-4: a piece 3.3
# lattice units wide grew to 6.3 along x as it unfolded); one whole extent converged with no refused step
ROOM = 1.0


def spread_labelled(X: np.ndarray, lab: np.ndarray, gap: float = 1.0, room: float = ROOM) -> np.ndarray:
    """(n, 2) — positions ``X`` (n, 2) with the pieces ``lab`` (n,) int64 translated apart along x.

    Two neighbouring pieces are at least ``gap`` apart and keep at least ``room`` (default :data:`ROOM`) of
    each one's extent free between them; ``room=0`` packs them ``gap`` apart (the optimized fabric, for the
    files). The optimizer deforms every piece (only its rigid motion is fixed), so a piece laid
    ``gap`` from the next grows into it: on the Stanford bunny with RESCH-6 at 600 lines (8 pieces, 2 lattice
    cells apart) the crossing guard then refused 1,549 of 1,605 trial steps — every one a stitching line of
    one piece crossing a line of the next — and E_shape stalled at 3.3. The optimized fabric is packed back
    together for the files (:func:`smocknb.stages.seamless_optimize.packed`)."""
    X = np.array(X, dtype=np.float64)
    n_p = int(lab.max(initial=-1)) + 1
    if n_p == 0:
        return X
    lo = np.full((n_p, 2), np.inf)
    hi = np.full((n_p, 2), -np.inf)
    np.minimum.at(lo, lab, X)
    np.maximum.at(hi, lab, X)
    ext = np.where(np.isfinite(lo).all(axis=1), (hi - lo).max(axis=1), 0.0)
    x0 = 0.0
    for p in range(n_p):  # a handful of pieces
        sel = lab == p
        if not sel.any():
            continue
        X[sel, 0] += x0 - lo[p, 0]
        nxt = ext[p + 1] if p + 1 < n_p else 0.0
        x0 += (hi[p, 0] - lo[p, 0]) + max(gap, room * (ext[p] + nxt))
    return X
