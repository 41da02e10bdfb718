"""Regenerate the figures shown in the README: python docs/make_figures.py"""

import re
from pathlib import Path

import numpy as np

import smocknb
from smocknb.face_rule import face_patch, face_sector_of
from smocknb.local_rule import local_patch, sector_of
from smocknb.resch import resch_3, resch_4
from smocknb.svg import configuration_svg, finite_pattern_svg, unit_pattern_svg

out = Path(__file__).parent / "img"
out.mkdir(exist_ok=True)
for name in ("arrow", "braid"):
    p = smocknb.load_pattern(name)
    res = smocknb.close_tangram(p)
    (out / f"{name}_tiled.svg").write_text(finite_pattern_svg(p.tile(4, 3), width=320))
    (out / f"{name}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=320))
    (out / f"{name}_closed.svg").write_text(configuration_svg(res, res.fully_closed, tiles=(3, 3), width=320))

def closing_animation(res, etas=(1.0, 0.75, 0.5, 0.25, 0.0), seconds: float = 1.2, width: int = 260) -> str:
    """An animated SVG (SMIL, no script): the Tangram at each η in turn, open to closed, repeating."""
    frames = [configuration_svg(res, res.open if eta == 1.0 else res.fully_closed if eta == 0.0
                                else res.configuration(eta), tiles=(3, 3), width=width) for eta in etas]
    h = max(float(re.search(r'height="([0-9.]+)"', f).group(1)) for f in frames)
    n = len(frames)
    parts = []
    for i, f in enumerate(frames):
        vis = ";".join("visible" if j == i else "hidden" for j in range(n))
        inner = f.replace("<svg ", '<svg x="0" y="0" ', 1)
        parts.append(f'<g visibility="{"visible" if i == 0 else "hidden"}"><animate attributeName="visibility" '
                     f'values="{vis}" dur="{n * seconds:g}s" calcMode="discrete" repeatCount="indefinite"/>'
                     f"{inner}</g>")
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{h:.0f}" viewBox="0 0 {width} {h:.0f}">'
            "<title>closing, eta = " + ", ".join(f"{e:g}" for e in etas) + "</title>" + "".join(parts) + "</svg>\n")


# the RESCH family: unit cell on its grid, open and closed Tangram, and the closing at η = 3/4, 1/2, 1/4 (Fig. 6)
for name in ("resch_3", "resch_4", "resch_6"):
    p = smocknb.load_pattern(name)
    res = smocknb.close_tangram(p)
    (out / f"{name}_unit.svg").write_text(unit_pattern_svg(p, width=220))
    (out / f"{name}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=260))
    (out / f"{name}_half.svg").write_text(configuration_svg(res, res.configuration(0.5), tiles=(3, 3), width=260))
    for eta in (0.75, 0.25):
        (out / f"{name}_eta{int(eta * 100)}.svg").write_text(
            configuration_svg(res, res.configuration(eta), tiles=(3, 3), width=200))
    (out / f"{name}_closed.svg").write_text(configuration_svg(res, res.fully_closed, tiles=(4, 4), width=260))
    (out / f"{name}_closing.svg").write_text(closing_animation(res))
res = smocknb.close_tangram(resch_4(135.0))
(out / "resch_4_135_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=220))


def patch_svg(X: np.ndarray, faces, pleats, groups, width: int = 240) -> str:
    """Open patch around a singularity: underlay faces blue, pleat faces pink, sewn corners in one colour."""
    lo, hi = X.min(axis=0) - 0.3, X.max(axis=0) + 0.3
    s = width / float((hi - lo).max())
    h = int(np.ceil((hi - lo)[1] * s))

    def pts(f) -> str:
        return " ".join(f"{(x - lo[0]) * s:.2f},{(hi[1] - y) * s:.2f}" for x, y in X[f])

    body = [f'<polygon points="{pts(f)}" fill="#f6c6d0" stroke="#b05" stroke-width="0.8"/>' for f in pleats]
    body += [f'<polygon points="{pts(f)}" fill="#9cc3e6" stroke="#135" stroke-width="0.8"/>' for f in faces]
    palette = ["#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#bcbd22"]
    for gi, g in enumerate(groups):
        for v in g:
            x, y = X[v]
            body.append(f'<circle cx="{(x - lo[0]) * s:.2f}" cy="{(hi[1] - y) * s:.2f}" r="2.6" '
                        f'fill="{palette[gi % len(palette)]}"/>')
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{h}" '
            f'viewBox="0 0 {width} {h}">' + "".join(body) + "</svg>\n")


# the local rule (Fig. 12): open Tangram around a singular vertex (RESCH-3, RESCH-4) or face (RESCH-6)
for name, N in (("resch_3", 3), ("resch_4", 4)):
    sector = sector_of(smocknb.close_tangram(smocknb.load_pattern(name)), N)
    for m in (N - 1, N + 1):
        patch = local_patch(sector, m)
        (out / f"{name}_singular_{m}.svg").write_text(
            patch_svg(patch.X_open, patch.faces, [], [g for g in patch.groups if len(g) > 2], width=200))
sector6 = face_sector_of(smocknb.close_tangram(smocknb.load_pattern("resch_6")), 6)
for m in (5, 7):
    patch = face_patch(sector6, m)
    (out / f"resch_6_singular_{m}.svg").write_text(
        patch_svg(patch.X_open, patch.faces, patch.pleats, [g for g in patch.groups if len(g) > 2], width=220))
for angle in (90.0, 150.0):
    p = resch_3(angle)
    res = smocknb.close_tangram(p)
    (out / f"resch_3_{angle:g}_open.svg").write_text(configuration_svg(res, res.open, tiles=(3, 3), width=220))
