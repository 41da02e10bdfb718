"""How much curvature at the cell's scale a pattern's Tangram can realise: one realistic surface with its height
scaled (the same outline, triangulation and facet noise; the Gaussian curvature K scales about like the square
of the factor), every pattern run with the defaults but an unaligned tiling (``--align none``, what the README's
table was measured with; ``--align auto`` gives BRICK the curvature alignment), and the curvature measured
against the cell's size.

    python bench/brick_curvature.py --surface monkey_saddle --scales 0.25 0.5 0.75 1 --patterns brick box
    python bench/brick_curvature.py --surface mixed --scales 0.5 0.75 --lines 300
    python bench/brick_curvature.py --curvature-only      # every surface at full height, no optimisation

``K h²`` is the angle defect of a cell: K per vertex of the noise-free copy (the angle defect over a third of
the incident area), h the median length of a closed edge (two stitching lines that a rigid edge joins) of the
design; the columns give the area-weighted median and 90th percentile of ``|K| h²`` and the 90th percentiles of
its negative part ``max(−K, 0) h²`` (saddle-shaped) and its positive part; the last curvature column is what
the run itself measures on the noisy mesh (:func:`smocknb.geometry.resolution.cell_curvature` at the closed
points, 90th percentile of the negative part), as the not-converged message quotes it.
Each design is checked from ``pattern.json`` alone (:func:`smocknb.validity.check_pattern`), as in
``bench/realistic.py``.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np
from realistic import checked_files

import smocknb
from smocknb.geometry.nrosy import gaussian_curvature
from smocknb.geometry.resolution import cell_curvature as cell_curvature_at
from smocknb.pipeline import Pipeline
from smocknb.surfaces import SURFACES, realistic_surface


def weighted_quantiles(x: np.ndarray, w: np.ndarray, qs: tuple[float, ...]) -> list[float]:
    """Quantiles ``qs`` (in [0, 1]) of ``x`` (n,) weighted by ``w`` (n,)."""
    o = np.argsort(x)
    c = np.cumsum(w[o]) / np.sum(w)
    return [float(x[o][min(np.searchsorted(c, q), len(x) - 1)]) for q in qs]


def cell_curvature(surface: str, scale: float, n_vertices: int, seed: int, h: float) -> list[float]:
    """Area-weighted median and 90th percentile of ``|K| h²`` on the noise-free copy of the surface, and the
    90th percentiles of its negative and positive parts."""
    m = realistic_surface(surface, n_vertices=n_vertices, seed=seed, noise=0.0, height_scale=scale)
    K, bnd = gaussian_curvature(m.V, m.F)
    a, b, c = (m.V[m.F[:, i]] for i in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    va = np.bincount(m.F.ravel(), np.repeat(area / 3, 3), minlength=len(m.V))
    inner = ~bnd & (va > 0)
    k, w = K[inner] / va[inner] * h * h, va[inner]
    return (weighted_quantiles(np.abs(k), w, (0.5, 0.9)) + weighted_quantiles(np.maximum(-k, 0), w, (0.9,))
            + weighted_quantiles(np.maximum(k, 0), w, (0.9,)))


def measured_negative(mesh: object, Z: np.ndarray, h: float) -> float:
    """90th percentile over the closed points ``Z`` of ``max(−K, 0) h²`` estimated on the (noisy) mesh itself."""
    kh2 = cell_curvature_at(mesh.V, mesh.F, Z, h)  # type: ignore[attr-defined]
    return float(np.percentile(np.maximum(-kh2, 0), 90))


def cell_size(pipe: Pipeline, Z: np.ndarray) -> float:
    """Median length of a closed edge (two stitching lines joined by a rigid edge) with closed points ``Z``."""
    pairs = np.unique(np.sort(pipe.cut.tangram.vertex_line[pipe.open.rigid_edges], axis=1), axis=0)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    return float(np.median(np.linalg.norm(Z[pairs[:, 1]] - Z[pairs[:, 0]], axis=1)))


def curvature_only(surface: str, pattern: str, lines: int, n_vertices: int, seed: int) -> None:
    """The curvature columns for the design's layout before optimisation (pulled-back closed points)."""
    mesh = realistic_surface(surface, n_vertices=n_vertices, seed=seed)
    pipe = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="open")
    h = cell_size(pipe, pipe.cut.Y_closed)
    k = cell_curvature(surface, 1.0, n_vertices, seed, h)
    print(f"| {surface} | 1 | {pattern} | {pipe.cut.n_lines} | {h:.3f} | {k[0]:.4f} / {k[1]:.4f} | {k[2]:.4f} | "
          f"{k[3]:.4f} | {measured_negative(mesh, pipe.cut.Y_closed, h):.4f} | – | – | – | – |", flush=True)


def run(surface: str, pattern: str, scale: float, lines: int, n_vertices: int, seed: int,
        align: str = "none") -> dict:
    mesh = realistic_surface(surface, n_vertices=n_vertices, seed=seed, height_scale=scale)
    pipe = Pipeline(mesh=mesh, pattern=pattern, field__lines=lines, field__align=align)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="optimize")
    dt = time.perf_counter() - t0
    _, chk = checked_files(pipe, mesh)
    cut, opt = pipe.cut, pipe.optimize
    h = cell_size(pipe, opt.Y_closed)
    return {"surface": surface, "pattern": pattern, "scale": scale, "lines": cut.n_lines, "h": h,
            "K_h2": cell_curvature(surface, scale, n_vertices, seed, h),
            "measured_negative": measured_negative(mesh, opt.Y_closed, h), "E_shape": chk["E_shape"],
            "converged": opt.converged, "iterations": opt.iterations, "total_s": dt}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--surface", default="monkey_saddle", choices=SURFACES)
    ap.add_argument("--scales", type=float, nargs="+", default=[0.25, 0.5, 0.75, 1.0])
    ap.add_argument("--patterns", nargs="+", default=["brick"])
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--align", default="none", choices=("none", "auto", "curvature"),
                    help="field__align (default none: the tiling the table in the README was measured with; "
                         "auto aligns BRICK's tiling with the principal curvature directions)")
    ap.add_argument("--json", default=None, help="also write all rows to this file")
    ap.add_argument("--curvature-only", action="store_true",
                    help="the curvature columns of every surface at full height, without optimising")
    a = ap.parse_args()
    rows = []
    print("| surface | height × | pattern | lines | cell h | abs(K) h² median / 90 % | max(−K, 0) h² 90 % | "
          "max(K, 0) h² 90 % | run's estimate, negative 90 % | E_shape | converged | rounds | seconds |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    if a.curvature_only:
        for s in SURFACES:
            for p in a.patterns:
                curvature_only(s, p, a.lines, a.vertices, a.seed)
        return
    for s in a.scales:
        for p in a.patterns:
            try:
                r = run(a.surface, p, s, a.lines, a.vertices, a.seed, a.align)
            except smocknb.SmockError as e:
                print(f"| {a.surface} | {s:g} | {p} | refused: {str(e).split(';')[0]} ||||||||||", flush=True)
                continue
            rows.append(r)
            k = r["K_h2"]
            print(f"| {a.surface} | {s:g} | {p} | {r['lines']} | {r['h']:.3f} | {k[0]:.4f} / {k[1]:.4f} | "
                  f"{k[2]:.4f} | {k[3]:.4f} | {r['measured_negative']:.4f} | {r['E_shape']:.1e} | "
                  f"{'yes' if r['converged'] else '**no**'} | "
                  f"{r['iterations']} | {r['total_s']:.0f} |", flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
