"""The face-centred local rule (RESCH-6): the open Tangram around one closed face of any valence (Fig. 12, right).

For a face-centred pattern the singularities sit on underlay faces: a closed hexagon of RESCH-6 becomes a
pentagon (index +1/6) or a heptagon (index −1/6). The regular open pattern is N-fold symmetric about the
centre of an underlay face ``F``; one *sector* is one side of ``F``, the pleat face ``P`` across that side,
and the underlay face ``A`` that touches ``P`` and the next sector's pleat face (in the closed Tangram ``A``
is the neighbour of ``F`` across that side). :func:`face_sector_of` reads the sector from the regular cell —
its vertices in the frame of F's side, its rigid edges with their rest lengths, and which corners are sewn
together (within the sector and with the next one). :func:`face_patch` puts ``m`` sectors around a regular
``m``-gon and lays the patch out flat with every rigid edge at its rest length: the pleat faces take up the
changed angle, exactly as the pleat face around a singular vertex does in :mod:`smocknb.local_rule`.

Closing (Eq. 1) sews every line into one point; each corner of ``F`` is then a closed point shared by ``F``
and two neighbours. For ``m = 5`` the rigid faces close in 3D into a cone (:func:`close_face_patch`). For
``m = 7`` they cannot: the three faces at a corner of ``F`` have angles summing to more than 2π, and three
planar faces around a point of R³ never do (their edge directions are three unit vectors, whose pairwise
angles sum to at most 2π). :func:`glued_angles` therefore also measures the closed patch intrinsically —
the rigid faces glued along the sewing, which is what the fabric realizes when its faces bend slightly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .errors import PatternError
from .local_rule import Patch, close_patch, sector_frames
from .stages.closing import ClosingResult


@dataclass(frozen=True)
class FaceSector:
    """One sector of a regular closed face, in the frame of the face's side (origin at its first corner).

    Attributes
    ----------
    N : int — regular valence of the centre face
    side : float — side length of the centre face
    local : (n, 2) float64 — the sector's vertices in the frame of side 0; vertex 0 is the side's first corner
    faces : tuple of (k,) int64 — the sector's underlay faces (``n + v``: vertex v of the next sector,
        ``2n + v``: of the previous one)
    pleats : tuple of (k,) int64 — the sector's pleat-face loops (same numbering)
    edges : (e, 2) int64 — rigid edges (same numbering), ``rest`` (e,) their open lengths
    merge_self, merge_next : (q, 2) int64 — sewn pairs within the sector / (v, u) with vertex u of the next
    """

    N: int
    side: float
    local: np.ndarray
    faces: tuple[np.ndarray, ...]
    pleats: tuple[np.ndarray, ...]
    edges: np.ndarray
    rest: np.ndarray
    merge_self: np.ndarray
    merge_next: np.ndarray


def _key(tg, v: int, s: np.ndarray) -> tuple[int, int, int]:
    c = np.asarray(s) - tg.line_shift[v]
    return int(tg.line_of[v]), int(c[0]), int(c[1])


def _shares_side(loop_a: tuple[np.ndarray, np.ndarray], loop_b: tuple[np.ndarray, np.ndarray]
                 ) -> np.ndarray | None:
    """Lattice offset o such that loop b (lifted by o) runs along a side of loop a in the opposite direction."""
    offs = _side_offsets(loop_a, loop_b)
    return offs[0] if offs else None


def _side_offsets(loop_a: tuple[np.ndarray, np.ndarray], loop_b: tuple[np.ndarray, np.ndarray]) -> list[np.ndarray]:
    """Every lattice offset o such that loop b lifted by o runs along a side of loop a, opposite direction."""
    ia, sa = loop_a
    ib, sb = loop_b
    na, nb = len(ia), len(ib)
    out: list[np.ndarray] = []
    for p in range(na):
        q = (p + 1) % na
        for r in range(nb):
            t = (r + 1) % nb
            if ib[r] == ia[q] and ib[t] == ia[p]:
                o = sa[q] - sb[r]
                if np.all(sb[t] + o == sa[p]) and not any(np.array_equal(o, x) for x in out):
                    out.append(o)
    return out


def face_sector_of(res: ClosingResult, N: int) -> FaceSector:
    """Read the sector of a regular closed face of valence N from a periodic closing (RESCH-6: N = 6)."""
    tg = res.tangram
    if not tg.periodic:
        raise PatternError("the local rule is read from a periodic unit cell")
    F = next((f for f in tg.underlay_faces if f.closed and len(f.outer[0]) == N
              and np.all(tg.line_of[f.outer[0]] >= 0)), None)
    if F is None:
        raise PatternError(f"the pattern has no closed underlay face with {N} corners; it is not face-centred")
    fid, fsh = F.outer
    corner = tg.lift(fid, fsh)
    centre = corner.mean(axis=0)
    refs: list[tuple[int, int, int]] = []
    P_open: list[np.ndarray] = []
    sector: list[int] = []

    def add(v: int, s: np.ndarray, sec: int) -> int:
        key = (int(v), int(s[0]), int(s[1]))
        if key not in refs:
            refs.append(key)
            P_open.append(tg.lift(np.array([v]), np.asarray(s)[None])[0])
            sector.append(sec)
        return refs.index(key)

    for k in range(N):
        add(int(fid[k]), fsh[k], k)
    pleat_loops: list[tuple[int, list[int]]] = []
    around: list[tuple[np.ndarray, np.ndarray]] = []  # the pleat faces P_k, lifted
    for k in range(N):
        side = (fid[[k, (k + 1) % N]], fsh[[k, (k + 1) % N]])
        hit = None
        for f in tg.pleat_faces:
            if f.closed:
                o = _shares_side(side, f.outer)
                if o is not None:
                    hit = (f.outer[0], f.outer[1] + o)
                    break
        if hit is None:
            raise PatternError(f"side {k} of the centre face has no bounded pleat face across it")
        around.append(hit)
    # the underlay face A_k touches P_k and P_{k+1}: it belongs to sector k
    under_loops: list[tuple[int, list[int]]] = []
    for k in range(N):
        found = False
        for f in tg.underlay_faces:
            if not f.closed:
                continue
            for o1 in _side_offsets(around[k], f.outer):
                lifted = (f.outer[0], f.outer[1] + o1)
                if f is F and not np.any(o1):
                    continue  # the centre face itself
                if not any(not np.any(o2) for o2 in _side_offsets(around[(k + 1) % N], lifted)):
                    continue  # not the face that also touches the next pleat face
                under_loops.append((k, [add(int(v), s, k) for v, s in zip(*lifted, strict=True)]))
                found = True
                break
            if found:
                break
        if not found:
            raise PatternError(f"no underlay face touches the pleat faces {k} and {k + 1} around the centre face")
    for k in range(N):
        ids, sh = around[k]
        loop = []
        for v, s in zip(ids, sh, strict=True):
            key = (int(v), int(s[0]), int(s[1]))
            if key not in refs:
                raise PatternError("a pleat face around the centre face has a corner on no sector's underlay face")
            loop.append(refs.index(key))
        pleat_loops.append((k, loop))
    P = np.array(P_open)
    n_all = len(refs)
    keys = [_key(tg, v, np.array([x, y])) for v, x, y in refs]
    # N-fold symmetry: sector j is sector 0 turned by 2πj/N about the centre
    v0 = [v for v in range(n_all) if sector[v] == 0]
    nv = len(v0)
    tol = 1e-7 * max(1.0, float(np.abs(P).max()))
    where, rel = sector_frames(P, sector, centre, N, v0,
                               f"the open pattern is not {N}-fold symmetric about its underlay face")

    # rigid: underlay faces' corners pairwise and every underlay edge among patch vertices
    E: dict[tuple[int, int], float] = {}

    def rigid(x: int, y: int) -> None:
        ed = rel(x, y)
        if ed is None:
            raise PatternError("a rigid edge joins two sectors that are not neighbours")
        E[(min(ed), max(ed))] = float(np.linalg.norm(P[x] - P[y]))

    for _, loop in under_loops:
        for a in range(len(loop)):
            for b in range(a + 1, len(loop)):
                rigid(loop[a], loop[b])
    index = {r: i for i, r in enumerate(refs)}
    UE, US = tg.underlay_edges
    for (i, j), s in zip(UE, US, strict=True):
        for x, (vi, sa, sb) in enumerate(refs):
            if vi == i:
                other = index.get((int(j), sa + int(s[0]), sb + int(s[1])))
                if other is not None:
                    rigid(x, other)
    merge_self: set[tuple[int, int]] = set()
    merge_next: set[tuple[int, int]] = set()
    for x in range(n_all):
        for y in range(x + 1, n_all):
            if keys[x] != keys[y]:
                continue
            pair = rel(x, y)
            if pair is None:
                raise PatternError("a stitching line joins two sectors that are not neighbours")
            pa, pb = pair
            if pb >= nv:
                merge_next.add((pa, pb - nv))
            else:
                merge_self.add((min(pa, pb), max(pa, pb)))

    def local_loop(loop: list[int]) -> np.ndarray:
        """Sector-0 numbering: own vertices u, the next sector's n + u, the previous sector's 2n + u."""
        out = []
        for v in loop:
            j, u = where[v]
            if j not in (0, 1, N - 1):
                raise PatternError("a face of the sector reaches beyond its neighbouring sectors")
            out.append(u if j == 0 else (nv + u if j == 1 else 2 * nv + u))
        return np.array(out, dtype=np.int64)

    # F's own edges and diagonals are rebuilt for every valence: drop those among F's corners
    f_local = {0}
    edges = np.array([e for e in sorted(E) if not (e[0] in f_local and e[1] == nv)], dtype=np.int64).reshape(-1, 2)
    rest = np.array([E[(int(a), int(b))] for a, b in edges])
    c0, c1 = corner[0], corner[1]
    d = (c1 - c0) / np.linalg.norm(c1 - c0)
    local = np.stack([(P[v0] - c0) @ d, (P[v0] - c0) @ np.array([-d[1], d[0]])], axis=1)
    if np.linalg.norm(local[0]) > tol:
        raise PatternError("the sector's first vertex is not the centre face's corner")
    return FaceSector(
        N=N, side=float(np.linalg.norm(c1 - c0)), local=local,
        faces=tuple(local_loop(loop) for k, loop in under_loops if k == 0),
        pleats=tuple(local_loop(loop) for k, loop in pleat_loops if k == 0),
        edges=edges, rest=rest,
        merge_self=np.array(sorted(merge_self), dtype=np.int64).reshape(-1, 2),
        merge_next=np.array(sorted(merge_next), dtype=np.int64).reshape(-1, 2),
    )


@dataclass(frozen=True)
class FacePatch(Patch):
    """The open Tangram around one closed face with ``m`` sides (index ``(N − m)/N``).

    ``faces[0]`` is the centre face; ``groups`` are the sewn vertex sets; ``rest`` (e,) the rigid edges'
    rest lengths (equal to their lengths in ``X_open``, which :func:`face_patch` checks); ``pleats`` the pleat
    faces' loops; ``layout_residual`` the largest rest-length error of the flat layout.
    """

    rest: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pleats: tuple[np.ndarray, ...] = ()
    layout_residual: float = 0.0


def face_patch(sector: FaceSector, m: int) -> FacePatch:
    """Put ``m`` sectors around a regular ``m``-gon (``m = N``: the regular face) and lay the patch out flat."""
    if m < 3:
        raise PatternError(f"a closed face needs at least 3 sides; got {m}.")
    nv = len(sector.local)
    X = _frame_layout(sector, m)
    C = X[::nv]

    def g(j: int, v: int) -> int:
        return _global(j, v, m, nv)

    centre = np.array([g(j, 0) for j in range(m)])
    faces = (centre,) + tuple(np.array([g(j, int(v)) for v in f]) for j in range(m) for f in sector.faces)
    pleats = tuple(np.array([g(j, int(v)) for v in f]) for j in range(m) for f in sector.pleats)
    pairs = [(g(j, int(a)), g(j, int(b))) for j in range(m) for a, b in sector.edges]
    rest = list(np.tile(sector.rest, m))
    # the centre face: its sides and diagonals at the regular m-gon's lengths
    for p_ in range(m):
        for q_ in range(p_ + 1, m):
            pairs.append((int(centre[p_]), int(centre[q_])))
            rest.append(float(np.linalg.norm(C[p_] - C[q_])))
    rigid = np.array(pairs, dtype=np.int64)
    rest_a = np.array(rest)
    # flat layout: keep every rest length, the pleat faces take up the changed angle. First pull every pleat
    # corner's signed angle towards the regular pattern's (so no pleat face folds over), then project exactly.
    a, b = rigid[:, 0], rigid[:, 1]
    prev, here, nxt = _corners(pleats)
    # the regular corner angles: sector 0's pleat faces in the regular (N-sided) layout, repeated m times
    first = [np.array([_global(0, int(v), sector.N, nv) for v in f]) for f in sector.pleats]
    regular = np.tile(_corner_angles(_frame_layout(sector, sector.N), *_corners(first)), m)

    def corner_angles(Y: np.ndarray) -> np.ndarray:
        return _corner_angles(Y, prev, here, nxt)

    def fun(z: np.ndarray) -> np.ndarray:
        Y = z.reshape(-1, 2)
        return np.linalg.norm(Y[a] - Y[b], axis=1) - rest_a

    def fun_soft(z: np.ndarray) -> np.ndarray:
        d = corner_angles(z.reshape(-1, 2)) - regular
        return np.concatenate([fun(z), 0.05 * np.angle(np.exp(1j * d))])

    if np.abs(fun(X.ravel())).max() > 1e-12:
        z = least_squares(fun_soft, X.ravel(), xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=500).x
        X = least_squares(fun, z, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=500).x.reshape(-1, 2)
    layout = float(np.abs(fun(X.ravel())).max())
    parent = list(range(m * nv))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for j in range(m):
        for p, q in sector.merge_self:
            parent[find(g(j, int(p)))] = find(g(j, int(q)))
        for p, q in sector.merge_next:
            parent[find(g(j, int(p)))] = find(g((j + 1) % m, int(q)))
    roots: dict[int, list[int]] = {}
    for v in range(m * nv):
        roots.setdefault(find(v), []).append(v)
    groups = tuple(np.array(v) for v in roots.values() if len(v) > 1)
    return FacePatch(m=m, N=sector.N, X_open=X, faces=faces, rigid=rigid, groups=groups, rest=rest_a,
                     pleats=pleats, layout_residual=layout)


def _global(j: int, v: int, m: int, nv: int) -> int:
    """Patch index of vertex v in sector j's numbering (n + u: next sector's u, 2n + u: previous sector's u)."""
    if v >= 2 * nv:
        return ((j - 1) % m) * nv + (v - 2 * nv)
    if v >= nv:
        return ((j + 1) % m) * nv + (v - nv)
    return j * nv + v


