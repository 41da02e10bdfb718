"""RESCH-6 on the Pringle with one singular face of either sign: a pentagon (``--singularity 1``, index +1/6)
or a heptagon (``--singularity -1``, index −1/6), through the whole seamless pipeline.

    python bench/resch6_singularity.py [--lines 135] [--resolution 24] [--singularities 1 -1 2 -2]

(``--singularity ±2``: index ±1/3, a square or an octagon.)

Prints, per sign, the stitching lines, the singular faces, the fabric pieces, E_shape, E_seam, the seam
mismatch (chains / single edges), convergence, crossings and the stage times of one run (wall clock; on a
shared machine compare rows of one run only), and whether ``check_seamless_pattern`` passes from the written
``pattern.json`` alone.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path

from smocknb.errors import SmockError
from smocknb.export import write_design
from smocknb.mesh import builtin_mesh
from smocknb.pipeline import Pipeline
from smocknb.validity import check_seamless_pattern

STAGES = ("field", "cut", "open", "optimize", "preview")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", type=int, default=135)
    ap.add_argument("--resolution", type=int, default=24)
    ap.add_argument("--singularities", type=int, nargs="+", default=[1, -1, 2, -2])
    args = ap.parse_args()
    print("| singularity | lines | singular faces | pieces | " + " | ".join(f"{s} (s)" for s in STAGES)
          + " | total (s) | E_shape | E_seam | seam mismatch (chain / edge) | converged | crossings | check from "
            "pattern.json |")
    print("|---" * (11 + len(STAGES)) + "|")
    for k in args.singularities:
        mesh = builtin_mesh("saddle", args.resolution)
        p = Pipeline(mesh=mesh, pattern="resch_6", field__lines=args.lines, field__singularity=k)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                p.run("preview")
        except SmockError as err:
            print(f"| {k:+d}/6 | {args.lines} (asked) | failed: {type(err).__name__}: {err} |", flush=True)
            continue
        total = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            write_design(p, Path(tmp) / "out", size_mm=200.0)
            data = json.loads((Path(tmp) / "out" / "pattern.json").read_text())
        target = p.target()
        chk = check_seamless_pattern(data, target.V, target.F)
        opt, cut = p.optimize, p.cut
        v = opt.validity
        cr = v.stitch_crossings + v.stitch_edge_crossings if v is not None else -1
        faces = ", ".join(f"{f['index'][0]:+d}/{f['index'][1]} ({len(f['lines'])} lines)"
                          for f in data["closed"]["singular_faces"])
        print(f"| {k:+d}/6 | {cut.n_lines} | {faces} | {cut.n_pieces} | "
              + " | ".join(f"{p.timings[s]:.2f}" for s in STAGES)
              + f" | {total:.2f} | {opt.E_shape:.2e} | {opt.E_seam:.2e} | {opt.seam_mismatch:.2%} / "
                f"{opt.edge_mismatch:.2%} | {opt.converged} | {cr} | {'ok' if chk['ok'] else 'FAILED'} |", flush=True)


if __name__ == "__main__":
    main()
