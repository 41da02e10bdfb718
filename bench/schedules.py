"""The pleat-weight schedules side by side on every closing translational pattern and the realistic surfaces.

    python bench/schedules.py [--schedules fast paper custom:0.8:100:0.25:0.5] [--lines 300] [--surfaces ...]
                              [--patterns ...] [--builtins]

For every surface of :mod:`smocknb.surfaces` (1,500 vertices) and pattern the pipeline runs once to ``open``;
then the optimize stage runs once per schedule in the same process. Printed per schedule: outer iterations,
E_shape, E_pleat, converged (C) or not (N) and the optimize stage's CPU seconds (``time.process_time``; on a
shared machine read them as relative); the column "braced" marks over-braced Tangrams (B: more rigid edges than
free motions, the test ``iterate_optimize`` makes) and stressed ones (S: more self-stresses per rigid edge than
``optimize.STRESSED_ABOVE``, which keep the schedule's decays as B does; the others take
``optimize.FREE_DECAY``), with the self-stresses per rigid edge (``optimize.stress_density``). The last lines
sum the rounds and count the converged runs, for all runs and for each mark apart, and give per pattern the
median and the worst ratio of each schedule's E_pleat to the first schedule's (runs where both converged).
A schedule ``custom:DECAY:MAX_OUTER:LATE_DECAY[:EARLY_DECAY[:QUICK_DECAY]]`` runs the 'custom' schedule with those
parameters (``custom:0.8:100:0.5`` is the 'fast' schedule before its early decay; ``custom:0.8:100:0.5:0.5:0.25``
is 'fast' without ``FREE_DECAY``: the same on B and S; ``custom:0.5:100:0.5:0.25:0.25`` is 'fast' on the other
Tangrams before its early ×1/64 and its aimed late decay). A surface ``builtin:NAME`` is a built-in one.
``--builtins`` adds the built-in surfaces (``builtin:saddle``, ``hemisphere``, ``hyperboloid``, ``bump``,
``wavy``) to the realistic ones. A schedule ``NAME-unaimed`` runs the named schedule without its aimed late decay
(``optimize.AIMED_DECAY`` emptied for that run, the stage called directly: the Pipeline's cache does not see a
module constant), so ``--schedules fast-unaimed fast`` compares 'fast' with and without it in one process;
``NAME-aim:FRACTION:CUT`` runs it with ``optimize.AIMED_DECAY[NAME] = (FRACTION, CUT)``; ``NAME-withfirst`` runs it
with the round at the initial pleat weight that ``optimize.FREE_START`` skips on the Tangrams of
``optimize.FREE_DECAY`` (``--schedules fast-withfirst fast``).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import smocknb
from smocknb.mesh import builtin_mesh
from smocknb.stages import optimize
from smocknb.stages.optimize import STRESSED_ABOVE, stress_density
from smocknb.stages.seamless_optimize import optimize_design
from smocknb.surfaces import SURFACES, realistic_surface

BUILTINS = ["saddle", "hemisphere", "hyperboloid", "bump", "wavy"]

SHAPING = ["arrow", "box", "braid", "brick", "diamond", "double_heart", "heart", "leaf", "leaf_reverse",
           "twisted_square"]


def schedule_params(spec: str) -> dict[str, object]:
    """The optimize parameters of a schedule name, or of
    ``custom:DECAY:MAX_OUTER:LATE_DECAY[:EARLY_DECAY[:QUICK_DECAY]]``."""
    if spec.endswith(("-unaimed", "-withfirst")) or "-aim:" in spec:
        return {"optimize__schedule": spec.split("-aim:")[0].removesuffix("-unaimed").removesuffix("-withfirst")}
    if not spec.startswith("custom:"):
        return {"optimize__schedule": spec}
    decay, max_outer, late, *rest = spec.split(":")[1:]
    return {"optimize__schedule": "custom", "optimize__decay": float(decay), "optimize__max_outer": int(max_outer),
            "optimize__late_decay": float(late), "optimize__early_decay": float(rest[0]) if rest else 0.0,
            "optimize__quick_decay": float(rest[1]) if len(rest) > 1 else 0.0}


def run_optimize(p: smocknb.Pipeline, spec: str) -> object:
    """The optimize result of ``p`` under the schedule ``spec`` (its parameters set already): the Pipeline's, or
    for ``NAME-unaimed`` (``NAME-aim:FRACTION:CUT``) the stage's own with ``optimize.AIMED_DECAY`` emptied (set)
    for the run, for ``NAME-withfirst`` with ``optimize.FREE_START[NAME]`` off."""
    if spec.endswith("-withfirst"):
        name = spec.removesuffix("-withfirst")
        was = optimize.FREE_START.get(name)
        optimize.FREE_START[name] = False
        try:
            inputs = {k: getattr(p, k) for k in ("closing", "field", "cut", "open")}
            return optimize_design(inputs, p.params("optimize"))
        finally:
            if was is None:
                optimize.FREE_START.pop(name)
            else:
                optimize.FREE_START[name] = was
    if not spec.endswith("-unaimed") and "-aim:" not in spec:
        p.run(until="optimize")
        return p.optimize
    saved = dict(optimize.AIMED_DECAY)
    optimize.AIMED_DECAY.clear()
    if "-aim:" in spec:
        name, aim = spec.split("-aim:")
        fraction, cut = aim.split(":")
        optimize.AIMED_DECAY[name] = (float(fraction), float(cut))
    try:
        inputs = {k: getattr(p, k) for k in ("closing", "field", "cut", "open")}
        return optimize_design(inputs, p.params("optimize"))
    finally:
        optimize.AIMED_DECAY.update(saved)


def over_braced(op: object) -> bool:
    """More rigid edges than free motions of the fabric: the test of ``iterate_optimize``."""
    return len(op.rigid_edges) > 2 * len(op.X_open) - 3  # type: ignore[attr-defined]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--schedules", nargs="+", default=["fast", "paper"])
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--surfaces", nargs="+", default=list(SURFACES))
    ap.add_argument("--patterns", nargs="+", default=SHAPING)
    ap.add_argument("--builtins", action="store_true", help="the built-in surfaces too")
    args = ap.parse_args()
    surfaces = list(args.surfaces) + ([f"builtin:{b}" for b in BUILTINS] if args.builtins else [])
    print("| surface | pattern | braced | "
          + " | ".join(f"{s}: rounds, E_shape, E_pleat, conv, CPU s" for s in args.schedules) + " |")
    print("|---|---|---|" + "---|" * len(args.schedules))
    groups = ("all", "B", "S", "-")
    rounds = {(g, s): 0 for g in groups for s in args.schedules}
    conv = {(g, s): 0 for g in groups for s in args.schedules}
    cpu = {(g, s): 0.0 for g in groups for s in args.schedules}
    runs = dict.fromkeys(groups, 0)
    ratios: dict[tuple[str, str], list[float]] = {}
    for surf in surfaces:
        mesh = builtin_mesh(surf[8:]) if surf.startswith("builtin:") else realistic_surface(surf, n_vertices=1500)
        for pat in args.patterns:
            p = smocknb.Pipeline(mesh=mesh, pattern=pat, field__lines=args.lines)
            cells = []
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p.run(until="open")
                braced = over_braced(p.open)
                density = stress_density(p.open.X_open, p.open.rigid_edges)
                mark = "B" if braced else "S" if density > STRESSED_ABOVE else "-"
                group = ("all", mark)
                first = None
                for sch in args.schedules:
                    p.set_params(**schedule_params(sch))
                    c0 = time.process_time()
                    r = run_optimize(p, sch)
                    t = time.process_time() - c0
                    for g in group:
                        rounds[g, sch] += r.iterations
                        conv[g, sch] += int(r.converged)
                        cpu[g, sch] += t
                    if first is None:
                        first = r
                    elif first.converged and r.converged and first.E_pleat > 0:
                        ratios.setdefault((pat, sch), []).append(r.E_pleat / first.E_pleat)
                    cells.append(f"{r.iterations}, {r.E_shape:.2e}, {r.E_pleat:.3g}, {'C' if r.converged else 'N'}, "
                                 f"{t:.2f}")
            for g in group:
                runs[g] += 1
            print(f"| {surf} | {pat} | {mark} {density:.3f} | " + " | ".join(cells) + " |", flush=True)
    for g in groups:
        for s in args.schedules:
            name = g if g == "all" else f"braced {g}"
            print(f"{name}: {s}: {conv[g, s]} of {runs[g]} converged, {rounds[g, s]} rounds, "
                  f"{cpu[g, s]:.1f} CPU s in all")
    for s in args.schedules[1:]:
        for pat in args.patterns:
            q = ratios.get((pat, s))
            if q:
                print(f"E_pleat {s} / {args.schedules[0]}, {pat}: median {statistics.median(q):.3f}, "
                      f"worst {max(q):.3f} ({len(q)} runs both converged)")


if __name__ == "__main__":
    main()
