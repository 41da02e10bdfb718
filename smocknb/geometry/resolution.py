"""Is the mesh finer than the pattern? The length of a closed edge (two stitching lines a rigid edge joins)
against the size of the mesh's faces there.

A mesh's facets carry its roughness (scan noise, a coarse export): where a closed edge spans about one mesh
edge, the chords between closed points take that roughness at the scale of a cell, and the targets of an
over-braced Tangram (BOX, BRICK) stop being lengths a planar fabric can have. Measured with
``python bench/realistic.py --lines 1000 --vertices V --patterns box`` on smocknb's realistic surfaces
(facet noise 0.15 of the local edge length): at 1,000 lines and a median span of 0.94 mesh edges (1,500
vertices) BOX converges on two of six, at 1.3 (3,000 vertices) on neither saddle, at 1.9 (6,000 vertices) on
five of six; at 300 lines on 1,500 vertices (1.65) on all six. Near the tolerance single runs vary (a
600-vertex saddle at 400 lines, span 0.9, converges), so the span explains a failure, it does not predict
one; README "Realistic surfaces".

>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]); F = np.array([[0, 1, 2], [1, 3, 2]])
>>> Z = np.array([[0.1, 0.1, 0], [0.9, 0.9, 0]]); round(closed_edge_span(V, F, Z, np.array([[0, 1]])), 3)
0.994
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .project import SurfaceProjector

# below this median span (closed-edge length / local mesh edge length) the mesh is coarser than the pattern
COARSE_SPAN = 1.5
# a design with fewer lines than this is not one to suggest (a few cells of the larger unit patterns)
MIN_LINES = 20
# a design whose closed Tangram covers less of the surface than this did not spread its lines over it
SPREAD_COVERAGE = 0.5


def closed_edge_span(V: np.ndarray, F: np.ndarray, Z: np.ndarray, pairs: np.ndarray,
                     projector: SurfaceProjector | None = None) -> float:
    """Median over ``pairs`` of the closed edge's length in mesh edge lengths at its ends.

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64 — the target mesh
    Z : (L, 3) float64 — closed points (on or near the mesh)
    pairs : (k, 2) int64 — closed edges (indices into ``Z``)
    projector : an existing :class:`SurfaceProjector` of the mesh (built when None)

    Returns
    -------
    float — ``median(|Z_a − Z_b| / ((e(a) + e(b)) / 2))`` with ``e`` the mean edge length of the face a closed
    point lies on; ``inf`` without pairs
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return float("inf")
    proj = projector if projector is not None else SurfaceProjector(V, F)
    _, faces = proj.project(np.asarray(Z, dtype=np.float64))
    T = np.asarray(V, dtype=np.float64)[np.asarray(F, dtype=np.int64)]
    face_edge = (np.linalg.norm(T[:, 1] - T[:, 0], axis=1) + np.linalg.norm(T[:, 2] - T[:, 1], axis=1)
                 + np.linalg.norm(T[:, 0] - T[:, 2], axis=1)) / 3
    local = 0.5 * (face_edge[faces[pairs[:, 0]]] + face_edge[faces[pairs[:, 1]]])
    chord = np.linalg.norm(Z[pairs[:, 1]] - Z[pairs[:, 0]], axis=1)
    return float(np.median(chord / np.maximum(local, 1e-300)))


# the most mesh vertices one quadric fit takes; on a finer mesh a stride subsample of them spans the fit's reach
FIT_POINTS = 400


