"""Scaling of the design pipeline with the number of stitching lines (README table).

    python bench/scaling.py [--mesh builtin:saddle] [--pattern arrow] [--lines 100,400,1600,5000,20000]
"""

from __future__ import annotations

import argparse
import time
import warnings

import smocknb
from smocknb.mesh import builtin_mesh, load_mesh

ap = argparse.ArgumentParser()
ap.add_argument("--mesh", default="builtin:saddle")
ap.add_argument("--pattern", default="arrow")
ap.add_argument("--lines", default="100,400,1600,5000,20000")
ap.add_argument("--resolution", type=int, default=64, help="resolution of a built-in mesh")
args = ap.parse_args()
mesh = (builtin_mesh(args.mesh.split(":", 1)[1], resolution=args.resolution) if args.mesh.startswith("builtin:")
        else load_mesh(args.mesh))
print(f"mesh {mesh.name}: {len(mesh.V)} vertices, {len(mesh.F)} faces; pattern {args.pattern}")
print("| lines | vertices | closing | field | cut | open | optimize | outer its | E_shape | total |")
print("|---|---|---|---|---|---|---|---|---|---|")
for n in (int(x) for x in args.lines.split(",")):
    p = smocknb.Pipeline(mesh=mesh, pattern=args.pattern, field__lines=n)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    total = time.perf_counter() - t0
    t = p.timings
    print(f"| {p.cut.n_lines} | {len(p.open.X_open)} | {t['closing']:.2f} | {t['field']:.2f} | {t['cut']:.2f} | "
          f"{t['open']:.3f} | {t['optimize']:.2f} | {p.optimize.iterations} | {p.optimize.E_shape:.1e} | {total:.2f} |",
          flush=True)
