"""The disk field's two schedules of Alg. 2 side by side: 'paper' (λ_s ×0.8 per round, up to 30 rounds) and
'fast' (6 rounds down to the same final λ_s), and what each gives downstream.

    python bench/field_schedule.py [--runs 3] [--lines 300] [--surfaces NAME ...] [--patterns NAME ...]

For every surface (the reference meshes of DESIGN.md §4 from ``../shared/meshes/reference/`` when present,
with their side-by-side pattern and line count, then the realistic procedural disks of
``smocknb.surfaces``) and both schedules, a fresh Pipeline runs to optimize and the table prints: the field
stage's median CPU seconds, its rounds, the field's smoothness energy (Eq. 18 of ∇u and ∇v over the total
area), the parameterization's mean area and angle distortion (Fig. 30), the stitching lines, and the
optimized pattern's E_shape, E_pleat and convergence. The largest change of the parameterization between the
schedules is given relative to one cell (the tiling's scale), i.e. how far the stitching lines move.
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings
from pathlib import Path

import numpy as np

import smocknb
import smocknb.stages.field as field_stage
from smocknb.geometry.field import face_frames, smoothness_operator
from smocknb.mesh import Mesh, load_mesh
from smocknb.surfaces import SURFACES, realistic_surface

REF = Path(__file__).resolve().parent.parent / ".." / "shared" / "meshes" / "reference"
REF_CASES = [("hemisphere", "arrow", 241), ("hemisphere", "box", 246), ("pringle", "leaf", 121),
             ("hemisphere", "twisted_square", 281)]


def _smoothness(mesh: Mesh, uv: np.ndarray) -> float:
    fr = face_frames(mesh.V, mesh.F)
    D = smoothness_operator(fr)
    e = sum(float(np.linalg.norm(D @ fr.gradient(uv[:, k])) ** 2) for k in range(2))
    return e / float(fr.area.sum())


def _run(mesh: Mesh, pattern: str, lines: int, schedule: str, runs: int) -> tuple[float, smocknb.Pipeline]:
    cpu, p = [], None
    for _ in range(runs):
        p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, field__schedule=schedule)
        p.run(until="closing")
        getattr(field_stage, "clear_cache", lambda: None)()  # the field computed afresh in every run
        c = time.process_time()
        p.run(until="field")
        cpu.append(time.process_time() - c)
    assert p is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="optimize")
    return statistics.median(cpu), p


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--lines", type=int, default=300, help="lines on the procedural surfaces")
    ap.add_argument("--surfaces", nargs="*", default=list(SURFACES))
    ap.add_argument("--patterns", nargs="*", default=["arrow", "box", "leaf", "twisted_square"])
    ap.add_argument("--no-reference", action="store_true")
    args = ap.parse_args()
    cases: list[tuple[str, Mesh, str, int]] = []
    if not args.no_reference:
        for name, pattern, lines in REF_CASES:
            if (REF / f"{name}.obj").is_file():
                cases.append((name, load_mesh(str(REF / f"{name}.obj")), pattern, lines))
    for s in args.surfaces:
        mesh = realistic_surface(s)
        cases += [(f"realistic:{s}", mesh, pat, args.lines) for pat in args.patterns]
    print("| surface | pattern | schedule | field CPU s | rounds | E_smooth | area dist. | angle dist. | lines | "
          "E_shape | E_pleat | converged | max Δuv / cell |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh, pattern, lines in cases:
        out = {}
        for schedule in ("paper", "fast"):
            out[schedule] = _run(mesh, pattern, lines, schedule, args.runs)
        uv_p = out["paper"][1].field.uv
        for schedule, (cpu, p) in out.items():
            f, o = p.field, p.optimize
            duv = float(np.abs(f.uv - uv_p).max()) / f.scale
            print(f"| {name} | {pattern} | {schedule} | {cpu:.3f} | {len(f.history)} | {_smoothness(mesh, f.uv):.4e} | "
                  f"{f.distortion.area_mean:.4f} | {f.distortion.angle_mean:.4f} | {p.cut.n_lines} | {o.E_shape:.2e} | "
                  f"{o.E_pleat:.2e} | {o.converged} | {duv:.3f} |", flush=True)


if __name__ == "__main__":
    main()
