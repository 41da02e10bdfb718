"""BRICK and the curvature alignment of its tiling (README "What BRICK needs: a tiling along the curvature").

    python bench/brick_alignment.py --surfaces mixed monkey_saddle --rotations 0 30 45 60 90 120 150
    python bench/brick_alignment.py --surfaces mixed monkey_saddle --lines 1000 --vertices 6000 --pulls 1 1.5 2
    python bench/brick_alignment.py --surfaces mixed --lines 1000 --vertices 6000 --fits 1 2

Each row is one design of BRICK on a realistic surface (``smocknb.surfaces.realistic_surface``), run like
``bench/realistic.py`` runs it (defaults, the optimize fallback on) and checked from its ``pattern.json``:

- ``--rotations``: the unaligned tiling (``field__align='none'``) turned by ``field__rotation``;
- ``--pulls`` / ``--fits``: the curvature alignment with ``smocknb.stages.field.CURVATURE_PULL`` /
  ``CURVATURE_FIT`` set to each value (the module's constants, restored afterwards);
- neither: the default design and the unaligned one.

Columns: the field's alignment, whether Alg. 2 was pulled towards the principal directions, the RMS angle left
to them (``FieldResult.misalignment``), the parameterization's folded faces, the field stage's seconds (wall clock,
a fresh parameterization), and the design's E_shape.
"""

from __future__ import annotations

import argparse
import time

from realistic import run

import smocknb.stages.field as field_stage
from smocknb.surfaces import SURFACES, realistic_surface


def field_row(surface: str, lines: int, n_vertices: int, seed: int, params: dict) -> dict:
    """The field stage's alignment figures for one design (cached, so the design reuses it)."""
    from smocknb.pipeline import Pipeline

    mesh = realistic_surface(surface, n_vertices=n_vertices, seed=seed)
    pipe = Pipeline(mesh=mesh, pattern="brick", field__lines=lines, **params)
    pipe.run(until="field")
    f = pipe.field
    return {"align": f.align, "pulled": f.pulled, "misalignment": f.misalignment, "folded": f.distortion.flipped,
            "field_s": pipe.timings["field"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--surfaces", nargs="+", default=list(SURFACES), choices=SURFACES)
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rotations", type=float, nargs="+", default=None, help="unaligned tiling at these angles")
    ap.add_argument("--pulls", type=float, nargs="+", default=None, help="CURVATURE_PULL values to try")
    ap.add_argument("--fits", type=float, nargs="+", default=None, help="CURVATURE_FIT values to try")
    a = ap.parse_args()
    variants: list[tuple[str, dict, dict]] = []
    if a.rotations is not None:
        variants += [(f"none, rotation {r:g}", {"field__align": "none", "field__rotation": r}, {})
                     for r in a.rotations]
    if a.pulls is not None:
        variants += [(f"pull {p:g}", {}, {"CURVATURE_PULL": p}) for p in a.pulls]
    if a.fits is not None:
        variants += [(f"fit {f:g}", {}, {"CURVATURE_FIT": f}) for f in a.fits]
    if not variants:
        variants = [("default", {}, {}), ("none", {"field__align": "none"}, {})]
    print("| surface | lines | variant | alignment | pulled | misalignment (°) | folded faces | field (s) | E_shape "
          "| converged | iterations | total (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    converged = total = 0
    for surface in a.surfaces:
        for name, params, constants in variants:
            saved = {k: getattr(field_stage, k) for k in constants}
            try:
                for k, v in constants.items():
                    setattr(field_stage, k, v)
                field_stage.clear_cache()
                t0 = time.perf_counter()
                f = field_row(surface, a.lines, a.vertices, a.seed, params)
                r = run(surface, "brick", a.lines, a.vertices, a.seed, extra=params)
                dt = time.perf_counter() - t0
            finally:
                for k, v in saved.items():
                    setattr(field_stage, k, v)
                field_stage.clear_cache()
            if "error" in r:
                print(f"| {surface} | {a.lines} | {name} | – | – | – | – | – | {r['error']} | – | – | – |")
                continue
            total += 1
            converged += bool(r["converged"])
            conv = "yes" if r["converged"] else "**no**"
            print(f"| {surface} | {r['lines']} | {name} | {f['align']} | {f['pulled']} | {f['misalignment']:.1f} | "
                  f"{f['folded']} | {f['field_s']:.3f} | {r['E_shape']:.2g} | {conv} | {r['iterations']} | {dt:.1f} |",
                  flush=True)
    print(f"\n{converged} of {total} converged")


if __name__ == "__main__":
    main()
