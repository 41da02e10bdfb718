"""The side-by-side cases of DESIGN.md §4: per-stage seconds (medians of 3) beside the authors' C++ code.

    python bench/reference_cases.py [--runs 3] [--until STAGE] [--warm]

Meshes are read from ``../shared/meshes/reference/`` next to the repository (skipped when absent). Each
run is a fresh Pipeline, preview included; "total" is the sum of the stages. By default nothing is kept
from one run to the next: the process's closed cells and disk parameterizations are forgotten before every
run (``smocknb.clear_caches``), so every stage computes afresh, as the C++ code does. ``--warm`` keeps them:
the first run fills them, and the medians are those of runs that find the closed cell and the field's
parameterization already made (another Pipeline on the same mesh and pattern). Every stage column shows
wall seconds and, in parentheses, CPU seconds of this process (on a shared machine the wall time also
counts the other processes' turns); "total CPU" is the whole run's.
The C++ figures and the goals (5x faster) are those of DESIGN.md §4, measured on the same kind of
2-core machine; absolute seconds move by about ±30 % with the load of the machine. ``--until STAGE`` runs
the stages up to that one only (for side-by-side runs of two versions of one stage: ``bench/side_by_side.py``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings
from pathlib import Path

import smocknb
from smocknb.mesh import load_mesh

REF = Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" / "reference"
# (mesh, pattern, lines, C++ optimize, C++ total, goal optimize, goal total)
CASES = [
    ("hemisphere", "arrow", 241, 0.47, 2.72, 0.09, 0.54),
    ("hemisphere", "box", 246, 3.13, 4.95, None, 0.99),
    ("pringle", "leaf", 121, 0.24, 1.16, 0.05, 0.23),
    ("hemisphere", "twisted_square", 281, 0.18, 1.67, 0.04, 0.33),
]
STAGES = ("closing", "field", "cut", "open", "optimize", "preview")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--until", choices=STAGES, default=STAGES[-1], help="last stage to run")
    ap.add_argument("--warm", action="store_true", help="keep the closed cells and parameterizations between runs")
    args = ap.parse_args()
    clear = getattr(smocknb, "clear_caches", lambda: None)  # (a version before the caches: nothing to clear)
    print("caches: " + ("kept between runs (--warm; the first run fills them)" if args.warm
                        else "cleared before every run") + "\n")
    stages = STAGES[: STAGES.index(args.until) + 1]
    full = stages == STAGES
    if full:
        print("| case | lines | " + " | ".join(stages) + " | optimize | total | total CPU | C++ optimize | C++ total | "
              "goal optimize | goal total | E_shape |")
        print("|---|---|" + "---|" * len(stages) + "---|---|---|---|---|---|---|---|")
    else:
        print("| case | " + " | ".join(stages) + " | total | total CPU |")
        print("|---|" + "---|" * len(stages) + "---|---|")
    for mesh_name, pattern, lines, cpp_opt, cpp_tot, goal_opt, goal_tot in CASES:
        path = REF / f"{mesh_name}.obj"
        if not path.is_file():
            print(f"| {mesh_name}, {pattern} | skipped: {path} not found |")
            continue
        mesh = load_mesh(str(path))
        per_stage: dict[str, list[float]] = {s: [] for s in stages}
        totals, cpus = [], []
        cpu_stage: dict[str, list[float]] = {s: [] for s in stages}
        if args.warm:
            smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines).run(until=args.until)
        for _ in range(args.runs):
            if not args.warm:
                clear()
            p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
            c_run = time.process_time()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                for s in stages:  # one stage at a time (each reuses the ones before): CPU seconds per stage
                    c0 = time.process_time()
                    p.run(until=s)
                    cpu_stage[s].append(time.process_time() - c0)
            cpus.append(time.process_time() - c_run)
            for s in stages:
                per_stage[s].append(p.timings[s])
            totals.append(sum(p.timings[s] for s in stages))
        med = {s: statistics.median(v) for s, v in per_stage.items()}
        tot = statistics.median(totals)
        g_opt = f"≤ {goal_opt}" if goal_opt is not None else "–"
        cmed = {s: statistics.median(v) for s, v in cpu_stage.items()}
        if not full:
            print(f"| {mesh_name}, {pattern} | " + " | ".join(f"{med[s]:.3f} ({cmed[s]:.3f})" for s in stages)
                  + f" | {tot:.2f} | {statistics.median(cpus):.2f} |", flush=True)
            continue
        print(f"| {mesh_name}, {pattern} | {p.cut.n_lines} | "
              + " | ".join(f"{med[s]:.3f} ({cmed[s]:.3f})" for s in stages)
              + f" | {med['optimize']:.3f} ({cpp_opt / max(med['optimize'], 1e-9):.1f}× C++) | {tot:.2f} "
              f"({cpp_tot / tot:.1f}× C++) | {statistics.median(cpus):.2f} | {cpp_opt} | {cpp_tot} | {g_opt} | "
              f"≤ {goal_tot} | {p.optimize.E_shape:.1e} |", flush=True)


if __name__ == "__main__":
    t_start = time.perf_counter()
    main()
    print(f"\nprocess: {time.perf_counter() - t_start:.1f} s wall after imports; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
