"""How low BRICK's E_shape can go on a surface, and where the rest of it lies (README "What BRICK needs").

    python bench/brick_floor.py --surfaces monkey_saddle mixed --seeds 1 2 --lines 300 600 1000
    python bench/brick_floor.py --surfaces monkey_saddle mixed --seeds 2 --lines 300 1000 --noise 0

Each row is one design of BRICK on a realistic surface (``smocknb.surfaces.realistic_surface``, 6 mesh vertices
per stitching line asked for) with the tolerance lowered to 1e-7, so that the run does not stop at the first
round below 1e-4 but goes on as far as the schedule takes it (defaults otherwise: the curvature alignment, the
closed points sliding, the smooth-start fallback). ``best E`` is the lowest E_shape of any of its rounds with the
closed points on the mesh (not the smooth start's first phase, measured on its smoothed copy): what a run could
reach at best. With ``--noise 0`` the surfaces have no facet noise (the same triangulation).

The next columns say where the rest lies. Every rigid edge of the last layout gets its face's anisotropy at the
cell's scale ``a = (k1 − k2)² h²`` and the angle θ between the tiling and the nearest principal direction there
(``smocknb.stages.field.curvature_pull``); the twist of a planar-quad cell goes like (k1 − k2) h² sin 2θ, so
its squared error like ``a sin² 2θ``. ``top fifth`` is the share of E_shape on the fifth of the edges (at least
2 cell sizes from the rim) with the largest ``a sin² 2θ``; ``ratio`` the mean squared error there over that of
the half with the smallest; ``rim`` the share of E_shape within 2 cell sizes of the rim.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np
from scipy.spatial import cKDTree

from smocknb.geometry.field import face_frames, quarter_angle
from smocknb.pipeline import Pipeline
from smocknb.stages.field import curvature_pull
from smocknb.surfaces import SURFACES, realistic_surface
from smocknb.validity import _surface_distance  # the checker's own distance (libigl, exact)

VERTICES_PER_LINE = 6


def row(surface: str, seed: int, lines: int, noise: float) -> dict:
    mesh = realistic_surface(surface, n_vertices=VERTICES_PER_LINE * lines, seed=seed, noise=noise)
    pipe = Pipeline(mesh=mesh, pattern="brick", field__lines=lines, optimize__tolerance=1e-7)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        snaps = list(pipe.iterate_optimize())
    o, op, cut, fld = pipe.optimize, pipe.open, pipe.cut, pipe.field
    # the best round whose closed points are on the mesh (the smooth start's first phase measures E_shape on its
    # smoothed copy)
    scale = float(np.mean(op.targets))
    best = float("nan")
    for i in np.argsort([s.E_shape for s in snaps]):
        Zs = snaps[i].Y_closed
        if Zs is not None and _surface_distance(Zs, mesh.V, mesh.F).max() < 1e-6 * scale:
            best = snaps[i].E_shape
            break
    Y, Z = o.Y_open, o.Y_closed
    E = op.rigid_edges
    ends = cut.tangram.vertex_line[E]
    t = np.linalg.norm(Z[ends[:, 1]] - Z[ends[:, 0]], axis=1)
    r = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1) / t - 1
    h = float(t.mean())
    fr = face_frames(mesh.V, mesh.F)
    d1, _beta, a, _group = curvature_pull(mesh, fr, lines)
    theta = quarter_angle(d1, fld.U)
    mid = 0.5 * (Z[ends[:, 0]] + Z[ends[:, 1]])
    face = cKDTree(mesh.V[mesh.F].mean(axis=1)).query(mid)[1]
    x = a[face] * np.sin(2 * theta[face]) ** 2
    rim = cKDTree(mesh.V[np.concatenate(mesh.boundary_loops)]).query(mid)[0] < 2 * h
    inner = np.flatnonzero(~rim)
    order = inner[np.argsort(x[inner])]
    top, low = order[int(0.8 * len(order)):], order[: len(order) // 2]
    e2 = r * r
    total = float(e2.sum())
    return {"surface": surface, "seed": seed, "lines": cut.n_lines, "vertices": len(mesh.V), "noise": noise,
            "misalignment": fld.misalignment, "best": best, "last": o.E_shape,
            "top": float(e2[top].sum()) / total, "ratio": float(e2[top].mean() / max(e2[low].mean(), 1e-300)),
            "rim": float(e2[rim].sum()) / total}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--surfaces", nargs="+", default=["monkey_saddle", "mixed"], choices=SURFACES)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--lines", type=int, nargs="+", default=[300, 1000])
    ap.add_argument("--noise", type=float, default=0.15, help="facet noise (realistic_surface's; 0: none)")
    a = ap.parse_args()
    print("| surface | seed | lines | vertices | misalignment (RMS °) | best E | last E | top fifth | ratio | rim |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for surface in a.surfaces:
        for seed in a.seeds:
            for lines in a.lines:
                w = row(surface, seed, lines, a.noise)
                print(f"| {w['surface']} | {w['seed']} | {w['lines']} | {w['vertices']} | {w['misalignment']:.1f} | "
                      f"{w['best']:.2g} | {w['last']:.2g} | {w['top']:.2f} | {w['ratio']:.2g} | {w['rim']:.2f} |",
                      flush=True)


if __name__ == "__main__":
    main()
