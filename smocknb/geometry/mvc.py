"""Polygon helpers and mean value coordinates (Floater 2003), used for pleat vertices (Sec. 6, Fig. 20)."""

from __future__ import annotations

import numpy as np


def polygon_area(P: np.ndarray) -> float:
    """Signed area of a closed polygon ``P`` (k, 2); positive when counter-clockwise."""
    P = np.asarray(P, dtype=np.float64)
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def polygon_areas(P: np.ndarray) -> np.ndarray:
    """Signed areas of a batch of polygons ``P`` (m, k, 2)."""
    x, y = P[..., 0], P[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)


def mean_value_coordinates(P: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Mean value coordinates of point ``p`` (2,) with respect to polygon ``P`` (k, 2).

    ``w_i = (tan(α_{i-1}/2) + tan(α_i/2)) / |v_i − p|``, normalised to sum to one, where ``α_i`` is the
    angle at ``p`` in the triangle (p, v_i, v_{i+1}). Reproduces linear functions: ``Σ w_i v_i = p``.
    A point on a vertex gets that vertex's indicator.
    """
    P = np.asarray(P, dtype=np.float64)
    d = P - np.asarray(p, dtype=np.float64)
    r = np.linalg.norm(d, axis=1)
    scale = max(float(np.ptp(P, axis=0).max()), 1e-300)
    hit = np.flatnonzero(r < 1e-12 * scale)
    if len(hit):
        w = np.zeros(len(P))
        w[hit[0]] = 1.0
        return w
    dn = np.roll(d, -1, axis=0)
    cross = d[:, 0] * dn[:, 1] - d[:, 1] * dn[:, 0]
    dot = np.sum(d * dn, axis=1)
    alpha = np.arctan2(cross, dot)  # signed angle v_i -> v_{i+1}
    t = np.tan(alpha / 2.0)
    w = (np.roll(t, 1) + t) / r
    return w / w.sum()


def ear_clip(P: np.ndarray) -> np.ndarray:
    """Triangulate a simple polygon ``P`` (k, 2) by ear clipping; returns (k-2, 3) int64 corner indices.

    Collinear corners are clipped last so that hinge vertices of Tangram faces are handled.
    """
    P = np.asarray(P, dtype=np.float64)
    idx = list(range(len(P)))
    if polygon_area(P) < 0:
        idx.reverse()
    tris: list[tuple[int, int, int]] = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    scale = max(float(np.ptp(P, axis=0).max()), 1e-300) ** 2
    guard = 0
    while len(idx) > 3 and guard < 10 * len(P) ** 2:
        guard += 1
        best = None
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            c = cross(P[i0], P[i1], P[i2])
            if c <= 1e-12 * scale:
                continue
            tri = (P[i0], P[i1], P[i2])
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                q = P[j]
                if (cross(tri[0], tri[1], q) >= -1e-12 * scale and cross(tri[1], tri[2], q) >= -1e-12 * scale
                        and cross(tri[2], tri[0], q) >= -1e-12 * scale):
                    inside = True
                    break
            if not inside:
                best = k
                break
        if best is None:  # only degenerate corners left: clip one
            best = 1
        k = best
        tris.append((idx[k - 1], idx[k], idx[(k + 1) % len(idx)]))
        del idx[k]
    if len(idx) == 3:
        tris.append((idx[0], idx[1], idx[2]))
    return np.asarray(tris, dtype=np.int64).reshape(-1, 3)
