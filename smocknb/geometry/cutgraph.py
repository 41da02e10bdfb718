"""Cut graph, combing and seam transitions of an N-field (Sec. 5.2.4, App. C.2).

The cut is the complement of a breadth-first spanning tree of the dual graph, pruned of dangling edges
that end at regular vertices. What is left passes through every singularity, cuts every handle (its 2g
loops), joins all boundary loops, and leaves one topological disk. Combing turns the field's roots so that
the matching is zero across every edge that is not cut; the cut edges group into *seam chains* — maximal
paths between nodes (cut-graph branch points, singularities, boundary vertices) — each with one
transition: a rotation by ``2π k / N`` (and, once integrated, a translation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

from .meshops import boundary_edges, central_face
from .nrosy import NField


@dataclass(frozen=True, eq=False)
class SeamChain:
    """One seam: an ordered path of cut edges with a constant transition.

    Attributes
    ----------
    vertices : (L+1,) int64 — mesh vertices along the chain
    edges : (L,) int64 — indices into the field's interior edges
    forward : (L,) bool — True when the chain runs ``edge_v[e, 0] -> edge_v[e, 1]`` (left face ``edge_f``)
    k : int — rotation of the transition from the left side to the right side, in units of 2π/N
    """

    vertices: np.ndarray
    edges: np.ndarray
    forward: np.ndarray
    k: int


@dataclass(frozen=True, eq=False)
class CutGraph:
    """The cut of a field's surface into a disk.

    Attributes
    ----------
    seam : (k,) bool — interior edges on the cut
    X : (m,) complex128 — combed roots (matching 0 across every uncut edge)
    matching : (k,) int64 — matching of the combed roots (nonzero only on the cut)
    chains : list[SeamChain]
    corner_vertex : (m, 3) int64 — the cut-mesh vertex of every face corner
    cut_to_vertex : (nc,) int64 — the mesh vertex of every cut-mesh vertex
    """

    seam: np.ndarray
    X: np.ndarray
    matching: np.ndarray
    chains: list[SeamChain]
    corner_vertex: np.ndarray
    cut_to_vertex: np.ndarray

    @property
    def n_cut_vertices(self) -> int:
        return len(self.cut_to_vertex)


def _face_pairs_lookup(ef: np.ndarray, eg: np.ndarray, m: int) -> sp.csr_matrix:
    k = len(ef)
    data = np.arange(1, k + 1, dtype=np.int64)
    M = sp.coo_matrix((np.concatenate([data, data]), (np.concatenate([ef, eg]), np.concatenate([eg, ef]))),
                      shape=(m, m)).tocsr()
    return M


def dual_tree(ef: np.ndarray, eg: np.ndarray, m: int, root: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Breadth-first dual spanning tree. Returns (tree (k,) bool, BFS order (m,), parent edge (m,), −1 at root)."""
    M = _face_pairs_lookup(ef, eg, m)
    order, pred = breadth_first_order(M, root, directed=False, return_predecessors=True)
    if len(order) != m:
        raise ValueError("the mesh is not connected")
    child = order[1:]
    pe = np.asarray(M[child, pred[child]]).ravel() - 1
    tree = np.zeros(len(ef), dtype=bool)
    tree[pe] = True
    parent_edge = np.full(m, -1, dtype=np.int64)
    parent_edge[child] = pe
    return tree, order, parent_edge


