"""Sizes and times of the seamless Tangram library: Y^c cut, X^c, X^o with half pleats, E_seam.

    python bench/seamless_tangram.py [--runs 5] [--points 2000 8000]

Surfaces (procedural): a bumpy ~10K-face sphere (tests/closed_surfaces.py) and the built-in Pringle
(``saddle``) with one singularity of index −1/N asked for at its centre. ``Y^c`` comes from the seamless
parameterization (geometry/: N-field, cut graph, integer-grid map, lattice mesh) with a lattice unit for
about ``--points`` lattice points; its time is printed for context. The pattern's cell rule (closing the
unit cell once) is timed apart. Times are medians over ``--runs``; on a shared machine compare rows of one
run, not across runs.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_surfaces import sphere  # noqa: E402

from smocknb.geometry.cutgraph import cut_graph  # noqa: E402
from smocknb.geometry.latticemesh import lattice_mesh  # noqa: E402
from smocknb.geometry.nrosy import nfield  # noqa: E402
from smocknb.geometry.seamless import seamless_map  # noqa: E402
from smocknb.mesh import builtin_mesh  # noqa: E402
from smocknb.resch import resch_3, resch_4  # noqa: E402
from smocknb.seamless import closed_tangram, cut_yc, open_tangram, pattern_reference  # noqa: E402
from smocknb.seamless.energy import seam_residuals, seam_terms  # noqa: E402
from smocknb.seamless.overlap import overlapping_faces  # noqa: E402
from smocknb.seamless.pieces import pieces, split_negative_cones  # noqa: E402


def surfaces():
    V, F = sphere(29, seed=1)
    yield "sphere", V, F, None
    d = builtin_mesh("saddle", 48)
    yield "pringle", d.V, d.F, -1.0


def yc(V, F, N, points, index):
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
    h = float(np.sqrt(area / points)) * (1.0 if N == 4 else 1.2)
    cons = None
    if index is not None:
        c = V[F].mean(axis=1)
        phi = index / N * np.arctan2(c[:, 1], c[:, 0])
        cons = (np.arange(len(F)), np.stack([np.cos(phi), np.sin(phi), 0 * phi], axis=1))
    nf = nfield(V, F, N, constraints=cons, weight=10.0)
    cg = cut_graph(nf)
    return lattice_mesh(nf, cg, seamless_map(nf, cg, h))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--points", type=int, nargs="+", default=[2000, 8000])
    args = ap.parse_args()
    refs = {}
    for N, p in ((3, resch_3()), (4, resch_4())):
        t = time.perf_counter()
        refs[N] = pattern_reference(p)
        print(f"# cell rule of {p.name}: {time.perf_counter() - t:.2f} s (closing the unit cell once)")
    print("| surface | pattern | Y^c V/F | cones | seam edges | X^c open vertices / pleats | X^o vertices / half "
          "pleats / seam edge pairs | χ Y^c, X^c, X^o | Y^c (s) | cut (s) | X^c (s) | X^o (s) | E_seam+J (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, V, F, index in surfaces():
        for pts in args.points:
            for N in (3, 4):
                ref = refs[N]
                t = time.perf_counter()
                lm = yc(V, F, N, pts, index)
                t_yc = time.perf_counter() - t
                T = defaultdict(list)
                for _ in range(args.runs):
                    t0 = time.perf_counter()
                    cut = cut_yc(lm.F, ref)
                    t1 = time.perf_counter()
                    xc = closed_tangram(cut, ref)
                    t2 = time.perf_counter()
                    xo = open_tangram(cut, ref, xc)
                    t3 = time.perf_counter()
                    terms = seam_terms(xo)
                    seam_residuals(xo.X, terms)
                    t4 = time.perf_counter()
                    for key, dt in (("cut", t1 - t0), ("xc", t2 - t1), ("xo", t3 - t2), ("es", t4 - t3)):
                        T[key].append(dt)
                med = {k: statistics.median(v) for k, v in T.items()}
                S = xo.seam_edges()
                chi_y = len(cut.fans) - len(lm.edges()) + len(lm.F)  # Y^c split at pinched vertices
                mism = 0.0
                if len(S):
                    a = np.linalg.norm(xo.X[S[:, 0, 0]] - xo.X[S[:, 0, 1]], axis=1)
                    b = np.linalg.norm(xo.X[S[:, 1, 0]] - xo.X[S[:, 1, 1]], axis=1)
                    mism = float(np.abs(a - b).max())
                print(f"| {name} ~{pts} pts | {ref.name} | {len(lm.V)}/{len(lm.F)} | {len(cut.cones)} | "
                      f"{int(cut.seam.sum())} | {xc.n_vertices} / {len(xc.pleats)} | {len(xo.X)} / {len(xo.halves)} / "
                      f"{len(S)} | {chi_y}, {xc.euler_characteristic()}, {xo.euler_characteristic()} | {t_yc:.2f} | "
                      f"{med['cut']:.3f} | {med['xc']:.3f} | {med['xo']:.3f} | {med['es']:.4f} |")
                print(f"#   max twin seam-edge length mismatch {mism:.1e}; dropped Y^c cells {lm.dropped_faces}; "
                      f"rim points without pleat {len(xc.open_lines)}; overlapping underlay face pairs in X^o "
                      f"{len(overlapping_faces(xo.X, xo.underlay))}", flush=True)
                if any(c.m > c.N for c in cut.cones):
                    t = time.perf_counter()
                    cut2 = split_negative_cones(cut)
                    xo2 = open_tangram(cut2, ref, closed_tangram(cut2, ref))
                    t_split = time.perf_counter() - t
                    fp = pieces(cut2)
                    ov = overlapping_faces(xo2.X, xo2.underlay)
                    inside = int((fp[ov[:, 0]] == fp[ov[:, 1]]).sum())
                    print(f"#   split at negative cones: {len(np.unique(fp))} pieces, overlapping pairs inside a piece "
                          f"{inside} (cut + X^c + X^o again: {t_split:.2f} s)", flush=True)


if __name__ == "__main__":
    main()
