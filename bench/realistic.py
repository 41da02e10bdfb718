"""Every closing translational pattern on realistic procedural disk meshes (README table).

    python bench/realistic.py                      # all surfaces x patterns, 300 lines
    python bench/realistic.py --lines 300 1000 --surfaces bumpy_cap shell --patterns box brick
    python bench/realistic.py --surfaces monkey_saddle mixed --patterns box brick --max-outer 200
    python bench/realistic.py --surfaces monkey_saddle mixed --patterns brick --noise 0   # no facet noise

``largest rise`` is the largest factor by which E_shape went up from one outer iteration to the next in the
second half of the run: with sliding closed points, the re-projection onto a rough mesh after each round
shows up there.

Each run writes its files like ``smocknb design`` does, then the independent checker
(:func:`smocknb.validity.check_pattern`) reads back ``pattern.json`` alone (plus the mesh) and recomputes
E_shape, the surface distance of the closed points, the coverage, the overlap, the crossings and the flips.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings

import numpy as np

import smocknb
from smocknb.export import write_design
from smocknb.geometry.arap import subdivide as subdivide_mesh
from smocknb.geometry.subdivision import loop_subdivide
from smocknb.mesh import Mesh, clean_mesh
from smocknb.pipeline import Pipeline
from smocknb.surfaces import SURFACES, realistic_surface
from smocknb.validity import check_pattern


def closing_translational() -> list[str]:
    out = []
    for name in smocknb.builtin_names():
        p = smocknb.load_pattern(name)
        if p.symmetry == 2 and smocknb.close_tangram(p).well_constrained:
            out.append(name)
    return out


def checked_files(pipe: Pipeline, mesh: Mesh) -> tuple[dict, dict]:
    """The report that ``write_design`` writes for the optimized ``pipe`` (300 mm wide) and the independent
    check (``validity.check_pattern``) of its ``pattern.json``, read back from the file, against ``mesh``."""
    with tempfile.TemporaryDirectory() as out:
        report = write_design(pipe, out, 300.0)
        with open(f"{out}/pattern.json") as f:
            data = json.load(f)
    return report, check_pattern(data, mesh.V, mesh.F, mm_per_unit=report["mm_per_unit"])


def run(surface: str, pattern: str, lines: int, n_vertices: int, seed: int, slide: str = "auto",
        max_outer: int | None = None, noise: float = 0.15, extra: dict | None = None, subdivide: int = 0,
        loop: int = 0) -> dict:
    mesh = realistic_surface(surface, n_vertices=n_vertices, seed=seed, noise=noise)
    if subdivide:
        T, V, _ = subdivide_mesh(mesh.F, mesh.V, levels=subdivide)  # the same surface, finer triangles
        mesh = clean_mesh(V, T, name=mesh.name)
    if loop:
        V, T = loop_subdivide(mesh.V, mesh.F, levels=loop)  # finer and smoother: the facet noise averaged out
        mesh = clean_mesh(V, T, name=mesh.name)
    sched = {} if max_outer is None else {"optimize__schedule": "custom", "optimize__max_outer": max_outer}
    pipe = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, optimize__slide=slide, **sched, **(extra or {}))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            pipe.run(until="optimize")
        except smocknb.SmockError as e:
            return {"surface": surface, "pattern": pattern, "error": str(e)}
    dt = time.perf_counter() - t0
    report, chk = checked_files(pipe, mesh)
    opt = pipe.optimize
    E = np.array([h.E_shape for h in opt.history])
    tail = E[len(E) // 2:]
    rise = float(np.max(tail[1:] / tail[:-1], initial=1.0)) if len(tail) > 1 else 1.0
    return {"largest_rise": rise, "surface": surface, "pattern": pattern, "lines": pipe.cut.n_lines,
            "E_shape": chk["E_shape"],
            "E_pleat": opt.E_pleat, "max_pleat_error_deg": report.get("max_pleat_error_deg", float("nan")),
            "converged": opt.converged, "overlap": chk["overlap_fraction"],
            "crossings": chk["stitch_crossings"] + chk["stitch_edge_crossings"], "flipped": chk["flipped"],
            "surface_distance": chk["surface_distance"], "coverage": chk["coverage"],
            "iterations": opt.iterations, "optimize_s": pipe.timings["optimize"], "total_s": dt}


def _value(text: str) -> int | float | str:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lines", type=int, nargs="+", default=[300])
    ap.add_argument("--surfaces", nargs="+", default=list(SURFACES))
    ap.add_argument("--patterns", nargs="+", default=None)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--subdivide", type=int, default=0,
                    help="midpoint-subdivide each surface this many times (4x the triangles each, the same surface)")
    ap.add_argument("--slide", default="auto", choices=("auto", "always", "never"),
                    help="optimize__slide (never: the paper's method, closed points fixed)")
    ap.add_argument("--loop", type=int, default=0,
                    help="Loop-subdivide each surface this many times (4x the triangles each, smoothed)")
    ap.add_argument("--noise", type=float, default=0.15,
                    help="per-vertex noise of the surfaces (fraction of the local edge length; 0: smooth facets)")
    ap.add_argument("--max-outer", type=int, default=None,
                    help="schedule 'custom' (x0.8 per round) with this many outer iterations, not the paper's 100")
    ap.add_argument("--set", nargs="+", default=[], metavar="STAGE__PARAM=VALUE",
                    help="further pipeline parameters, e.g. optimize__max_inner=4 optimize__w_barrier=0")
    ap.add_argument("--json", default=None, help="also write all rows to this file")
    a = ap.parse_args()
    patterns = a.patterns or closing_translational()
    extra: dict = {k: _value(v) for k, v in (kv.split("=", 1) for kv in a.set)}
    rows = []
    print("| surface | pattern | lines | E_shape | E_pleat | max pleat-angle error (°) | converged | overlap | "
          "crossings | flips | surface dist. | coverage | iterations | largest rise | optimize (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in a.lines:
        for s in a.surfaces:
            for p in patterns:
                r = run(s, p, n, a.vertices, a.seed, a.slide, a.max_outer, a.noise, extra, a.subdivide, a.loop)
                rows.append(r)
                if "error" in r:
                    print(f"| {s} | {p} | {n} | refused: {r['error'].split(',')[0]} ||||||||||||", flush=True)
                    continue
                print(f"| {s} | {p} | {r['lines']} | {r['E_shape']:.1e} | {r['E_pleat']:.1e} | "
                      f"{r['max_pleat_error_deg']:.2g} | {'yes' if r['converged'] else '**no**'} | "
                      f"{r['overlap']:.1%} | {r['crossings']} | {r['flipped']} | {r['surface_distance']:.1e} | "
                      f"{r['coverage']:.2f} | {r['iterations']} | {r['largest_rise']:.3g} | {r['optimize_s']:.2f} |",
                      flush=True)
    ok = [r for r in rows if "error" not in r]
    conv = sum(r["converged"] for r in ok)
    print(f"\n{conv} of {len(ok)} runs converged; median optimize {np.median([r['optimize_s'] for r in ok]):.2f} s")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
