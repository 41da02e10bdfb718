"""Gauss–Newton steps per outer iteration of optimize: energies reached and time (optimize__max_inner).

    python bench/optimize_inner.py
"""

from __future__ import annotations

import time
import warnings

import smocknb

print("| surface | pattern | max_inner | E_shape | E_pleat | outer its | converged | optimize (s) |")
print("|---|---|---|---|---|---|---|---|")
for mesh, pat in [("builtin:saddle", "arrow"), ("builtin:saddle", "box"), ("builtin:hemisphere", "leaf")]:
    for mi in (1, 2, 4, 8):
        p = smocknb.Pipeline(mesh=mesh, pattern=pat, field__lines=400, optimize__max_inner=mi)
        p.run(until="open")
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="optimize")
        o = p.optimize
        print(f"| {mesh} | {pat} | {mi} | {o.E_shape:.2e} | {o.E_pleat:.3g} | {o.iterations} | {o.converged} | "
              f"{time.perf_counter() - t0:.2f} |", flush=True)
