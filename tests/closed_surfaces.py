"""Procedural surfaces of several topologies for the seamless tests and benchmarks.

Every builder takes a resolution and a seed; irregularity comes from random diagonals, jittered
vertices and (for the genus-2 surface) a voxel construction smoothed into strong curvature.
"""

from __future__ import annotations

import numpy as np


def _grid_faces(nu: int, nv: int, wrap_u: bool, wrap_v: bool, rng: np.random.Generator) -> np.ndarray:
    """Triangles of an nu × nv vertex grid (optionally periodic), random diagonals."""
    iu = np.arange(nu if wrap_u else nu - 1)
    iv = np.arange(nv if wrap_v else nv - 1)
    I, J = np.meshgrid(iu, iv, indexing="ij")
    I, J = I.ravel(), J.ravel()
    a = I * nv + J
    b = ((I + 1) % nu) * nv + J
    c = ((I + 1) % nu) * nv + (J + 1) % nv
    d = I * nv + (J + 1) % nv
    flip = rng.random(len(a)) < 0.5
    t1 = np.where(flip[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(flip[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    return np.concatenate([t1, t2]).astype(np.int64)


def torus(nu: int = 40, nv: int = 20, R: float = 1.0, r: float = 0.4, seed: int = 0,
          jitter: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    u = (np.arange(nu)[:, None] + jitter * (rng.random((nu, nv)) - 0.5)) * 2 * np.pi / nu
    v = (np.arange(nv)[None, :] + jitter * (rng.random((nu, nv)) - 0.5)) * 2 * np.pi / nv
    rr = r * (1 + 0.15 * np.sin(3 * u))
    X = np.stack([(R + rr * np.cos(v)) * np.cos(u), (R + rr * np.cos(v)) * np.sin(u), rr * np.sin(v)], -1)
    return X.reshape(-1, 3), _grid_faces(nu, nv, True, True, rng)


def sphere(n: int = 24, seed: int = 0, jitter: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """A bumpy sphere from a cube's six gridded faces projected outwards (irregular: random diagonals)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(-1, 1, n + 1)
    P = []
    for axis in range(3):
        for sgn in (-1.0, 1.0):
            A, B = np.meshgrid(t, t, indexing="ij")
            Q = np.zeros(A.shape + (3,))
            Q[..., axis] = sgn
            Q[..., (axis + 1) % 3] = A if sgn > 0 else B
            Q[..., (axis + 2) % 3] = B if sgn > 0 else A
            P.append(Q.reshape(-1, 3))
    Pall = np.concatenate(P)
    key = np.round(Pall * 1e6).astype(np.int64)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    inv = inv.ravel()
    V = uniq / 1e6
    Fs = []
    m = n + 1
    for k in range(6):
        f = _grid_faces(m, m, False, False, rng) + k * m * m
        Fs.append(inv[f])
    F = np.concatenate(Fs)
    V = V + jitter / n * (rng.random(V.shape) - 0.5)
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    V = V * (1 + 0.2 * V[:, [0]] * V[:, [1]] + 0.1 * np.sin(3 * V[:, [2]]))
    # cube faces may be oriented inwards: make every normal point outwards
    c = V[F].mean(axis=1)
    nrm = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    inward = np.einsum("ij,ij->i", nrm, c) < 0
    F[inward] = F[inward][:, ::-1]
    return V, F


def voxel_surface(occ: np.ndarray, smooth: int = 10, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Boundary of a voxel set (must be manifold), triangulated and Laplacian-smoothed."""
    rng = np.random.default_rng(seed)
    occ = np.pad(occ, 1)
    quads = []
    for axis in range(3):
        d = np.diff(occ.astype(np.int8), axis=axis)  # +1: empty -> full, -1: full -> empty
        for sgn in (1, -1):
            idx = np.argwhere(d == sgn)
            o = idx.astype(np.int64).copy()
            o[:, axis] += 1
            a1, a2 = (axis + 1) % 3, (axis + 2) % 3
            e1 = np.zeros(3, dtype=np.int64)
            e2 = np.zeros(3, dtype=np.int64)
            e1[a1] = 1
            e2[a2] = 1
            q = np.stack([o, o + e1, o + e1 + e2, o + e2], 1)
            if sgn == 1:  # normal points to -axis
                q = q[:, ::-1]
            quads.append(q)
    Q = np.concatenate(quads)
    key = Q.reshape(-1, 3)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    Qi = inv.ravel().reshape(-1, 4)
    flip = rng.random(len(Qi)) < 0.5
    t1 = np.where(flip[:, None], Qi[:, [0, 1, 2]], Qi[:, [0, 1, 3]])
    t2 = np.where(flip[:, None], Qi[:, [0, 2, 3]], Qi[:, [1, 2, 3]])
    F = np.concatenate([t1, t2]).astype(np.int64)
    V = uniq.astype(np.float64)
    n = len(V)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    deg = np.bincount(E[:, 0], minlength=n) + np.bincount(E[:, 1], minlength=n)
    for _ in range(smooth):
        S = np.zeros_like(V)
        np.add.at(S, E[:, 0], V[E[:, 1]])
        np.add.at(S, E[:, 1], V[E[:, 0]])
        V = 0.5 * V + 0.5 * S / deg[:, None]
    return V, F


def genus2(n: int = 3, smooth: int = 8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A plate with two holes (genus 2), ``n`` voxels per unit of its 7 × 4 × 1 outline."""
    occ = np.zeros((7 * n, 4 * n, n), dtype=bool)
    occ[:] = True
    occ[n:3 * n, n:3 * n, :] = False
    occ[4 * n:6 * n, n:3 * n, :] = False
    return voxel_surface(occ, smooth=smooth, seed=seed)


def annulus(nr: int = 8, nt: int = 48, r0: float = 0.5, r1: float = 1.0,
            seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A skirt-like open cylinder/annulus: waist radius r0, hem r1, with a wavy hem."""
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, nr)[:, None] * np.ones((1, nt))
    t = (np.arange(nt)[None, :] + 0.2 * (rng.random((nr, nt)) - 0.5) * (s > 0) * (s < 1)) * 2 * np.pi / nt
    rad = r0 + (r1 - r0) * s
    z = -s + 0.05 * s * np.sin(5 * t)
    X = np.stack([rad * np.cos(t), rad * np.sin(t), z], -1)
    return X.reshape(-1, 3), _grid_faces(nr, nt, False, True, rng)


def euler(V: np.ndarray, F: np.ndarray) -> int:
    E = np.unique(np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
    return len(V) - len(E) + len(F)


def open_torus(nu: int = 48, nv: int = 24, R: float = 1.0, r: float = 0.4, opening: float = 0.9, seed: int = 0,
               jitter: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """A torus with its top left open (Fig. 7): the faces above ``z > opening · r`` removed, so genus 1 with
    one boundary loop; irregular (jittered vertices, random diagonals, a wavy tube radius)."""
    V, F = torus(nu, nv, R, r, seed, jitter)
    top = V[F].mean(axis=1)[:, 2] > opening * r * np.cos(np.pi / 4)
    top &= V[F].mean(axis=1)[:, 0] > 0.3
    F = F[~top]
    used = np.unique(F)
    new = np.full(len(V), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    return V[used], new[F]


def blob(n: int = 16, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A bunny-like lumpy genus-0 blob: the bumpy sphere's grid squeezed so its triangles are about three
    times denser on one side than on the other, pushed out into a body, a head and two ear-like lobes."""
    V, F = sphere(n, seed=seed, jitter=0.3)
    d = V / np.linalg.norm(V, axis=1, keepdims=True)
    # uneven triangulation: slide points along the sphere towards +x before shaping
    w = d + 0.6 * np.array([1.0, 0.0, 0.0]) * (1 - d[:, [0]] ** 2)
    d = w / np.linalg.norm(w, axis=1, keepdims=True)

    def lobe(c: np.ndarray, width: float, height: float) -> np.ndarray:
        c = c / np.linalg.norm(c)
        return height * np.exp(-(1 - d @ c) / width)

    r = (1.0 + 0.35 * d[:, 0] ** 2
         + lobe(np.array([0.6, 0.0, 0.8]), 0.08, 0.45)    # head
         + lobe(np.array([0.2, 0.35, 1.0]), 0.02, 0.35)   # ear
         + lobe(np.array([0.2, -0.35, 1.0]), 0.02, 0.35)  # ear
         + lobe(np.array([-1.0, 0.0, -0.3]), 0.05, 0.15))  # tail
    return d * r[:, None] * np.array([1.0, 0.8, 0.9]), F


def holed_shell(n: int = 24, hole: float = 0.3, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A shell with a hole: an irregular dome (jittered, random diagonals, wavy rim) with a round hole of
    geodesic radius ``hole`` cut into its flank, so two boundary loops."""
    rng = np.random.default_rng(seed)
    t = np.linspace(-1, 1, n + 1)
    A, B = np.meshgrid(t, t, indexing="ij")
    P = np.stack([A.ravel(), B.ravel()], 1)
    P = P + 0.3 / n * (rng.random(P.shape) - 0.5)
    F = _grid_faces(n + 1, n + 1, False, False, rng)
    keep = np.linalg.norm(P[F].mean(axis=1), axis=1) < 1.0 + 0.06 * np.sin(5 * np.arctan2(
        P[F].mean(axis=1)[:, 1], P[F].mean(axis=1)[:, 0]))
    F = F[keep]
    r = np.linalg.norm(P, axis=1)
    theta = r * (np.pi * 0.45)
    phi = np.arctan2(P[:, 1], P[:, 0])
    V = np.stack([np.sin(theta) * np.cos(phi), 1.2 * np.sin(theta) * np.sin(phi), 0.8 * np.cos(theta)], 1)
    c = np.array([np.sin(0.6), 0.0, 0.8 * np.cos(0.6)])
    F = F[np.linalg.norm(V[F].mean(axis=1) - c, axis=1) > hole]
    used = np.unique(F)
    new = np.full(len(V), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    return V[used], new[F]
