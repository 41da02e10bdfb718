"""2D drawings as SVG strings (no matplotlib): unit and tiled patterns, open and closed Tangrams.

Colours follow the paper: underlay faces blue, pleat faces pink, stitching lines dark.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .pattern import FinitePattern, UnitPattern
    from .stages.closing import ClosingResult, Configuration
    from .tangram import Tangram

UNDERLAY = "#8fb8e8"
UNDERLAY_EDGE = "#2f5f9e"
PLEAT = "#f2b8c6"
STITCH = "#222222"
GRID = "#c8c8c8"


class SVG:
    """An SVG string that shows itself inline in a notebook."""

    def __init__(self, text: str) -> None:
        self.text = text

    def _repr_svg_(self) -> str:
        return self.text

    def __str__(self) -> str:
        return self.text

    def save(self, path: str) -> None:
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(self.text)


def html_table(title: str, rows: list[tuple[str, str]]) -> str:
    body = "".join(
        f"<tr><td style='text-align:left'>{html.escape(k)}</td><td style='text-align:left'>{html.escape(v)}</td></tr>"
        for k, v in rows
    )
    return f"<table><caption style='text-align:left'><b>{html.escape(title)}</b></caption>{body}</table>"


class _Canvas:
    def __init__(self, pts: np.ndarray, width: float = 480.0, margin: float = 0.04) -> None:
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        span = np.maximum(hi - lo, 1e-9)
        pad = margin * float(span.max())
        self.lo = lo - pad
        self.span = span + 2 * pad
        self.s = width / float(self.span[0])
        self.w = width
        self.h = float(self.span[1]) * self.s
        self.items: list[str] = []
        self.unit = float(max(self.span)) / 100.0

    def xy(self, P: np.ndarray) -> np.ndarray:
        P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
        return np.stack([(P[:, 0] - self.lo[0]) * self.s, (self.lo[1] + self.span[1] - P[:, 1]) * self.s], 1)

    def polygon(self, P: np.ndarray, fill: str, stroke: str = "none", sw: float = 0.0, opacity: float = 1.0) -> None:
        q = self.xy(P)
        pts = " ".join(f"{x:.2f},{y:.2f}" for x, y in q)
        self.items.append(f'<polygon points="{pts}" fill="{fill}" fill-opacity="{opacity}" stroke="{stroke}" '
                          f'stroke-width="{sw}" stroke-linejoin="round"/>')

    def path(self, loops: list[np.ndarray], fill: str, opacity: float = 1.0) -> None:
        d = ""
        for P in loops:
            q = self.xy(P)
            d += "M" + " L".join(f"{x:.2f},{y:.2f}" for x, y in q) + " Z "
        self.items.append(f'<path d="{d}" fill="{fill}" fill-opacity="{opacity}" fill-rule="evenodd"/>')

    def segments(self, A: np.ndarray, B: np.ndarray, stroke: str, sw: float) -> None:
        if len(A) == 0:
            return
        a, b = self.xy(A), self.xy(B)
        d = " ".join(f"M{p[0]:.2f},{p[1]:.2f} L{q[0]:.2f},{q[1]:.2f}" for p, q in zip(a, b, strict=True))
        self.items.append(f'<path d="{d}" stroke="{stroke}" stroke-width="{sw}" fill="none" stroke-linecap="round"/>')

    def polyline(self, P: np.ndarray, stroke: str, sw: float) -> None:
        q = self.xy(P)
        pts = " ".join(f"{x:.2f},{y:.2f}" for x, y in q)
        self.items.append(f'<polyline points="{pts}" stroke="{stroke}" stroke-width="{sw}" fill="none" '
                          'stroke-linejoin="round" stroke-linecap="round"/>')

    def dots(self, P: np.ndarray, r: float, fill: str) -> None:
        q = self.xy(P)
        self.items.append("".join(f'<circle cx="{x:.2f}" cy="{y:.2f}" r="{r}" fill="{fill}"/>' for x, y in q))

    def text(self, p: np.ndarray, s: str, size: float = 11.0) -> None:
        x, y = self.xy(p)[0]
        self.items.append(f'<text x="{x:.2f}" y="{y:.2f}" font-size="{size}" font-family="sans-serif">'
                          f"{html.escape(s)}</text>")

    def render(self, title: str = "") -> str:
        t = f"<title>{html.escape(title)}</title>" if title else ""
        return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.w:.0f}" height="{self.h:.0f}" '
                f'viewBox="0 0 {self.w:.2f} {self.h:.2f}">{t}<rect width="100%" height="100%" fill="white"/>'
                + "".join(self.items) + "</svg>")


def _grid_segments(p: UnitPattern) -> tuple[np.ndarray, np.ndarray]:
    """Grid edges of a unit cell (0..X × 0..Y points): sides, plus the short diagonals of a triangular grid."""
    X, Y = p.grid
    mx, my = np.meshgrid(np.arange(X + 1), np.arange(Y + 1))
    gx, gy = mx.ravel(), my.ravel()
    steps = [(1, 0), (0, 1)] + ([(-1, 1)] if p.lattice == "triangular" else [])
    A, B = [], []
    for dx, dy in steps:
        ok = (gx + dx >= 0) & (gx + dx <= X) & (gy + dy <= Y)
        A.append(p.grid_positions(gx[ok], gy[ok]))
        B.append(p.grid_positions(gx[ok] + dx, gy[ok] + dy))
    return np.concatenate(A), np.concatenate(B)


def unit_pattern_svg(p: UnitPattern, tiles: tuple[int, int] = (1, 1), width: float = 360.0) -> str:
    """The unit pattern on its grid (square or triangular, moved points where the pattern places them)."""
    if tiles != (1, 1):
        return finite_pattern_svg(p.tile(*tiles), width=width)
    A, B = _grid_segments(p)
    c = _Canvas(np.concatenate([A, B]), width=width, margin=0.08)
    c.segments(A, B, GRID, 1.0)
    r = max(2.5, min(6.0, 0.12 * c.s))
    for line in p.lines:
        arr = np.asarray(line)
        P = p.grid_positions(arr[:, 0], arr[:, 1])
        c.polyline(P, STITCH, max(1.5, 0.06 * c.s))
        c.dots(P, r, STITCH)
    return c.render(f"{p.name} unit pattern {p.X}x{p.Y}")


def finite_pattern_svg(p: FinitePattern, width: float = 480.0) -> str:
    V = p.vertices
    c = _Canvas(V, width=width)
    for f in p.faces:
        P = V[f]
        c.segments(P, np.roll(P, -1, axis=0), GRID, 0.8)
    r = max(1.2, min(5.0, 0.1 * c.s))
    for line in p.lines:
        c.polyline(V[line], STITCH, max(1.0, 0.05 * c.s))
        c.dots(V[line], r, STITCH)
    return c.render(p.name)


def _draw_tangram(c: _Canvas, tg: Tangram, lift: Any, periods: np.ndarray, tiles: tuple[int, int],
                  stitches: bool, sw: float) -> None:
    offs = [i * periods[0] + j * periods[1] for i in range(tiles[0]) for j in range(tiles[1])]
    U, US = tg.underlay_triangles
    tri = lift(U.ravel(), US.reshape(-1, 2)).reshape(-1, 3, 2) if len(U) else np.zeros((0, 3, 2))
    pleats = [[lift(*loop) for loop in f.loops] for f in tg.pleat_faces if f.closed]
    (UE, UES) = tg.underlay_edges
    A, B = lift(UE[:, 0], np.zeros_like(UES)), lift(UE[:, 1], UES)
    # all pleat faces first: a pleat face's lift may reach into a neighbouring copy's underlay faces
    for o in offs:
        for loops in pleats:
            c.path([L + o for L in loops], PLEAT)
    for o in offs:
        for t in tri:
            c.polygon(t + o, UNDERLAY, UNDERLAY, 0.6)
    for o in offs:
        c.segments(A + o, B + o, UNDERLAY_EDGE, sw)
    if stitches:
        for o in offs:
            for ids, sh in tg.lines:
                c.polyline(lift(ids, sh) + o, STITCH, 1.6 * sw)


def tangram_svg(tg: Tangram, tiles: tuple[int, int] = (3, 3), width: float = 420.0) -> str:
    """Open Tangram of a cell (tiled for display) or of a finite pattern."""
    t = tiles if tg.periodic else (1, 1)

    def lift(ids, sh):
        return tg.positions[ids] + np.asarray(sh, dtype=np.float64) @ tg.periods

    pts = [lift(*loop) + i * tg.periods[0] + j * tg.periods[1] for f in tg.faces for loop in f.loops
           for i in range(t[0]) for j in range(t[1])]
    c = _Canvas(np.concatenate(pts), width=width)
    _draw_tangram(c, tg, lift, tg.periods, t, True, max(0.6, min(2.0, 0.04 * c.s)))
    return c.render("open Tangram")


def configuration_svg(res: ClosingResult, cfg: Configuration, tiles: tuple[int, int] = (3, 3),
                      width: float = 420.0, title: str = "") -> str:
    tg = res.tangram
    t = tiles if tg.periodic else (1, 1)

    def lift(ids, sh):
        return res.lift(ids, sh, cfg)

    pts = [lift(*loop) + i * cfg.periods[0] + j * cfg.periods[1] for f in tg.faces if f.closed
           for loop in f.loops for i in range(t[0]) for j in range(t[1])]
    if not pts:
        pts = [cfg.X]
    c = _Canvas(np.concatenate(pts), width=width)
    _draw_tangram(c, tg, lift, cfg.periods, t, cfg.eta > 0, max(0.6, min(2.0, 0.04 * c.s)))
    if cfg.eta == 0:
        lp = np.array([lift(ids, sh).mean(axis=0) for ids, sh in tg.lines])
        for i in range(t[0]):
            for j in range(t[1]):
                c.dots(lp + i * cfg.periods[0] + j * cfg.periods[1], max(1.5, min(4.0, 0.08 * c.s)), STITCH)
    return c.render(title or f"Tangram at eta={cfg.eta:.2f}")


def closing_svg(res: ClosingResult, which: str = "both", tiles: tuple[int, int] = (3, 3),
                width: float = 360.0) -> str:
    """Open and/or closed Tangram of a closing result side by side."""
    parts = []
    if which in ("open", "both"):
        parts.append(configuration_svg(res, res.open, tiles, width, "open Tangram"))
    if which in ("closed", "both"):
        parts.append(configuration_svg(res, res.closed, tiles, width, f"closed Tangram (eta={res.closed.eta:g})"))
    if which not in ("open", "closed", "both"):
        raise ValueError("which must be 'open', 'closed' or 'both'")
    return "<div style='display:flex;gap:12px;align-items:center'>" + "".join(parts) + "</div>"
