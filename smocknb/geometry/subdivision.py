"""Loop subdivision of a triangle mesh with boundary (vectorised): four triangles per triangle, the new
vertices smoothed by Loop's masks (Warren's weights inside, the cubic B-spline rule along the rim).

A mesh whose facets are rough at the scale of a smocking pattern's cells (a scan, a coarse export) makes
the pattern's target lengths inconsistent; one or two rounds give a finer, smoother surface close to the
original (each vertex moves by a fraction of the local facet noise).

>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]); F = np.array([[0, 1, 2], [1, 3, 2]])
>>> V2, F2 = loop_subdivide(V, F)
>>> V2.shape, F2.shape
((9, 3), (8, 3))
"""

from __future__ import annotations

import numpy as np


def loop_subdivide(V: np.ndarray, F: np.ndarray, levels: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """``levels`` rounds of Loop subdivision.

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64, a manifold triangle mesh (with or without boundary)
    levels : number of rounds (each multiplies the faces by four)

    Returns
    -------
    V : (n', 3) float64 — the old vertices (smoothed) first, then one vertex per edge
    F : (4^levels m, 3) int64, oriented like the input
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    for _ in range(levels):
        V, F = _loop_once(V, F)
    return V, F


def _loop_once(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = len(V)
    # face-edge slot k of face f joins F[f, k] and F[f, (k+1) % 3]; its opposite vertex is F[f, (k+2) % 3]
    a = F.ravel()
    b = F[:, [1, 2, 0]].ravel()
    opp = F[:, [2, 0, 1]].ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key, inv = np.unique(lo * n + hi, return_inverse=True)
    inv = inv.ravel()
    E = np.stack([key // n, key % n], axis=1)
    ne = len(E)
    faces_per_edge = np.bincount(inv, minlength=ne)
    boundary = faces_per_edge == 1
    opp_sum = np.zeros((ne, 3))
    np.add.at(opp_sum, inv, V[opp])
    mid = V[E[:, 0]] + V[E[:, 1]]
    edge_pts = np.where(boundary[:, None], 0.5 * mid, 0.375 * mid + 0.125 * opp_sum)
    # even vertices: Warren's weights inside, 3/4 v + 1/8 (its two rim neighbours) on the rim
    valence = np.bincount(E.ravel(), minlength=n).astype(np.float64)
    nb_sum = np.zeros((n, 3))
    np.add.at(nb_sum, E[:, 0], V[E[:, 1]])
    np.add.at(nb_sum, E[:, 1], V[E[:, 0]])
    beta = np.where(valence > 3, 3.0 / (8.0 * np.maximum(valence, 1)), 3.0 / 16.0)
    even = (1 - valence * beta)[:, None] * V + beta[:, None] * nb_sum
    Eb = E[boundary]
    on_rim = np.zeros(n, dtype=bool)
    on_rim[Eb.ravel()] = True
    rim_sum = np.zeros((n, 3))
    np.add.at(rim_sum, Eb[:, 0], V[Eb[:, 1]])
    np.add.at(rim_sum, Eb[:, 1], V[Eb[:, 0]])
    even[on_rim] = 0.75 * V[on_rim] + 0.125 * rim_sum[on_rim]
    e = inv.reshape(-1, 3) + n  # the new vertex on face-edge slot k (F[:, k] -> F[:, k+1])
    v0, v1, v2 = F[:, 0], F[:, 1], F[:, 2]
    e01, e12, e20 = e[:, 0], e[:, 1], e[:, 2]
    F2 = np.concatenate([np.stack([v0, e01, e20], 1), np.stack([e01, v1, e12], 1), np.stack([e20, e12, v2], 1),
                         np.stack([e01, e12, e20], 1)])
    return np.concatenate([even, edge_pts]), F2


__all__ = ["loop_subdivide"]
