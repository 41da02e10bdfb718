"""Preview (ARAP) time at several fabric resolutions: setup, per iteration, total (README table).

    python bench/preview.py [--sizes 25000,50000,100000,200000] [--compare] [--phases]
    python bench/preview.py --cases [--runs 5] [--against DIR | --keep-freed] [--pairs 5]

The second table runs the ``preview`` stage itself (subdivisions, hints, metrics) on the same fabrics and
prints its quality measures: distance to the target and pleat height (relative to the bounding-box diagonal)
and the unit-free ARAP energy, once with the stage's default plain local/global steps (``acceleration`` 0)
and once Anderson-accelerated (5). ``--compare`` runs every size with the four factorizations of the
global step (SuperLU; CHOLMOD through ``cholespy``, in its own METIS nested-dissection order — "cholespy";
CHOLMOD called directly in the order METIS gives the coarse fabric grid — "cholmod", what 'auto' takes;
SuperLU in the geometric nested-dissection order of :mod:`smocknb.geometry.ordering`) in one process, so their
rows can be compared under the same machine load. The CPU columns (this process's CPU seconds) are the ones to
read on a loaded machine; "iterations CPU" includes the first iteration's conjugate gradients. "ARAP energy"
is the final energy divided by the rest mesh's Σ w|p_i − p_j|² (unit-free; equal rows mean equal results).
``--phases`` adds, per size, the CPU milliseconds of one ARAP iteration's parts at the final positions (local
step, right-hand side, solve of the global step, energy with one product with L and as the loop takes it after
a factorized step, ``Xᵀ L X`` from the solve's right-hand side; medians of 5) and of the first iteration's
conjugate gradients (the system that also holds the pleat hints), with their iterations from zero at the loop's
tolerance and at 1e-10; a whole iteration of the loop itself (six iterations less two, over four; medians of 3)
and what it spends besides the local step, the right-hand side, the solve and the loop's energy; and a table
of the factorization's parts (medians of 3): METIS ordering all the unknowns, METIS ordering the graph of the
coarse cells (quotient graph included), the order from METIS on the coarse fabric grid
(``subdivision_order_key``, what the stage uses), each with its factor's entries, CHOLMOD's symbolic and
numeric factorization in the last order, and the whole ``cholespy`` factorization (which orders by itself).
The first table and the phases number the fabric as the stage numbers it for its loop (free vertices first).
``--stage-defaults`` runs the second table with the stage's own iterations and tolerance (at most 12, stopping
when the energy changes by less than 1e-4: what a design run does) instead of ``--iterations`` with no
tolerance.
``--cases`` runs only the preview stage of the side-by-side cases of ``bench/reference_cases.py`` (the stages
before it once, the stage ``--runs`` times: its median CPU seconds, the median of the minor page faults of a
run — memory the process touches for the first time — and its quality measures); with ``--against DIR`` this
checkout's package and another's (e.g. an older commit unpacked by ``git archive``) in ``--pairs`` alternating
child processes (the machine's speed drifts within minutes), with the medians of both, the median of the
per-pair ratios this / other, and whether the quality measures are the same to the last bit. ``--keep-freed``
compares, the same way, this checkout in child processes whose allocator (glibc) takes large arrays from the
heap and never hands freed memory back to the system with this checkout as it is: what the page faults cost.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import smocknb
from smocknb.geometry.arap import ARAP, _CholmodFactor, subdivide
from smocknb.geometry.meshops import vertex_normals
from smocknb.geometry.ordering import subdivision_order_key
from smocknb.stages.preview import _loop_order, preview_smocking
from smocknb.whole import fabric_grid

ap = argparse.ArgumentParser()
ap.add_argument("--sizes", default="25000,50000,100000,200000")
ap.add_argument("--iterations", type=int, default=10)
ap.add_argument("--compare", action="store_true",
                help="run SuperLU, CHOLMOD and SuperLU in nested-dissection order side by side")
ap.add_argument("--phases", action="store_true", help="CPU time of one iteration's parts")
ap.add_argument("--stage-defaults", action="store_true",
                help="the stage table with the stage's own iterations and tolerance (what a design run does)")
ap.add_argument("--cases", action="store_true",
                help="only the preview stage on the side-by-side cases (bench/reference_cases.py), CPU medians")
ap.add_argument("--runs", type=int, default=5, help="with --cases: runs of the stage per case")
ap.add_argument("--against", metavar="DIR",
                help="with --cases: another checkout's package, timed in alternating child processes")
ap.add_argument("--pairs", type=int, default=5, help="with --against: child processes of each version")
ap.add_argument("--keep-freed", action="store_true",
                help="with --cases: this checkout with glibc's allocator told to keep freed memory (no page "
                "faults on reuse) against it as it is, in alternating child processes")
ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # a child of --against
ap.add_argument("--no-trim", action="store_true", help=argparse.SUPPRESS)  # a child of --keep-freed
args = ap.parse_args()
if (args.against or args.keep_freed) and not args.cases:
    ap.error("--against and --keep-freed compare the side-by-side cases: give --cases too")
if args.against and args.keep_freed:
    ap.error("--against and --keep-freed are two different comparisons: give one")
if args.no_trim:  # large arrays from the heap, and freed memory never handed back to the system (Linux, glibc)
    import ctypes

    _libc = ctypes.CDLL("libc.so.6")
    _libc.mallopt(-3, 1 << 30)  # M_MMAP_THRESHOLD
    _libc.mallopt(-1, 1 << 31 - 1)  # M_TRIM_THRESHOLD


def case_medians(runs: int) -> dict[str, dict[str, float]]:
    """Per side-by-side case: the preview stage's median CPU seconds over ``runs`` (the stages before it run
    once), and its last result's quality measures."""
    from reference_cases import CASES, REF

    from smocknb.mesh import load_mesh

    out = {}
    for mesh_name, pattern, lines, *_ in CASES:
        path = REF / f"{mesh_name}.obj"
        if not path.is_file():
            continue
        p = smocknb.Pipeline(mesh=load_mesh(str(path)), pattern=pattern, field__lines=lines)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            p.run(until="optimize")
            inputs = {k: getattr(p, k) for k in ("closing", "cut", "optimize", "open", "field")}
            cpu, faults = [], []
            for _ in range(runs):
                f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
                c0 = time.process_time()
                res = preview_smocking(inputs, p.params("preview"))
                cpu.append(time.process_time() - c0)
                faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
        m = res.metrics
        out[f"{mesh_name}, {pattern}"] = {"cpu": statistics.median(cpu), "vertices": m["vertices"],
                                          "faults": statistics.median(faults),
                                          **{k: m[k] for k in ("distance_mean", "distance_max", "pleat_height_mean",
                                                               "pleat_height_max", "arap_energy", "iterations")}}
    return out


