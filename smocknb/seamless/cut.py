"""``Y^c`` cut open into a disk with every singularity on its boundary, and laid out on the lattice (Sec. 5.2.4).

The cut is the complement of a breadth-first spanning tree of ``Y^c``'s dual graph, pruned of dangling edges
that end at regular vertices (:func:`smocknb.geometry.cutgraph.prune`); what is left runs through every
singular vertex, every handle and joins the boundary loops. The faces are then placed on the lattice along
the tree, every cell the point reflection of its parent through their shared edge, so the layout is exact in
integer lattice coordinates. Across a cut edge the two placements differ by a lattice element — a rotation
by a multiple of ``2π/N`` and a translation — constant along each seam chain.

Because only pleat faces lie between the closed points, cutting ``Y^c`` along its edges never splits an
underlay face (every ``Y^c`` face is one); the pleat faces around the cut are split when opening
(:mod:`.opened`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshError, PatternError
from ..geometry.cutgraph import SeamChain, dual_tree, prune, seam_chains
from .fans import Fans, HalfEdges, half_edges, unfold, vertex_fans
from .reference import PatternReference, cell_shape, lattice_basis


@dataclass(frozen=True, eq=False)
class Cone:
    """A singular closed point: ``m`` sectors instead of ``N``.

    ``index = (N − m)/N``; the angle of material around it is ``θ = 2π m / N`` (Eq. 4c), the gap left
    when it is laid flat ``2π − θ = 2π·index``.
    """

    vertex: int
    m: int
    N: int

    @property
    def index(self) -> tuple[int, int]:
        from math import gcd

        p, q = self.N - self.m, self.N
        g = gcd(abs(p), q) or 1
        return p // g, q // g

    @property
    def theta(self) -> float:
        return 2.0 * np.pi * self.m / self.N


@dataclass(frozen=True, eq=False)
class CutYc:
    """``Y^c`` cut into a disk and laid out on the lattice.

    Attributes
    ----------
    F : (q, k) int64 — faces of ``Y^c`` ; he : HalfEdges ; N : int
    edges : (e, 2) int64 — interior edges ``(a, b)``; the left face ``edge_f`` holds ``a → b``
    edge_f, edge_g : (e,) int64 — faces left and right of every interior edge
    edge_h : (e,) int64 — the half-edge ``a → b`` of every interior edge (in ``edge_f``)
    seam : (e,) bool — interior edges on the cut
    q : (q, k, 2) int64 — lattice coordinates of every face corner in the disk's layout
    rotation : (e,) int64 — on cut edges, the turn (units of 2π/N) taking the right face's placement onto the
        left face's; 0 elsewhere
    translation : (e, 2) int64 — the lattice translation of the same element (``q_f = R q_g + t``)
    chains : list[SeamChain] — ordered cut chains; ``k`` is the turn (units of 2π/N) of the lattice element
        taking the placement on the chain's right onto the placement on its left
    cones : list[Cone] — singular closed points (interior vertices whose fan is not regular)
    fans : Fans — closed fans of ``Y^c`` (uncut)
    """

    F: np.ndarray
    he: HalfEdges
    N: int
    edges: np.ndarray
    edge_f: np.ndarray
    edge_g: np.ndarray
    edge_h: np.ndarray
    seam: np.ndarray
    q: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    chains: list[SeamChain]
    cones: list[Cone]
    fans: Fans

    @property
    def cut_half_edges(self) -> np.ndarray:
        """(q·k,) bool — both halves of every cut edge."""
        b = np.zeros(len(self.he.twin), dtype=bool)
        h = self.edge_h[self.seam]
        b[h] = True
        b[self.he.twin[h]] = True
        return b

    def disk_fans(self) -> Fans:
        """Fans of the cut disk: a vertex on the cut has one fan per side."""
        return vertex_fans(self.he, self.cut_half_edges)

    def euler_characteristic(self) -> int:
        """V − E + F of the cut mesh (1 for a disk)."""
        df = self.disk_fans()
        nE = len(self.edges) + int(self.seam.sum()) + int((self.he.twin < 0).sum())
        return len(df) - nE + len(self.F)


def _rot_matrix(N: int, k: int) -> np.ndarray:
    """(2, 2) int64 — the turn by ``k`` lattice steps acting on integer lattice coordinates (row vectors)."""
    if N == 4:
        M = np.array([[0, 1], [-1, 0]], dtype=np.int64)  # (1,0)->(0,1), (0,1)->(-1,0)
    else:
        M = np.array([[0, 1], [-1, 1]], dtype=np.int64)  # triangular lattice, turn by π/3
    out = np.eye(2, dtype=np.int64)
    for _ in range(k % (4 if N == 4 else 6)):
        out = out @ M
    return out


def layout(he: HalfEdges, N: int, tree: np.ndarray, edge_h: np.ndarray, root: int) -> np.ndarray:
    """(q, k, 2) int64 — every face placed on the lattice along the dual spanning tree (level by level)."""
    F = he.F
    q_, k = F.shape
    ef = edge_h // k
    eg = he.twin[edge_h] // k
    placed = np.zeros(q_, dtype=bool)
    pos = np.zeros((q_, k, 2), dtype=np.int64)
    pos[root] = cell_shape(N)
    placed[root] = True
    te = np.flatnonzero(tree)
    # a tree edge joins a placed face to an unplaced one; process them as the placed front grows
    for _ in range(q_):
        if placed.all() or len(te) == 0:
            break
        a, b = placed[ef[te]], placed[eg[te]]
        go = te[a ^ b]
        if len(go) == 0:
            break
        # orient every edge from the placed face f (half-edge h in f) to the new face g
        h = np.where(placed[ef[go]], edge_h[go], he.twin[edge_h[go]])
        f, ia = np.divmod(h, k)
        g, jb = np.divmod(he.twin[h], k)
        new = unfold(pos[f], ia, jb)
        # a face reached by two front edges at once keeps one placement (the other becomes consistent
        # through the tree: the tree has one parent per face)
        ug, first = np.unique(g, return_index=True)
        pos[ug] = new[first]
        placed[ug] = True
        te = te[~(placed[ef[te]] & placed[eg[te]])]
    if not placed.all():
        raise MeshError("the lattice mesh Y^c is not connected; give one connected surface.")
    return pos


def cut_yc(F: np.ndarray, ref: PatternReference, root: int | None = None) -> CutYc:
    """Cut ``Y^c`` (faces ``F``, cells of ``ref``'s lattice) into a disk through every singularity.

    Raises
    ------
    MeshError — ``F`` is not a valid index array, or is non-manifold or inconsistently oriented.
    PatternError — a seam turns by an angle the pattern is not symmetric under (a triangle mesh that is not
        3-colourable, for RESCH-3), or the mesh's cells do not match the pattern's.
    """
    N = ref.N
    he = half_edges(F)  # validates the index array
    F = he.F
    if F.shape[1] != ref.k:
        raise PatternError(f"pattern {ref.name!r} needs a lattice mesh of {ref.k}-gons; Y^c has {F.shape[1]}-gons.")
    k = F.shape[1]
    h, ht = he.interior_edges()
    edges = np.stack([he.origin[h], he.target[h]], axis=1)
    ef, eg = h // k, ht // k
    n = int(F.max()) + 1
    fans = vertex_fans(he)
    sing = np.zeros(n, dtype=bool)
    reg = ref.regular_valence
    cones = []
    for j in np.flatnonzero(fans.cycle & (fans.size != reg)):
        m = int(fans.size[j])
        if m % ref.faces_per_sector:
            raise PatternError(f"a closed point with {m} underlay faces around it cannot be built from sectors of "
                               f"{ref.faces_per_sector} ({ref.name}); Y^c does not fit this pattern.")
        cones.append(Cone(vertex=int(fans.vertex[j]), m=m // ref.faces_per_sector, N=N))
        sing[fans.vertex[j]] = True
    if root is None:
        root = 0
    tree, _, _ = dual_tree(ef, eg, len(F), root)
    bnd = he.twin < 0
    bedges = np.stack([he.origin[bnd], he.target[bnd]], axis=1)
    seam = prune(n, edges, ~tree, bedges, sing)
    q = layout(he, N, tree, h, root)
    # element across every cut edge: right placement -> left placement
    ia = h % k
    jb = ht % k
    qa_f, qb_f = q[ef, ia], q[ef, (ia + 1) % k]
    qb_g, qa_g = q[eg, jb], q[eg, (jb + 1) % k]
    B = lattice_basis(N)
    df = (qb_f - qa_f) @ B
    dg = (qb_g - qa_g) @ B
    ang = np.arctan2(dg[:, 0] * df[:, 1] - dg[:, 1] * df[:, 0], np.einsum("ij,ij->i", dg, df))
    steps = 4 if N == 4 else 6
    rot = np.mod(np.rint(ang / (2 * np.pi / steps)).astype(np.int64), steps)
    rot[~seam] = 0
    if N == 3 and np.any(rot[seam] % 2):
        raise PatternError("a seam of Y^c turns by 60° or 180°: its triangles are not 3-colourable, so a 3-fold "
                           f"pattern ({ref.name}) cannot follow it; remesh with a 3-RoSy field.")
    rot_n = rot // 2 if N == 3 else rot
    trans = np.zeros((len(h), 2), dtype=np.int64)
    for r in np.unique(rot[seam]):
        sel = seam & (rot == r)
        trans[sel] = qa_f[sel] - qa_g[sel] @ _rot_matrix(N, int(r))
    on_bnd = np.zeros(n, dtype=bool)
    on_bnd[bedges.ravel()] = True
    chains = seam_chains(n, edges, seam, rot_n, sing | on_bnd, N)
    return CutYc(F=F, he=he, N=N, edges=edges, edge_f=ef, edge_g=eg, edge_h=h, seam=seam, q=q, rotation=rot_n,
                 translation=trans, chains=chains, cones=cones, fans=fans)
