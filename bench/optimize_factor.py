"""The optimize stage with each factorization of its Gauss–Newton systems, side by side in one process.

    python bench/optimize_factor.py [--mesh builtin:saddle] [--pattern arrow] [--lines 3000] [--reps 3]

The pipeline runs once up to ``open``; then the optimize stage runs ``reps`` times with SuperLU and with
CHOLMOD (``cholespy``), alternating, so both see the same machine load. Printed per factorization: the
median, min and max CPU seconds of the stage, its outer iterations, E_shape, convergence and the loop's
factorizations and CG iterations (equal counts and E_shape mean equal steps).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import smocknb
from smocknb.geometry import lsq
from smocknb.mesh import builtin_mesh, load_mesh
from smocknb.stages.optimize import optimize_tangram


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="builtin:saddle")
    ap.add_argument("--pattern", default="arrow")
    ap.add_argument("--lines", type=int, default=3000)
    ap.add_argument("--resolution", type=int, default=64, help="resolution of a built-in mesh")
    ap.add_argument("--reps", type=int, default=3)
    args = ap.parse_args()
    mesh = (builtin_mesh(args.mesh.split(":", 1)[1], resolution=args.resolution) if args.mesh.startswith("builtin:")
            else load_mesh(args.mesh))
    solvers: list = []
    method = ["auto"]
    init = lsq.ReusedFactorSolver.__init__

    def with_method(self, *a, **k):  # the optimize loop's solver, with the factorization under test
        init(self, *a, **k)
        self.method = method[0]
        solvers.append(self)

    lsq.ReusedFactorSolver.__init__ = with_method  # type: ignore[method-assign]
    p = smocknb.Pipeline(mesh=mesh, pattern=args.pattern, field__lines=args.lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="open")
    inputs = {k: getattr(p, k) for k in ("closing", "cut", "open", "field")}
    cpu: dict[str, list[float]] = {"superlu": [], "cholmod": []}
    info: dict[str, str] = {}
    for _ in range(args.reps):
        for m in cpu:
            method[0] = m
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c0 = time.process_time()
                res = optimize_tangram(inputs, p.params("optimize"))
                cpu[m].append(time.process_time() - c0)
            s = solvers[-1]
            info[m] = (f"{res.iterations} | {res.E_shape:.4e} | {res.converged} | {s.factorizations} / "
                       f"{s.cg_iterations}")
    print(f"{p.cut.n_lines} lines, {2 * len(p.open.X_open)} unknowns, {args.pattern} on {args.mesh}")
    print("| factorization | optimize CPU median (s) | min | max | outer its | E_shape | converged | "
          "factorizations / CG its |")
    print("|---|---|---|---|---|---|---|---|")
    for m, t in cpu.items():
        print(f"| {m} | {statistics.median(t):.2f} | {min(t):.2f} | {max(t):.2f} | {info[m]} |")


if __name__ == "__main__":
    main()
