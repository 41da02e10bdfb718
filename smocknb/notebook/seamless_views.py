"""Views of a seamless (RESCH) pipeline: the singularities coloured by index at their closed points, the seams
on the surface (one colour per seam chain), and the fabric in pieces with both sides of every seam in that
chain's colour and labelled ``S k a`` / ``S k b``.

:func:`seamless_layers` gathers the geometry (numpy only); :func:`add_seamless_layers` puts it into a
:class:`~smocknb.notebook.views3d.SceneView` as layers with check boxes, :func:`seamless_fabric_svg` draws
the 2D fabric view.
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..svg import _Canvas

#: colours of the fabric pieces (light fills) and of the seam chains (strong strokes), cycled; the two sets
#: differ so a seam stands out on its piece
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#17becf", "#bcbd22", "#7f7f7f")
SEAM_PALETTE = ("#d62728", "#6a3d9a", "#8c564b", "#e377c2", "#111111", "#b15928")
_POSITIVE = ("#d62728", "#ff7f0e", "#8c1a1a")  # index 1/N, 2/N, more
_NEGATIVE = ("#1f77b4", "#17becf", "#0b3d66")


def index_colour(p: int, q: int) -> str:
    """The colour of a singularity of index ``p/q``: reds for positive, blues for negative, darker as
    ``|p/q|`` grows."""
    k = min(max(round(abs(p) * 6 / q) - 1, 0), 2)  # 1/6, 1/3 (and 1/4), larger
    return (_POSITIVE if p > 0 else _NEGATIVE)[k]


def _hex_rgb(c: str) -> np.ndarray:
    return np.array([int(c[i:i + 2], 16) / 255.0 for i in (1, 3, 5)])


@dataclass(frozen=True)
class SeamlessLayers:
    """What a seamless pipeline's scene shows.

    Attributes
    ----------
    cone_position : (k, 3) float64 — the singularities at their closed points on the surface
    cone_index : list of (p, q) — their indices p/q
    seam_a, seam_b : (s, 3) float64 — every seam pair's edge on the surface (the cut curves)
    seam_chain : (s,) int64 — the seam chain of every pair (-1: in no chain)
    fabric : (n, 2) float64 — fabric positions (optimized when optimize is ready, else the open layout)
    piece : (n,) int64 — fabric piece of every fabric vertex
    """

    cone_position: np.ndarray
    cone_index: list[tuple[int, int]]
    seam_a: np.ndarray
    seam_b: np.ndarray
    seam_chain: np.ndarray
    fabric: np.ndarray
    piece: np.ndarray

    @property
    def n_pieces(self) -> int:
        return int(self.piece.max(initial=-1)) + 1


def is_seamless(pipe: Any) -> bool:
    """True when the pipeline's field (or cut) stage is the seamless one."""
    return bool(getattr(pipe.field, "seamless", False) or getattr(pipe.cut, "seamless", False))


def _fabric_positions(pipe: Any) -> np.ndarray:
    st = pipe.status()
    if pipe.optimize is not None and st.get("optimize") == "ready":
        return np.asarray(pipe.optimize.Y_open, dtype=np.float64)
    if pipe.open is not None and st.get("open") == "ready":
        return np.asarray(pipe.open.X_open, dtype=np.float64)
    return np.asarray(pipe.cut.tangram.X_open, dtype=np.float64)


def seamless_layers(pipe: Any) -> SeamlessLayers:
    """The singularities, seams and pieces of a seamless pipeline whose ``cut`` is ready."""
    from ..export import closed_points

    cut = pipe.cut
    pt = cut.tangram
    Z = closed_points(pipe) if pipe.status().get("optimize") == "ready" else np.asarray(cut.Y_closed)
    yc = np.asarray(pipe.field.yc.V, dtype=np.float64)
    line_of_cp = {int(c): i for i, c in enumerate(cut.fabric.closed_point)}
    cones = cut.design.cut.cones
    pos = np.array([Z[line_of_cp[int(c.vertex)]] if int(c.vertex) in line_of_cp else yc[int(c.vertex)]
                    for c in cones], dtype=np.float64).reshape(-1, 3)
    pairs = np.asarray(cut.seams, dtype=np.int64).reshape(-1, 2, 2)
    vl = pt.vertex_line
    chain = np.full(len(pairs), -1, dtype=np.int64)
    for k, ch in enumerate(cut.seam_data.chains):
        chain[np.asarray(ch, dtype=np.int64)] = k
    return SeamlessLayers(cone_position=pos, cone_index=[tuple(c.index) for c in cones],
                          seam_a=Z[vl[pairs[:, 0, 0]]], seam_b=Z[vl[pairs[:, 0, 1]]], seam_chain=chain,
                          fabric=_fabric_positions(pipe), piece=np.asarray(cut.fabric.piece, dtype=np.int64))


