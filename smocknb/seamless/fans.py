"""Half-edges and vertex fans of a polygon mesh, and the unfolding of lattice cells across an edge.

``Y^c`` is a mesh of regular lattice cells (unit triangles or unit squares). Laying its faces out on the
lattice needs one primitive: the cell across an edge is the point reflection of the cell through the edge's
midpoint (the rotation by π maps a lattice cell onto its neighbour and keeps the orientation), which is
exact in integer lattice coordinates. The fans (the faces around a vertex in counter-clockwise order) are
walked for all vertices at once, one step per loop iteration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshError


@dataclass(frozen=True, eq=False)
class HalfEdges:
    """Half-edges of a polygon mesh with ``k`` corners per face (all faces counter-clockwise).

    Half-edge ``h = k·f + i`` runs from ``F[f, i]`` to ``F[f, (i + 1) % k]``.

    Attributes
    ----------
    F : (q, k) int64
    twin : (q·k,) int64 — the opposite half-edge, −1 on the boundary
    """

    F: np.ndarray
    twin: np.ndarray

    @property
    def k(self) -> int:
        return int(self.F.shape[1])

    @property
    def origin(self) -> np.ndarray:
        """(q·k,) — start vertex of every half-edge."""
        return self.F.ravel()

    @property
    def target(self) -> np.ndarray:
        """(q·k,) — end vertex of every half-edge."""
        return np.roll(self.F, -1, axis=1).ravel()

    def prev(self, h: np.ndarray) -> np.ndarray:
        """Previous half-edge in the same face."""
        f, i = np.divmod(h, self.k)
        return f * self.k + (i - 1) % self.k

    def next(self, h: np.ndarray) -> np.ndarray:
        f, i = np.divmod(h, self.k)
        return f * self.k + (i + 1) % self.k

    def interior_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Interior edges as half-edge pairs ``(h, twin h)`` with ``h < twin h``: two (e,) int64 arrays."""
        h = np.flatnonzero((self.twin >= 0) & (np.arange(len(self.twin)) < self.twin))
        return h, self.twin[h]


def half_edges(F: np.ndarray) -> HalfEdges:
    """Twin half-edges of a polygon mesh; a non-manifold or inconsistently oriented edge is refused."""
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] < 3 or len(F) == 0 or not np.issubdtype(F.dtype, np.integer):
        raise MeshError(f"faces must be a non-empty (q, k ≥ 3) integer index array; got shape {F.shape}, "
                        f"dtype {F.dtype}.")
    F = F.astype(np.int64)
    if F.min() < 0:
        raise MeshError(f"face indices must be non-negative; found {int(F.min())}.")
    S = np.sort(F, axis=1)
    if np.any(S[:, 1:] == S[:, :-1]):
        raise MeshError("a face repeats a vertex (a degenerate cell); rebuild Y^c.")
    a = F.ravel()
    b = np.roll(F, -1, axis=1).ravel()
    n = int(F.max(initial=0)) + 1
    code = a * n + b
    order = np.argsort(code, kind="stable")
    cs = code[order]
    if np.any(cs[1:] == cs[:-1]):
        raise MeshError("a directed edge occurs twice: the lattice mesh is non-manifold or not consistently "
                        "oriented; rebuild Y^c.")
    rev = b * n + a
    pos = np.searchsorted(cs, rev)
    pos = np.minimum(pos, len(cs) - 1)
    found = cs[pos] == rev
    twin = np.where(found, order[pos], -1).astype(np.int64)
    return HalfEdges(F=F, twin=twin)


@dataclass(frozen=True, eq=False)
class Fans:
    """The faces around vertices, counter-clockwise, as a CSR list of outgoing half-edges.

    Attributes
    ----------
    vertex : (r,) int64 — the vertex of every fan (a vertex cut by seams has one fan per side)
    ptr : (r + 1,) int64 — fan ``j`` is ``he[ptr[j]:ptr[j + 1]]``
    he : (s,) int64 — outgoing half-edges ``v → a`` of the fan's faces, in counter-clockwise order
    cycle : (r,) bool — the fan closes around its vertex (no boundary or cut edge met)
    """

    vertex: np.ndarray
    ptr: np.ndarray
    he: np.ndarray
    cycle: np.ndarray

    @property
    def size(self) -> np.ndarray:
        return np.diff(self.ptr)

    def __len__(self) -> int:
        return len(self.vertex)

    def fan_of_he(self) -> np.ndarray:
        """(s,) — the fan index of every entry of ``he``."""
        return np.repeat(np.arange(len(self.vertex)), self.size)


