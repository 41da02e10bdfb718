"""The ``optimize`` stage of a seamless design: the shared optimizer (``stages/optimize.py``, E_shape +
E_pleat + E_seam with Eqs. 4a–4c through the seamless cut's hooks) and what it says about the seams.

A seamless result reports ``E_seam`` (Eq. 4, unweighted) and the largest relative length mismatch of twin
seam edges; it is converged only when the shared optimizer says so, every twin pair of seam edges agrees
within :data:`SEAM_TOLERANCE` (the two sides must sew together) *and* the stitching lines as ``pattern.json``
writes them cross nothing (:func:`smocknb.seamless.crossings.straight_crossings`: the straight segments that
the drawings show and the tightened thread follows; the shared optimizer's guard and validity route them along
their pleat faces). Its ``validity`` counts the crossings of both readings.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..seamless.crossings import straight_crossings
from ..validity import Validity
from .base import Params
from .optimize import OptimizeResult, optimize_tangram
from .seam_energy import stitch_lines

SEAM_TOLERANCE = 0.01  # twin seam edges agree within 1 %
POLISH_ROUNDS = 30  # extra outer rounds (at most) once E_shape is met while a seam edge is still off


@dataclass(frozen=True, eq=False, repr=False)
class SeamlessOptimizeResult(OptimizeResult):
    """:class:`OptimizeResult` with the seams' energy and length mismatch.

    Attributes (beyond OptimizeResult)
    ----------
    E_seam : float — Eq. (4) at ``Y_open`` (without its weight w_c)
    seam_mismatch : float — largest ``|l − l′| / max(l, l′)`` over the seams (``l``, ``l′``: the lengths of
        the two sides of a seam chain)
    edge_mismatch : float — the same over single twin seam edges (pleat-interior edges at the cut included)
    n_pieces : int — fabric pieces
    stall : str — when E_shape stayed above its tolerance and most of it lies next to one cone: where, and
        what to try ('' otherwise; :func:`shape_hotspot`)
    written_crossings : (int, int) — crossings of the stitching lines as written (straight segments,
        :func:`~smocknb.seamless.crossings.straight_crossings`): of two lines, of a line and an underlay edge
    """

    E_seam: float = float("nan")
    seam_mismatch: float = float("nan")
    edge_mismatch: float = float("nan")
    n_pieces: int = 1
    stall: str = ""
    written_crossings: tuple[int, int] = (0, 0)

    def rows(self) -> list[tuple[str, str]]:
        return super().rows() + [("E_seam", f"{self.E_seam:.3g}"),
                                 ("largest seam-length mismatch", f"{self.seam_mismatch:.2%}"),
                                 ("largest seam-edge mismatch", f"{self.edge_mismatch:.2%}"),
                                 ("fabric pieces", str(self.n_pieces)),
                                 ("crossings of the written (straight) lines", str(sum(self.written_crossings)))] + (
            [("where E_shape stalls", self.stall)] if self.stall else [])


def edge_mismatch(Y: np.ndarray, pairs: np.ndarray) -> float:
    """Largest relative length difference of twin seam edges ``pairs`` (s, 2, 2) at fabric positions ``Y``."""
    if len(pairs) == 0:
        return 0.0
    P = np.asarray(pairs)
    a = np.linalg.norm(Y[P[:, 0, 1]] - Y[P[:, 0, 0]], axis=1)
    b = np.linalg.norm(Y[P[:, 1, 1]] - Y[P[:, 1, 0]], axis=1)
    return float(np.max(np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-300)))


def seam_mismatch(Y: np.ndarray, pairs: np.ndarray, chains: list[np.ndarray]) -> float:
    """Largest relative length difference of the two sides of a seam (chain ``C`` and its twin ``C′``, the
    lengths summed over the chain's edge pairs, indices into ``pairs`` (s, 2, 2))."""
    if len(pairs) == 0 or not chains:
        return 0.0
    P = np.asarray(pairs)
    a = np.linalg.norm(Y[P[:, 0, 1]] - Y[P[:, 0, 0]], axis=1)
    b = np.linalg.norm(Y[P[:, 1, 1]] - Y[P[:, 1, 0]], axis=1)
    la = np.array([a[c].sum() for c in chains])  # a handful of chains
    lb = np.array([b[c].sum() for c in chains])
    return float(np.max(np.abs(la - lb) / np.maximum(np.maximum(la, lb), 1e-300)))


HOTSPOT_SHARE = 0.5  # a cone whose neighbourhood holds at least this share of E_shape is named
HOTSPOT_RADIUS = 1.5  # the neighbourhood: closed points within this many median target edge lengths


def cone_shares(rel: np.ndarray, edge_lines: np.ndarray, Y_closed: np.ndarray, cone_lines: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Share of E_shape on the rigid edges next to every cone, and the number of those edges.

    Parameters
    ----------
    rel : (r,) float64 — relative length errors of the rigid edges (Eq. 2's residuals)
    edge_lines : (r, 2) int64 — the stitching lines of every rigid edge's two ends
    Y_closed : (L, 3) float64 — closed points
    cone_lines : (c,) int64 — the stitching line of every cone

    Returns
    -------
    share : (c,) float64 ; count : (c,) int64 — an edge is next to a cone when both of its closed points lie
    within :data:`HOTSPOT_RADIUS` median target lengths of the cone's closed point
    """
    E = rel ** 2
    total = float(E.sum())
    t = np.linalg.norm(Y_closed[edge_lines[:, 1]] - Y_closed[edge_lines[:, 0]], axis=1)
    r = HOTSPOT_RADIUS * float(np.median(t)) if len(t) else 0.0
    d = np.linalg.norm(Y_closed[None, :, :] - Y_closed[cone_lines][:, None, :], axis=2)  # (c, L), a few cones
    near = (d[:, edge_lines[:, 0]] <= r) & (d[:, edge_lines[:, 1]] <= r)  # (c, r)
    share = (near @ E) / total if total > 0 else np.zeros(len(cone_lines))
    return share, near.sum(axis=1)


def shape_hotspot(res: OptimizeResult, cut: Any) -> str:
    """Where E_shape stalls, when most of it lies next to one cone ('' otherwise or when it converged).

    Measured on the wavy torus (RESCH-3, 250 lines asked) and the lumpy blob (RESCH-4, 250 lines): the
    designs that end above the tolerance hold most of E_shape on the three rigid edges of one underlay face
    at one cone, 2–4 % off their targets, whose cell on ``Y^c`` is squeezed (on the torus its edges are
    0.38–0.78 of the median lattice edge); other line counts place the cones elsewhere and converge."""
    if res.reached_tolerance or not cut.design.cut.cones:
        return ""
    pt = cut.tangram
    Y = np.asarray(res.Y_open)
    Yc = np.asarray(res.Y_closed if res.Y_closed is not None else cut.Y_closed)
    E = np.asarray(pt.rigid_edges)
    L = pt.vertex_line[E]
    t = np.linalg.norm(Yc[L[:, 1]] - Yc[L[:, 0]], axis=1)
    rel = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1) / np.maximum(t, 1e-300) - 1
    line_of = {int(v): i for i, v in enumerate(cut.fabric.closed_point)}
    cones = [c for c in cut.design.cut.cones if int(c.vertex) in line_of]
    if not cones:
        return ""
    lines = np.array([line_of[int(c.vertex)] for c in cones], dtype=np.int64)
    share, count = cone_shares(rel, L, Yc, lines)
    j = int(np.argmax(share))
    if share[j] < HOTSPOT_SHARE:
        return ""
    p, q = cones[j].index
    n = cut.n_lines
    near = (np.linalg.norm(Yc[L] - Yc[lines[j]], axis=2) <= HOTSPOT_RADIUS * float(np.median(t))).all(axis=1)
    squeeze = float(t[near].min() / np.median(t)) if near.any() else 1.0
    return (f"{share[j]:.0%} of E_shape lies on the {int(count[j])} rigid edges next to the cone of index {p:+d}/{q} "
            f"at stitching line {int(lines[j])}, where the lattice cells are squeezed (the shortest edge there is "
            f"{squeeze:.0%} of the median; the largest edge error {np.abs(rel[near]).max():.1%}) and cannot close "
            f"at this resolution; try another --lines (field__lines, e.g. {int(round(n * 1.4, -1))}), which places "
            f"the cones differently")


def packed(Y: np.ndarray, cut: Any) -> np.ndarray:
    """(n, 2) — the optimized fabric ``Y`` (n, 2) with its pieces moved back together along x, two median
    rigid edge lengths apart (the cut stage lays them far apart so that the optimizer's pieces do not grow into
    each other: :func:`~smocknb.seamless.pieces.spread_labelled`). Each piece only translates, so every energy,
    seam and validity figure stays what it was; ``Y`` itself when there is one piece."""
    if cut.n_pieces < 2:
        return Y
    from ..seamless.pieces import spread_labelled

    E = np.asarray(cut.tangram.rigid_edges)
    gap = 2.0 * float(np.median(np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1))) if len(E) else 1.0
    out = spread_labelled(Y, np.asarray(cut.fabric.piece), gap=gap, room=0.0)
    out.flags.writeable = False
    return out


def seamless_result(res: OptimizeResult, cut: Any) -> SeamlessOptimizeResult:
    """The seamless view of a shared-optimizer result on the seamless cut ``cut`` (its pieces packed)."""
    # a stopped run is warm-started from its Y_open: its pieces keep their room
    Y = np.asarray(res.Y_open) if res.stopped else packed(np.asarray(res.Y_open), cut)
    n = len(Y)
    term = cut.seam_energy(2 * n)
    mism = seam_mismatch(Y, cut.seams, cut.seam_data.chains)
    edge = edge_mismatch(Y, cut.seams)
    # the independent check (validity.check_seamless_pattern) asks both within the tolerance
    seams_ok = mism <= SEAM_TOLERANCE and edge <= SEAM_TOLERANCE
    pt = cut.tangram
    written = straight_crossings(Y, stitch_lines(cut), pt.rigid_edges, list(pt.pleat_faces), pt.X_open)
    n_written = int(written[0]) + int(written[1])
    converged = bool(res.converged and seams_ok and n_written == 0)
    if res.converged and not seams_ok:
        warnings.warn(f"optimize did not converge: the sides of a seam differ in length by up to {mism:.1%} and two "
                      f"twin seam edges by up to {edge:.1%} (tolerance {SEAM_TOLERANCE:.0%}), so the seams would not "
                      "sew together.", RuntimeWarning, stacklevel=3)
    if res.converged and n_written:
        warnings.warn(f"optimize did not converge: the stitching lines as pattern.json writes them (straight segments "
                      f"between their points) cross {written[0]} time(s) another line and {written[1]} time(s) an "
                      "underlay edge, so the drawn pattern cannot be sewn as drawn; try another --lines "
                      "(field__lines), which places the lattice differently.", RuntimeWarning, stacklevel=3)
    val = res.validity
    if val is not None and n_written:
        val = Validity(overlap_area=val.overlap_area, overlap_fraction=val.overlap_fraction,
                       stitch_crossings=val.stitch_crossings + written[0],
                       stitch_edge_crossings=val.stitch_edge_crossings + written[1], flipped=val.flipped)
    stall = shape_hotspot(res, cut)
    if stall:
        warnings.warn(f"optimize did not converge: {stall}.", RuntimeWarning, stacklevel=3)
    base = {f.name: getattr(res, f.name) for f in fields(OptimizeResult)}
    base["converged"] = converged
    base["Y_open"] = Y
    base["validity"] = val
    return SeamlessOptimizeResult(**base, E_seam=term.energy(Y), seam_mismatch=mism,
                                  edge_mismatch=edge_mismatch(Y, cut.seams), n_pieces=cut.n_pieces, stall=stall,
                                  written_crossings=written)


def optimize_design(inputs: dict[str, Any], params: Params) -> OptimizeResult:
    """The optimize stage: the shared optimizer, with the seam report on a seamless design."""
    res = optimize_tangram(inputs, params)
    cut = inputs["cut"]
    if not getattr(cut, "seamless", False):
        return res
    # E_shape stops the shared loop; points inside pleats at the cut, held by E_seam alone, may still be off:
    # a few more rounds (warm-started, one Gauss–Newton step each) bring the twin edges together
    for _ in range(POLISH_ROUNDS):
        Y = np.asarray(res.Y_open)
        if not res.reached_tolerance or (edge_mismatch(Y, cut.seams) <= SEAM_TOLERANCE
                                         and seam_mismatch(Y, cut.seams, cut.seam_data.chains) <= SEAM_TOLERANCE):
            break
        res = optimize_tangram({**inputs, "resume": res}, params)
    return seamless_result(res, cut)
