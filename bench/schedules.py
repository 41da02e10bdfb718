"""The pleat-weight schedules side by side on every closing translational pattern and the realistic surfaces.

    python bench/schedules.py [--schedules fast paper] [--lines 300] [--surfaces ...] [--patterns ...]

For every surface of :mod:`smocknb.surfaces` (1,500 vertices) and pattern the pipeline runs once to ``open``;
then the optimize stage runs once per schedule in the same process. Printed per schedule: outer iterations,
E_shape, E_pleat, converged (C) or not (N) and the optimize stage's CPU seconds (``time.process_time``; on a
shared machine read them as relative). The last lines sum the rounds and count the converged runs.
"""

from __future__ import annotations

import argparse
import time
import warnings

import smocknb
from smocknb.surfaces import SURFACES, realistic_surface

SHAPING = ["arrow", "box", "braid", "brick", "diamond", "double_heart", "heart", "leaf", "leaf_reverse",
           "twisted_square"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--schedules", nargs="+", default=["fast", "paper"])
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--surfaces", nargs="+", default=list(SURFACES))
    ap.add_argument("--patterns", nargs="+", default=SHAPING)
    args = ap.parse_args()
    print("| surface | pattern | " + " | ".join(f"{s}: rounds, E_shape, E_pleat, conv, CPU s" for s in args.schedules)
          + " |")
    print("|---|---|" + "---|" * len(args.schedules))
    rounds = {s: 0 for s in args.schedules}
    conv = {s: 0 for s in args.schedules}
    cpu = {s: 0.0 for s in args.schedules}
    runs = 0
    for surf in args.surfaces:
        mesh = realistic_surface(surf, n_vertices=1500)
        for pat in args.patterns:
            p = smocknb.Pipeline(mesh=mesh, pattern=pat, field__lines=args.lines)
            cells = []
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p.run(until="open")
                for sch in args.schedules:
                    p.set_params(optimize__schedule=sch)
                    c0 = time.process_time()
                    p.run(until="optimize")
                    t = time.process_time() - c0
                    r = p.optimize
                    rounds[sch] += r.iterations
                    conv[sch] += int(r.converged)
                    cpu[sch] += t
                    cells.append(f"{r.iterations}, {r.E_shape:.2e}, {r.E_pleat:.3g}, {'C' if r.converged else 'N'}, "
                                 f"{t:.2f}")
            runs += 1
            print(f"| {surf} | {pat} | " + " | ".join(cells) + " |", flush=True)
    for s in args.schedules:
        print(f"{s}: {conv[s]} of {runs} converged, {rounds[s]} rounds, {cpu[s]:.1f} CPU s in all")


if __name__ == "__main__":
    main()