def comb(nf: NField, order: np.ndarray, parent_edge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-face root rotations making the matching 0 across the tree; returns (combed X, new matching)."""
    N, m = nf.N, len(nf.F)
    ef, eg, k = nf.edge_f, nf.edge_g, nf.matching
    r = np.zeros(m, dtype=np.int64)
    # BFS levels are processed in vectorised batches (a loop over tree depth, not over faces)
    child = order[1:]
    pe = parent_edge[child]
    par = np.where(ef[pe] == child, eg[pe], ef[pe])
    remaining = np.ones(len(child), dtype=bool)
    known = np.zeros(m, dtype=bool)
    known[order[0]] = True
    while remaining.any():
        now = remaining & known[par]
        c, p, e = child[now], par[now], pe[now]
        # tree edge e between parent p and child c: k' = k − r_g + r_f = 0
        r[c] = np.where(ef[e] == p, r[p] + k[e], r[p] - k[e]) % N
        known[c] = True
        remaining &= ~now
    X = nf.X * np.exp(2j * np.pi * r / N)
    kk = np.mod(k - r[eg] + r[ef], N)
    return X, kk


def prune(n: int, ev: np.ndarray, cut: np.ndarray, boundary_edges: np.ndarray, keep_vertex: np.ndarray) -> np.ndarray:
    """Remove dangling interior cut edges whose free end is not in ``keep_vertex``; returns the new mask."""
    alive = cut.copy()
    bdeg = np.bincount(boundary_edges.ravel(), minlength=n) if len(boundary_edges) else np.zeros(n, np.int64)
    while True:
        a = ev[alive]
        deg = bdeg + np.bincount(a.ravel(), minlength=n)
        leaf = (deg == 1) & ~keep_vertex
        kill = alive & (leaf[ev[:, 0]] | leaf[ev[:, 1]])
        if not kill.any():
            return alive
        alive &= ~kill


def cut_graph(nf: NField, root: int | None = None) -> CutGraph:
    """Cut through all singularities, handles and boundary loops; comb the field; seam chains."""
    F, N = nf.F, nf.N
    n, m = len(nf.V), len(F)
    ef, eg, ev = nf.edge_f, nf.edge_g, nf.edge_v
    if root is None:
        root = central_face(nf.V, F)
    tree, order, parent_edge = dual_tree(ef, eg, m, root)
    bedges = boundary_edges(F)
    on_bnd = np.zeros(n, dtype=bool)
    on_bnd[bedges.ravel()] = True
    sing = nf.index != 0
    seam = prune(n, ev, ~tree, bedges, sing)
    X, kk = comb(nf, order, parent_edge)
    chains = seam_chains(n, ev, seam, kk, sing | on_bnd, N)
    corner_vertex, cut_to_vertex = cut_mesh_corners(F, ef, eg, ev, seam)
    return CutGraph(seam=seam, X=X, matching=kk, chains=chains, corner_vertex=corner_vertex,
                    cut_to_vertex=cut_to_vertex)


def seam_chains(n: int, ev: np.ndarray, seam: np.ndarray, k: np.ndarray, force_node: np.ndarray,
                N: int) -> list[SeamChain]:
    """Split the seam edges into maximal chains between nodes (loop over cut-graph paths)."""
    se = np.flatnonzero(seam)
    if len(se) == 0:
        return []
    deg = np.bincount(ev[se].ravel(), minlength=n)
    node = force_node | ((deg != 2) & (deg > 0))
    # incidence lists of seam edges per vertex (CSR)
    ends = np.concatenate([ev[se, 0], ev[se, 1]])
    eids = np.concatenate([se, se])
    o = np.argsort(ends, kind="stable")
    ends, eids = ends[o], eids[o]
    ptr = np.searchsorted(ends, np.arange(n + 1))
    used = np.zeros(len(ev), dtype=bool)
    chains: list[SeamChain] = []

    def walk(v0: int, e0: int) -> None:
        vs, es, fw = [v0], [], []
        v, e = v0, e0
        while True:
            used[e] = True
            a, b = int(ev[e, 0]), int(ev[e, 1])
            fwd = a == v
            nxt = b if fwd else a
            es.append(e)
            fw.append(fwd)
            vs.append(nxt)
            if node[nxt] or nxt == v0:
                break
            cand = [int(x) for x in eids[ptr[nxt]:ptr[nxt + 1]] if not used[x]]
            if not cand:
                break
            v, e = nxt, cand[0]
        ea = np.asarray(es, dtype=np.int64)
        fa = np.asarray(fw, dtype=bool)
        # transition left -> right: left face is edge_f when forward; k is defined f -> g
        kk = np.where(fa, k[ea], -k[ea]) % N
        chains.append(SeamChain(np.asarray(vs, dtype=np.int64), ea, fa, int(kk[0])))

    for v in np.flatnonzero(node):
        for e in eids[ptr[v]:ptr[v + 1]]:
            if not used[e]:
                walk(int(v), int(e))
    for e in se:  # cycles without a node
        if not used[e]:
            walk(int(ev[e, 0]), int(e))
    return chains


def cut_mesh_corners(F: np.ndarray, ef: np.ndarray, eg: np.ndarray, ev: np.ndarray,
                     seam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cut-mesh vertex of every face corner: corners are merged across every interior edge off the seam."""
    m = len(F)
    keep = ~seam
    f, g, a, b = ef[keep], eg[keep], ev[keep, 0], ev[keep, 1]
    ca_f = np.argmax(F[f] == a[:, None], axis=1)
    cb_f = np.argmax(F[f] == b[:, None], axis=1)
    ca_g = np.argmax(F[g] == a[:, None], axis=1)
    cb_g = np.argmax(F[g] == b[:, None], axis=1)
    r = np.concatenate([3 * f + ca_f, 3 * f + cb_f])
    c = np.concatenate([3 * g + ca_g, 3 * g + cb_g])
    G = sp.coo_matrix((np.ones(len(r)), (r, c)), shape=(3 * m, 3 * m))
    _, lab = connected_components(G, directed=False)
    # relabel compactly in order of first appearance
    _, first, inv = np.unique(lab, return_index=True, return_inverse=True)
    corner_vertex = inv.reshape(m, 3).astype(np.int64)
    cut_to_vertex = F.ravel()[first].astype(np.int64)
    return corner_vertex, cut_to_vertex


def chain_pairs(F: np.ndarray, ef: np.ndarray, eg: np.ndarray, corner_vertex: np.ndarray,
                chains: list[SeamChain]) -> np.ndarray:
    """(P, 3) int64 unique (left copy, right copy, chain) of the cut-mesh copies at every vertex of every
    seam chain (loop over chains)."""
    rows = []
    for c, ch in enumerate(chains):
        e = ch.edges
        lf = np.where(ch.forward, ef[e], eg[e])
        rf = np.where(ch.forward, eg[e], ef[e])
        for end in (ch.vertices[:-1], ch.vertices[1:]):
            li = np.argmax(F[lf] == end[:, None], axis=1)
            ri = np.argmax(F[rf] == end[:, None], axis=1)
            rows.append(np.stack([corner_vertex[lf, li], corner_vertex[rf, ri], np.full(len(e), c)], axis=1))
    if not rows:
        return np.zeros((0, 3), dtype=np.int64)
    return np.unique(np.concatenate(rows), axis=0).astype(np.int64)