def cases_table() -> None:
    """The side-by-side cases' preview: this checkout alone, or against another in alternating processes."""
    if args.json:
        print(json.dumps(case_medians(args.runs)))
        return
    if not args.against and not args.keep_freed:
        res = {"this": [case_medians(args.runs)], "other": []}
    else:
        here = Path(__file__).resolve().parent.parent
        other = Path(args.against).resolve() if args.against else here
        if not (other / "smocknb" / "__init__.py").is_file():
            ap.error(f"--against {other}: no smocknb package there (give a checkout's root folder)")
        res = {"this": [], "other": []}
        # --keep-freed: "this" is the child told to keep freed memory, "other" the same code as it is
        flag = ["--no-trim"] if args.keep_freed else []
        for _ in range(args.pairs):
            for key, root, extra in (("this", here, flag), ("other", other, [])):
                env = dict(os.environ, PYTHONPATH=str(root), OPENBLAS_NUM_THREADS="1")
                r = subprocess.run([sys.executable, __file__, "--cases", "--json", "--runs", str(args.runs), *extra],
                                   env=env, cwd=root, capture_output=True, text=True, check=False)
                if r.returncode != 0:
                    sys.exit(f"the {key} checkout's run failed: {r.stderr.strip().splitlines()[-1:]}")
                res[key].append(json.loads(next(x for x in r.stdout.splitlines() if x.startswith("{"))))
        print((f"this checkout against {other}" if args.against else "this checkout keeping freed memory "
               "against it as it is (other's)") + f": {args.pairs} pairs of processes in turn, {args.runs} runs "
              "of the stage each; CPU seconds, medians\n")
    cols = ["case", "vertices", "iterations", "preview CPU (s)"]
    if res["other"]:
        cols += ["other's", "ratio"]
    cols += ["page faults"] + (["other's"] if res["other"] else [])
    table(cols + ["distance mean", "distance max", "pleat height mean", "pleat height max", "ARAP energy"]
          + (["the same as other's"] if res["other"] else []), first=True)
    for case, last in res["this"][-1].items():
        a = [r[case]["cpu"] for r in res["this"]]
        row = f"| {case} | {last['vertices']} | {last['iterations']} | {statistics.median(a):.4f} | "
        quality = ("distance_mean", "distance_max", "pleat_height_mean", "pleat_height_max", "arap_energy")
        if res["other"]:
            b = [r[case]["cpu"] for r in res["other"]]
            ratio = statistics.median(x / y for x, y in zip(a, b, strict=True))
            row += f"{statistics.median(b):.4f} | {ratio:.2f} | "
        for side in ("this", "other") if res["other"] else ("this",):
            row += f"{statistics.median(r[case]['faults'] for r in res[side]):.0f} | "
        row += " | ".join(f"{last[k]:.4e}" for k in quality)
        if res["other"]:
            row += " | " + ("yes" if all(last[k] == res["other"][-1][case][k] for k in quality) else "no")
        print(row + " |", flush=True)