def add_field_singularities(view: Any, field: Any) -> None:
    """Layers ``singularities p/q`` of a seamless field result (its singular mesh vertices), before the cut."""
    V = np.asarray(field.mesh.V)
    s = np.asarray(field.singularities, dtype=np.int64).reshape(-1, 2)
    size = 1.5 * float(field.scale)
    from math import gcd

    N = int(field.symmetry)
    for m in np.unique(s[:, 1]):
        g = gcd(int(m), N) or 1
        p, q = int(m) // g, N // g
        view.add_points(f"singularities {p:+d}/{q}", V[s[s[:, 1] == m, 0]], color=index_colour(p, q), size=size)


def add_seamless_layers(view: Any, pipe: Any, data: SeamlessLayers | None = None) -> SeamlessLayers:
    """Add ``singularities p/q`` (one layer per index, coloured by it) and ``seams`` (the cut curves on the
    surface, one colour per seam chain) to a SceneView; returns the data drawn."""
    d = seamless_layers(pipe) if data is None else data
    size = 1.5 * float(pipe.field.scale)
    for pq in sorted(set(d.cone_index), key=lambda t: t[0] / t[1]):
        sel = [i for i, c in enumerate(d.cone_index) if c == pq]
        view.add_points(f"singularities {pq[0]:+d}/{pq[1]}", d.cone_position[sel], color=index_colour(*pq),
                        size=size)
    if len(d.seam_a):
        rgb = np.array([_hex_rgb(SEAM_PALETTE[k % len(SEAM_PALETTE)]) if k >= 0 else _hex_rgb("#444444")
                        for k in d.seam_chain])
        view.add_lines("seams", d.seam_a, d.seam_b, colors=np.repeat(rgb, 2, axis=0))
    return d


def seamless_fabric_svg(pipe: Any, width: float = 520.0, data: SeamlessLayers | None = None) -> str:
    """The fabric of a seamless pipeline: underlay faces filled in one colour per piece (pleats lighter), the
    stitching lines, both sides of every seam chain in one colour labelled ``S k a`` / ``S k b``.

    Every piece is a ``<g class="smocknb-piece">`` group and every seam side a ``<g class="smocknb-seam">``
    group, so scripts can find them."""
    d = seamless_layers(pipe) if data is None else data
    pt = pipe.cut.tangram
    X, piece = d.fabric, d.piece
    c = _Canvas(X, width=width)
    T = np.asarray(pt.underlay_triangles, dtype=np.int64)
    loops = [np.asarray(f, dtype=np.int64) for f in pt.pleat_faces]
    for k in range(d.n_pieces):
        col = PALETTE[k % len(PALETTE)]
        c.items.append(f'<g class="smocknb-piece" data-piece="{k}">')
        for f in loops:
            if piece[f[0]] == k:
                c.polygon(X[f], fill=col, opacity=0.25)
        for t in T[piece[T[:, 0]] == k]:
            c.polygon(X[t], fill=col, opacity=0.6)
        c.items.append("</g>")
    A = [X[ln[:-1]] for ln in pt.lines if len(ln) > 1]
    B = [X[ln[1:]] for ln in pt.lines if len(ln) > 1]
    if A:
        c.segments(np.concatenate(A), np.concatenate(B), stroke="#222222", sw=0.8)
    pairs = np.asarray(pipe.cut.seams, dtype=np.int64).reshape(-1, 2, 2)
    for k in range(int(d.seam_chain.max(initial=-1)) + 1):
        sel = d.seam_chain == k
        col = SEAM_PALETTE[k % len(SEAM_PALETTE)]
        for side, tag in ((0, "a"), (1, "b")):
            E = pairs[sel, side]
            c.items.append(f'<g class="smocknb-seam" data-seam="{k + 1}" data-side="{tag}">')
            c.segments(X[E[:, 0]], X[E[:, 1]], stroke=col, sw=3.0)
            mid = X[E].reshape(-1, 2).mean(axis=0)
            c.text(mid, f"S{k + 1} {tag}", size=11.0)
            c.items.append("</g>")
    return c.render(f"{html.escape(pipe.pattern.name)}: {d.n_pieces} fabric piece(s), "
                    f"{int(d.seam_chain.max(initial=-1)) + 1} seam(s)")
