"""The seamless cases of DESIGN.md §4, timed on the reference meshes: per stage, files, imports, whole command.

    python bench/seamless_speed.py [--runs 3] [--cases pringle sphere] [--meshes DIR] [--python PY]

Cases (the authors' figures in DESIGN.md §4): ``pringle`` — ``pringle.obj``, RESCH-3, 135 stitching lines
(C++ total 27.3 s, goal ≤ 2.7 s); ``sphere`` — ``sphere.obj``, RESCH-3, 411 lines (C++ 120.8 s, goal ≤ 12 s).
The meshes are read from ``--meshes`` (default ``../shared/meshes/reference`` beside the repository); a
missing mesh skips its case with a line saying so.

Each run has two parts, both in fresh processes of ``--python`` (default this interpreter):

1. **the whole command**, ``python -m smocknb design MESH --pattern resch_3 --lines N --out TMP``, timed from
   outside (wall clock, and the child's user + system CPU from ``os.wait4``): interpreter start-up, imports,
   every stage, every file written. Its ``pattern.json`` is then checked on its own against the mesh file by
   ``smocknb.validity.check_seamless_pattern`` (``ok`` or the checks that fail), and E_shape, lines and
   ``converged`` are read from its ``report.json``.
2. **the same design stage by stage** in a child process (this file with ``--child``): start-up and imports
   (CPU time of the process when the design begins, ``time.process_time``), then wall and CPU seconds of
   every stage (``Pipeline.run`` up to that stage), and of writing the files (``export.write_design``).

Bytecode: an installed package has its modules compiled to bytecode once; a process started with
``PYTHONDONTWRITEBYTECODE=1`` (as on some shared machines) compiles all of smocknb again on every command,
about 0.3–0.5 CPU s. The bench therefore runs every child without that variable and with
``PYTHONPYCACHEPREFIX`` in a temporary folder filled by compiling the package first (nothing is written into the
checkout); ``--no-bytecode-cache`` times the processes in the environment as it is.

Printed: one table row per case and part with the medians over ``--runs``, the C++ figure, the 10× goal and
the margin: the goal over the median whole-command wall time (above 1 the goal holds), and over its CPU time
(what the wall time of this one-threaded command comes to on an idle machine). On a shared machine wall
clock is inflated by other work far more than CPU time: read both columns, compare rows of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("closing", "field", "cut", "open", "optimize", "preview")
# name: (mesh file, lines, C++ total seconds, goal seconds) — DESIGN.md §4
CASES: dict[str, tuple[str, int, float, float]] = {
    "pringle": ("pringle.obj", 135, 27.3, 2.7),
    "sphere": ("sphere.obj", 411, 120.8, 12.0),
}


def child(mesh_path: str, lines: int, out: str) -> None:
    """Run one design stage by stage in this (fresh) process and print its timings as one JSON line."""
    c_start = time.process_time()
    from smocknb.export import write_design
    from smocknb.mesh import load_mesh
    from smocknb.pipeline import Pipeline

    c_imports = time.process_time()
    row: dict[str, Any] = {"startup_cpu": c_start, "imports_cpu": c_imports - c_start}
    mesh = load_mesh(mesh_path)
    pipe = Pipeline(mesh=mesh, pattern="resch_3", field__lines=lines)
    for s in STAGES:
        t0, c0 = time.perf_counter(), time.process_time()
        pipe.run(until=s)
        row[s] = (time.perf_counter() - t0, time.process_time() - c0)
    t0, c0 = time.perf_counter(), time.process_time()
    write_design(pipe, out, 200.0, force=True)
    row["files"] = (time.perf_counter() - t0, time.process_time() - c0)
    row["E_shape"] = float(pipe.optimize.E_shape)
    print(json.dumps(row))


def run_command(cmd: list[str], env: dict[str, str]) -> tuple[float, float, int]:
    """Run ``cmd`` and reap it with ``os.wait4`` (its own CPU time, not other children's)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                            cwd=tempfile.gettempdir())
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        print(f"    exit {proc.returncode}: {err.decode().strip()[-300:]}", flush=True)
    return time.perf_counter() - t0, usage.ru_utime + usage.ru_stime, proc.returncode


def check_folder(folder: Path, mesh_path: Path) -> dict[str, Any]:
    """The independent check of the command's pattern.json against the mesh file, and its report's figures."""
    from smocknb.mesh import load_mesh
    from smocknb.validity import check_seamless_pattern

    data = json.loads((folder / "pattern.json").read_text(encoding="utf-8"))
    report = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    mesh = load_mesh(str(mesh_path))
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    fails = [k for k in ("E_shape", "seams_ok", "surface_distance", "piece_overlap_fraction",
                         "faces_across_pieces", "stitch_crossings") if k in r]
    verdict = "ok" if r["ok"] else "fails (" + ", ".join(f"{k} {r[k]:.3g}" for k in fails) + ")"
    return {"lines": report["stitching_lines"], "E_shape": report["E_shape"], "converged": report["converged"],
            "check": verdict, "check_E_shape": r["E_shape"], "crossings": r["stitch_crossings"]
            + r["stitch_edge_crossings"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--meshes", default=str(ROOT.parent / "shared" / "meshes" / "reference"))
    ap.add_argument("--python", default=sys.executable, help="interpreter whose smocknb is timed")
    ap.add_argument("--no-bytecode-cache", action="store_true",
                    help="time the processes in the environment as it is (see the module's docstring)")
    ap.add_argument("--child", nargs=3, metavar=("MESH", "LINES", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]), args.child[2])
        return
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    ap_env = dict(os.environ, OPENBLAS_NUM_THREADS=os.environ.get("OPENBLAS_NUM_THREADS", "1"))
    cache = tempfile.TemporaryDirectory()
    if not args.no_bytecode_cache:
        ap_env.pop("PYTHONDONTWRITEBYTECODE", None)
        ap_env["PYTHONPYCACHEPREFIX"] = cache.name
        subprocess.run([args.python, "-c", "import compileall, os, smocknb; "
                        "compileall.compile_dir(os.path.dirname(smocknb.__file__), quiet=1)"],
                       env=ap_env, check=True, cwd=tempfile.gettempdir())
    env = ap_env
    print(f"interpreter {args.python}, {args.runs} run(s), load average {os.getloadavg()[0]:.1f} at the start, "
          f"bytecode {'as the environment has it' if args.no_bytecode_cache else 'cached'}")
    head = ("| case | part | lines | E_shape | pattern.json check | start-up + imports | "
            + " | ".join(STAGES) + " | files | total wall (s) | total CPU (s) | C++ (s) | goal (s) | "
              "margin (wall / CPU) |")
    print(head)
    print("|---" * (head.count("|") - 1) + "|")
    for name in args.cases:
        file, lines, cpp, goal = CASES[name]
        mesh_path = Path(args.meshes) / file
        if not mesh_path.is_file():
            print(f"| {name} | skipped: {mesh_path} not found |")
            continue
        whole: list[tuple[float, float]] = []
        parts: list[dict[str, Any]] = []
        res: dict[str, Any] = {}
        with tempfile.TemporaryDirectory() as tmp:
            for k in range(args.runs):
                out = Path(tmp) / f"cmd{k}"
                cmd = [args.python, "-m", "smocknb", "design", str(mesh_path), "--pattern", "resch_3",
                       "--lines", str(lines), "--out", str(out)]
                wall, cpu, status = run_command(cmd, env)
                if status == 0:
                    whole.append((wall, cpu))
                    res = check_folder(out, mesh_path)
                child_cmd = [args.python, str(Path(__file__).resolve()), "--child", str(mesh_path), str(lines),
                             str(Path(tmp) / f"child{k}")]
                proc = subprocess.run(child_cmd, capture_output=True, env=env, cwd=tempfile.gettempdir())
                if proc.returncode == 0:
                    parts.append(json.loads(proc.stdout.decode().strip().splitlines()[-1]))
                else:
                    print(f"    stage run failed: {proc.stderr.decode().strip()[-300:]}", flush=True)
        if not whole or not parts:
            print(f"| {name} | failed: {' '.join(shlex.quote(c) for c in cmd)} |", flush=True)
            continue
        med = statistics.median
        w, c = med(x[0] for x in whole), med(x[1] for x in whole)
        print(f"| {name} | whole command | {res['lines']} | {res['E_shape']:.2e} | {res['check']} | | "
              + " | ".join("" for _ in STAGES) + f" | | {w:.2f} | {c:.2f} | {cpp:.1f} | {goal:.1f} | "
              f"{goal / w:.2f}× / {goal / c:.2f}× |")
        sw = {s: med(p[s][0] for p in parts) for s in (*STAGES, "files")}
        sc = {s: med(p[s][1] for p in parts) for s in (*STAGES, "files")}
        imp = med(p["startup_cpu"] + p["imports_cpu"] for p in parts)
        tw = sum(sw.values())
        tc = sum(sc.values()) + imp
        print(f"| {name} | stages: wall / CPU (s) | | {med(p['E_shape'] for p in parts):.2e} | | – / {imp:.2f} | "
              + " | ".join(f"{sw[s]:.2f} / {sc[s]:.2f}" for s in (*STAGES, "files"))
              + f" | {tw:.2f} (without imports) | {tc:.2f} | | | |", flush=True)
        print("    whole command runs (wall/CPU): " + ", ".join(f"{a:.2f}/{b:.2f}" for a, b in whole)
              + f"; crossings in pattern.json {res['crossings']}, converged {res['converged']}", flush=True)


if __name__ == "__main__":
    main()
