"""A small fabric for the barrier's tests: a lattice's triangles and edges with stitching lines across two cells."""

import numpy as np


def lattice_fabric(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(Y, S, owner, vline, T)`` of an ``n`` × ``n`` lattice of unit squares, each cut into two triangles
    ``T``: its vertices ``Y``, the segments ``S`` (the stitching lines' segments first, then every underlay
    edge), the line of each segment (``owner``, −1 for an underlay edge) and of each vertex (``vline``, −1 for
    none). Every third row of vertices, every second point, is a line: no line segment is an underlay edge."""
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    Y = np.stack([x.ravel(), y.ravel()], axis=1)
    vid = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = vid[:-1, :-1].ravel(), vid[1:, :-1].ravel(), vid[1:, 1:].ravel(), vid[:-1, 1:].ravel()
    T = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    E = np.unique(np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1), axis=0)
    lines = [vid[k, ::2] for k in range(0, n + 1, 3)]
    L = np.concatenate([np.stack([ln[:-1], ln[1:]], 1) for ln in lines])
    owner = np.concatenate([np.full(len(ln) - 1, k) for k, ln in enumerate(lines)] + [np.full(len(E), -1)])
    vline = np.full(len(Y), -1)
    for k, ln in enumerate(lines):
        vline[ln] = k
    return Y, np.concatenate([L, E]), owner, vline, T
