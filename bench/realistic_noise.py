"""How much of E_shape the facet noise of the realistic surfaces puts on the closed edges (README "Realistic
surfaces"), and a continuation from the noise-free surface.

    python bench/realistic_noise.py                          # the cost table
    python bench/realistic_noise.py --cases shell:box:1000:6000 --continue-on-noisy

For each case the design is optimised on the *noise-free* copy of the surface (the same triangulation, z noise
0: it converges in a few dozen rounds); its closed points are carried to the noisy surface with the same faces
and barycentric coordinates, and E_shape of the same fabric is evaluated against the noisy chords: the part
of E_shape the sliding closed points must remove on the noisy mesh. ``--continue-on-noisy`` then resumes the
optimisation on the noisy mesh from there (closed points sliding from the first round).
"""

from __future__ import annotations

import argparse
import dataclasses
import warnings

import numpy as np

from smocknb.geometry.smoothing import taubin_smooth
from smocknb.geometry.walk import SurfaceWalker
from smocknb.mesh import Mesh
from smocknb.pipeline import Pipeline
from smocknb.stages.optimize import optimize_tangram
from smocknb.surfaces import realistic_surface

CASES = ("shell:box:300:1500", "shell:box:1000:1500", "shell:box:1000:6000", "wavy_lily:brick:300:1500",
         "wavy_lily:brick:1000:1500", "wavy_lily:brick:1000:6000")


def case(surface: str, pattern: str, lines: int, n_vertices: int, resume: bool, passes: int = 0) -> dict:
    noisy = realistic_surface(surface, n_vertices)
    smooth = realistic_surface(surface, n_vertices, noise=0.0) if passes == 0 else \
        Mesh(V=taubin_smooth(noisy.V, noisy.F, passes), F=noisy.F, name=noisy.name)
    assert np.array_equal(smooth.F, noisy.F)
    pipe = Pipeline(mesh=smooth, pattern=pattern, field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="optimize")
    opt = pipe.optimize
    Z = np.asarray(opt.Y_closed)
    walker = SurfaceWalker(smooth.V, smooth.F)
    faces, bary = walker.locate(Z)
    Zn = np.einsum("pi,pik->pk", bary, noisy.V[noisy.F[faces]])
    E, vl = pipe.open.rigid_edges, pipe.cut.tangram.vertex_line
    Y = np.asarray(opt.Y_open)
    lengths = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1)

    def e_shape(Zx: np.ndarray) -> tuple[float, float]:
        rel = lengths / np.linalg.norm(Zx[vl[E[:, 1]]] - Zx[vl[E[:, 0]]], axis=1) - 1
        return float(rel @ rel), float(np.sqrt(np.mean(rel * rel)))

    row = {"case": f"{surface} {pattern} {pipe.cut.n_lines} lines, {n_vertices} vertices", "edges": len(E),
           "smooth": e_shape(Z)[0], "smooth_rounds": opt.iterations, "noisy": e_shape(Zn)[0],
           "rms": e_shape(Zn)[1]}
    if resume:
        cut = dataclasses.replace(pipe.cut, mesh=noisy, Y_closed=Zn)
        op = dataclasses.replace(pipe.open, targets=np.linalg.norm(Zn[vl[E[:, 1]]] - Zn[vl[E[:, 0]]], axis=1))
        params = Pipeline(mesh=noisy, pattern=pattern, field__lines=lines, optimize__slide="always").params("optimize")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = optimize_tangram({"open": op, "cut": cut, "resume": opt}, params)
        hist = [h.E_shape for h in res.history][opt.iterations:]
        row.update(continued=res.E_shape, best=min(hist, default=float("nan")), rounds=len(hist),
                   converged=res.converged)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--cases", nargs="+", default=list(CASES), metavar="SURFACE:PATTERN:LINES:VERTICES")
    ap.add_argument("--continue-on-noisy", action="store_true")
    ap.add_argument("--smooth-passes", type=int, default=0,
                    help="start on the noisy mesh Taubin-smoothed this many times instead of the noise-free copy")
    a = ap.parse_args()
    print("| case | rigid edges | E_shape, noise-free (rounds) | same fabric on the noisy mesh | RMS edge error |"
          + (" continued on the noisy mesh (best, rounds) |" if a.continue_on_noisy else ""))
    print("|---|---|---|---|---|" + ("---|" if a.continue_on_noisy else ""))
    for c in a.cases:
        s, p, n, v = c.split(":")
        r = case(s, p, int(n), int(v), a.continue_on_noisy, a.smooth_passes)
        line = (f"| {r['case']} | {r['edges']} | {r['smooth']:.1e} ({r['smooth_rounds']}) | {r['noisy']:.2g} | "
                f"{r['rms']:.1%} |")
        if a.continue_on_noisy:
            line += (f" {r['continued']:.1e}{' converged' if r['converged'] else ''} ({r['best']:.1e}, "
                     f"{r['rounds']}) |")
        print(line, flush=True)


if __name__ == "__main__":
    main()