phases: list[str] = []


def table(columns: list[str], rows: Sequence[str] = (), first: bool = False) -> None:
    """Print a Markdown table: its header and the ``rows`` made so far (a table whose rows are printed as
    they are measured passes none); a blank line before it unless it is the ``first``."""
    print(("" if first else "\n") + "| " + " | ".join(columns) + " |")
    print("|" + "---|" * len(columns))
    if rows:
        print("\n".join(rows), flush=True)


def _ms(f, runs: int = 5) -> float:
    ts = []
    for _ in range(runs):
        c = time.process_time()
        f()
        ts.append(time.process_time() - c)
    return 1e3 * float(np.median(ts))


def iteration_phases(arap: ARAP, V: np.ndarray) -> str:
    """One table row: CPU ms of the parts of an ARAP iteration at positions ``V`` (merged ids as ``V``), of a
    whole iteration of the loop, and of what the loop does besides those parts."""
    X = np.zeros((arap.m, 3))
    X[arap.rep] = V
    free, fx, lu, Lfk = arap._system(False)
    free, fx = arap._split(free, fx)  # as the loop indexes them (slices when the free unknowns lead)
    local = _ms(lambda: arap._flat_local(X))
    tok = arap._flat_local(X)  # the token of the last local step stands for its rotations
    b = arap.rhs(tok)
    rhs = np.ascontiguousarray(b[free] - Lfk @ X[fx])
    free1, fx1, lu1, Lfk1 = arap._system(True)
    free1, fx1 = arap._split(free1, fx1)
    rhs1 = np.ascontiguousarray(b[free1] - Lfk1 @ X[fx1])
    G = lu.solve(rhs)

    def loop_energy() -> float:  # as the loop after a factorized step: Xᵀ L X from the solve's right-hand side
        quad = float(np.einsum("ia,ia->", G, b[free])) + float(np.einsum("ia,ia->", X[fx], arap._fixed_rows(fx) @ X))
        return arap.energy(X, tok, quad)

    parts = [local, _ms(lambda: arap.rhs(tok)), _ms(lambda: lu.solve(rhs)), _ms(lambda: arap.energy(X, tok)),
             _ms(loop_energy), _ms(lambda: lu1.solve(rhs1), 3)]
    its = [lu1.iterations]
    rtol, lu1.rtol = lu1.rtol, 1e-10  # the same system solved tightly, for comparison
    lu1.solve(rhs1)
    its.append(lu1.iterations)
    lu1.rtol = rtol
    # a whole iteration of the loop itself: six iterations less two (the first, with its conjugate
    # gradients, in both), over four
    whole = (_ms(lambda: arap._iterate(X.copy(), 6, 0.0, None), 3)
             - _ms(lambda: arap._iterate(X.copy(), 2, 0.0, None), 3)) / 4
    other = whole - (parts[0] + parts[1] + parts[2] + parts[4])
    return (f"| {len(V)} | " + " | ".join(f"{t:.1f}" for t in parts) + f" | {its[0]} ({rtol:.0e}) | {its[1]} | "
            f"{whole:.1f} | {other:.1f} |")

