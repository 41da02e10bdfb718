"""Regenerate the seamless figures of the README and print their table: python docs/make_seamless_figures.py

Two designs as in the tutorial ``09_seamless_smocking``: RESCH-4 on a sphere (icosphere, one fabric piece
with its cones) and RESCH-3 on a Pringle with one singularity of index -1/3. For each: the fabric (pieces,
seams labelled on both sides, stitching lines) as SVG and the ARAP preview rendered as PNG (a small depth-buffered rasteriser).
The printed table (lines, cones, pieces, E_shape, the pattern.json check, the preview's distances) is what the
README quotes.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import trimesh

import smocknb
from smocknb.export import mm_per_unit, pattern_dict
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.notebook.seamless_views import seamless_fabric_svg
from smocknb.validity import check_seamless_pattern

OUT = Path(__file__).parent / "img"


def render_preview(V: np.ndarray, F: np.ndarray, path: Path, elev: float, azim: float, size: int = 420) -> None:
    """Flat-shaded render of a triangle mesh (V (n, 3), F (m, 3)) seen from (elev, azim) degrees, with a
    depth buffer (matplotlib's 3D polygons are sorted by mean depth only, which draws folded pleats wrongly)."""
    e, a = np.radians(elev), np.radians(azim)
    view = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])  # towards the viewer
    right = np.cross([0.0, 0.0, 1.0], view)
    right /= np.linalg.norm(right)
    up = np.cross(view, right)
    P = (V - (V.min(axis=0) + V.max(axis=0)) / 2.0) @ np.c_[right, up, view]
    s = 0.92 * size / float(np.ptp(P[:, :2], axis=0).max())
    xy = P[:, :2] * s + size / 2.0
    z = P[:, 2]
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    light = view + 0.4 * up - 0.3 * right
    light /= np.linalg.norm(light)
    shade = 0.3 + 0.7 * np.abs(n @ light)
    depth = np.full((size, size), -np.inf)
    img = np.ones((size, size, 3))
    colour = np.array([0.62, 0.74, 0.92])
    for t in range(len(F)):  # a figure script, not a hot path
        p = xy[F[t]]
        x0, y0 = np.floor(p.min(axis=0)).astype(int)
        x1, y1 = np.ceil(p.max(axis=0)).astype(int)
        x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, size - 1), min(y1, size - 1)
        if x1 < x0 or y1 < y0:
            continue
        X, Y = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        d = (p[1, 0] - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[2, 0] - p[0, 0]) * (p[1, 1] - p[0, 1])
        if abs(d) < 1e-12:
            continue
        w1 = ((X - p[0, 0]) * (p[2, 1] - p[0, 1]) - (p[2, 0] - p[0, 0]) * (Y - p[0, 1])) / d
        w2 = ((p[1, 0] - p[0, 0]) * (Y - p[0, 1]) - (X - p[0, 0]) * (p[1, 1] - p[0, 1])) / d
        w0 = 1.0 - w1 - w2
        inside = (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
        zz = w0 * z[F[t, 0]] + w1 * z[F[t, 1]] + w2 * z[F[t, 2]]
        sub = depth[y0:y1 + 1, x0:x1 + 1]
        front = inside & (zz > sub)
        sub[front] = zz[front]
        img[y0:y1 + 1, x0:x1 + 1][front] = shade[t] * colour
    plt.imsave(path, img[::-1])


def design(name: str, mesh: Mesh, pattern: str, lines: int, **params: object) -> tuple[smocknb.Pipeline, float]:
    pipe = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, **params)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="preview")
    return pipe, time.perf_counter() - t0


def main() -> None:
    OUT.mkdir(exist_ok=True)
    ball = trimesh.creation.icosphere(subdivisions=3)
    cases = [
        ("sphere", Mesh(np.asarray(ball.vertices), np.asarray(ball.faces), name="sphere"), "resch_4", 300,
         {}, (20.0, 35.0)),
        ("pringle", builtin_mesh("saddle", 16), "resch_3", 120, {"field__singularity": -1}, (35.0, -60.0)),
    ]
    print("| surface | pattern | lines | cones | pieces | E_shape | converged | pattern.json check | "
          "preview vertices | preview distance mean / max (of diagonal) | seconds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh, pattern, lines, params, view in cases:
        pipe, secs = design(name, mesh, pattern, lines, **params)
        target = pipe.target()
        data = pattern_dict(pipe, mm_per_unit(target.V, 200.0))
        check = check_seamless_pattern(data, target.V, target.F)
        (OUT / f"seamless_{name}_fabric.svg").write_text(seamless_fabric_svg(pipe, width=360.0))
        V, F = np.asarray(pipe.preview.V), np.asarray(pipe.preview.F)
        render_preview(V, F, OUT / f"seamless_{name}_preview.png", *view)
        m = pipe.preview.metrics
        dist = f"{m['distance_mean']:.4f} / {m['distance_max']:.4f}"
        print(f"| {name} | {pattern} | {pipe.cut.n_lines} | {len(data.get('singularities', []))} | "
              f"{len(set(data['fabric'].get('pieces', [0])))} | {pipe.optimize.E_shape:.2e} | "
              f"{pipe.optimize.converged} | {'ok' if check['ok'] else 'FAILED'} | {len(V)} | {dist} | {secs:.1f} |",
              flush=True)


if __name__ == "__main__":
    main()
