"""What a design costs beyond its six stage functions: start-up, mesh loading and the Pipeline's own work.

    python bench/startup.py [--runs 3] [--case hemisphere:arrow:241]

Prints CPU milliseconds (medians of ``--runs``; this process and its children only, so the figures hold on a
shared machine better than wall seconds do):

- **imports**: a fresh ``python`` importing ``smocknb`` alone, then what ``smocknb design`` needs
  (``Pipeline``, every stage, the writers), with Python's bytecode cache on (``PYTHONDONTWRITEBYTECODE``
  unset: the first import writes ``__pycache__``, as an installed package has it);
- **load_mesh**: reading, cleaning and validating a reference mesh of DESIGN.md §4 (from
  ``../shared/meshes/reference/``), and the topology check ``Pipeline.run`` makes before the closing on a mesh
  loaded afresh (its edges and boundary loops are cached on the mesh afterwards);
- **Pipeline overhead**: one ``run(until=STAGE)`` per stage as ``bench/reference_cases.py`` runs them, the CPU
  of the calls minus the CPU inside the stage functions (parameter validation, content fingerprints, the cache,
  result bookkeeping), and a second ``run(until='preview')`` with every result current (fingerprints only).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

REF = Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" / "reference"
STAGES = ("closing", "field", "cut", "open", "optimize", "preview")


def _child_cpu(code: str) -> float:
    """CPU seconds of a fresh interpreter running ``code`` (bytecode cache on)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def imports(runs: int) -> None:
    codes = {"python alone": "pass", "import smocknb": "import smocknb",
             "smocknb design's modules": "from smocknb import Pipeline; import smocknb.export, smocknb.cli, "
                                         "smocknb.stages.preview"}
    for code in codes.values():  # once each: the bytecode cache is written
        _child_cpu(code)
    for name, code in codes.items():
        t = statistics.median(_child_cpu(code) for _ in range(runs))
        print(f"| imports | {name} | {1e3 * t:.0f} |", flush=True)


def _cpu(f: Any, runs: int) -> float:
    ts = []
    for _ in range(runs):
        c = time.process_time()
        f()
        ts.append(time.process_time() - c)
    return statistics.median(ts)


def loading(path: Path, runs: int) -> None:
    from smocknb.mesh import load_mesh
    from smocknb.stages.field import check_topology

    print(f"| load_mesh | {path.name} (read, weld, validate) | {1e3 * _cpu(lambda: load_mesh(str(path)), runs):.1f} |")
    meshes = [load_mesh(str(path)) for _ in range(runs)]
    it = iter(meshes)
    t = _cpu(lambda: check_topology(next(it)), runs)
    print(f"| topology check | on a mesh loaded afresh | {1e3 * t:.1f} |", flush=True)


def pipeline_overhead(path: Path, pattern: str, lines: int, runs: int) -> None:
    import smocknb
    from smocknb.mesh import load_mesh
    from smocknb.pipeline import Pipeline

    inside: dict[str, float] = {}

    def timed(spec: Any) -> Any:
        def run(inputs: dict[str, Any], params: Any) -> Any:
            c = time.process_time()
            try:
                return spec.run(inputs, params)
            finally:
                inside[spec.name] = inside.get(spec.name, 0.0) + time.process_time() - c
        return replace(spec, run=run)

    class Timed(Pipeline):
        stages = tuple(timed(s) for s in Pipeline.stages)

    over, cached, calls = [], [], []
    for _ in range(runs):
        getattr(smocknb, "clear_caches", lambda: None)()  # every stage computed afresh
        mesh = load_mesh(str(path))  # a fresh mesh: its cached topology is part of the first run
        p = Timed(mesh=mesh, pattern=pattern, field__lines=lines)
        inside.clear()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c = time.process_time()
            for s in STAGES:
                p.run(until=s)
            total = time.process_time() - c
            over.append(total - sum(inside.values()))
            calls.append(total)
            c = time.process_time()
            p.run(until="preview")
            cached.append(time.process_time() - c)
    assert isinstance(p, smocknb.Pipeline)
    print(f"| Pipeline.run | {path.stem}, {pattern}, {p.cut.n_lines} lines: six run(until=STAGE) calls | "
          f"{1e3 * statistics.median(calls):.0f} |")
    print(f"| Pipeline.run | of which outside the stage functions | {1e3 * statistics.median(over):.1f} |")
    print(f"| Pipeline.run | again, every result current | {1e3 * statistics.median(cached):.2f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--case", default="hemisphere:arrow:241", help="MESH:PATTERN:LINES (a reference mesh)")
    args = ap.parse_args()
    mesh_name, pattern, lines = args.case.split(":")
    path = REF / f"{mesh_name}.obj"
    print("| what | case | CPU ms |")
    print("|---|---|---|")
    imports(args.runs)
    if not path.is_file():
        print(f"| skipped | {path} not found | |")
        return
    loading(path, args.runs)
    pipeline_overhead(path, pattern, int(lines), args.runs)
    print(f"\nmedians of {args.runs}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
