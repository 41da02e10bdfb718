"""The ``cut`` and ``open`` stages for rotational (RESCH) patterns (Sec. 5.2.4, 5.3.3).

cut: ``Y^c`` cut into a disk through every singularity (plus a lattice ray from every cone of negative
index, and further cuts through any piece whose opening still lies on itself, so that the open pattern does
not overlap itself: several fabric pieces then), the closed Tangram
``X^c`` on it and the open Tangram ``X^o`` with half pleat faces along the seams. The fabric Tangram is
``X^o``'s combinatorics; the seams carry their rotations, chains and (Eq. 4c) cones.

open: ``X^o`` laid out (pieces side by side), scaled so that its rigid edges match the target lengths
``|y_i − y_j|`` of ``Y^c`` on average.

Optimize (``stages/optimize.py``) runs unchanged on these results; two hooks of the cut result give it the
seam energy with the cone term and the gauge of every piece.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import ParameterError
from ..seamless import SeamlessTangram, closed_tangram, cut_yc, open_tangram, pattern_reference
from ..seamless.design import FabricTangram, fabric_tangram, gauge_free_columns_per_piece, surface_area
from ..seamless.energy import (
    HoldTerms,
    SeamTerms,
    hold_structure,
    hold_terms,
    hold_values,
    seam_structure,
    seam_terms,
    seam_values,
)
from ..seamless.overlap import overlapping_faces
from ..seamless.pieces import pieces as face_pieces
from ..seamless.pieces import split_negative_cones, split_overlaps, spread_pieces
from .base import Params
from .cut import CutResult
from .open import OpenResult, scaled_open
from .seam_energy import W_SEAM


class RotationalSeamEnergy:
    """E_seam (Eqs. 4a–4c, weight ``w_c``) over the optimizer's unknowns, rows appended to the others.

    The Jacobian's sparsity is built once (:func:`~smocknb.seamless.energy.seam_structure`); every
    evaluation computes only the residuals and the entries and appends them to the other blocks' COO
    arrays (no sparse stacking or format conversion in the optimizer's loop)."""

    def __init__(self, terms: SeamTerms, n_unknowns: int, weight: float = W_SEAM, hold: HoldTerms | None = None,
                 hold_weight: float = 0.0) -> None:
        self.terms = terms
        self.n_unknowns = n_unknowns
        self.w = float(weight)
        rows, cols = seam_structure(terms)
        self.hold = hold if hold is not None and hold_weight > 0 and hold.n_residuals else None
        # the held lengths' rows follow E_seam's, scaled so that the common factor √w_c gives them √hold_weight
        self.hold_factor = float(np.sqrt(hold_weight / self.w)) if self.hold is not None and self.w > 0 else 0.0
        if self.hold is not None:
            hr, hc = hold_structure(self.hold)
            rows, cols = np.concatenate([rows, hr + terms.n_residuals]), np.concatenate([cols, hc])
        self.rows, self.cols = rows, cols
        self.m = terms.n_residuals + (self.hold.n_residuals if self.hold is not None else 0)

    def _values(self, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r, v = seam_values(Y, self.terms)
        if self.hold is None:
            return r, v
        rh, vh = hold_values(Y, self.hold)
        return np.concatenate([r, self.hold_factor * rh]), np.concatenate([v, self.hold_factor * vh])

    def residuals(self, Y: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
        r, v = self._values(Y)
        sw = np.sqrt(self.w)
        J = sp.coo_matrix((sw * v, (self.rows, self.cols)), shape=(self.m, self.n_unknowns))
        return sw * r, J.tocsr()

    def energy(self, Y: np.ndarray) -> float:
        """``E_seam`` without its weight."""
        r, _ = seam_values(Y, self.terms)
        return float(r @ r)

    def stack(self, Y: np.ndarray, r: np.ndarray, J: Any) -> tuple[np.ndarray, sp.coo_matrix]:
        """``[r; r_seam]`` and ``[J; J_seam]`` (COO, the same entry order at every call)."""
        C = J if isinstance(J, sp.coo_matrix) else sp.coo_matrix(J)
        rs, v = self._values(Y)
        sw = np.sqrt(self.w)
        data = np.concatenate([C.data, sw * v])
        row = np.concatenate([C.row, self.rows + C.shape[0]])
        col = np.concatenate([C.col, self.cols])
        return np.concatenate([r, sw * rs]), sp.coo_matrix((data, (row, col)),
                                                           shape=(C.shape[0] + self.m, self.n_unknowns))


@dataclass(frozen=True, eq=False, repr=False)
class SeamlessCutResult(CutResult):
    """A :class:`CutResult` over ``X^o`` with the seamless objects it came from.

    Attributes (beyond CutResult)
    ----------
    design : SeamlessTangram — the pattern's cell rule, the cut ``Y^c``, ``X^c`` and ``X^o``
    fabric : FabricTangram — ``X^o`` as the fabric Tangram, its seams and pieces
    terms : SeamTerms — the index arrays of Eqs. 4a–4c
    face_piece : (q,) int64 — fabric piece of every ``Y^c`` face
    loose_cells : int — ``Y^c`` cells left out because no pleat would hold them to the rest of the fabric
    """

    design: Any = None
    fabric: Any = None
    terms: Any = None
    face_piece: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    loose_cells: int = 0
    hold: Any = None

    seamless = True

    @property
    def n_pieces(self) -> int:
        return int(self.fabric.piece.max(initial=-1)) + 1

    def seam_energy(self, n_unknowns: int, op: Any = None) -> RotationalSeamEnergy:
        """The optimizer's seam hook: E_seam with Eqs. 4a–4c and, given the open result ``op``, the held lengths
        of the twin seam edge pairs that no rigid edge reaches (:class:`~smocknb.seamless.energy.HoldTerms`)."""
        hold = self.hold
        if hold is not None and op is not None and len(op.rigid_edges):  # lengths in the opened layout's units
            E = np.asarray(op.rigid_edges)
            X0, X = np.asarray(self.tangram.X_open), np.asarray(op.X_open)
            f = float(np.median(np.linalg.norm(X[E[:, 1]] - X[E[:, 0]], axis=1))
                      / np.median(np.linalg.norm(X0[E[:, 1]] - X0[E[:, 0]], axis=1)))
            hold = replace(hold, rest=hold.rest * f)
        return RotationalSeamEnergy(self.terms, n_unknowns, hold=hold if op is not None else None,
                                    hold_weight=W_HOLD)

    def gauge_free_columns(self, Y: np.ndarray) -> np.ndarray:
        """The optimizer's gauge hook: the rigid motion of every fabric piece fixed."""
        return gauge_free_columns_per_piece(Y, self.fabric.piece)

    def rows(self) -> list[tuple[str, str]]:
        d = self.design
        cones = ", ".join(f"{c.index[0]:+d}/{c.index[1]}" for c in d.cut.cones[:8]) or "none"
        return super().rows() + [("fabric pieces", str(self.n_pieces)), ("seam chains", str(len(d.open.seams))),
                                 ("cones", f"{len(d.cut.cones)} ({cones})"),
                                 ("half pleat faces", str(len(d.open.halves))),
                                 ("loose rim cells left out", str(self.loose_cells))]


# weight of the held lengths of the twin seam edge pairs that no rigid edge reaches (seamless.energy.HoldTerms),
# as w_c; measured with bench/sphere_triangulations.py --seam-state and bench/seamless_design.py --hold-weight
W_HOLD = W_SEAM

MAX_LOOSE_ROUNDS = 4  # rebuilds after leaving out loose rim cells (each round can only free a few more)


def seamless_cut(field_res: Any, closing: Any) -> SeamlessCutResult:
    """Cut ``Y^c``, build ``X^c`` and ``X^o`` and the fabric Tangram (pieces where negative cones need).

    Cells the fabric cannot hold are left out: a closed point on the rim of ``Y^c`` keeps no pleat (it would be
    incomplete), so a cell whose every corner is such a rim point, or that hangs on the rest by one corner only,
    touches the rest of the fabric at no pleat and would come out as a loose square or triangle of its own.
    ``loose_cells`` counts them; the coverage is measured without them."""
    if int(closing.symmetry) == 6:  # face-centred (RESCH-6): the dual X^c
        from .seamless_dual import seamless_cut_dual
        return cast(SeamlessCutResult, seamless_cut_dual(field_res, closing))
    ref = pattern_reference(closing.pattern)
    yc = field_res.yc
    F = _largest_edge_component(np.asarray(yc.F, dtype=np.int64))
    for _ in range(MAX_LOOSE_ROUNDS):
        cut, xc, xo, fp, fab = _build(F, ref)
        loose = _loose_faces(fab, xo)
        if len(loose) == 0 or len(loose) == len(F):
            break
        F = _largest_edge_component(np.delete(F, loose, axis=0))
    pt = fab.tangram
    Y_closed = np.asarray(yc.V, dtype=np.float64)[fab.closed_point]
    X_closed = np.stack([np.bincount(pt.vertex_line[pt.line_idx], pt.X_open[pt.line_idx, c], pt.n_lines)
                         for c in range(2)], axis=1) / np.bincount(pt.vertex_line[pt.line_idx],
                                                                  minlength=pt.n_lines)[:, None]
    cover = surface_area(yc.V, _triangles(F)) / surface_area(field_res.mesh.V, field_res.mesh.F)
    for a in (X_closed, Y_closed):
        a.flags.writeable = False
    return SeamlessCutResult(
        tangram=pt, X_closed=X_closed, Y_closed=Y_closed, seams=fab.seams.pairs, seam_rotation=fab.seams.rotation,
        coverage=float(cover), dropped_lines=0, mesh=field_res.mesh, dropped_points=0, seam_data=fab.seams,
        design=SeamlessTangram(reference=ref, cut=cut, closed=xc, open=xo), fabric=fab, terms=seam_terms(xo),
        face_piece=fp, loose_cells=len(yc.F) - len(F), hold=held_pairs(fab))


def held_pairs(fab: FabricTangram) -> HoldTerms:
    """The twin seam edge pairs of a fabric Tangram whose lengths are held (:func:`~smocknb.seamless.energy.
    hold_terms`), at their lengths in ``X^o`` (pattern units)."""
    pt = fab.tangram
    return hold_terms(pt.X_open, pt.rigid_edges, fab.seams.pairs)


def _build(F: np.ndarray, ref: Any) -> tuple[Any, Any, Any, np.ndarray, FabricTangram]:
    """The cut, ``X^c``, ``X^o`` (pieces laid apart), the face pieces and the fabric Tangram of faces ``F``."""
    cut = cut_yc(F, ref)
    if any(c.m > c.N for c in cut.cones):
        cut = split_negative_cones(cut)
    xc = closed_tangram(cut, ref)
    xo = open_tangram(cut, ref, xc)
    fp = face_pieces(cut)
    pairs = overlapping_faces(xo.X, xo.underlay)  # underlay faces of X^o are the faces of the cut Y^c
    if np.any(fp[pairs[:, 0]] == fp[pairs[:, 1]]):  # the opening lies on itself: cut its pieces further
        cut = split_overlaps(cut, pairs)
        xc = closed_tangram(cut, ref)
        xo = open_tangram(cut, ref, xc)
        fp = face_pieces(cut)
    if int(fp.max(initial=0)) > 0:  # pieces side by side, a lattice cell apart
        xo = _with_positions(xo, spread_pieces(xo, fp, gap=2.0))
    return cut, xc, xo, fp, fabric_tangram(xo, ref.N)


def _loose_faces(fab: FabricTangram, xo: Any) -> np.ndarray:
    """Indices of the underlay faces of ``X^o`` (= faces of the cut ``Y^c``) that form a fabric piece alone,
    with no pleat face (whole or half) in it."""
    U = np.asarray(xo.underlay, dtype=np.int64)
    n_p = int(fab.piece.max(initial=-1)) + 1
    faces_in = np.bincount(fab.piece[U[:, 0]], minlength=n_p)
    polys = [np.asarray(q, dtype=np.int64) for q in xo.pleats] + [np.asarray(h.polygon, dtype=np.int64)
                                                                  for h in xo.halves]
    pleats_in = np.bincount(np.array([fab.piece[q[0]] for q in polys], dtype=np.int64), minlength=n_p) \
        if polys else np.zeros(n_p, dtype=np.int64)
    alone = (faces_in == 1) & (pleats_in == 0)
    return np.flatnonzero(alone[fab.piece[U[:, 0]]])


def _largest_edge_component(F: np.ndarray) -> np.ndarray:
    """The faces of the largest set of faces joined across shared edges (a cell hanging on the rest by one
    corner is no part of it)."""
    if len(F) < 2:
        return F
    k = F.shape[1]
    E = np.sort(np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    _, edge = np.unique(E, axis=0, return_inverse=True)
    face = np.repeat(np.arange(len(F)), k)
    H = sp.csr_matrix((np.ones(len(face)), (face, edge.ravel())), shape=(len(F), int(edge.max()) + 1))
    n, lab = connected_components(H @ H.T, directed=False)
    if n == 1:
        return F
    return F[lab == np.argmax(np.bincount(lab))]


def _triangles(F: np.ndarray) -> np.ndarray:
    F = np.asarray(F)
    return np.concatenate([F[:, [0, 1, 2]], F[:, [0, 2, 3]]]) if F.shape[1] == 4 else F


def _with_positions(xo: Any, X: np.ndarray) -> Any:
    from dataclasses import replace

    return replace(xo, X=X)


def seamless_open(inputs: dict[str, Any], params: Params) -> OpenResult:
    """``X^o`` scaled to the target lengths of ``Y^c`` (one scale for the whole fabric)."""
    if params.eta < 1.0:
        raise ParameterError("open__eta < 1 (a half-closed start) is for translational patterns; the seamless "
                             "pipeline starts from the open RESCH pattern (leave open__eta at 1).")
    cut: SeamlessCutResult = inputs["cut"]
    op = scaled_open(cut.tangram, np.asarray(cut.tangram.X_open, dtype=np.float64), cut.Y_closed, 1.0)
    check_lies_flat(op.X_open, cut)
    X = op.X_open
    for gap in SLIT:  # the widest opening of the slits that turns no underlay triangle over
        X = open_slits(op.X_open, cut.tangram, gap * float(np.median(op.targets)))
        if X is op.X_open or _same_turn(op.X_open, X, cut.tangram.underlay_triangles):
            break
    else:
        X = op.X_open
    if X is op.X_open:
        return op
    from dataclasses import replace

    X.flags.writeable = False
    return replace(op, X_open=X)  # targets and rest angles stay those of the pattern


OVERLAP = 1e-6  # share of the underlay area that X^o may cover twice (rounding) before it is refused


def check_lies_flat(X: np.ndarray, cut: Any) -> None:
    """Refuse, with one line, an opened pattern ``X`` (n, 2) whose underlay faces lie on each other.

    The cut stage splits every piece whose opening lies on itself (:func:`~smocknb.seamless.pieces.
    split_overlaps`) until no piece holds two overlapping underlay faces; a layout that still covers part of
    its area twice after that (the splitting ran out of rounds, or the overlap is between faces the split
    cannot separate) cannot be pulled apart by the optimizer without crossing stitching lines. Ending here
    says so at once, with the measured overlap."""
    from ..errors import MeshError
    from ..validity import overlap_area, signed_areas

    T = cut.tangram.underlay_triangles
    if len(T) < 2:
        return
    total = float(np.abs(signed_areas(X, T)).sum())
    ov = overlap_area(X, T)
    if ov > OVERLAP * total:
        L = cut.n_lines
        raise MeshError(f"the opened pattern still lies on itself after splitting it into {cut.n_pieces} fabric "
                        f"piece(s) ({ov / total:.2%} of its underlay area covered twice, "
                        f"{len(cut.design.cut.cones)} cones) at {L} stitching lines, so it cannot be sewn flat: "
                        f"try another --lines (field__lines, e.g. {int(L * 0.6)} or {int(L * 1.3)}), smooth the "
                        f"surface, or use a pattern of another symmetry.")


# the sides of a slit are moved this many target edge lengths apart (the first that flips no triangle):
# on a sphere opened at the top and at -x, 0.05 let the optimizer stall at E_shape 3.5 against the crossing
# guard, 0.25 and 0.5 both reached the tolerance
SLIT = (0.25, 0.1, 0.05)


def _same_turn(X0: np.ndarray, X: np.ndarray, T: np.ndarray) -> bool:
    from ..validity import signed_areas

    return bool(np.all(np.sign(signed_areas(X, T)) == np.sign(signed_areas(X0, T)))) if len(T) else True


def open_slits(X: np.ndarray, pt: Any, gap: float) -> np.ndarray:
    """``X`` (n, 2) with the fabric vertices that lie on top of another one (the two sides of a seam laid out
    in one chart without a turn between them: a lattice ray that does not split the disk, or a cut between
    the rim and the cut tree with no holonomy) each moved by ``gap`` towards the middle of its own faces.

    Coincident copies make every step of the optimizer cross their stitching lines and underlay edges (the
    crossing guard then rejects all steps and E_shape never leaves its start value); opened by a little
    they are an ordinary seam, sewn by E_seam. Returns ``X`` itself when no vertex coincides."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(X).query_pairs(1e-9 * max(gap, 1e-300), output_type="ndarray")
    if len(pairs) == 0:
        return X
    faces = [np.asarray(f, dtype=np.int64) for f in (*pt.underlay_triangles, *pt.pleat_faces)]
    flat = np.concatenate(faces)
    fid = np.repeat(np.arange(len(faces)), [len(f) for f in faces])
    cnt = np.bincount(fid).astype(np.float64)
    cen = np.stack([np.bincount(fid, weights=X[flat, c]) for c in range(2)], axis=1) / cnt[:, None]
    deg = np.bincount(flat, minlength=len(X)).astype(np.float64)
    mid = np.stack([np.bincount(flat, weights=cen[fid, c], minlength=len(X)) for c in range(2)], axis=1)
    moved = np.unique(pairs)
    d = mid[moved] / np.maximum(deg[moved], 1.0)[:, None] - X[moved]
    norm = np.linalg.norm(d, axis=1)
    ok = (deg[moved] > 0) & (norm > 0)
    out = np.array(X, dtype=np.float64)
    out[moved[ok]] += gap * d[ok] / norm[ok, None]
    return out
