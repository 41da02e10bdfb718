"""The optimize stage with each factorization of its Gauss–Newton systems, side by side in one process.

    python bench/optimize_factor.py [--mesh builtin:saddle] [--pattern arrow] [--lines 3000] [--reps 3]

The pipeline runs once up to ``open``; then the optimize stage runs ``reps`` times with SuperLU and with
CHOLMOD (``cholespy``), alternating, so both see the same machine load. Printed per factorization: the
median, min and max CPU seconds of the stage, its outer iterations, E_shape, convergence and the loop's
factorizations and CG iterations (equal counts and E_shape mean equal steps).

    python bench/optimize_factor.py --cg [--hopeless 2 3 5]

runs the optimize stage of 36 design cases (the reference hemisphere with ARROW 241, TWISTED_SQUARE 281 and
BOX 246 lines, the reference pringle with LEAF 121, and ARROW, BOX, BRAID, HEART, LEAF, TWISTED_SQUARE,
DIAMOND and BRICK at 300 lines on the built-in saddle, bump, wavy and hyperboloid) with CG never given up
early (``ReusedFactorSolver(hopeless=0)``, the loop's steps then as before the rule) and records the residual
of every iteration of every CG run with the last factor. Printed per value of ``hopeless``: of the runs that
failed (no convergence within their cap, the system then factorized), how many the rule gives up early and
how many of their iterations it saves, and how many runs that converged it would have given up (0: the
loop's steps are bit for bit those without the rule); per case, its CG iterations with the last factor, those
of them in failed runs and those the default ``lsq.HOPELESS`` saves; then the same cases with the default:
their rounds and E_shape against the runs without the rule, and the CG iterations of both.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

import smocknb
from smocknb.geometry import lsq
from smocknb.mesh import builtin_mesh, load_mesh
from smocknb.stages.optimize import optimize_tangram

CG_CASES = ([("/tmp/shared/meshes/reference/hemisphere.obj", "arrow", 241),
             ("/tmp/shared/meshes/reference/hemisphere.obj", "twisted_square", 281),
             ("/tmp/shared/meshes/reference/hemisphere.obj", "box", 246),
             ("/tmp/shared/meshes/reference/pringle.obj", "leaf", 121)]
            + [(f"builtin:{s}", pat, 300) for s in ("saddle", "bump", "wavy", "hyperboloid")
               for pat in ("arrow", "box", "braid", "heart", "leaf", "twisted_square", "diamond", "brick")])


def cg_table(values: list[float]) -> None:
    """The ``--cg`` table (see the module's docstring)."""
    import numpy as np

    pcg = lsq._pcg
    rtol = lsq.ReusedFactorSolver().rtol
    runs: list[tuple[list[float], int, bool]] = []  # per CG run with the last factor: residuals, cap, converged
    case_of: list[str] = []  # and its case

    tol = rtol

    def traced(A, b, precond, rtol, maxiter, hopeless=0.0):  # type: ignore[no-untyped-def]
        if hopeless == 0.0 and rtol == tol:  # with the last factor (not a new one's first solve)
            bn = float(np.linalg.norm(b))
            hist: list[float] = []

            def pre(v):  # type: ignore[no-untyped-def]  # r_k / |b| at every preconditioning (k = 0 … it − 1)
                hist.append(float(np.linalg.norm(v)) / bn)
                return precond(v)

            x, it, ok = pcg(A, b, pre, rtol, maxiter, hopeless)
            runs.append((hist[:it], maxiter, ok))
            case_of.append(current[0])
            return x, it, ok
        return pcg(A, b, precond, rtol, maxiter, hopeless)

    lsq._pcg = traced  # type: ignore[assignment]
    init = lsq.ReusedFactorSolver.__init__
    hopeless = [0.0]
    solvers: list = []

    def with_hopeless(self, *a, **k):  # type: ignore[no-untyped-def]
        init(self, *a, **k)
        self.hopeless = hopeless[0]
        solvers.append(self)

    lsq.ReusedFactorSolver.__init__ = with_hopeless  # type: ignore[method-assign]
    results: dict[str, tuple[int, float, int, int, float]] = {}
    current = [""]
    for mesh_arg, pattern, lines in CG_CASES:
        if not mesh_arg.startswith("builtin:") and not Path(mesh_arg).is_file():
            print(f"skipped: {mesh_arg} not found")
            continue
        mesh = builtin_mesh(mesh_arg[8:]) if mesh_arg.startswith("builtin:") else load_mesh(mesh_arg)
        p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
        name = f"{Path(mesh_arg).stem if not mesh_arg.startswith('builtin:') else mesh_arg} {pattern} {lines}"
        current[0] = name
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="open")
            inputs = {k: getattr(p, k) for k in ("closing", "cut", "open", "field")}
            for h in (0.0, lsq.HOPELESS):
                hopeless[0] = h
                res = optimize_tangram(inputs, p.params("optimize"))
                s = solvers[-1]
                results[f"{name}|{h}"] = (res.iterations, res.E_shape, s.cg_iterations, s.factorizations,
                                          res.E_pleat)
    kept = runs  # the runs of the loops without the rule (the traced ones); iterations: len(hist)
    failed = [r for r in kept if not r[2]]
    print(f"{len(results) // 2} cases, {len(kept)} CG runs with the last factor, {len(failed)} failed, "
          f"{sum(len(r[0]) for r in failed)} of their iterations")
    print("| hopeless | failed runs given up early | their iterations saved | converged runs it would give up |")
    print("|---|---|---|---|")
    def given_up(hist: list[float], cap: int, v: float) -> int:
        """The iteration at which the rule with ``hopeless = v`` gives the run up (0: never)."""
        limit = [(v * rtol) ** (k / cap) for k in range(cap + 1)]
        return next((k for k in range(2, min(len(hist), cap)) if hist[k] > limit[k]), 0)

    for v in values:
        stops = [(given_up(h, cap, v), h, ok) for h, cap, ok in kept]
        caught = sum(1 for k, _, ok in stops if k and not ok)
        saved = sum(len(h) - k for k, h, ok in stops if k and not ok)
        false = sum(1 for k, _, ok in stops if k and ok)
        print(f"| {v:g} | {caught} of {len(failed)} | {saved} | {false} |")
    print(f"per case, CG iterations with the last factor (of them in failed runs; saved by hopeless = "
          f"{lsq.HOPELESS:g}):")
    per_case: dict[str, list[int]] = {}
    for (h, cap, ok), case in zip(kept, case_of, strict=True):
        c = per_case.setdefault(case, [0, 0, 0])
        k = given_up(h, cap, lsq.HOPELESS)
        c[0] += len(h)
        c[1] += 0 if ok else len(h)
        c[2] += len(h) - k if k and not ok else 0
    print("; ".join(f"{case} {c[0]} ({c[1]}; {c[2]})" for case, c in per_case.items()))
    same = sum(results[k][:2] == results[k.replace("|0.0", f"|{lsq.HOPELESS}")][:2]
               for k in results if k.endswith("|0.0"))
    cg = [sum(results[k][2] for k in results if k.endswith(f"|{h}")) for h in (0.0, lsq.HOPELESS)]
    fac = [sum(results[k][3] for k in results if k.endswith(f"|{h}")) for h in (0.0, lsq.HOPELESS)]
    print(f"with hopeless = {lsq.HOPELESS:g}: {same} of {len(results) // 2} cases in the same rounds to the same "
          f"E_shape (all digits); CG iterations {cg[1]} against {cg[0]}, factorizations {fac[1]} against {fac[0]}")
    for k in results:
        if k.endswith("|0.0"):
            a, b = results[k], results[k.replace("|0.0", f"|{lsq.HOPELESS}")]
            if a[:2] != b[:2]:
                print(f"  {k[:-4]}: rounds {a[0]} / {b[0]}, E_shape {a[1]:.4e} / {b[1]:.4e}, "
                      f"E_pleat {a[4]:.4g} / {b[4]:.4g}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mesh", default="builtin:saddle")
    ap.add_argument("--pattern", default="arrow")
    ap.add_argument("--lines", type=int, default=3000)
    ap.add_argument("--resolution", type=int, default=64, help="resolution of a built-in mesh")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--cg", action="store_true", help="the CG runs given up early on 36 design cases (docstring)")
    ap.add_argument("--hopeless", type=float, nargs="+", default=[2.0, 3.0, 5.0])
    args = ap.parse_args()
    if args.cg:
        cg_table(args.hopeless)
        return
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
