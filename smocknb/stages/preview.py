"""The ``preview`` stage: the smocked fabric, by seamless ARAP from ``Y_open`` to ``Y_closed`` (Sec. 6).

The fabric grid (underlay and pleat faces) is refined by midpoint subdivision; every underlay vertex is
held at the closed position of its stitching line. To decide on which side each pleat pops out, one point
per pleat face — its mean value coordinates taken on the open layout, applied to the closed underlay
positions and lifted along the surface normal by ``h`` (the average target edge length) — is held in the
first iteration only and then released. The cotangent system is factorized once (CHOLMOD, in an order
from METIS on the coarse fabric grid). With ``acceleration`` > 0 the iterations after the first are
Anderson-accelerated: at the same number of iterations the ARAP energy ends about 30 % lower, a different
preview (``python bench/preview.py --sizes 100000 --stage-defaults`` prints both).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.arap import ARAP, subdivide
from ..geometry.meshops import vertex_normals
from ..geometry.ordering import stable_argsort
from ..whole import fabric_grid
from .base import Param, Params, ResultDisplay

PARAMS = (
    Param("subdivisions", 2, "Midpoint subdivisions of the fabric grid (×4 triangles each).", "int", 0, 7),
    Param("target_vertices", 0, "If > 0, subdivide until the preview has at least this many vertices.", "int",
          0, 5_000_000),
    Param("iterations", 12, "Maximum ARAP iterations.", "int", 1, 1000),
    Param("tolerance", 1e-4, "Stop when the ARAP energy changes by less than this (relative).", "float", 0.0, 1.0),
    Param("acceleration", 0, "Anderson acceleration of the ARAP iterations: the number of past steps mixed "
          "(0: plain local/global steps). Translational designs.", "int", 0, 50),
    Param("side", "front", "Side the pleats pop out to (front: along the surface normal).", "choice",
          choices=("front", "back")),
    Param("height", 1.0, "Pleat hint height, in average target edge lengths (Sec. 6: h).", "float", 0.0, 10.0),
)


@dataclass(frozen=True, eq=False, repr=False)
class PreviewResult(ResultDisplay):
    """The preview mesh (in the target mesh's frame and units) and its quality measures.

    Attributes
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64 — the smocked fabric
    rest : (n, 2) float64 — the same vertices on the flat fabric (``Y_open`` refined)
    energies : list of float — ARAP energy per iteration
    metrics : dict — distance to the target (mean, max, relative to the bounding-box diagonal), pleat
        heights, ARAP energy (divided by the rest mesh's Σ w|p_i − p_j|², so unit-free), iterations, vertices, seconds
    """

    V: np.ndarray
    F: np.ndarray
    rest: np.ndarray
    energies: tuple[float, ...]
    metrics: dict[str, Any]

    def rows(self) -> list[tuple[str, str]]:
        return [(k, f"{v:.3g}" if isinstance(v, float) else str(v)) for k, v in self.metrics.items()
                if k != "seconds"]


def _pleat_centres(T: np.ndarray, label: np.ndarray, rest: np.ndarray, n_underlay: int) -> np.ndarray:
    """One interior vertex per labelled face group, nearest to the group's centroid."""
    n = len(rest)
    # a vertex is inside one group when the labels of its faces have no spread: count · Σ l² = (Σ l)², in
    # integers (three counting passes instead of unbuffered minimum/maximum scatters)
    corner = T.ravel()
    lab3 = np.repeat(np.asarray(label, dtype=np.int64), 3)
    cnt = np.bincount(corner, minlength=n)
    s1 = np.bincount(corner, lab3, minlength=n).round().astype(np.int64)
    s2 = np.bincount(corner, lab3 * lab3, minlength=n).round().astype(np.int64)
    neg = np.bincount(corner, lab3 < 0, minlength=n)
    inner = (cnt > 0) & (cnt * s2 == s1 * s1) & (neg == 0)
    inner[:n_underlay] = False
    v = np.flatnonzero(inner)
    if len(v) == 0:
        return v
    g = s1[v] // cnt[v]
    k = int(label.max()) + 1
    lab = label >= 0
    TL = T[lab]
    # the centroids (the sums of the mean over the corners, no reduction; np.take: a gather of whole rows)
    tc = np.take(rest, TL[:, 0], axis=0) + np.take(rest, TL[:, 1], axis=0)
    tc += np.take(rest, TL[:, 2], axis=0)
    tc /= 3
    nf = np.maximum(np.bincount(label[lab], minlength=k), 1).astype(np.float64)
    cen: np.ndarray = np.stack([np.bincount(label[lab], tc[:, a], minlength=k) for a in range(rest.shape[1])], axis=1)
    cen = cen / nf[:, None]
    d = np.linalg.norm(rest[v] - cen[g], axis=1)
    order = np.lexsort((d, g))
    first = np.concatenate([[True], g[order][1:] != g[order][:-1]])
    return v[order][first]


def _factor_order(T0: np.ndarray, n0: int, cells: np.ndarray) -> np.ndarray | None:
    """The order of the global step's factorization (:func:`subdivision_order_key`), or None (CHOLMOD's own
    order through cholespy) when CHOLMOD cannot be called directly."""
    from ..geometry.ordering import cholmod_direct_available, subdivision_order_key

    return subdivision_order_key(T0, n0, cells) if cholmod_direct_available() and len(T0) else None


def _loop_order(T: np.ndarray, n: int, n_underlay: int, centres: np.ndarray,
                key: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The numbering of the fabric for the ARAP loop: ``order`` (n,) and ``tri`` (t,), new → old, of the
    vertices and the triangles; ``at`` (n,), old → new, of the vertices; the renumbered triangles (t, 3).

    The free vertices come first, then the pleat hints (held in the first iteration only), then the underlay
    (always held), so that the free unknowns of both global steps are leading ranges (slices, no gathers).
    Within each group the vertices follow ``key`` (the factorization's nested-dissection key, whose blocks
    are patches of the fabric), and the triangles their lowest new corner: the sparse products of the loop
    then read and write neighbouring memory (README, "Preview, the loop's numbering")."""
    group = np.zeros(n, dtype=np.int64)
    group[centres] = 1
    group[:n_underlay] = 2
    if key is not None:  # by group, then by key: one stable sort of a combined key
        group = group * (int(key.max()) + 1) + key if n else group
    order = stable_argsort(group)
    at = np.empty(n, dtype=np.int64)
    at[order] = np.arange(n)
    Ta = at[T]
    tri = stable_argsort(np.minimum(np.minimum(Ta[:, 0], Ta[:, 1]), Ta[:, 2]))
    return order, tri, at, Ta[tri]


def seam_merge(cut: Any) -> np.ndarray | None:
    """(q, 2) fabric vertex pairs that the seams sew into one point (None without seams): seamless ARAP
    (Sec. 6) joins their neighbourhoods across the seam. Underlay vertices keep their ids in the fabric grid."""
    data = getattr(cut, "seam_data", None)
    return None if data is None or len(data) == 0 else data.merge_pairs()


def seam_edge_matches(pairs: np.ndarray, T: np.ndarray, rest: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(q, 2) int64 — vertices of the fabric mesh ``(rest, T)`` lying inside a seam pair's edges (pleat-grid
    vertices, subdivision midpoints) matched with their twins on the pair's other edge.

    ``pairs`` (s, 2, 2): fabric edge ``(a, b)`` sewn to ``(d, c)`` (a to d, b to c), ids of ``rest``. A
    boundary vertex of ``T`` within ``tol`` (relative to the edge) of an edge's interior belongs to it; the
    vertices on the two edges of a pair are matched in order along the edge when both edges hold as many
    (otherwise that pair's inner vertices are left unmatched).
    """
    P = np.asarray(pairs, dtype=np.int64).reshape(-1, 2, 2)
    if len(P) == 0 or len(T) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    H = np.sort(T[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    n = len(rest)
    _, inv, cnt = np.unique(H[:, 0] * n + H[:, 1], return_inverse=True, return_counts=True)
    bv = np.unique(H[cnt[inv] == 1].ravel())
    bv = bv[~np.isin(bv, P.ravel())]
    if len(bv) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    X = rest[bv]
    hits = []
    for side in (0, 1):  # the two edges of every pair
        A, B = rest[P[:, side, 0]], rest[P[:, side, 1]]
        d = B - A
        L2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
        r = X[:, None, :] - A[None]  # (v, s, dim)
        t = np.einsum("vsk,sk->vs", r, d) / L2
        off = np.linalg.norm(r - t[..., None] * d[None], axis=2) / np.sqrt(L2)
        on = (off < tol) & (t > tol) & (t < 1 - tol)
        v, k = np.nonzero(on)
        _, first = np.unique(v, return_index=True)  # a vertex on one edge only
        v, k = v[first], k[first]
        hits.append((k, t[v, k], bv[v]))
    (k0, t0, v0), (k1, t1, v1) = hits
    out = []
    c0 = np.bincount(k0, minlength=len(P))
    c1 = np.bincount(k1, minlength=len(P))
    good = (c0 == c1) & (c0 > 0)
    m0, m1 = good[k0], good[k1]
    o0 = np.lexsort((t0[m0], k0[m0]))
    o1 = np.lexsort((t1[m1], k1[m1]))
    if m0.any():
        out.append(np.stack([v0[m0][o0], v1[m1][o1]], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 2), dtype=np.int64)


def seam_merge_fabric(cut: Any, T: np.ndarray, rest: np.ndarray) -> np.ndarray | None:
    """:func:`seam_merge` plus every other vertex of the (subdivided) fabric on a seam, so pleat points and
    midpoints along a seam are sewn to their twins too (no crease or gap along the seam in the preview)."""
    base = seam_merge(cut)
    if base is None:
        return None
    extra = seam_edge_matches(cut.seam_data.pairs, T, rest)
    return np.concatenate([base, extra]) if len(extra) else base


def preview_smocking(inputs: dict[str, Any], params: Params) -> PreviewResult:
    if getattr(inputs["cut"], "seamless", False):  # a RESCH design across seams with rotations
        from .seamless_preview import preview_seamless

        return preview_seamless(inputs, params)
    t0 = time.perf_counter()
    closing, cut, opt, op, fld = inputs["closing"], inputs["cut"], inputs["optimize"], inputs["open"], inputs["field"]
    pt = cut.tangram
    fg = fabric_grid(closing.tangram, pt)
    rest0 = fg.positions(opt.Y_open)
    Yc = np.asarray(cut.Y_closed if getattr(opt, "Y_closed", None) is None else opt.Y_closed)
    Nl = vertex_normals(Yc, pt.closed_triangles) if len(pt.closed_triangles) else np.tile([0, 0, 1.0], (len(Yc), 1))
    X0 = fg.positions(Yc[pt.vertex_line])  # pleat vertices: MVC on the open layout, closed underlay points
    N0 = fg.positions(Nl[pt.vertex_line])
    levels = params.subdivisions
    if params.target_vertices > 0:
        levels, est = 0, fg.n
        while est < params.target_vertices and levels < 8:
            levels += 1
            est = est * 4 - int(0.5 * est)  # a grid gains about 3 vertices per vertex per level
    T, rest, X, N, label, cells = subdivide(fg.triangles, rest0, X0, N0, labels=fg.tri_pleat, levels=levels,
                                            cells=True)
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    h = params.height * float(np.mean(op.targets))
    sign = 1.0 if params.side == "front" else -1.0
    centres = _pleat_centres(T, label, rest, fg.n_underlay)
    X = X.copy()
    X[centres] += sign * h * N[centres]
    t_setup = time.perf_counter()
    # a triangle that the closed layout collapses turns like its neighbours, about the target's normal
    # the sums over the corners, without a reduction over the small axis (np.take along the first axis:
    # whole rows, several times faster than N[idx] on a (n, 3) array)
    nf = np.take(N, T[:, 0], axis=0) + np.take(N, T[:, 1], axis=0)
    nf += np.take(N, T[:, 2], axis=0)
    nf /= np.maximum(np.linalg.norm(nf, axis=1, keepdims=True), 1e-300)
    key = _factor_order(fg.triangles, len(rest0), cells)
    merge = seam_merge_fabric(cut, T, rest)
    # ARAP works on the fabric renumbered for its loop (:func:`_loop_order`); only the order of its sums
    # depends on it, the preview comes back in the fabric's own numbering
    order, tri, at, Tl = _loop_order(T, len(rest), fg.n_underlay, centres, key)
    arap = ARAP(np.take(rest, order, axis=0), Tl, fixed=at[: fg.n_underlay], merge=None if merge is None else at[merge],
                first_fixed=at[centres], normals=np.take(nf, tri, axis=0),
                order_key=None if key is None else key[order])
    progress = inputs.get("progress")
    cb = (lambda it, e: progress("preview", it, e)) if progress is not None else None
    V, rep = arap.solve(np.take(X, order, axis=0), iterations=params.iterations, tol=params.tolerance, callback=cb,
                        accelerate=params.acceleration)
    V = np.take(V, at, axis=0)
    t_end = time.perf_counter()
    # metrics
    mesh = fld.mesh
    diag = mesh.bbox_diagonal
    spacing = float(np.mean(op.targets))
    near = cKDTree(Yc).query(mesh.V)[0] <= spacing  # target vertices inside the smocked region
    # the nearest preview vertex of every target vertex: a tree over the preview's many vertices, built by
    # sliding midpoints without shrinking its boxes (a cheaper build; the same exact nearest points)
    d = (cKDTree(V, balanced_tree=False, compact_nodes=False).query(mesh.V[near])[0] if near.any()
         else np.zeros(1))
    heights = np.einsum("ij,ij->i", V[centres] - (X[centres] - sign * h * N[centres]), N[centres]) * sign \
        if len(centres) else np.zeros(1)
    metrics = {
        "vertices": len(V),
        "faces": len(T),
        "subdivisions": levels,
        "distance_mean": float(d.mean() / diag),
        "distance_max": float(d.max() / diag),
        "pleat_height_mean": float(heights.mean() / diag),
        "pleat_height_max": float(heights.max() / diag),
        "pleat_hint_height": float(h / diag),
        "arap_energy": float(rep.energies[-1]) / max(arap.energy_scale(), 1e-300),
        "iterations": rep.iterations,
        "seconds_setup": round(t_setup - t0, 4),
        "seconds_arap": round(t_end - t_setup, 4),
        "seconds": round(t_end - t0, 4),
    }
    for a in (V, T, rest):
        a.flags.writeable = False
    return PreviewResult(V=V, F=T, rest=rest, energies=tuple(rep.energies), metrics=metrics)