def _corners(loops) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(previous, corner, next) vertex of every corner of the loops, concatenated."""
    if not loops:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    return (np.concatenate([np.roll(f, 1) for f in loops]), np.concatenate(loops),
            np.concatenate([np.roll(f, -1) for f in loops]))


def _corner_angles(Y: np.ndarray, prev: np.ndarray, here: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """Signed angle at every corner (from the edge to the previous vertex to the edge to the next one)."""
    u, w = Y[prev] - Y[here], Y[nxt] - Y[here]
    return np.arctan2(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0], (u * w).sum(axis=1))


def _frame_layout(sector: FaceSector, m: int) -> np.ndarray:
    """(m·n, 2) — sector j placed in the frame of side j of the regular m-gon (exact for m = N only)."""
    nv = len(sector.local)
    ang = 2 * np.pi / m
    R_circ = sector.side / (2 * np.sin(np.pi / m))
    C = R_circ * np.stack([np.cos(ang * np.arange(m) - np.pi / 2 - ang / 2),
                           np.sin(ang * np.arange(m) - np.pi / 2 - ang / 2)], axis=1)
    X = np.zeros((m * nv, 2))
    for j in range(m):
        o, e = C[j], C[(j + 1) % m]
        d = (e - o) / np.linalg.norm(e - o)
        X[j * nv: (j + 1) * nv] = o + sector.local[:, :1] * d + sector.local[:, 1:] * np.array([-d[1], d[0]])
    return X


@dataclass(frozen=True)
class GluedAngles:
    """The closed patch seen intrinsically: rigid faces glued where their corners are sewn.

    Attributes
    ----------
    corner_sums : (m,) float64 — sum of the faces' angles at each closed corner of the centre face
    fans_closed : bool — at every corner of the centre face the faces around it form one cycle, consecutive
        faces sharing a sewn edge
    cone_angle : float — 2π minus the angle defects at the centre face's corners (the holonomy around it)
    """

    corner_sums: np.ndarray
    fans_closed: bool
    cone_angle: float


def glued_angles(patch: FacePatch) -> GluedAngles:
    """Measure the closed patch intrinsically from the rigid faces' open angles (which closing keeps)."""
    group_of = np.full(len(patch.X_open), -1, dtype=np.int64)
    for gi, grp in enumerate(patch.groups):
        group_of[grp] = gi
    X = patch.X_open
    sums, ok = [], True
    for c in patch.faces[0]:
        gc = group_of[c]
        total, spokes = 0.0, []
        for f in patch.faces:
            for k, v in enumerate(f):
                if group_of[v] != gc or gc < 0:
                    continue
                p, q = f[k - 1], f[(k + 1) % len(f)]
                u, w = X[p] - X[v], X[q] - X[v]
                total += float(np.arccos(np.clip(u @ w / np.linalg.norm(u) / np.linalg.norm(w), -1, 1)))
                spokes += [int(group_of[p]), int(group_of[q])]
        sums.append(total)
        ok &= len(spokes) >= 6 and min(spokes) >= 0 and all(spokes.count(s) == 2 for s in spokes)
    S = np.array(sums)
    return GluedAngles(corner_sums=S, fans_closed=bool(ok), cone_angle=float(2 * np.pi - np.sum(2 * np.pi - S)))


