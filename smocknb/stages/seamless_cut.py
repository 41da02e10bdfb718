"""The ``cut`` and ``open`` stages for rotational (RESCH) patterns (Sec. 5.2.4, 5.3.3).

cut: ``Y^c`` cut into a disk through every singularity (plus a lattice ray from every cone of negative
index, so that the open pattern does not overlap itself: several fabric pieces then), the closed Tangram
``X^c`` on it and the open Tangram ``X^o`` with half pleat faces along the seams. The fabric Tangram is
``X^o``'s combinatorics; the seams carry their rotations, chains and (Eq. 4c) cones.

open: ``X^o`` laid out (pieces side by side), scaled so that its rigid edges match the target lengths
``|y_i − y_j|`` of ``Y^c`` on average.

Optimize (``stages/optimize.py``) runs unchanged on these results; two hooks of the cut result give it the
seam energy with the cone term and the gauge of every piece.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..errors import ParameterError
from ..seamless import SeamlessTangram, closed_tangram, cut_yc, open_tangram, pattern_reference
from ..seamless.design import FabricTangram, fabric_tangram, gauge_free_columns_per_piece, surface_area
from ..seamless.energy import SeamTerms, seam_residuals, seam_terms
from ..seamless.pieces import pieces as face_pieces
from ..seamless.pieces import split_negative_cones, spread_pieces
from .base import Params
from .cut import CutResult
from .open import OpenResult, scaled_open
from .seam_energy import W_SEAM


class RotationalSeamEnergy:
    """E_seam (Eqs. 4a–4c, weight ``w_c``) over the optimizer's unknowns, rows appended to the others."""

    def __init__(self, terms: SeamTerms, n_unknowns: int, weight: float = W_SEAM) -> None:
        self.terms = terms
        self.n_unknowns = n_unknowns
        self.w = float(weight)

    def residuals(self, Y: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
        r, J = seam_residuals(Y, self.terms)
        sw = np.sqrt(self.w)
        J = sp.csr_matrix((J.data * sw, J.indices, J.indptr), shape=(J.shape[0], self.n_unknowns))
        return sw * r, J

    def energy(self, Y: np.ndarray) -> float:
        """``E_seam`` without its weight."""
        r, _ = seam_residuals(Y, self.terms)
        return float(r @ r)

    def stack(self, Y: np.ndarray, r: np.ndarray, J: Any) -> tuple[np.ndarray, sp.spmatrix]:
        rs, Js = self.residuals(Y)
        return np.concatenate([r, rs]), sp.vstack([sp.csr_matrix(J), Js]).tocoo()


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

    seamless = True

    @property
    def n_pieces(self) -> int:
        return int(self.fabric.piece.max(initial=-1)) + 1

    def seam_energy(self, n_unknowns: int, op: Any = None) -> RotationalSeamEnergy:
        """The optimizer's seam hook: E_seam with Eqs. 4a–4c."""
        return RotationalSeamEnergy(self.terms, n_unknowns)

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


MAX_LOOSE_ROUNDS = 4  # rebuilds after leaving out loose rim cells (each round can only free a few more)


def seamless_cut(field_res: Any, closing: Any) -> SeamlessCutResult:
    """Cut ``Y^c``, build ``X^c`` and ``X^o`` and the fabric Tangram (pieces where negative cones need).

    Cells the fabric cannot hold are left out: a closed point on the rim of ``Y^c`` keeps no pleat (it would be
    incomplete), so a cell whose every corner is such a rim point, or that hangs on the rest by one corner only,
    touches the rest of the fabric at no pleat and would come out as a loose square or triangle of its own.
    ``loose_cells`` counts them; the coverage is measured without them."""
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
        face_piece=fp, loose_cells=len(yc.F) - len(F))


def _build(F: np.ndarray, ref: Any) -> tuple[Any, Any, Any, np.ndarray, FabricTangram]:
    """The cut, ``X^c``, ``X^o`` (pieces laid apart), the face pieces and the fabric Tangram of faces ``F``."""
    cut = cut_yc(F, ref)
    if any(c.m > c.N for c in cut.cones):
        cut = split_negative_cones(cut)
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
    return scaled_open(cut.tangram, np.asarray(cut.tangram.X_open, dtype=np.float64), cut.Y_closed, 1.0)
