"""Scaling of the design pipeline with the number of stitching lines (README table).

    python bench/scaling.py [--mesh builtin:saddle] [--pattern arrow] [--lines 300,1000,3000,20000]
    python bench/scaling.py --profile 3000     # cProfile (CPU time) of the optimize stage at one line count
    python bench/scaling.py --factor 3000      # SuperLU, CHOLMOD, nested dissection (double, single): its first system
    python bench/scaling.py --lines 20000 --nd-double   # the loop with double-precision nested-dissection factors

Each line count runs in a fresh process (so that its peak memory is its own). Printed per run: stitching
lines, unknowns of the optimization (2 per fabric vertex), outer iterations, E_shape, the optimize loop's
factorizations / solves / CG iterations, its orderings (nested dissection or banded: how many, CPU seconds),
seconds per stage (wall clock) and the optimize stage's CPU seconds
(less sensitive to other work on the machine), and the process's peak resident memory.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
import warnings


def one(mesh_name: str, pattern: str, lines: int, resolution: int, profile: bool = False, method: str = "auto"
        ) -> dict:
    import smocknb
    from smocknb.geometry import lsq
    from smocknb.mesh import builtin_mesh, load_mesh

    mesh = (builtin_mesh(mesh_name.split(":", 1)[1], resolution=resolution) if mesh_name.startswith("builtin:")
            else load_mesh(mesh_name))
    solvers: list = []
    init = lsq.ReusedFactorSolver.__init__

    def counting_init(self, *a, **k):  # count the optimize loop's linear-algebra work
        init(self, *a, **k)
        self.method = method
        solvers.append(self)

    lsq.ReusedFactorSolver.__init__ = counting_init  # type: ignore[method-assign]
    p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="open")
        c0 = time.process_time()
        if profile:
            import cProfile
            import pstats

            prof = cProfile.Profile(time.process_time)
            prof.enable()
        p.run(until="optimize")
        cpu = time.process_time() - c0
        if profile:
            prof.disable()
            pstats.Stats(prof, stream=sys.stderr).sort_stats("cumulative").print_stats(30)
    s = solvers[-1]
    return {"lines": p.cut.n_lines, "unknowns": 2 * len(p.open.X_open), "its": p.optimize.iterations,
            "E_shape": p.optimize.E_shape, "converged": p.optimize.converged, "fact": s.factorizations,
            "solves": getattr(s, "solves", -1), "cg": s.cg_iterations, "t": p.timings, "cpu": cpu,
            "orderings": sum(getattr(x, "orderings", 0) for x in solvers),
            "order_s": sum(getattr(x, "order_s", 0.0) for x in solvers),
            "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def factor_compare(mesh_name: str, pattern: str, lines: int, resolution: int, reps: int = 3) -> None:
    """CPU seconds of the ordering, one factorization and one solve of the optimize loop's first damped
    system, the entries of the lower factor, for SuperLU (symmetric mode, MMD), CHOLMOD (``cholespy``, its
    METIS nested dissection) and SuperLU in the geometric nested-dissection order of the fabric points
    (``nd``), medians of ``reps`` in this process."""
    import statistics

    import numpy as np
    import scipy.sparse as sp

    import smocknb
    from smocknb.geometry import lsq
    from smocknb.mesh import builtin_mesh, load_mesh
    from smocknb.stages import optimize as opt

    mesh = (builtin_mesh(mesh_name.split(":", 1)[1], resolution=resolution) if mesh_name.startswith("builtin:")
            else load_mesh(mesh_name))
    saved: list = []
    factor = lsq.ReusedFactorSolver._factor

    def keep_first(self, A, columns=None):  # the first system of the loop (its first solve factorizes it)
        if not saved:
            saved.append((sp.csc_matrix(A).copy(), np.random.default_rng(0).normal(size=A.shape[0]), columns,
                          self.points))
        return factor(self, A, columns)

    lsq.ReusedFactorSolver._factor = keep_first  # type: ignore[method-assign]
    opt.SCHEDULES["fast"] = (0.8, 1, 0.5)  # one outer iteration is enough to see the system
    p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    lsq.ReusedFactorSolver._factor = factor  # type: ignore[method-assign]
    A, b, columns, points = saved[0]
    print(f"{p.cut.n_lines} lines: {A.shape[0]} unknowns, {A.nnz} nonzeros")
    print("| factorization | ordering CPU (s) | factor CPU (s) | L nonzeros | solve CPU (s) | relative residual |")
    print("|---|---|---|---|---|---|")
    for method in ("superlu", "cholmod", "nd", "nd, single"):
        to, tf, ts = [], [], []
        for _ in range(reps):
            s = lsq.ReusedFactorSolver(method=method.split(",")[0], points=points, single=method.endswith("single"))
            c0 = time.process_time()
            F = s._factor(A, columns)
            c1 = time.process_time()
            for _ in range(5):
                x = F.solve(b)
            to.append(s.order_s)
            tf.append(c1 - c0 - s.order_s)
            ts.append((time.process_time() - c1) / 5)
        res = float(np.linalg.norm(A @ x - b) / np.linalg.norm(b))
        lnz = F.L_nnz if hasattr(F, "L_nnz") else (F.L.nnz if hasattr(F, "L") else "–")
        print(f"| {method} | {statistics.median(to):.3f} | {statistics.median(tf):.3f} | {lnz} | "
              f"{statistics.median(ts):.4f} | {res:.1e} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="builtin:saddle")
    ap.add_argument("--pattern", default="arrow")
    ap.add_argument("--lines", default="300,1000,3000,20000")
    ap.add_argument("--resolution", type=int, default=64, help="resolution of a built-in mesh")
    ap.add_argument("--one", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--profile", type=int, default=None, help="profile the optimize stage at this many lines")
    ap.add_argument("--factor", type=int, default=None, help="compare the factorizations at this many lines")
    ap.add_argument("--method", default="auto", help="the optimize loop's factorization (auto, cholmod, superlu, nd)")
    ap.add_argument("--nd-double", action="store_true",
                    help="nested-dissection factors in double precision (default: single, lsq.ND_SINGLE)")
    args = ap.parse_args()
    if args.nd_double:
        from smocknb.geometry import lsq

        lsq.ND_SINGLE = False
    if args.factor:
        factor_compare(args.mesh, args.pattern, args.factor, args.resolution)
        return
    if args.profile:
        print(json.dumps(one(args.mesh, args.pattern, args.profile, args.resolution, profile=True)))
        return
    if args.one:
        print(json.dumps(one(args.mesh, args.pattern, args.one, args.resolution, method=args.method)))
        return
    print(f"mesh {args.mesh} (resolution {args.resolution}); pattern {args.pattern}; factorization {args.method}")
    print("| lines | unknowns | outer its | E_shape | converged | factorizations / solves / CG its | orderings, CPU s "
          "| closing | field | cut | open | optimize (s) | optimize CPU (s) | peak memory (MB) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in (int(x) for x in args.lines.split(",")):
        out = subprocess.run([sys.executable, __file__, "--mesh", args.mesh, "--pattern", args.pattern,
                              "--resolution", str(args.resolution), "--one", str(n), "--method", args.method]
                             + (["--nd-double"] if args.nd_double else []),
                             capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        t = r["t"]
        print(f"| {r['lines']} | {r['unknowns']} | {r['its']} | {r['E_shape']:.1e} | {r['converged']} | "
              f"{r['fact']} / {r['solves']} / {r['cg']} | {r['orderings']}, {r['order_s']:.3f} | "
              f"{t['closing']:.2f} | {t['field']:.2f} | {t['cut']:.2f} | "
              f"{t['open']:.3f} | {t['optimize']:.2f} | {r['cpu']:.2f} | {r['rss_mb']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