@dataclass(frozen=True)
class ClosedFacePatch:
    patch: FacePatch
    Y: np.ndarray  # (n, 3)
    rigid_residual: float
    stitch_residual: float
    cone_angle: float  # 2π minus the angle defects of the closed faces at the centre face's corners (3D)


def close_face_patch(patch: FacePatch, seed: int = 0) -> ClosedFacePatch:
    """Solve Eq. (1) at η = 0 for the face patch in 3D (rigid edges at their rest lengths, sewn groups met)."""
    cp = close_patch(patch, seed=seed, height=0.3, rest=patch.rest)
    group_of = np.full(len(patch.X_open), -1, dtype=np.int64)
    for gi, grp in enumerate(patch.groups):
        group_of[grp] = gi
    Y = cp.Y
    defect = 0.0
    for c in patch.faces[0]:
        total = 0.0
        for f in patch.faces:
            for k, v in enumerate(f):
                if group_of[v] == group_of[c]:
                    u, w = Y[f[k - 1]] - Y[v], Y[f[(k + 1) % len(f)]] - Y[v]
                    total += float(np.arccos(np.clip(u @ w / np.linalg.norm(u) / np.linalg.norm(w), -1, 1)))
        defect += 2 * np.pi - total
    return ClosedFacePatch(patch=patch, Y=Y, rigid_residual=cp.rigid_residual, stitch_residual=cp.stitch_residual,
                           cone_angle=float(2 * np.pi - defect))
