"""Benchmark matrix: surfaces × translational patterns at --lines 300 (README table).

    python bench/design_matrix.py [--lines 300] [--meshes DIR]

Surfaces: the disk meshes of ../shared/meshes (when present) and the built-ins. Prints one row per run:
stitching lines, E_shape, converged, coverage and per-stage times.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import smocknb
from smocknb.errors import SmockError


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lines", type=int, default=300, help="stitching lines of every run (default 300)")
    ap.add_argument("--meshes", default=str(Path(__file__).resolve().parents[2] / "shared" / "meshes"),
                    help="folder of the disk meshes (default ../shared/meshes; left out when absent)")
    ap.add_argument("--patterns", default="", help="comma-separated patterns (default: every translational one)")
    args = ap.parse_args(argv)

    surfaces = [f"builtin:{n}" for n in ("saddle", "hemisphere", "hyperboloid", "bump", "wavy")]
    shared = Path(args.meshes)
    for name in ("hemisphere_cap", "hyperboloid_disk", "saddle_pringle", "spherical_cap_large"):
        if (shared / f"{name}.obj").is_file():
            surfaces.append(str(shared / f"{name}.obj"))
    # the rotational (RESCH) patterns are measured on closed and curved surfaces by bench/seamless_design.py
    patterns = args.patterns.split(",") if args.patterns else [
        n for n in smocknb.builtin_names() if smocknb.load_pattern(n).family == "translational"]

    print("| surface | pattern | lines | E_shape | converged | coverage | closing | field | cut | open | optimize "
          "| total |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for surf in surfaces:
        for pat in patterns:
            label = Path(surf).stem if not surf.startswith("builtin:") else surf
            p = smocknb.Pipeline(mesh=surf, pattern=pat, field__lines=args.lines)
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    p.run(until="optimize")
            except SmockError as exc:
                print(f"| {label} | {pat} | — | — | refused: {str(exc)[:60]}… | | | | | | | |")
                continue
            total = time.perf_counter() - t0
            t = p.timings
            o = p.optimize
            print(f"| {label} | {pat} | {p.cut.n_lines} | {o.E_shape:.1e} | {'yes' if o.converged else '**no**'} | "
                  f"{p.cut.coverage:.2f} | {t['closing']:.2f} | {t['field']:.2f} | {t['cut']:.3f} | {t['open']:.3f} | "
                  f"{t['optimize']:.2f} | {total:.2f} |", flush=True)


if __name__ == "__main__":
    main()
