"""The local rule of a rotational pattern: the open Tangram around one closed vertex of any valence (Fig. 12).

For a vertex-centred pattern (RESCH-3, RESCH-4) the closed point of a stitching line ``P`` is surrounded by
``N`` congruent *sectors*. Read from the regular unit cell, a sector is one stitched corner ``b`` of P's
pleat face, the next corner ``w`` (another line), the underlay faces and underlay edges that hang on the two
pleat-face sides ``b→w`` and ``w→b'``, and which of their corners are sewn together (within the sector, with
the next sector, and with P). A closed vertex of another valence repeats the sector ``m`` times instead of
``N``: singularity index ``(N − m)/N`` (for RESCH-3 the sector holds two triangles, so index ±1/3 is
valence 4 or 8 triangles; for RESCH-4 index ±1/4 is valence 3 or 5 squares).

:func:`local_patch` builds that open patch: the pleat face becomes a ``2m``-gon with the regular pattern's
side lengths and corner angle at its stitched corners, the underlay faces ride rigidly on their sides.
:func:`close_patch` solves Eq. (1) for it in 3D (a cone does not lie flat) so that the cone angle at the
closed point can be measured.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import least_squares

from .errors import PatternError
from .stages.closing import ClosingResult


@dataclass(frozen=True)
class Sector:
    """One sector of the regular closed vertex, in the open configuration, in the frame of its first side.

    Attributes
    ----------
    side_lengths : (2,) — |b w| and |w b'|
    angle_b : float — interior angle of the pleat face at its stitched corner b (radians)
    faces : tuple of ((k,) int64 local vertex ids, int side index 0/1)
    local : (n, 2) float64 — positions of the sector's vertices in the frame of the side they hang on
        (origin at the side's start, x along the side); vertex 0 is b, vertex 1 is w
    side_of : (n,) int64 — the side a vertex hangs on (0, 1; b and w: 0)
    edges : (e, 2) int64 — rigid edges among the sector's vertices (and ``n + v`` for vertex v of the next sector)
    merge_next : (q, 2) int64 — (v, u): vertex v of this sector is sewn to vertex u of the next sector
    merge_self : (r, 2) int64 — pairs of this sector's vertices sewn together
    """

    side_lengths: np.ndarray
    angle_b: float
    faces: tuple[tuple[np.ndarray, int], ...]
    local: np.ndarray
    side_of: np.ndarray
    edges: np.ndarray
    merge_next: np.ndarray
    merge_self: np.ndarray
    N: int


def _ref_key(line_of: np.ndarray, line_shift: np.ndarray, v: int, s: np.ndarray) -> tuple[int, int, int]:
    c = s - line_shift[v]
    return int(line_of[v]), int(c[0]), int(c[1])


def sector_of(res: ClosingResult, N: int, line: int = 0) -> Sector:
    """Read the sector of the closed point of ``line`` from a regular periodic closing."""
    tg = res.tangram
    if not tg.periodic:
        raise PatternError("the local rule is read from a periodic unit cell")
    pf, own = None, None
    for f in tg.pleat_faces:
        if not f.closed:
            continue
        fid, fsh = f.outer
        keys = [_ref_key(tg.line_of, tg.line_shift, int(v), s) for v, s in zip(fid, fsh, strict=True)]
        best = max(set(keys), key=keys.count)
        if best[0] == line and keys.count(best) >= 2:
            pf, own = f, best
            break
    if pf is None or own is None:
        raise PatternError(f"line {line} has no bounded pleat face; the pattern is not vertex-centred")
    ids, sh = pf.outer
    ids, sh = np.asarray(ids), np.asarray(sh)
    is_b = np.array([_ref_key(tg.line_of, tg.line_shift, int(v), s) == own for v, s in zip(ids, sh, strict=True)])
    k = len(ids)
    if k % 2 or not np.all(is_b[::2] != is_b[1::2]):
        raise PatternError("the pleat face's corners do not alternate between its line and others")
    start = int(np.flatnonzero(is_b)[0])
    order = (start + np.arange(k)) % k
    ids, sh = ids[order], sh[order]
    if k // 2 != N:
        raise PatternError(f"the pleat face has {k // 2} stitched corners, not N = {N}")
    corner = tg.lift(ids, sh)
    centre = corner.mean(axis=0)

    # the whole regular patch: the pleat face's corners and the underlay faces on its 2N sides
    refs: list[tuple[int, int, int]] = []
    P_open: list[np.ndarray] = []
    sector: list[int] = []

    def add(v: int, s: np.ndarray, sec: int) -> int:
        key = (int(v), int(s[0]), int(s[1]))
        if key in refs:
            return refs.index(key)
        refs.append(key)
        P_open.append(tg.lift(np.array([v]), np.asarray(s)[None])[0])
        sector.append(sec)
        return len(refs) - 1

    for c in range(k):
        add(int(ids[c]), sh[c], c // 2)
    faces: list[tuple[list[int], int, int]] = []  # (global corners, sector, side within sector)
    for side in range(k):
        a, b = (ids[side], sh[side]), (ids[(side + 1) % k], sh[(side + 1) % k])
        for f in tg.underlay_faces:
            if not f.closed:
                continue
            fid, fsh = f.outer
            n = len(fid)
            for p in range(n):
                q = (p + 1) % n
                if fid[p] == b[0] and fid[q] == a[0]:  # the face runs b→a along the side
                    o = b[1] - fsh[p]
                    if np.all(fsh[q] + o == a[1]):
                        loop = [add(int(fid[r]), fsh[r] + o, side // 2) for r in range(n)]
                        faces.append((loop, side // 2, side % 2))
    P = np.array(P_open)
    n_all = len(refs)
    keys = [_ref_key(tg.line_of, tg.line_shift, v, np.array([x, y])) for v, x, y in refs]
    # rigid: face corners pairwise and underlay edges between patch vertices
    E: set[tuple[int, int]] = set()
    for loop, _, _ in faces:
        for x in range(len(loop)):
            for y in range(x + 1, len(loop)):
                E.add((min(loop[x], loop[y]), max(loop[x], loop[y])))
    index = {r: i for i, r in enumerate(refs)}
    UE, US = tg.underlay_edges
    for (i, j), s in zip(UE, US, strict=True):
        for x, (vi, sa, sb) in enumerate(refs):
            if vi == i:
                hit = index.get((int(j), sa + int(s[0]), sb + int(s[1])))
                if hit is not None:
                    E.add((min(x, hit), max(x, hit)))
    # local ids: vertices of sector 0 in order; sector j is sector 0 turned by 2πj/N about the centre
    v0 = [v for v in range(n_all) if sector[v] == 0]
    nv = len(v0)
    local_of = {v: i for i, v in enumerate(v0)}
    where, rel = sector_frames(P, sector, centre, N, v0,
                        "the regular closed vertex is not N-fold symmetric in the open pattern")

    edges: set[tuple[int, int]] = set()
    merge_self: set[tuple[int, int]] = set()
    merge_next: set[tuple[int, int]] = set()
    for x, y in E:
        ed = rel(x, y)
        if ed is None:
            raise PatternError("an underlay edge joins two sectors that are not neighbours")
        edges.add(ed)
    for x in range(n_all):
        for y in range(x + 1, n_all):
            if keys[x] != keys[y] or keys[x] == own:
                continue
            pair = rel(x, y)
            if pair is None:
                raise PatternError("a stitching line joins two sectors that are not neighbours")
            pa, pb = pair
            if pb >= nv:
                merge_next.add((pa, pb - nv))
            else:
                merge_self.add((min(pa, pb), max(pa, pb)))
    faces0: list[tuple[np.ndarray, int]] = []
    for loop, sec, side in faces:
        if sec != 0:
            continue
        faces0.append((np.array([local_of[v] if sector[v] == 0 else nv + where[v][1] for v in loop]), side))
    # local frames on the two sides of sector 0: b0→w0 and w0→b1
    b0, w0, b1 = corner[0], corner[1], corner[2]
    sides = [(b0, w0), (w0, b1)]
    side_of = np.zeros(nv, dtype=np.int64)
    for floop, side in faces0:
        for v in floop:
            if v < nv and v > 1:
                side_of[v] = side
    local = np.zeros((nv, 2))
    for i, v in enumerate(v0):
        o, e = sides[int(side_of[i])]
        d = (e - o) / np.linalg.norm(e - o)
        r = P[v] - o
        local[i] = (r @ d, d[0] * r[1] - d[1] * r[0])
    u1, u2 = corner[-1] - corner[0], corner[1] - corner[0]
    ang_b = float(np.arccos(np.clip(np.dot(u1, u2) / np.linalg.norm(u1) / np.linalg.norm(u2), -1, 1)))
    return Sector(
        side_lengths=np.array([np.linalg.norm(w0 - b0), np.linalg.norm(b1 - w0)]),
        angle_b=ang_b,
        faces=tuple(faces0),
        local=local,
        side_of=side_of,
        edges=np.array(sorted(edges), dtype=np.int64).reshape(-1, 2),
        merge_next=np.array(sorted(merge_next), dtype=np.int64).reshape(-1, 2),
        merge_self=np.array(sorted(merge_self), dtype=np.int64).reshape(-1, 2),
        N=N,
    )


@dataclass(frozen=True)
class Patch:
    """The open Tangram around one closed vertex with ``m`` sectors (index ``(N − m)/N``).

    Attributes
    ----------
    X_open : (n, 2) — open positions
    faces : tuple of (k,) int64 — underlay faces
    rigid : (e, 2) int64 — rigid edges (face corners pairwise, underlay edges)
    groups : tuple of (g,) int64 — vertices sewn into one point (the first is the centre line P)
    centre_faces : tuple of (face index, corner position of P in it)
    """

    m: int
    N: int
    X_open: np.ndarray
    faces: tuple[np.ndarray, ...]
    rigid: np.ndarray
    groups: tuple[np.ndarray, ...]

    @property
    def index(self) -> tuple[int, int]:
        from math import gcd

        p, q = self.N - self.m, self.N
        g = gcd(abs(p), q) or 1
        return p // g, q // g


def local_patch(sector: Sector, m: int) -> Patch:
    """Repeat a sector ``m`` times around one closed point (``m = N``: the regular vertex)."""
    if m < 2:
        raise PatternError(f"a closed vertex needs at least 2 sectors; got {m}.")
    nv = len(sector.local)  # vertices per sector (b is vertex 0, w vertex 1)
    Lb, Lw = sector.side_lengths
    alpha = sector.angle_b
    beta = ((2 * m - 2) * np.pi - m * alpha) / m
    if not 0 < beta < 2 * np.pi:
        raise PatternError(f"{m} sectors do not fit around a pleat face with the pattern's opening angle.")
    # the pleat 2m-gon, counter-clockwise: b0 w0 b1 w1 ...
    corners = [np.zeros(2)]
    heading = 0.0
    for j in range(2 * m - 1):
        L = Lb if j % 2 == 0 else Lw
        corners.append(corners[-1] + L * np.array([np.cos(heading), np.sin(heading)]))
        heading += np.pi - (beta if j % 2 == 0 else alpha)
    C = np.array(corners)
    X = np.zeros((m * nv, 2))
    for j in range(m):
        sides = [(C[2 * j], C[2 * j + 1]), (C[2 * j + 1], C[(2 * j + 2) % (2 * m)])]
        for v in range(nv):
            o, e = sides[int(sector.side_of[v])]
            d = (e - o) / np.linalg.norm(e - o)
            nrm = np.array([-d[1], d[0]])
            X[j * nv + v] = o + sector.local[v, 0] * d + sector.local[v, 1] * nrm

    def g(j: int, v: int) -> int:
        if v >= nv:
            return ((j + 1) % m) * nv + (v - nv)
        return j * nv + v

    faces = tuple(np.array([g(j, int(v)) for v in loop]) for j in range(m) for loop, _ in sector.faces)
    rigid = np.array([(g(j, int(a)), g(j, int(b))) for j in range(m) for a, b in sector.edges], dtype=np.int64)
    rigid = np.unique(np.sort(rigid, axis=1), axis=0)
    # sewing: all b's; pairs within and across consecutive sectors, closed transitively
    parent = list(range(m * nv))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    def union(a: int, b: int) -> None:
        parent[find(a)] = find(b)

    for j in range(m):
        union(g(j, 0), g(0, 0))
        for a, b in sector.merge_self:
            union(g(j, int(a)), g(j, int(b)))
        for a, b in sector.merge_next:
            union(g(j, int(a)), g((j + 1) % m, int(b)))
    roots: dict[int, list[int]] = {}
    for v in range(m * nv):
        roots.setdefault(find(v), []).append(v)
    centre = find(0)
    groups = [np.array(roots[centre])] + [np.array(v) for r, v in roots.items() if r != centre and len(v) > 1]
    return Patch(m=m, N=sector.N, X_open=X, faces=faces, rigid=rigid, groups=tuple(groups))


@dataclass(frozen=True)
class ClosedPatch:
    patch: Patch
    Y: np.ndarray  # (n, 3) closed positions
    rigid_residual: float
    stitch_residual: float
    cone_angle: float  # sum of the underlay faces' angles at the closed centre point
    fan_closed: bool  # every closed neighbour of the centre is shared by exactly two faces around it


def close_patch(patch: Patch, seed: int = 0, height: float = 0.3, rest: np.ndarray | None = None) -> ClosedPatch:
    """Solve Eq. (1) at η = 0 for the patch in 3D: rigid edges keep their length, sewn groups meet.

    ``rest`` (e,) gives the rigid edges' lengths (default: their lengths in the open patch).
    """
    X0 = np.c_[patch.X_open, np.zeros(len(patch.X_open))]
    rng = np.random.default_rng(seed)
    # start from the open patch lifted a little out of the plane (a cone bends off it)
    r = np.linalg.norm(patch.X_open - patch.X_open.mean(axis=0), axis=1)
    sign = 1.0 if patch.m < patch.N else -1.0
    Z0 = X0.copy()
    Z0[:, 2] = sign * height * (r.max() - r) + 1e-3 * rng.normal(size=len(r))
    a, b = patch.rigid[:, 0], patch.rigid[:, 1]
    L = np.linalg.norm(X0[a] - X0[b], axis=1) if rest is None else np.asarray(rest, dtype=np.float64)
    pairs = np.array([(gp[k], gp[k + 1]) for gp in patch.groups for k in range(len(gp) - 1)], dtype=np.int64)

    def fun(z: np.ndarray) -> np.ndarray:
        Y = z.reshape(-1, 3)
        r1 = np.linalg.norm(Y[a] - Y[b], axis=1) - L
        r2 = (Y[pairs[:, 0]] - Y[pairs[:, 1]]).ravel()
        return np.concatenate([r1, r2])

    n3 = 3 * len(X0)
    ne, npairs = len(a), len(pairs)
    rows2 = np.repeat(ne + np.arange(3 * npairs), 2)
    cols2 = np.stack([3 * np.repeat(pairs[:, 0], 3) + np.tile(np.arange(3), npairs),
                      3 * np.repeat(pairs[:, 1], 3) + np.tile(np.arange(3), npairs)], axis=1).ravel()
    vals2 = np.tile([1.0, -1.0], 3 * npairs)

    def jac(z: np.ndarray) -> sp.csr_matrix:
        Y = z.reshape(-1, 3)
        d = Y[a] - Y[b]
        u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        rows1 = np.repeat(np.arange(ne), 6)
        cols1 = np.concatenate([3 * a[:, None] + np.arange(3), 3 * b[:, None] + np.arange(3)], axis=1).ravel()
        vals1 = np.concatenate([u, -u], axis=1).ravel()
        return sp.csr_matrix((np.concatenate([vals1, vals2]), (np.concatenate([rows1, rows2]),
                              np.concatenate([cols1, cols2]))), shape=(ne + 3 * npairs, n3))

    def dense(z: np.ndarray) -> np.ndarray:  # a patch has a few hundred unknowns: dense steps are exact and fast
        return jac(z).toarray()

    sol = least_squares(fun, Z0.ravel(), jac=dense, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=500)
    z = sol.x
    if len(sol.fun) >= len(z):  # polish: the trust region stalls a little short of machine precision here
        z = least_squares(fun, z, jac=dense, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=200).x
    Y = z.reshape(-1, 3)
    res = fun(z)
    rig = float(np.abs(res[: len(L)]).max(initial=0.0))
    st = float(np.abs(res[len(L):]).max(initial=0.0))
    centre = set(patch.groups[0].tolist())
    cone = 0.0
    spokes = []
    n_centre_faces = 0
    for f in patch.faces:
        for k, v in enumerate(f):
            if int(v) in centre:
                n_centre_faces += 1
                p, q = Y[f[k - 1]], Y[f[(k + 1) % len(f)]]
                spokes += [p, q]
                u, w = p - Y[v], q - Y[v]
                cone += float(np.arccos(np.clip(np.dot(u, w) / np.linalg.norm(u) / np.linalg.norm(w), -1, 1)))
    S = np.array(spokes).reshape(-1, 3)
    tol = 1e-6 * max(1.0, float(np.abs(Y).max()))
    near = np.linalg.norm(S[:, None] - S[None], axis=2) < tol
    fan = bool(np.all(near.sum(axis=1) == 2)) and len(S) == 2 * n_centre_faces
    return ClosedPatch(patch=patch, Y=Y, rigid_residual=rig, stitch_residual=st, cone_angle=cone, fan_closed=fan)


def sector_frames(P: np.ndarray, sector: list[int] | np.ndarray, centre: np.ndarray, N: int, v0: list[int],
                  message: str) -> tuple[dict[int, tuple[int, int]], Callable[[int, int], tuple[int, int] | None]]:
    """Each patch vertex in the frame of its sector: sector j is sector 0 turned by 2πj/N about ``centre``.

    ``P`` (n, 2) open positions, ``sector`` (n,) sector of each vertex, ``v0`` the vertices of sector 0 in
    order. Returns ``where`` (vertex → (its sector, its local id)) and ``rel``: ``rel(x, y)`` is the pair
    (a, b) of local ids in the frame of x's sector (b ≥ len(v0): vertex b − len(v0) of the next sector), or
    None for vertices more than one sector apart. A patch that is not N-fold symmetric raises
    :class:`PatternError` with ``message``.
    """
    nv = len(v0)
    tol = 1e-7 * max(1.0, float(np.abs(P).max()))
    where: dict[int, tuple[int, int]] = {}
    for v in range(len(P)):  # the vertices of one patch: a few dozen
        j = int(sector[v])
        ang = -2 * np.pi * j / N
        R = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
        d = np.linalg.norm(P[v0] - ((P[v] - centre) @ R.T + centre), axis=1)
        u = int(np.argmin(d))
        if d[u] > tol:
            raise PatternError(message)
        where[v] = (j, u)

    def rel(x: int, y: int) -> tuple[int, int] | None:
        (jx, ux), (jy, uy) = where[x], where[y]
        dd = (jy - jx) % N
        if dd == 0:
            return ux, uy
        if dd == 1:
            return ux, nv + uy
        if dd == N - 1:
            return uy, nv + ux
        return None

    return where, rel