if args.cases:  # only the side-by-side cases
    cases_table()
    raise SystemExit(0)
methods = ("superlu", "cholespy", "cholmod", "nd") if args.compare else ("auto",)
factor_parts: list[str] = []


def factorization_parts(arap: ARAP, T0: np.ndarray, n0: int, cells: np.ndarray) -> str:
    """One table row: CPU seconds of the factorization's parts for the global step of ``arap``."""
    from smocknb.geometry.ordering import CholmodFactor, group_order, metis_order, subdivision_order_key

    free = arap._system(False)[0]
    A = arap.L[free][:, free].tocsr()
    g = cells[free]

    def med(f) -> float:
        return _ms(f, 3) / 1e3

    def key_order() -> np.ndarray:
        return np.argsort(subdivision_order_key(T0, n0, cells)[free], kind="stable")

    perm = key_order()
    F = CholmodFactor(A, perm)
    F_all = CholmodFactor(A, metis_order(A))
    F_q = CholmodFactor(A, group_order(A, g))
    return (f"| {arap.m} | {len(free)} | {med(lambda: metis_order(A)):.3f} | {F_all.L_nnz:,} | "
            f"{med(lambda: group_order(A, g)):.3f} | {F_q.L_nnz:,} | {med(key_order):.3f} | {F.L_nnz:,} | "
            f"{med(lambda: CholmodFactor(A, perm)):.3f} | {med(lambda: _CholmodFactor(A)):.3f} |")



