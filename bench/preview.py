"""Preview (ARAP) time at several fabric resolutions: setup, per iteration, total (README table).

    python bench/preview.py [--sizes 25000,50000,100000,200000]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import smocknb
from smocknb.geometry.arap import ARAP, subdivide
from smocknb.whole import fabric_grid

ap = argparse.ArgumentParser()
ap.add_argument("--sizes", default="25000,50000,100000,200000")
ap.add_argument("--iterations", type=int, default=10)
args = ap.parse_args()
print("| vertices | triangles | setup (s) | factorization (s) | per iteration (s) | iterations | total (s) | "
      "total CPU (s) |")
print("|---|---|---|---|---|---|---|---|")
for target in (int(s) for s in args.sizes.split(",")):
    # choose the number of stitching lines so that two subdivisions give about `target` vertices
    lines = max(50, int(target / 16 / 3.2))
    p = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    t0, c0 = time.perf_counter(), time.process_time()
    fg = fabric_grid(p.closing.tangram, p.cut.tangram)
    rest0 = fg.positions(p.optimize.Y_open)
    Yc = np.asarray(p.cut.Y_closed)
    X0 = fg.positions(Yc[p.cut.tangram.vertex_line])
    T, rest, X = subdivide(fg.triangles, rest0, X0, levels=2)[:3]
    t1 = time.perf_counter()
    # the stage holds one pleat-side hint per pleat face in the first iteration: do the same here
    hints = np.arange(fg.n_underlay, fg.n, 9)
    arap = ARAP(rest, T, fixed=np.arange(fg.n_underlay), first_fixed=hints)
    arap._system(False)
    t2 = time.perf_counter()
    V, rep = arap.solve(X, iterations=args.iterations, tol=0)
    t3, c3 = time.perf_counter(), time.process_time()
    print(f"| {len(rest)} | {len(T)} | {t1 - t0:.2f} | {t2 - t1:.2f} | {(t3 - t2) / rep.iterations:.3f} | "
          f"{rep.iterations} | {t3 - t0:.2f} | {c3 - c0:.2f} |", flush=True)
