"""Per-stage timing of the seamless half: N-field, cut graph, integer-grid map, Y^c.

    python bench/seamless.py [--runs 3] [--points 2000] [--N 4 6]

Meshes: procedural ~10K-face sphere, torus and genus-2 surface (tests/closed_surfaces.py) and, when
``../shared/meshes`` exists, its closed meshes. The lattice unit is chosen for about ``--points`` lattice
points. Medians over ``--runs`` runs; on a shared machine compare rows of one run, not across runs.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_surfaces import genus2, sphere, torus  # noqa: E402

from smocknb.geometry.cutgraph import cut_graph  # noqa: E402
from smocknb.geometry.latticemesh import lattice_mesh  # noqa: E402
from smocknb.geometry.nrosy import nfield  # noqa: E402
from smocknb.geometry.seamless import seamless_map  # noqa: E402


def meshes():
    yield "sphere (procedural)", sphere(29, seed=1)
    yield "torus (procedural)", torus(100, 50, seed=1)
    yield "genus 2 (procedural)", genus2(6, smooth=12)
    shared = ROOT.parent / "shared" / "meshes"
    if shared.exists():
        from smocknb.mesh import load_mesh

        for name in ("icosphere.obj", "torus.stl", "bunny_1k.obj"):
            p = shared / name
            if p.exists():
                try:
                    m = load_mesh(str(p))
                except Exception as exc:
                    print(f"# skipped {name}: {exc}")
                    continue
                yield name, (m.V, m.F)


def run(V, F, N, points):
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
    h = float(np.sqrt(area / points))
    t0 = time.perf_counter()
    nf = nfield(V, F, N)
    t1 = time.perf_counter()
    cg = cut_graph(nf)
    t2 = time.perf_counter()
    sm = seamless_map(nf, cg, h)
    t3 = time.perf_counter()
    lm = lattice_mesh(nf, cg, sm)
    t4 = time.perf_counter()
    rep = lm.report(V, F)
    return [t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0], nf, sm, rep


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--N", type=int, nargs="+", default=[4, 6])
    a = ap.parse_args()
    print("| mesh | faces | N | singularities | field s | cut s | integrate s | Y^c s | total s | "
          "param. flips | Y^c faces | Y^c flips | Y^c holes (boundary vertices) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, (V, F) in meshes():
        for N in a.N:
            times = []
            for _ in range(a.runs):
                t, nf, sm, rep = run(V, F, N, a.points)
                times.append(t)
            med = [statistics.median(x) for x in zip(*times, strict=True)]
            print(f"| {name} | {len(F)} | {N} | {len(nf.singularities)} | " + " | ".join(f"{x:.2f}" for x in med)
                  + f" | {sm.flipped} | {rep['faces']} | {rep['flipped_faces']} | {rep['boundary_vertices']} |",
                  flush=True)


if __name__ == "__main__":
    main()