def _quadrics(V: np.ndarray, F: np.ndarray, Z: np.ndarray, h: float, k: int | None, noise: bool = False
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Least-squares quadrics ``w = a u² + b uv + c v² + d u + e v + f`` through the mesh vertices nearest each
    point of ``Z`` (the ``k`` nearest, weighted by ``exp(−(r / h)²)``; None: about those within 2 h, from a stride
    subsample of the vertices when more than :data:`FIT_POINTS` lie there, so the fit keeps its reach on fine
    meshes), in the frame of each neighbourhood's principal axes: the coefficients (L, 6), the frames (L, 3, 3),
    columns (normal, v, u), and with ``noise`` the variance of ``(a − c) + i b`` that the fit's own residuals
    imply (L,) (else None). Done in blocks of points, so the memory stays bounded on fine meshes."""
    used = np.unique(np.asarray(F, dtype=np.int64))
    P = np.asarray(V, dtype=np.float64)[used]
    Z = np.asarray(Z, dtype=np.float64).reshape(-1, 3)
    if k is None:
        T = np.asarray(V, dtype=np.float64)[np.asarray(F, dtype=np.int64)]
        area = 0.5 * float(np.linalg.norm(np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]), axis=1).sum())
        k = int(len(P) / max(area, 1e-300) * np.pi * (2 * h) ** 2)
        if k > FIT_POINTS:
            stride = int(np.ceil(k / FIT_POINTS))
            P = P[::stride]
            k //= stride
    k = int(min(max(k, 12), FIT_POINTS, len(P)))
    tree = cKDTree(P)
    coef = np.empty((len(Z), 6))
    frames = np.empty((len(Z), 3, 3))
    qvar = np.empty(len(Z)) if noise else None
    step = max(1, 2_000_000 // (k * 6))  # points per block: about 2 million quadric rows
    for s in range(0, len(Z), step):
        z = Z[s:s + step]
        d, idx = tree.query(z, k=k)
        X = P[idx.reshape(len(z), k)] - z[:, None, :]  # (l, k, 3)
        w = np.exp(-(d.reshape(len(z), k) / h) ** 2)
        C = np.einsum("lk,lki,lkj->lij", w, X, X)
        _, vec = np.linalg.eigh(C)  # ascending: the normal is the axis of least spread
        L = np.einsum("lki,lij->lkj", X, vec)
        wn, u, v = L[..., 0], L[..., 2], L[..., 1]
        A = np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=2)  # (l, k, 6)
        N = np.einsum("lk,lki,lkj->lij", w, A, A) + 1e-12 * h ** 4 * np.eye(6)
        c = np.linalg.solve(N, np.einsum("lk,lki,lk->li", w, A, wn)[..., None])[..., 0]
        coef[s:s + step] = c
        frames[s:s + step] = vec
        if qvar is not None:
            # weighted least squares: Cov(c) = σ² N⁻¹ (Aᵀ W² A) N⁻¹, σ² the weighted mean squared residual
            r = wn - np.einsum("lki,li->lk", A, c)
            sig2 = np.einsum("lk,lk->l", w, r * r) / np.maximum(w.sum(axis=1) - 6, 1e-300)
            Ni = np.linalg.inv(N)
            cov = sig2[:, None, None] * (Ni @ np.einsum("lk,lki,lkj->lij", w * w, A, A) @ Ni)
            qvar[s:s + step] = cov[:, 0, 0] + cov[:, 2, 2] - 2 * cov[:, 0, 2] + cov[:, 1, 1]
    return coef, frames, qvar


def cell_curvature(V: np.ndarray, F: np.ndarray, Z: np.ndarray, h: float, k: int | None = None) -> np.ndarray:
    """The surface's Gaussian curvature at the scale of a cell: ``K h²`` at every closed point.

    ``K`` of the least-squares quadric ``w = a u² + b uv + c v² + d u + e v + f`` through the mesh vertices
    nearest the point (the ``k`` nearest, weighted by ``exp(−(r / h)²)``, so the fit spans about a cell and
    averages the facets' noise out: the median within 10 % of the analytic K of a noisy saddle and dome,
    ``tests/test_realistic.py``; the 90th percentile of the negative part within 20 % of the noise-free copy's on
    the two saddles of :mod:`smocknb.surfaces`, ``bench/brick_curvature.py --curvature-only``), in the frame of the
    neighbourhood's principal axes; per-vertex angle defects of a noisy mesh are dominated by the noise instead.
    ``K h²`` is about the angle defect of one cell (negative on a saddle).

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64 — the target mesh (``F`` names the vertices that are used)
    Z : (L, 3) float64 — closed points
    h : the cell's size (a closed edge's median length)
    k : neighbours per fit (at least 6); None: about the vertices within 2 h (from the mean density)

    Returns
    -------
    (L,) float64 — ``K h²``
    """
    coef, _, _ = _quadrics(V, F, Z, h, k)
    a, b, c, du, dv = coef[:, 0], coef[:, 1], coef[:, 2], coef[:, 3], coef[:, 4]
    K = (4 * a * c - b * b) / (1 + du * du + dv * dv) ** 2
    return K * h * h


def principal_directions(V: np.ndarray, F: np.ndarray, Z: np.ndarray, h: float, k: int | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A principal direction of the surface (the first or the second, as the sign of the fit's normal has it:
    uses that take the directions 4-fold do not care) and its anisotropy at the scale of a cell, at every point of
    ``Z``: ``((L, 3) unit vectors, (L,) (k₁ − k₂)² h², (L,) the same that the fit's noise alone would give)``,
    from the same fits as :func:`cell_curvature`.

    ``(k₁ − k₂) h`` is about how far a square cell of side ``h`` whose sides make 45° with the principal
    directions is from planar, relative to ``h`` (the twist ``II(u, v) = (k₂ − k₁) sin θ cos θ``); along the
    principal directions (θ = 0) the twist vanishes. 0 on a plane or a sphere, where every direction is principal.
    The third array is ``4 h² Var((a − c) + i b)`` from the fit's residuals (the facets' noise): the anisotropy
    a noisy plane would show, its mean (a chi-square of two degrees of freedom).
    """
    coef, frames, qvar = _quadrics(V, F, Z, h, k, noise=True)
    assert qvar is not None
    # arg q: twice the first principal angle in (u, v); |q| = (k₁ − k₂) / 2
    q = (coef[:, 0] - coef[:, 2]) + 1j * coef[:, 1]
    psi = 0.5 * np.angle(q)
    d1 = np.cos(psi)[:, None] * frames[:, :, 2] + np.sin(psi)[:, None] * frames[:, :, 1]
    return d1, 4.0 * np.abs(q) ** 2 * h * h, 4.0 * qvar * h * h


