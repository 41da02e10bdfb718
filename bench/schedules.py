"""The pleat-weight schedules side by side on every closing translational pattern and the realistic surfaces.

    python bench/schedules.py [--schedules fast paper custom:0.8:100:0.25:0.5] [--lines 300] [--surfaces ...]
                              [--patterns ...] [--builtins]

For every surface of :mod:`smocknb.surfaces` (1,500 vertices) and pattern the pipeline runs once to ``open``;
then the optimize stage runs once per schedule in the same process. Printed per schedule: outer iterations,
E_shape, E_pleat, converged (C) or not (N) and the optimize stage's CPU seconds (``time.process_time``; on a
shared machine read them as relative). The last lines sum the rounds and count the converged runs.
A schedule ``custom:DECAY:MAX_OUTER:LATE_DECAY[:EARLY_DECAY]`` runs the 'custom' schedule with those parameters
(``custom:0.8:100:0.5`` is the 'fast' schedule before its early decay). A surface ``builtin:NAME`` is a built-in one.
``--builtins`` adds the built-in surfaces (``builtin:saddle``, ``hemisphere``, ``hyperboloid``, ``bump``,
``wavy``) to the realistic ones.
"""

from __future__ import annotations

import argparse
import time
import warnings

import smocknb
from smocknb.mesh import builtin_mesh
from smocknb.surfaces import SURFACES, realistic_surface

BUILTINS = ["saddle", "hemisphere", "hyperboloid", "bump", "wavy"]

SHAPING = ["arrow", "box", "braid", "brick", "diamond", "double_heart", "heart", "leaf", "leaf_reverse",
           "twisted_square"]


def schedule_params(spec: str) -> dict[str, object]:
    """The optimize parameters of a schedule name, or of ``custom:DECAY:MAX_OUTER:LATE_DECAY[:EARLY_DECAY]``."""
    if not spec.startswith("custom:"):
        return {"optimize__schedule": spec}
    decay, max_outer, late, *early = spec.split(":")[1:]
    return {"optimize__schedule": "custom", "optimize__decay": float(decay), "optimize__max_outer": int(max_outer),
            "optimize__late_decay": float(late), "optimize__early_decay": float(early[0]) if early else 0.0}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--schedules", nargs="+", default=["fast", "paper"])
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--surfaces", nargs="+", default=list(SURFACES))
    ap.add_argument("--patterns", nargs="+", default=SHAPING)
    ap.add_argument("--builtins", action="store_true", help="the built-in surfaces too")
    args = ap.parse_args()
    surfaces = list(args.surfaces) + ([f"builtin:{b}" for b in BUILTINS] if args.builtins else [])
    print("| surface | pattern | " + " | ".join(f"{s}: rounds, E_shape, E_pleat, conv, CPU s" for s in args.schedules)
          + " |")
    print("|---|---|" + "---|" * len(args.schedules))
    rounds = {s: 0 for s in args.schedules}
    conv = {s: 0 for s in args.schedules}
    cpu = {s: 0.0 for s in args.schedules}
    runs = 0
    for surf in surfaces:
        mesh = builtin_mesh(surf[8:]) if surf.startswith("builtin:") else realistic_surface(surf, n_vertices=1500)
        for pat in args.patterns:
            p = smocknb.Pipeline(mesh=mesh, pattern=pat, field__lines=args.lines)
            cells = []
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p.run(until="open")
                for sch in args.schedules:
                    p.set_params(**schedule_params(sch))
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
