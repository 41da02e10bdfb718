"""The optimize stage alone, run again in one process: its rounds, and how many CG iterations it allows.

    python bench/optimize_rounds.py [--case saddle|sphere|pringle] [--lines N] [--max-cg 6 12 20 30]
                                    [--reps 2] [--history]

The pipeline runs once up to ``open``; then the optimize stage (with the seamless polish on the sphere and
the Pringle) runs ``reps`` times for every ``--max-cg`` (the CG iterations that
:class:`smocknb.geometry.lsq.ReusedFactorSolver` allows with the previous factor before it refactorizes;
the code's own is 6), alternating. Printed per run: optimize CPU seconds (``time.process_time``), outer
iterations, E_shape, convergence and the loop's factorizations / solves / CG iterations. ``--history``
prints E_shape, E_pleat and the pleat weight of every round of the first run (what each round achieves).

Cases: ``saddle`` — ARROW on ``builtin:saddle`` (resolution 64, 3,000 lines unless ``--lines``);
``sphere`` — RESCH-3 on the bumpy sphere of ``tests/closed_surfaces.py`` (411 lines); ``pringle`` — RESCH-3
on the built-in Pringle with one singularity (135 lines).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from smocknb.geometry import lsq  # noqa: E402
from smocknb.mesh import Mesh, builtin_mesh  # noqa: E402
from smocknb.pipeline import Pipeline  # noqa: E402
from smocknb.stages.seamless_optimize import optimize_design  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="saddle", choices=("saddle", "sphere", "pringle"))
    ap.add_argument("--lines", type=int, default=0)
    ap.add_argument("--max-cg", type=int, nargs="+", default=[6])
    ap.add_argument("--reps", type=int, default=1)
    ap.add_argument("--history", action="store_true")
    args = ap.parse_args()
    if args.case == "sphere":
        from closed_surfaces import sphere

        V, F = sphere(18, seed=1)
        p = Pipeline(mesh=Mesh(V, F, name="bumpy sphere"), pattern="resch_3", field__lines=args.lines or 411)
    elif args.case == "pringle":
        p = Pipeline(mesh=builtin_mesh("saddle", 24), pattern="resch_3", field__lines=args.lines or 135,
                     field__singularity=-1)
    else:
        p = Pipeline(mesh=builtin_mesh("saddle", resolution=64), pattern="arrow", field__lines=args.lines or 3000)
    solvers: list = []
    max_cg = [6]
    init = lsq.ReusedFactorSolver.__init__

    def counting_init(self, *a, **k):  # the optimize loop's solvers, with the CG allowance under test
        init(self, *a, **k)
        self.max_cg = max_cg[0]
        solvers.append(self)

    lsq.ReusedFactorSolver.__init__ = counting_init  # type: ignore[method-assign]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="open")
    inputs = {k: getattr(p, k) for k in ("closing", "cut", "open", "field")}
    print(f"{args.case}: {p.cut.n_lines} lines, {2 * len(p.open.X_open)} unknowns")
    print("| max CG | run | optimize CPU (s) | outer its | E_shape | converged | factorizations / solves / CG its |")
    print("|---|---|---|---|---|---|---|")
    first = True
    for rep in range(args.reps):
        for m in args.max_cg:
            max_cg[0] = m
            n0 = len(solvers)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c0 = time.process_time()
                res = optimize_design(inputs, p.params("optimize"))
                cpu = time.process_time() - c0
            s = solvers[n0:]
            print(f"| {m} | {rep + 1} | {cpu:.2f} | {res.iterations} | {res.E_shape:.4e} | {res.converged} | "
                  f"{sum(x.factorizations for x in s)} / {sum(x.solves for x in s)} / "
                  f"{sum(x.cg_iterations for x in s)} |", flush=True)
            if args.history and first:
                first = False
                for snap in res.history:
                    print(f"  round {snap.iteration}: E_shape {snap.E_shape:.3e}  E_pleat {snap.E_pleat:.3e}  "
                          f"w_pleat {snap.w_pleat:.2e}")


if __name__ == "__main__":
    main()
