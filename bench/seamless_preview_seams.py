"""Is the seamless preview as smooth along its seams as away from them?

    python bench/seamless_preview_seams.py [--cases sphere pringle torus] [--subdivisions 2]

Designs (procedural surfaces): RESCH-4 on an icosphere at 300 lines (the README's figure), RESCH-3 on the
built-in Pringle with one singularity of index −1/3 at 135 lines, RESCH-4 on the wavy torus of
``tests/closed_surfaces.py`` at 250 lines. For each, the preview's seam metrics
(:func:`smocknb.seamless.preview.seam_band`): the 90th percentile of the triangles' distortion
(``max |log σ|`` of the map from the flat fabric to the preview) within half a lattice spacing of a seam and
farther than two spacings from every seam, the median height of the centres of the pleats cut by a seam and
of the whole ones (in lattice spacings, from the surface), the share of pleats on the side asked (front),
and the preview's distance to the target (mean / max, of the bounding-box diagonal). A preview that is
smooth across its seams has the two distortions and the two heights alike and all its pleats on one side.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_surfaces import torus  # noqa: E402

from smocknb.mesh import Mesh, builtin_mesh  # noqa: E402
from smocknb.pipeline import Pipeline  # noqa: E402


def cases(which: list[str]):
    if "sphere" in which:
        ball = trimesh.creation.icosphere(subdivisions=3)
        yield "icosphere", Mesh(np.asarray(ball.vertices), np.asarray(ball.faces), name="sphere"), "resch_4", 300, {}
    if "pringle" in which:
        yield "Pringle, one singularity", builtin_mesh("saddle", 24), "resch_3", 135, {"field__singularity": -1}
    if "torus" in which:
        V, F = torus(48, 20, seed=2)
        yield "torus", Mesh(V, F, name="torus"), "resch_4", 250, {}


def main() -> None:
    ap = argparse.ArgumentParser()
    names = ["sphere", "pringle", "torus"]
    ap.add_argument("--cases", nargs="+", default=names, choices=names)
    ap.add_argument("--subdivisions", type=int, default=2)
    args = ap.parse_args()
    print("| surface | pattern | lines | converged | preview (s) | distortion p90: seam band / away | "
          "pleat height (spacings): cut by a seam / whole | pleats on the side asked | "
          "distance to target mean / max (of diag) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, mesh, pat, lines, kw in cases(args.cases):
        p = Pipeline(mesh=mesh, pattern=pat, field__lines=lines, preview__subdivisions=args.subdivisions, **kw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run("optimize")
            t0 = time.process_time()
            p.run("preview")
        m = p.preview.metrics
        print(f"| {name} | {pat} | {p.cut.n_lines} | {p.optimize.converged} | {time.process_time() - t0:.2f} | "
              f"{m['distortion_seam']:.3f} / {m['distortion_away']:.3f} | "
              f"{m['pleat_height_seam']:.3f} / {m['pleat_height_away']:.3f} | {m['pleats_on_side']:.1%} | "
              f"{m['distance_mean']:.4f} / {m['distance_max']:.4f} |", flush=True)


if __name__ == "__main__":
    main()
