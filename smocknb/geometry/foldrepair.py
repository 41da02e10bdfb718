"""Recovery when rounding folds the integer-grid map: move the offending singularity (Sec. 5.2.3, App. C.3).

:func:`~smocknb.geometry.seamless.seamless_map` already tries other roundings of the values next to a fold.
What it cannot change is *where* the cones are: a cone whose lattice point lands too far from where the
continuous map puts it folds the triangles between them. Moving a singularity of index ``s/N`` from a
vertex ``v`` to a neighbour ``w`` only changes the matching (the period jump) across the edge ``vw`` by
``±s`` — the field's roots stay as they are, the integration absorbs the new jump — and the cut graph and
the map are then computed again. :func:`repaired_map` tries the neighbours of the singularities nearest
the flipped triangles, keeps the move that leaves the fewest flipped triangles, and repeats while that
count falls. What it cannot repair stays counted in ``SeamlessMap.flipped``: never a silent fold.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .cones import ConeEdit, simplify_cones
from .cutgraph import CutGraph, cut_graph
from .nrosy import NField, _connection, vertex_indices
from .seamless import SeamlessMap, seamless_map


@dataclass(frozen=True, eq=False)
class Repair:
    """The map after the recovery, with what was done.

    Attributes
    ----------
    nf : NField — the field with its singularities where the map was computed (moved ones included)
    cg : CutGraph ; sm : SeamlessMap — the cut and the map of ``nf``
    moves : list of (v, w, s) — singularities of index s/N moved from mesh vertex v to its neighbour w, in
        order
    flipped_before : int — flipped triangles of the first map (before any move)
    evaluations : int — maps computed by the recovery (besides the first)
    """

    nf: NField
    cg: CutGraph
    sm: SeamlessMap
    moves: list[tuple[int, int, int]]
    flipped_before: int
    evaluations: int


def move_singularity(nf: NField, v: int, w: int) -> NField | None:
    """The field with the singularity at mesh vertex ``v`` moved to its neighbour ``w``.

    The matching across the edge ``vw`` changes by the singularity's index numerator ``s`` (the sign from
    the edge's orientation); indices are recomputed from the new matching. Returns None when ``vw`` is no
    interior edge, ``v`` is regular, ``w`` is singular, or the index is too large for one jump
    (``2|s| + 1 > N``: the residual rotation would wrap)."""
    s = int(nf.index[v])
    N = nf.N
    if s == 0 or nf.index[w] != 0 or 2 * abs(s) + 1 > N:
        return None
    ev = nf.edge_v
    hit = np.flatnonzero(((ev[:, 0] == v) & (ev[:, 1] == w)) | ((ev[:, 0] == w) & (ev[:, 1] == v)))
    if len(hit) != 1:
        return None
    e = int(hit[0])
    match = nf.matching.copy()
    # a matching step of +1 across e adds 1 to the index numerator of ev[e, 1] and takes 1 from ev[e, 0]
    match[e] = (match[e] + (s if ev[e, 0] == v else -s)) % N
    rho = _connection(nf.frames, nf.edge_f, nf.edge_g, ev, nf.V)
    index = vertex_indices(nf.V, nf.F, nf.X, nf.edge_f, nf.edge_g, ev, rho, match, N)
    want = nf.index.copy()
    want[v], want[w] = 0, s
    if not np.array_equal(index, want):
        return None
    return replace(nf, matching=match, index=index)


def _neighbours(nf: NField, v: int) -> np.ndarray:
    ev = nf.edge_v
    return np.unique(np.concatenate([ev[ev[:, 0] == v, 1], ev[ev[:, 1] == v, 0]]))


def offending_singularities(nf: NField, sm: SeamlessMap, count: int = 2) -> np.ndarray:
    """(≤ count,) int64 — the singular mesh vertices nearest (in space) to the flipped parameter triangles."""
    sing = np.flatnonzero(nf.index)
    bad = sm.face_orientation() <= 0
    if not bad.any() or len(sing) == 0:
        return np.zeros(0, dtype=np.int64)
    c = nf.V[nf.F[bad]].mean(axis=1)  # (b, 3) flipped face centroids
    d = np.linalg.norm(nf.V[sing][:, None, :] - c[None, :, :], axis=2).min(axis=1)
    return sing[np.argsort(d, kind="stable")[:count]]


def repaired_map(nf: NField, cg: CutGraph, h: float, max_trials: int = 12, max_moves: int = 3,
                 candidates: int = 4, max_evaluations: int = 80) -> Repair:
    """:func:`~smocknb.geometry.seamless.seamless_map` of ``(nf, cg)`` at lattice unit ``h`` and, when
    its rounding folds the map, the recovery by moving singularities (see the module's docstring).

    Parameters
    ----------
    nf, cg : the field and its cut ; h : float — the lattice unit (3D length)
    max_trials : int — rounding trials of every map (:func:`seamless_map`)
    max_moves : int — singularity moves kept at most, one after the other
    candidates : int — singularities (nearest the folds) whose neighbours are tried per move
    max_evaluations : int — maps computed at most by the recovery
    """
    sm = seamless_map(nf, cg, h, max_trials=max_trials)
    return _moved(nf, cg, sm, h, max_trials, max_moves, candidates, max_evaluations)


def _moved(nf: NField, cg: CutGraph, sm: SeamlessMap, h: float, max_trials: int, max_moves: int,
           candidates: int, max_evaluations: int) -> Repair:
    """The singularity moves of :func:`repaired_map` from the map ``sm`` of ``(nf, cg)``."""
    first = sm.flipped
    moves: list[tuple[int, int, int]] = []
    evals = 0
    cur = (nf, cg, sm)
    while cur[2].flipped > 0 and len(moves) < max_moves and evals < max_evaluations:
        best = cur
        best_move: tuple[int, int, int] | None = None
        for v in offending_singularities(cur[0], cur[2], candidates):
            for w in _neighbours(cur[0], int(v)):
                if evals >= max_evaluations:
                    break
                nf2 = move_singularity(cur[0], int(v), int(w))
                if nf2 is None:
                    continue
                evals += 1
                try:
                    cg2 = cut_graph(nf2)
                    sm2 = seamless_map(nf2, cg2, h, max_trials=max_trials)
                except ValueError:
                    continue
                if sm2.flipped < best[2].flipped:
                    best, best_move = (nf2, cg2, sm2), (int(v), int(w), int(cur[0].index[v]))
                    if sm2.flipped == 0:
                        break
            if best[2].flipped == 0:
                break
        if best_move is None:
            break
        moves.append(best_move)
        cur = best
    return Repair(nf=cur[0], cg=cur[1], sm=cur[2], moves=moves, flipped_before=first, evaluations=evals)


# (cancel, spread) in lattice units tried by :func:`fold_free_map`, in order (bench/seamless.py --folds)
CONE_SCALES = ((1.0, 1.0), (1.5, 1.2), (1.0, 0.0), (2.0, 1.5))


@dataclass(frozen=True, eq=False)
class FoldFree:
    """:func:`fold_free_map`'s result: the repair and the cone edit it started from.

    Attributes
    ----------
    repair : Repair — the map (``repair.nf`` is the field it was computed from)
    edit : ConeEdit or None — the cones cancelled and spread before (None: the first map did not fold)
    scales : tuple or None — the (cancel, spread) of :data:`CONE_SCALES` kept
    flipped_first : int — flipped triangles of the map of the field as given
    maps : int — maps computed in all
    """

    repair: Repair
    edit: ConeEdit | None
    scales: tuple[float, float] | None
    flipped_first: int
    maps: int


def fold_free_map(nf: NField, h: float, max_trials: int = 12, max_moves: int = 3, candidates: int = 4,
                  max_evaluations: int = 80) -> FoldFree:
    """The integer-grid map of ``nf`` at lattice unit ``h``, with the recovery when its rounding folds.

    A map that does not fold is returned as it is. Otherwise the field's cones are first brought to the
    lattice's scale (:func:`~smocknb.geometry.cones.simplify_cones` with every ``(cancel, spread)`` of
    :data:`CONE_SCALES`, the first fold-free map wins, else the one with the fewest flipped triangles), then
    singularities are moved next to what still folds (:func:`repaired_map`); the field as given competes
    with the edited ones, so an edit that folds more is not kept."""
    cg = cut_graph(nf)
    sm = seamless_map(nf, cg, h, max_trials=max_trials)
    maps = 1
    if sm.flipped == 0:
        return FoldFree(Repair(nf=nf, cg=cg, sm=sm, moves=[], flipped_before=0, evaluations=0), None, None, 0,
                        maps)
    best: tuple[NField, CutGraph, SeamlessMap, ConeEdit | None, tuple[float, float] | None] = (
        nf, cg, sm, None, None)
    for scales in CONE_SCALES:
        nf2, edit = simplify_cones(nf, h, cancel=scales[0], spread=scales[1])
        if nf2 is nf:
            continue
        try:
            cg2 = cut_graph(nf2)
            sm2 = seamless_map(nf2, cg2, h, max_trials=max_trials)
        except ValueError:
            continue
        maps += 1
        if sm2.flipped < best[2].flipped:
            best = (nf2, cg2, sm2, edit, scales)
            if sm2.flipped == 0:
                break
    rep = _moved(best[0], best[1], best[2], h, max_trials, max_moves, candidates, max_evaluations)
    return FoldFree(rep, best[3], best[4], sm.flipped, maps + rep.evaluations)
