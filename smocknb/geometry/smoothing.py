"""Taubin smoothing of a triangle mesh's vertices (the triangulation kept, rim vertices fixed): removes the
facet noise of a scan or a coarse export at the scale of a few edges without shrinking the surface.

>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]); F = np.array([[0, 1, 2], [1, 3, 2]])
>>> bool(np.allclose(taubin_smooth(V, F, 3), V))  # every vertex is on the rim: nothing moves
True
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def taubin_smooth(V: np.ndarray, F: np.ndarray, passes: int, lam: float = 0.5, mu: float = -0.53) -> np.ndarray:
    """(n, 3) float64 — ``V`` after ``passes`` Taubin rounds (umbrella operator, a step ``lam`` then ``mu``).

    Parameters
    ----------
    V : (n, 3) float64 ; F : (m, 3) int64 — a manifold triangle mesh; vertices on its boundary stay
    passes : rounds (0: ``V`` unchanged)
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    n = len(V)
    half = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    E, counts = np.unique(half, axis=0, return_counts=True)
    A = sp.coo_matrix((np.ones(2 * len(E)), (E.ravel(), E[:, ::-1].ravel())), shape=(n, n)).tocsr()
    W = sp.diags(1 / np.maximum(np.asarray(A.sum(axis=1)).ravel(), 1)) @ A
    inner = np.ones(n, dtype=bool)
    inner[E[counts == 1].ravel()] = False
    X = V.copy()
    for _ in range(passes):
        for f in (lam, mu):
            X[inner] += f * (W @ X - X)[inner]
    return X


__all__ = ["taubin_smooth"]
