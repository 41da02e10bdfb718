"""Translational patterns across seams: a skirt (annulus) and opened tori, designed end to end and checked.

Every surface is procedural and irregular (tests/closed_surfaces.py: jittered vertices, random diagonals,
a wavy hem or tube). For each surface and pattern the whole pipeline runs up to ``optimize`` and the
independent checker (``smocknb.validity.check_pattern``) reads the written ``pattern.json`` alone.

    OPENBLAS_NUM_THREADS=1 python bench/seams.py [--lines 300] [--patterns braid leaf twisted_square arrow]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_surfaces import annulus, open_torus  # noqa: E402

from smocknb import Pipeline  # noqa: E402
from smocknb.export import pattern_dict  # noqa: E402
from smocknb.mesh import clean_mesh  # noqa: E402
from smocknb.validity import check_pattern  # noqa: E402

SURFACES = {
    "skirt (annulus, waist 0.5, hem 1.0)": lambda: annulus(10, 60),
    "opened torus r/R = 0.2": lambda: open_torus(nu=56, nv=20, r=0.2, seed=1),
    "opened torus r/R = 0.3": lambda: open_torus(nu=56, nv=20, r=0.3, seed=1),
    "opened torus r/R = 0.4": lambda: open_torus(nu=48, nv=24, r=0.4, seed=0),
}


def seam_translations(p: Pipeline) -> int:
    """Distinct fabric translations (up to sign) between the two copies of the seams' points: the seam
    curves the chains belong to (one per seam of the cut, and one per combination where seams meet)."""
    import numpy as np

    S, X = p.cut.seam_data.pairs, p.cut.tangram.X_open
    if len(S) == 0:
        return 0
    off = np.round(X[S[:, 1, 0]] - X[S[:, 0, 0]], 2)
    off = np.where((off[:, :1] < 0) | ((off[:, :1] == 0) & (off[:, 1:] < 0)), -off, off)
    return len(np.unique(off, axis=0))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--patterns", nargs="+", default=["braid", "leaf", "twisted_square", "arrow"])
    ap.add_argument("--surfaces", nargs="+", default=None, help="substrings of the surface names")
    a = ap.parse_args()
    unknown = [s for s in a.surfaces or [] if not any(s in name for name in SURFACES)]
    if unknown:
        ap.error(f"--surfaces {' '.join(unknown)}: in none of the surface names ({'; '.join(SURFACES)})")
    print("| surface | faces | pattern | cell stretch | lines | seam pairs | seam chains | E_shape (checker) | "
          "seam translations | seam length error | overlap | crossings | converged | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, build in SURFACES.items():
        if a.surfaces and not any(s in name for s in a.surfaces):
            continue
        V, F = build()
        mesh = clean_mesh(V, F, name=name.split(" (")[0])
        for pat in a.patterns:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p = Pipeline(mesh=mesh, pattern=pat, field__lines=a.lines)
                try:
                    p.run(until="optimize")
                except Exception as e:
                    print(f"| {name} | {len(F)} | {pat} | – | – | – | – | – | – | – | – | refused: {e} | – |")
                    continue
            dt = time.perf_counter() - t0
            d = pattern_dict(p, 1.0)
            r = check_pattern(d)
            cross = r["stitch_crossings"] + r["stitch_edge_crossings"]
            ok = d["converged"]
            chains = len(d["fabric"].get("seam_chains", [])) // 2
            moves = seam_translations(p)
            print(f"| {name} | {len(F)} | {pat} | ×{p.field.cell_stretch():.2f} | {p.cut.n_lines} | "
                  f"{r.get('seam_pairs', 0)} | {chains} | {moves} | {r['E_shape']:.2e} | "
                  f"{r.get('seam_length_error', 0):.2%} | {r['overlap_fraction']:.2%} | {cross} | "
                  f"{'yes' if ok else 'no'} | {dt:.1f} |", flush=True)


if __name__ == "__main__":
    main()
