"""Mesh helpers shared by every module: normals, areas, corner angles (vectorised, no loops over elements)."""

from __future__ import annotations

import numpy as np


def face_cross(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) — ``(v1 − v0) × (v2 − v0)`` per triangle: twice the area times the unit normal."""
    V = np.asarray(V, dtype=np.float64)
    return np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])


def face_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m, 3) unit normals of the triangles ``F`` (m, 3) over vertices ``V`` (n, 3)."""
    n = face_cross(V, F)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def triangle_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(m,) areas of 3D triangles."""
    return 0.5 * np.linalg.norm(face_cross(V, F), axis=1)


def vertex_normals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(n, 3) area-weighted unit vertex normals (zero vectors stay zero)."""
    n = face_cross(V, F)
    N = np.zeros((len(V), 3))
    for k in range(3):  # three scatter-adds, not a loop over elements
        np.add.at(N, F[:, k], n)
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)


def signed_areas_2d(Y: np.ndarray, T: np.ndarray) -> np.ndarray:
    """(m,) signed areas of 2D triangles ``T`` (m, 3) over points ``Y`` (n, 2); positive counter-clockwise."""
    # rows gathered by ``take``: the same values as ``Y[T[:, k]]``, several times faster on (n, 2) arrays
    a, b, c = Y.take(T[:, 0], axis=0), Y.take(T[:, 1], axis=0), Y.take(T[:, 2], axis=0)
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))


def turning_angles(P: np.ndarray, triples: np.ndarray) -> np.ndarray:
    """(a,) angles ∠(p_i − p_j, p_k − p_j) ∈ [0, 2π) measured counter-clockwise, for triples (i, j, k)."""
    a = P[triples[:, 0]] - P[triples[:, 1]]
    b = P[triples[:, 2]] - P[triples[:, 1]]
    return np.mod(np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1)), 2 * np.pi)


def _edge_keys(H: np.ndarray) -> np.ndarray:
    """(h,) int64 — one integer per undirected edge of the (h, 2) vertex pairs ``H``, ordered as the sorted
    pairs are lexicographically (a 1D ``np.unique`` is several times faster than one over rows)."""
    H = np.asarray(H, dtype=np.int64)
    lo, hi = np.minimum(H[:, 0], H[:, 1]), np.maximum(H[:, 0], H[:, 1])
    n = int(hi.max(initial=0)) + 1
    return lo * n + hi


def interior_edges(F: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Interior edges of a manifold mesh.

    Returns
    -------
    ef, eg : (k,) int64 — the two faces; ``ev`` (k, 2) int64 — vertices, ``ev[:,0] -> ev[:,1]`` in ``ef``;
    corner : (k,) int64 — local index (0..2) in ``ef`` of the half-edge (edge ``corner`` goes from corner
        ``corner`` to ``corner + 1``)
    """
    H = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inv, cnt = np.unique(_edge_keys(H), return_inverse=True, return_counts=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(len(cnt)))
    paired = cnt == 2
    h1, h2 = order[starts[paired]], order[starts[paired] + 1]
    return h1 // 3, h2 // 3, H[h1], h1 % 3


def boundary_halfedges(F: np.ndarray) -> np.ndarray:
    """(b,) int64 — indices ``3 f + i`` of the half-edges (corner ``i`` to ``i + 1`` of face ``f``) that no
    other face shares, i.e. the boundary half-edges of a manifold mesh."""
    H = F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inv, cnt = np.unique(_edge_keys(H), return_inverse=True, return_counts=True)
    return np.flatnonzero(cnt[inv.ravel()] == 1)


def boundary_edges(F: np.ndarray) -> np.ndarray:
    """(b, 2) int64 — boundary edges of a manifold triangle mesh, oriented as in their face."""
    F = np.asarray(F, dtype=np.int64)
    return F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)[boundary_halfedges(F)]


def central_face(V: np.ndarray, F: np.ndarray) -> int:
    """The face whose centroid is nearest the mean of all centroids (a deterministic root for dual trees)."""
    c = np.asarray(V)[np.asarray(F)].mean(axis=1)
    return int(np.argmin(np.linalg.norm(c - c.mean(axis=0), axis=1)))
