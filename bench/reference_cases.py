"""The side-by-side cases of DESIGN.md §4: per-stage seconds (medians of 3) beside the authors' C++ code.

    python bench/reference_cases.py [--runs 3] [--until STAGE] [--warm]
    python bench/reference_cases.py --against DIR [--pairs 5] [--runs 3]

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

``--against DIR`` times this checkout's package and another checkout's (``DIR``, e.g. an older commit unpacked
by ``git archive``) in turn: ``--pairs`` times a child process of each, alternating, each child running the
four cases ``--runs`` times afresh. This machine's speed drifts by up to 1.6× within minutes, so a figure
from one process says little and two versions are compared only in such pairs. It prints, per case, the
medians over the pairs of both versions' optimize and total CPU seconds (each child's own medians), the
median of the per-pair ratios this / other, and the goals; the E_shape column is this checkout's.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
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
    ap.add_argument("--against", metavar="DIR", help="another checkout, timed in turn with this one (see above)")
    ap.add_argument("--pairs", type=int, default=5, help="with --against: child processes of each version")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # a child of --against
    args = ap.parse_args()
    if args.against:
        if not (Path(args.against) / "smocknb" / "__init__.py").is_file():
            ap.error(f"--against {args.against}: no smocknb package there (give a checkout's root folder)")
        return against(Path(args.against).resolve(), args.pairs, args.runs)
    if args.json:
        return print(json.dumps(cpu_medians(args.runs)))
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


def cpu_medians(runs: int) -> dict[str, dict[str, float]]:
    """Per case: median CPU seconds of the optimize stage and of a whole run afresh, and the last E_shape."""
    out = {}
    for mesh_name, pattern, lines, *_ in CASES:
        path = REF / f"{mesh_name}.obj"
        if not path.is_file():
            continue
        mesh = load_mesh(str(path))
        opt, tot = [], []
        for _ in range(runs):
            getattr(smocknb, "clear_caches", lambda: None)()
            p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                c0 = time.process_time()
                p.run(until="open")
                c1 = time.process_time()
                p.run(until="optimize")
                c2 = time.process_time()
                p.run(until="preview")
                c3 = time.process_time()
            opt.append(c2 - c1)
            tot.append(c3 - c0)
        out[f"{mesh_name}, {pattern}"] = {"optimize": statistics.median(opt), "total": statistics.median(tot),
                                          "E_shape": float(p.optimize.E_shape)}
    return out


def against(other: Path, pairs: int, runs: int) -> None:
    """Children of this checkout and of ``other`` in turn; medians and paired ratios (see the docstring)."""
    here = Path(__file__).resolve().parent.parent
    res: dict[str, list[dict[str, dict[str, float]]]] = {"this": [], "other": []}
    for _ in range(pairs):
        for key, root in (("this", here), ("other", other)):
            env = dict(os.environ, PYTHONPATH=str(root), OPENBLAS_NUM_THREADS="1")
            r = subprocess.run([sys.executable, __file__, "--json", "--runs", str(runs)], env=env, cwd=root,
                               capture_output=True, text=True, check=False)
            if r.returncode != 0:
                sys.exit(f"the {key} checkout's run failed: {r.stderr.strip().splitlines()[-1:]}")
            res[key].append(json.loads(next(x for x in r.stdout.splitlines() if x.startswith("{"))))
    print(f"this checkout against {other}: {pairs} pairs of processes in turn, {runs} runs each; CPU seconds\n")
    print("| case | optimize | other's | ratio | total | other's | ratio | goal optimize | goal total | E_shape |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for mesh_name, pattern, _, _, _, goal_opt, goal_tot in CASES:
        case = f"{mesh_name}, {pattern}"
        if case not in res["this"][0]:
            continue
        cols = []
        for part in ("optimize", "total"):
            a = [r[case][part] for r in res["this"]]
            b = [r[case][part] for r in res["other"]]
            ratio = statistics.median(x / y for x, y in zip(a, b, strict=True))
            cols.append(f"{statistics.median(a):.3f} | {statistics.median(b):.3f} | {ratio:.2f}")
        g_opt = f"≤ {goal_opt}" if goal_opt is not None else "–"
        print(f"| {case} | {cols[0]} | {cols[1]} | {g_opt} | ≤ {goal_tot} | {res['this'][-1][case]['E_shape']:.1e} |")


if __name__ == "__main__":
    t_start = time.perf_counter()
    main()
    print(f"\nprocess: {time.perf_counter() - t_start:.1f} s wall after imports; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