# BRICK with the unaligned tiling (field__align='none'; its default aligns it with the principal curvature
# directions, which lifts this limit on the measured surfaces) on smocknb's realistic surfaces with their heights
# scaled, at 300 and 1,000 lines (python bench/brick_curvature.py; the run's own estimate at its closed points): it
# converged wherever the 90th percentile of the negative part of K h², times the number of lines, was at most
# SADDLE_OK and failed wherever it was at least SADDLE_FAIL (between the two, either; h² falls like 1/lines, so the
# product is about a property of the surface and more lines do not lower it); positive curvature up to DOME_OK did
# not stop it
SADDLE_OK, SADDLE_FAIL, DOME_OK = 5.1, 9.0, 13.0


def saddle_at_cell_scale(V: np.ndarray, F: np.ndarray, Z: np.ndarray, pairs: np.ndarray) -> float:
    """90th percentile over the closed points of ``max(−K, 0) h²`` (:func:`cell_curvature`; 0 on a dome), with
    ``h`` the median length of the closed edges ``pairs`` (k, 2) between the closed points ``Z`` (L, 3)."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    Z = np.asarray(Z, dtype=np.float64)
    if len(pairs) == 0 or len(Z) == 0:
        return 0.0
    h = float(np.median(np.linalg.norm(Z[pairs[:, 1]] - Z[pairs[:, 0]], axis=1)))
    if not h > 0:
        return 0.0
    return float(np.percentile(np.maximum(-cell_curvature(V, F, Z, h), 0.0), 90))


def saddle_advice(neg: float, lines: int) -> str:
    """The clause of an over-braced design's message about the saddle curvature ``neg`` at the cell's scale
    (:func:`saddle_at_cell_scale`) of a design with ``lines`` stitching lines."""
    return (f"the surface's saddle curvature at the cell's scale is |K|h² = {neg:.2g} (90th percentile over the "
            f"closed points), {neg * lines:.2g} times the {lines} lines; BRICK with a tiling not aligned to the "
            f"curvature converged wherever this product was at most {SADDLE_OK:g} and failed wherever it was at "
            f"least {SADDLE_FAIL:g} (measured at 300 and 1,000 lines: more lines do not lower it), while domes up to "
            f"{DOME_OK:g} did not stop it")


def coarse_mesh_advice(span: float, lines: int, coverage: float = 1.0) -> str:
    """One line for a design whose mesh is coarser than its pattern ('' when ``span`` ≥ :data:`COARSE_SPAN`):
    the span, and the remedies (fewer lines, a finer mesh; the span grows like 1/√lines and like √vertices).

    The named count is ``lines · (span / COARSE_SPAN)²`` when the closed Tangram covers at least
    :data:`SPREAD_COVERAGE` of the surface (``coverage``); a design that covers less has cells smaller than its
    lines ask for on that surface, and its lines count as ``lines · SPREAD_COVERAGE / coverage``. A count below
    the smallest design (:data:`MIN_LINES`) is not named: then only a finer mesh helps.
    """
    if not span < COARSE_SPAN:
        return ""
    cover = float(coverage) if np.isfinite(coverage) and coverage > 0 else 1.0
    fewer = int(lines * max(1.0, SPREAD_COVERAGE / cover) * (span / COARSE_SPAN) ** 2)
    finer = (COARSE_SPAN / span) ** 2
    what = f"use at most about {fewer} lines, or a mesh" if fewer >= MIN_LINES else "use a mesh"
    return (f"the mesh is coarser than the pattern: a closed edge spans {span:.2g} mesh edges (median; below "
            f"{COARSE_SPAN:g} the facets' roughness is at the scale of a cell, and most measured box and brick "
            f"designs miss the tolerance): {what} with {finer:.1f}x the "
            "vertices that resolves the surface (subdividing this mesh does not help: it keeps the facets)")


__all__ = ["COARSE_SPAN", "DOME_OK", "MIN_LINES", "SADDLE_FAIL", "SADDLE_OK", "SPREAD_COVERAGE", "cell_curvature",
           "closed_edge_span", "coarse_mesh_advice", "principal_directions", "saddle_advice", "saddle_at_cell_scale"]