def optimized(target: int) -> smocknb.Pipeline:
    """ARROW on the built-in saddle, optimized, with about ``target`` preview vertices at two subdivisions."""
    p = smocknb.Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=max(50, int(target / 16 / 3.2)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    return p

table(["vertices", "triangles", "factorization", "setup (s)", "factorization (s)", "per iteration (s)", "iterations",
       "total (s)", "setup CPU (s)", "factorization CPU (s)", "iterations CPU (s)", "total CPU (s)", "ARAP energy"],
      first=True)
for target in (int(s) for s in args.sizes.split(",")):
    p = optimized(target)
    for method in methods:
        t0, c0 = time.perf_counter(), time.process_time()
        fg = fabric_grid(p.closing.tangram, p.cut.tangram)
        rest0 = fg.positions(p.optimize.Y_open)
        Yc = np.asarray(p.cut.Y_closed)
        X0 = fg.positions(Yc[p.cut.tangram.vertex_line])
        pt = p.cut.tangram
        N0 = fg.positions(vertex_normals(Yc, pt.closed_triangles)[pt.vertex_line])
        T, rest, X, N, _lab, cells = subdivide(fg.triangles, rest0, X0, N0, levels=2, cells=True)
        nf = N[T].sum(axis=1)
        nf /= np.maximum(np.linalg.norm(nf, axis=1, keepdims=True), 1e-300)
        # the stage holds one pleat-side hint per pleat face in the first iteration and turns collapsed
        # triangles about the target's normals: do the same here
        hints = np.arange(fg.n_underlay, fg.n, 9)
        key = None if method == "cholespy" else subdivision_order_key(fg.triangles, len(rest0), cells)
        # numbered for the loop as the stage numbers its fabric (free vertices first; positions, phases and
        # factorization parts below in that numbering)
        order, tri, at, Tl = _loop_order(T, len(rest), fg.n_underlay, hints, key)
        arap = ARAP(rest[order], Tl, fixed=at[: fg.n_underlay], first_fixed=at[hints], normals=nf[tri],
                    order_key=None if key is None else key[order])
        arap.factor_method = "cholmod" if method == "cholespy" else method
        t1, c1 = time.perf_counter(), time.process_time()
        arap._system(False)
        t2, c2 = time.perf_counter(), time.process_time()
        V, rep = arap.solve(X[order], iterations=args.iterations, tol=0)
        t3, c3 = time.perf_counter(), time.process_time()
        name = {"_CholmodFactor": "CHOLMOD (cholespy)", "CholmodFactor": "CHOLMOD (coarse cells)",
                "PermutedFactor": "nested dissection"}.get(
            type(arap._system(False)[2]).__name__, "SuperLU")
        print(f"| {len(rest)} | {len(T)} | {name} | {t1 - t0:.2f} | {t2 - t1:.2f} | "
              f"{(t3 - t2) / rep.iterations:.3f} | {rep.iterations} | {t3 - t0:.2f} | {c1 - c0:.2f} | {c2 - c1:.2f} | "
              f"{c3 - c2:.2f} | {c3 - c0:.2f} | "
              f"{rep.energies[-1] / arap.energy_scale():.4e} |", flush=True)
        if args.phases and arap.flat:
            phases.append(iteration_phases(arap, V).replace("|", f"| {name} |", 1))
            if method in ("auto", "cholmod"):
                factor_parts.append(factorization_parts(arap, fg.triangles, len(rest0), cells[order]))

if phases:
    table(["factorization", "vertices", "local step CPU ms", "right-hand side CPU ms", "solve CPU ms",
           "energy CPU ms", "the loop's energy CPU ms", "first iteration's CG CPU ms",
           "its CG iterations from zero (tolerance)", "the same at 1e-10", "the loop's iteration CPU ms",
           "the loop besides local step, right-hand side, solve and its energy CPU ms"], phases)
if factor_parts:
    table(["vertices", "unknowns", "METIS order of all unknowns CPU s", "its L entries",
           "METIS order of the coarse cells CPU s", "its L entries",
           "order from the coarse grid (subdivision_order_key) CPU s", "its L entries",
           "CHOLMOD symbolic + numeric in that order CPU s", "cholespy (its own order) CPU s"], factor_parts)

# the preview stage itself at the same sizes: the result's quality measures beside its time, per factorization
table(["vertices", "factorization", "acceleration", "stage (s)", "stage CPU (s)", "iterations", "distance mean",
       "distance max", "pleat height mean", "ARAP energy"])
for target in (int(s) for s in args.sizes.split(",")):
    p = optimized(target)
    if not args.stage_defaults:
        p.set_params(preview__iterations=args.iterations, preview__tolerance=0.0)
    inputs = {k: getattr(p, k) for k in ("closing", "cut", "optimize", "open", "field")}
    default_acc = p.params("preview").acceleration
    for method in methods:
        if method == "cholespy":  # the stage always passes the coarse cells: drop them to order by cholespy
            continue
        for acc in (default_acc, 5):
            ARAP.factor_method = method
            p.set_params(preview__acceleration=acc)
            t0, c0 = time.perf_counter(), time.process_time()
            res = preview_smocking(inputs, p.params("preview"))
            t1, c1 = time.perf_counter(), time.process_time()
            m = res.metrics
            print(f"| {m['vertices']} | {method} | {acc} | {t1 - t0:.2f} | {c1 - c0:.2f} | {m['iterations']} | "
                  f"{m['distance_mean']:.4e} | {m['distance_max']:.4e} | {m['pleat_height_mean']:.4e} | "
                  f"{m['arap_energy']:.4e} |", flush=True)
        p.set_params(preview__acceleration=default_acc)
ARAP.factor_method = "auto"
