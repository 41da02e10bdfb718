"""Per-stage times and results of the seamless design pipeline (RESCH patterns on curved and closed surfaces).

    python bench/seamless_design.py [--runs 3] [--patterns resch_3 resch_4] [--surfaces sphere pringle hemisphere]
                                   [--lines N] [--matrix] [--hold-weight W] [--first-corner-fans]

``--matrix`` runs the whole matrix of the issue: RESCH-3, RESCH-4 and RESCH-6 on all seven surfaces, each at its
own lines, one run per cell unless ``--runs`` says otherwise.

Surfaces: a bumpy sphere (tests/closed_surfaces.py, 1,944 vertices) at 411 lines, the built-in Pringle
(``saddle``) with one singularity of index −1/N asked for (``field__singularity=-1``) at 135 lines, and the
built-in hemisphere at 200 lines — the sizes of the paper's Pringle and sphere examples — and, with
``--surfaces torus blob bunny shell``, an irregular torus with a wavy tube (250 lines), a lumpy bunny-like
genus-0 blob with a triangulation about three times denser on one side (250 lines), the decimated Stanford
bunny of ``tests/data/bunny_1k.obj`` (300 lines) and a dome with a second boundary loop cut into its flank and
a wavy rim (200 lines); the procedural ones from ``tests/closed_surfaces.py``. A run that
fails prints its one-line error in the row instead of the figures. Every stage is
timed by the Pipeline (``pipe.timings``, wall clock); "total CPU" is the process's CPU time over the whole
design (``time.process_time``), which a busy machine inflates far less. "pattern.json check" is
``smocknb.validity.check_seamless_pattern`` on the design's ``pattern.json`` content (200 mm, read back from
its JSON text) and the surface alone: ``ok`` or the checks that fail. The preview columns are its metrics
over the bounding-box diagonal: target to preview, the preview's underlay to the surface, and the stitched
points to their closed points and twin seam points apart (held exactly by the solve: round-off only). A
line under a row gives the ``Y^c`` vertices relaxed next to squeezed cones, when any. The table shows
medians over ``--runs`` fresh runs. On a shared machine compare rows of one run, not across runs. A line
under a row gives the twin seam edge pairs whose lengths are held (no rigid edge reaches their ends:
``smocknb.seamless.energy.HoldTerms``), when any; ``--hold-weight W`` sets their weight
(``smocknb.stages.seamless_cut.W_HOLD``; 0: none held, the rule before). ``--first-corner-fans`` triangulates
RESCH-6's underlay polygons from their first corners (the rule before
``smocknb.stages.seamless_dual.fan_starts``).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_surfaces import blob, holed_shell, sphere, torus  # noqa: E402

from smocknb.errors import SmockError  # noqa: E402
from smocknb.export import json_safe, mm_per_unit, pattern_dict  # noqa: E402
from smocknb.mesh import Mesh, builtin_mesh, load_mesh  # noqa: E402
from smocknb.pipeline import Pipeline  # noqa: E402
from smocknb.stages import seamless_cut  # noqa: E402
from smocknb.validity import check_seamless_pattern  # noqa: E402

STAGES = ("closing", "field", "cut", "open", "optimize", "preview")


def surfaces(which: list[str]):
    if "sphere" in which:
        V, F = sphere(18, seed=1)
        yield "bumpy sphere", Mesh(V, F, name="bumpy sphere"), 411, {}
    if "pringle" in which:
        yield "Pringle, one singularity", builtin_mesh("saddle", 24), 135, {"field__singularity": -1}
    if "hemisphere" in which:
        yield "hemisphere", builtin_mesh("hemisphere", 24), 200, {}
    if "torus" in which:
        V, F = torus(48, 20, seed=2)
        yield "torus", Mesh(V, F, name="torus"), 250, {}
    if "blob" in which:
        V, F = blob(16, seed=4)
        yield "lumpy blob (bunny-like)", Mesh(V, F, name="lumpy blob"), 250, {}
    if "bunny" in which:  # the decimated Stanford bunny shipped with the tests (tests/data/NOTICE.md)
        yield "Stanford bunny (1,047 vertices)", load_mesh(str(ROOT / "tests" / "data" / "bunny_1k.obj")), 300, {}
    if "shell" in which:
        V, F = holed_shell(24, seed=5)
        yield "shell with a hole", Mesh(V, F, name="shell with a hole"), 200, {}


CHECKS = ("E_shape", "seams_ok", "surface_distance", "piece_overlap_fraction", "faces_across_pieces",
          "stitch_crossings", "stitch_edge_crossings")


def checked(p: Pipeline) -> str:
    """The independent check of the design's pattern.json (read back from its JSON text) on its surface."""
    mesh = p.target()
    data = json.loads(json.dumps(json_safe(pattern_dict(p, mm_per_unit(mesh.V, 200.0)))))
    r = check_seamless_pattern(data, mesh.V, mesh.F)
    if r["ok"]:
        return "ok"
    return "fails: " + ", ".join(f"{k} {r[k]}" for k in CHECKS if k in r)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--patterns", nargs="+", default=["resch_3", "resch_4"])
    ap.add_argument("--surfaces", nargs="+", default=["sphere", "pringle", "hemisphere"],
                    choices=["sphere", "pringle", "hemisphere", "torus", "blob", "bunny", "shell"])
    ap.add_argument("--lines", type=int, default=0, help="stitching lines for every surface (0: each its own)")
    ap.add_argument("--matrix", action="store_true", help="RESCH-3/4/6 on all seven surfaces")
    ap.add_argument("--hold-weight", type=float, default=None, help="weight of the loose seam pairs' held lengths")
    ap.add_argument("--first-corner-fans", action="store_true",
                    help="RESCH-6: triangulate every underlay polygon from its first corner (the rule before "
                         "smocknb.stages.seamless_dual.fan_starts)")
    args = ap.parse_args()
    if args.first_corner_fans:
        from smocknb.stages import seamless_dual

        seamless_dual.FAN_STARTS = False
    if args.hold_weight is not None:
        seamless_cut.W_HOLD = args.hold_weight
    if args.matrix:
        args.patterns = ["resch_3", "resch_4", "resch_6"]
        if "--surfaces" not in sys.argv:
            args.surfaces = ["sphere", "torus", "blob", "bunny", "pringle", "hemisphere", "shell"]
        if "--runs" not in sys.argv:
            args.runs = 1
    print("| surface | pattern | lines | Y^c V/F | cones | pieces | " + " | ".join(f"{s} (s)" for s in STAGES)
          + " | total (s) | total CPU (s) | E_shape | E_seam | seam mismatch (chain / edge) | converged | crossings | "
            "pattern.json check | preview: distance mean / max (of diag) | preview underlay to surface: mean / max "
            "(of diag) | preview: closed points max / seam gap max (of diag) |")
    print("|---" * (17 + len(STAGES)) + "|")
    for name, mesh, lines, kw in surfaces(args.surfaces):
        lines = args.lines or lines
        for pat in args.patterns:
            T: dict[str, list[float]] = defaultdict(list)
            p = None
            try:
                for _ in range(args.runs):
                    p = Pipeline(mesh=mesh, pattern=pat, field__lines=lines, **kw)
                    t0, c0 = time.perf_counter(), time.process_time()
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", RuntimeWarning)
                        p.run("preview")
                    T["total"].append(time.perf_counter() - t0)
                    T["cpu"].append(time.process_time() - c0)
                    for s in STAGES:
                        T[s].append(p.timings[s])
            except SmockError as err:
                done = "" if p is None else ", ".join(f"{s} {p.timings[s]:.2f} s" for s in STAGES if s in p.timings)
                print(f"| {name} | {pat} | {lines} (asked) | failed: {type(err).__name__}: {err} ({done}) |",
                      flush=True)
                continue
            assert p is not None
            med = {k: statistics.median(v) for k, v in T.items()}
            opt, cut, pv = p.optimize, p.cut, p.preview.metrics
            v = opt.validity
            cr = v.stitch_crossings + v.stitch_edge_crossings if v is not None else -1
            print(f"| {name} | {pat} | {cut.n_lines} | {len(p.field.yc.V)}/{len(p.field.yc.F)} | "
                  f"{len(cut.design.cut.cones)} | {cut.n_pieces} | " + " | ".join(f"{med[s]:.2f}" for s in STAGES)
                  + f" | {med['total']:.2f} | {med['cpu']:.2f} | {opt.E_shape:.2e} | {opt.E_seam:.2e} | "
                    f"{opt.seam_mismatch:.2%} / {opt.edge_mismatch:.2%} | {opt.converged} | {cr} | {checked(p)} | "
                    f"{pv['distance_mean']:.3f} / {pv['distance_max']:.3f} | "
                  f"{pv['underlay_distance_mean']:.4f} / {pv['underlay_distance_max']:.3f} | "
                  f"{pv['closed_point_distance_max']:.1e} / {pv['seam_gap_max']:.1e} |", flush=True)
            relaxed = p.field.report.get("relaxed_vertices", 0)
            if relaxed:
                print(f"    Y^c vertices relaxed next to squeezed cones: {relaxed}", flush=True)
            if opt.stall:
                print(f"    where E_shape stalls: {opt.stall}", flush=True)
            held = len(cut.hold.pairs) if getattr(cut, "hold", None) is not None and seamless_cut.W_HOLD > 0 else 0
            if held:
                print(f"    twin seam edge pairs on no rigid edge, their lengths held: {held}", flush=True)


if __name__ == "__main__":
    main()
