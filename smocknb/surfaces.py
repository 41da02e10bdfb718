"""Realistic procedural disk surfaces for tests and benchmarks.

The built-in surfaces (``builtin:hemisphere`` …) are smooth, evenly triangulated grids; real meshes are not.
Every surface here is built on an *irregular* Delaunay triangulation of a disk whose point density varies
by a factor of about four across the surface, lifted by a height function with mixed or strong curvature,
with per-vertex noise. All of it is seeded and deterministic: the same name and seed give the same mesh.

>>> m = realistic_surface("bumpy_cap", n_vertices=600)
>>> m.is_disk
True
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import Delaunay

from .errors import ParameterError
from .mesh import Mesh, clean_mesh

Height = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _bumpy_cap(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    R = 1.35
    z = np.sqrt(R * R - np.minimum(x * x + y * y, R * R * 0.999)) - np.sqrt(R * R - 1)
    for cx, cy, a, s in ((0.3, 0.2, 0.07, 0.18), (-0.35, 0.3, 0.06, 0.2), (0.0, -0.45, 0.08, 0.22),
                         (-0.2, -0.1, -0.05, 0.15), (0.55, -0.3, 0.05, 0.15)):
        z = z + a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))
    return z


def _monkey_saddle(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.45 * (x ** 3 - 3 * x * y * y)


def _turtle_shell(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # a high dome with a flattened, slightly upturned rim and shallow grooves between scutes
    r2 = (x * x + y * y) / 1.15
    z = 0.6 * np.maximum(1 - r2, 0) ** 1.2 + 0.05 * r2 ** 3
    groove = np.cos(5.0 * x) * np.cos(5.0 * (0.5 * x + 0.866 * y)) * np.cos(5.0 * (0.5 * x - 0.866 * y))
    return z - 0.02 * groove * (1 - r2)


def _wavy_lily(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # a cup whose rim waves up and down like a petal edge (the outline is wavy too, see _RIMS)
    r2 = x * x + y * y
    t = np.arctan2(y, x)
    return 0.35 * r2 + 0.09 * r2 ** 2 * np.sin(5 * t)


def _mixed(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # a bump, a dent and a saddle side by side: Gaussian curvature of both signs
    return (0.35 * np.exp(-((x - 0.35) ** 2 + y * y) / 0.12) - 0.25 * np.exp(-((x + 0.4) ** 2 + (y - 0.25) ** 2)
                                                                                 / 0.08) + 0.2 * x * y)


def _shell(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # an architectural shell: a strongly curved vault, steeper along one side
    return 0.45 * (1 - x * x) * (1 - 0.6 * y * y) + 0.12 * np.tanh(3 * y)


_HEIGHTS: dict[str, Height] = {
    "bumpy_cap": _bumpy_cap,
    "monkey_saddle": _monkey_saddle,
    "turtle_shell": _turtle_shell,
    "wavy_lily": _wavy_lily,
    "mixed": _mixed,
    "shell": _shell,
}

# outline of the disk: radius as a function of the angle
_RIMS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "wavy_lily": lambda t: 1 + 0.12 * np.sin(5 * t),
    "turtle_shell": lambda t: 1 + 0.06 * np.cos(2 * t),
    "shell": lambda t: 1 + 0.08 * np.sin(3 * t + 0.4),
}

SURFACES: tuple[str, ...] = tuple(_HEIGHTS)


def irregular_disk(n_vertices: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """An unevenly sampled Delaunay triangulation of the unit disk.

    Density grows about fourfold from one side to the other and the boundary spacing varies too.

    Returns
    -------
    P : (n, 2) float64 ; F : (m, 3) int64 (counter-clockwise)
    """
    rng = np.random.default_rng(seed)
    n_b = max(12, int(2.2 * np.sqrt(n_vertices)))
    t = np.sort(rng.uniform(0, 2 * np.pi, n_b))
    t = np.sort(0.5 * t + 0.5 * np.linspace(0, 2 * np.pi, n_b, endpoint=False))  # uneven, never clumped
    rim = np.stack([np.cos(t), np.sin(t)], axis=1)
    want = n_vertices - n_b
    pts = np.zeros((0, 2))
    phase = rng.uniform(0, 2 * np.pi)
    d = np.array([np.cos(phase), np.sin(phase)])
    while len(pts) < want:
        q = rng.uniform(-1, 1, (4 * want, 2))
        q = q[np.sum(q * q, axis=1) < 0.97 ** 2]
        dens = 0.25 + 0.75 * (0.5 + 0.5 * (q @ d))  # 0.25 .. 1: a fourfold density change
        q = q[rng.uniform(0, 1, len(q)) < dens]
        pts = np.concatenate([pts, q])
    P = np.concatenate([rim, pts[:want]])
    tri = Delaunay(P)
    F = tri.simplices.astype(np.int64)
    a, b, c = P[F[:, 0]], P[F[:, 1]], P[F[:, 2]]
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    F[area < 0] = F[area < 0][:, [0, 2, 1]]
    # drop slivers along the rim (Delaunay of a circle's points makes some nearly flat boundary triangles)
    area = np.abs(area)
    keep = area > 1e-6 * float(np.median(area))
    return P, F[keep]


def realistic_surface(name: str, n_vertices: int = 1500, seed: int = 0, noise: float = 0.15,
                      height_scale: float = 1.0) -> Mesh:
    """A realistic procedural disk mesh.

    Parameters
    ----------
    name : one of :data:`SURFACES` ('bumpy_cap', 'monkey_saddle', 'turtle_shell', 'wavy_lily', 'mixed', 'shell')
    n_vertices : about how many vertices
    seed : seed of the triangulation and the noise
    noise : per-vertex noise along z, as a fraction of the local mean edge length
    height_scale : factor on the height function (the same outline and triangulation; the Gaussian curvature
        scales about like its square, so 0.5 is the same shape with about a quarter of the curvature)

    Returns
    -------
    Mesh named ``realistic:NAME`` (unit-disk sized, about 2 units across)
    """
    if name not in _HEIGHTS:
        raise ParameterError(f"unknown realistic surface '{name}'; choose one of {', '.join(SURFACES)}.")
    if not np.isfinite(height_scale) or height_scale < 0:
        raise ParameterError(f"height_scale must be a finite number >= 0; got {height_scale}.")
    if n_vertices < 30:
        raise ParameterError(f"n_vertices must be at least 30; got {n_vertices}.")
    P, F = irregular_disk(n_vertices, seed)
    t = np.arctan2(P[:, 1], P[:, 0])
    if name in _RIMS:
        P = P * _RIMS[name](t)[:, None]
    z = height_scale * _HEIGHTS[name](P[:, 0], P[:, 1])
    V = np.column_stack([P, z])
    if noise > 0:
        E = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        E = np.unique(E, axis=0)
        el = np.linalg.norm(V[E[:, 1]] - V[E[:, 0]], axis=1)
        local = np.bincount(E.ravel(), np.repeat(el, 2), minlength=len(V)) / np.maximum(
            np.bincount(E.ravel(), minlength=len(V)), 1)
        rng = np.random.default_rng(seed + 7919)
        V[:, 2] += noise * local * rng.standard_normal(len(V))
    return clean_mesh(V, F, name=f"realistic:{name}")


def realistic_surfaces(n_vertices: int = 1500, seed: int = 0) -> list[Mesh]:
    """All :data:`SURFACES`, in order."""
    return [realistic_surface(s, n_vertices, seed) for s in SURFACES]


__all__ = ["SURFACES", "irregular_disk", "realistic_surface", "realistic_surfaces"]