def vertex_fans(he: HalfEdges, blocked: np.ndarray | None = None) -> Fans:
    """Walk the fans of all vertices, treating ``blocked`` half-edges (cuts) like boundary edges.

    Parameters
    ----------
    he : HalfEdges
    blocked : (q·k,) bool, optional — half-edges whose twin is ignored (both halves of a cut edge)

    Returns
    -------
    Fans — one fan per maximal run of faces around a vertex; runs start at the clockwise-most face
    (the one whose outgoing edge has no usable twin), closed cycles start at the lowest half-edge.
    """
    twin = he.twin.copy()
    if blocked is not None:
        twin[np.asarray(blocked, dtype=bool)] = -1
    nh = len(twin)
    org = he.origin
    # the counter-clockwise successor of the outgoing half-edge h = v→a is twin(prev(h)) (out of v again)
    succ = twin[he.prev(np.arange(nh))]
    starts = np.flatnonzero(twin < 0)  # clockwise-most faces of open fans
    covered = np.zeros(nh, dtype=bool)
    runs: list[np.ndarray] = []
    cyc: list[np.ndarray] = []

    def walk(st: np.ndarray, is_cycle: bool) -> None:
        cur = st.copy()
        cols = [cur.copy()]
        alive = np.ones(len(st), dtype=bool)
        closed = np.zeros(len(st), dtype=bool)
        for _ in range(nh):
            nxt = np.where(alive, succ[cur], -1)
            closed |= alive & (nxt == st)
            alive &= (nxt >= 0) & (nxt != st)
            if not alive.any():
                break
            cur = np.where(alive, nxt, cur)
            cols.append(np.where(alive, cur, -1))
        M = np.stack(cols, axis=1)
        covered[M[M >= 0]] = True
        runs.append(M)
        cyc.append(closed if is_cycle else np.zeros(len(st), dtype=bool))

    if len(starts):
        walk(starts, False)
    rest = np.flatnonzero(~covered)
    # closed cycles: one start per cycle (the smallest half-edge of each remaining vertex cycle)
    while len(rest):
        o = np.argsort(org[rest], kind="stable")
        r = rest[o]
        first = r[np.r_[True, org[r][1:] != org[r][:-1]]]
        walk(first, True)
        rest = np.flatnonzero(~covered)
    widths = max(M.shape[1] for M in runs)
    M = np.concatenate([np.pad(m, ((0, 0), (0, widths - m.shape[1])), constant_values=-1) for m in runs])
    closed = np.concatenate(cyc)
    size = (M >= 0).sum(axis=1)
    ptr = np.r_[0, np.cumsum(size)].astype(np.int64)
    flat = M[M >= 0]
    vertex = org[M[:, 0]]
    return Fans(vertex=vertex.astype(np.int64), ptr=ptr, he=flat.astype(np.int64), cycle=closed)


def unfold(pos_f: np.ndarray, ia: np.ndarray, jb: np.ndarray) -> np.ndarray:
    """Lattice positions of the cells across an edge, by point reflection through the edge's midpoint.

    Parameters
    ----------
    pos_f : (t, k, 2) int64 — placed corners of faces ``f`` (counter-clockwise)
    ia : (t,) int — corner of ``f`` where the shared edge starts (``f`` runs a → b)
    jb : (t,) int — corner of the neighbour ``g`` holding ``b`` (``g`` runs b → a)

    Returns
    -------
    (t, k, 2) int64 — corners of ``g`` in its own corner order
    """
    t, k = pos_f.shape[:2]
    rows = np.arange(t)[:, None]
    off = np.arange(k)[None, :]
    qa = pos_f[np.arange(t), ia]
    qb = pos_f[np.arange(t), (ia + 1) % k]
    out = np.zeros_like(pos_f)
    out[rows, (jb[:, None] + off) % k] = (qa + qb)[:, None, :] - pos_f[rows, (ia[:, None] + off) % k]
    return out
